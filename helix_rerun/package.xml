<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helix_rerun</name>
  <version>0.1.0</version>
  <description>Rerun bridge of the helix graph: the scene model and the rerun_bridge node.</description>
  <maintainer email="helix@example.com">helix developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>helix_core</exec_depend>
  <exec_depend>helix_ros</exec_depend>
  <exec_depend>helix_control</exec_depend>
  <exec_depend>helix_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <!-- rerun-sdk has no rosdep key: make setup installs it (requirements/rerun-native.txt on a native install) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
