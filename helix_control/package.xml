<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helix_control</name>
  <version>0.1.0</version>
  <description>Error geometry, P / PI / fuzzy-PI laws and the staged 5-DOF mission of the helix microrobot; the controller node and the goal command (what ships to hardware: no rerun-sdk).</description>
  <maintainer email="helix@example.com">helix developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>helix_core</exec_depend>
  <exec_depend>helix_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>helix_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>python3-packaging</exec_depend>
  <!-- scikit-fuzzy has no rosdep key: make setup installs it (requirements/python-native.txt and rerun-native.txt on a native install) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
