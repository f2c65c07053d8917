<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helix_experiments</name>
  <version>0.1.0</version>
  <description>Headless closed-loop experiments of helix: the paper's cases, the closed-loop runner and metrics, experiment, paper_figures and sweep.</description>
  <maintainer email="helix@example.com">helix developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>helix_core</exec_depend>
  <exec_depend>helix_sim</exec_depend>
  <exec_depend>helix_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- sweep: pip (requirements/python-native.txt) where rosdep has no key -->
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
