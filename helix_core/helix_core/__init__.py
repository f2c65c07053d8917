"""helix_core: what the plant and the controller share, ROS-free (numpy, scipy).

Rotations, the exact kinematics of the three-helix swimmer (one implementation, used by the
simulated plant and by the controller's estimator), input validation and the one
parameter-spec type every node, command line, YAML file and docs table is made from.
Nothing here imports rclpy or another helix package.
"""
