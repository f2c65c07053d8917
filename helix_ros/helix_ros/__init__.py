"""helix_ros: the ROS 2 plumbing every helix node shares (rclpy).

QoS profiles, the node main, the CDR fast path, the dedicated pose subscription, and the
conversions between messages and core types / between parameter specs and ROS parameters.
It depends on ``helix_core`` and ROS only, never on the plant or the controller.
"""
