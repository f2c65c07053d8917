<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helix_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 plumbing shared by the helix nodes: QoS profiles, node main, CDR fast path, dedicated subscription, message and parameter conversions.</description>
  <maintainer email="helix@example.com">helix developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>helix_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
