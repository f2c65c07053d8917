<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helix_core</name>
  <version>0.1.0</version>
  <description>ROS-free shared core of helix: rotations, the exact kinematics of the three-helix swimmer, input validation, the parameter-spec type.</description>
  <maintainer email="helix@example.com">helix developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
