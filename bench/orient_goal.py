"""The goal of the controller benchmarks (``latency.py``, ``controller_floor.py`` through it,
``pose_path.py``, ``cold_step.py``): at the goal position with the approach 3 degrees off the
nose of a robot at the origin pointing along world +X, so the mission stays in ORIENT under
the fuzzy-PI stage of the proposed law (switch angle 6 degrees), the costliest step."""

import math

ANGLE_OFF_NOSE_RAD = math.radians(3.0)


def orient_goal():
    """The goal as a ``helix_control.mission.Goal`` of whichever ``helix_control`` is first
    on ``sys.path`` (``cold_step.py --mypyc`` puts a compiled copy there)."""
    from helix_control.mission import Goal

    angle = ANGLE_OFF_NOSE_RAD
    return Goal((0.0, 0.0, 0.0), (math.cos(angle), math.sin(angle), 0.0))
