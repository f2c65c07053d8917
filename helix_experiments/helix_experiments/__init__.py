"""helix_experiments: the headless closed loop (plant core + controller core, no ROS), the
paper's cases and their metrics, and the ``experiment`` / ``paper_figures`` commands.
"""
