"""helix_rerun: the Rerun bridge (rerun-sdk), kept out of the controller that ships to hardware.

``rerun_scene`` is the ROS-free scene model; ``rerun_bridge_node`` the thin node around it.
"""
