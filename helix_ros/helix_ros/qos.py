"""QoS profiles of the helix graph, as named constants (one place for every node and tool).

- ``GOAL_QOS``: reliable, transient local, keep last 1 -- the goal is *latched*, so a
  controller (or bridge) that starts or restarts late still receives the last goal. A
  subscriber must use this profile too (a volatile subscriber gets no history).
- ``POSE_QOS``, ``RATES_QOS``: reliable, volatile, keep last 5 -- the control loop wants the
  newest sample; a small depth keeps a slow subscriber from building a backlog. Publishers
  of poses offer ``POSE_QOS`` (reliable), which every subscriber accepts.
- ``POSE_SUBSCRIPTION_QOS``: best effort, volatile, keep last 5 -- for subscriptions to the
  measured ``pose`` (REP 2003's sensor-data rule): it matches reliable publishers and the
  best-effort ``SensorDataQoS`` of camera drivers alike, and a lost sample is skipped, not
  waited for (the stamp carries the timing; a newer pose replaces it).
- ``GOAL_POSE_QOS``: reliable, volatile, keep last 1 -- for ``goal_pose`` subscriptions:
  matches RViz's goal tool (a volatile publisher) and latched publishers alike.
- ``STATE_QOS``: reliable, volatile, keep last 10 (controller_state, one per pose).
- ``CLOCK_QOS``: for publishing ``/clock``: reliable, keep last 1; compatible with the
  best-effort subscription rclpy's ``TimeSource`` makes for ``use_sim_time``.

Importing this module needs rclpy (it is not part of the ROS-free core).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _reliable_keep_last(
    depth: int, durability: DurabilityPolicy = DurabilityPolicy.VOLATILE
) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=durability,
    )


GOAL_QOS = _reliable_keep_last(1, DurabilityPolicy.TRANSIENT_LOCAL)
POSE_QOS = _reliable_keep_last(5)
POSE_SUBSCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
RATES_QOS = _reliable_keep_last(5)
GOAL_POSE_QOS = _reliable_keep_last(1)
STATE_QOS = _reliable_keep_last(10)
CLOCK_QOS = _reliable_keep_last(1)
