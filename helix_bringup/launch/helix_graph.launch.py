"""The helix graph on a native ROS 2 install: simulator + controller (+ rerun_bridge) in /helix.

    ros2 launch helix_control helix_graph.launch.py [real_time_factor:=5.0] [lockstep:=true]
        [use_sim_time:=true] [bridge:=false] [namespace:=helix]
    ros2 run helix_control goal --position -0.010 -0.015 0.020 --approach 4 7 -4 --wait

The PyPI route has no `launch`; `helix graph` starts the same nodes with the same files.
"""

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    simulator_yaml = get_package_share_directory("helix_sim") + "/config/simulator.yaml"
    controller_yaml = get_package_share_directory("helix_control") + "/config/controller.yaml"
    namespace = LaunchConfiguration("namespace")
    use_sim_time = ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool)
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "namespace",
                default_value="helix",
                description="namespace of the graph (one per robot)",
            ),
            DeclareLaunchArgument(
                "use_sim_time",
                default_value="true",
                description="controller and bridge follow the simulator's /clock",
            ),
            DeclareLaunchArgument(
                "real_time_factor", default_value="1.0", description="sim seconds per wall second"
            ),
            DeclareLaunchArgument(
                "lockstep",
                default_value="false",
                description="simulator holds sim time until each pose is answered",
            ),
            DeclareLaunchArgument(
                "bridge", default_value="false", description="also start the Rerun bridge"
            ),
            Node(
                package="helix_sim",
                executable="simulator",
                name="simulator",
                namespace=namespace,
                output="screen",
                parameters=[
                    simulator_yaml,
                    {
                        "real_time_factor": ParameterValue(
                            LaunchConfiguration("real_time_factor"), value_type=float
                        ),
                        "lockstep": ParameterValue(
                            LaunchConfiguration("lockstep"), value_type=bool
                        ),
                    },
                ],
            ),
            Node(
                package="helix_control",
                executable="controller",
                name="controller",
                namespace=namespace,
                output="screen",
                parameters=[controller_yaml, {"use_sim_time": use_sim_time}],
            ),
            Node(
                package="helix_control",
                executable="rerun_bridge",
                name="rerun_bridge",
                namespace=namespace,
                output="screen",
                parameters=[{"use_sim_time": use_sim_time}],
                condition=IfCondition(LaunchConfiguration("bridge")),
            ),
        ]
    )
