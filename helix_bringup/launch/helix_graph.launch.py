"""The helix graph on a native ROS 2 install, built from the one graph definition
(:func:`helix_bringup.graph.graph_nodes`): simulator + controller (+ rerun_bridge) in /helix.

    ros2 launch helix_bringup helix_graph.launch.py [real_time_factor:=5.0] [lockstep:=true]
        [use_sim_time:=true] [bridge:=true] [sink:=save] [recording_path:=out/run.rrd]
        [namespace:=helix] [params_file:=my.yaml]
    ros2 run helix_control goal --position -0.010 -0.015 0.020 --approach 4 7 -4 --wait

`ros2 launch helix_bringup helix_graph.launch.py --show-args` lists the arguments. The PyPI
route has no `launch`; `helix graph` starts the same nodes from the same definition.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from helix_bringup.graph import GRAPH_ARGUMENTS, graph_nodes, options_from_arguments


def _graph(context):
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in GRAPH_ARGUMENTS}
    return [
        Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.name,
            namespace=spec.namespace,
            output="screen",
            parameters=[*spec.params_files, dict(spec.parameters)],
        )
        for spec in graph_nodes(options_from_arguments(values))
    ]


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
            for a in GRAPH_ARGUMENTS
        ]
        + [OpaqueFunction(function=_graph)]
    )
