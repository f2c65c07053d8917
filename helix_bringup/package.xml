<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>helix_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the helix graph: the graph defined once (launch file, `helix graph`, the main job and the graph tests use it), the process supervisor, the `helix` command and the main_job entry point.</description>
  <maintainer email="helix@example.com">helix developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>helix_core</exec_depend>
  <exec_depend>helix_ros</exec_depend>
  <exec_depend>helix_sim</exec_depend>
  <exec_depend>helix_control</exec_depend>
  <exec_depend>helix_rerun</exec_depend>
  <exec_depend>helix_experiments</exec_depend>
  <exec_depend>helix_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
