"""A subject of ``python bench/latency.py --floor``: the controller node without its control step.

The controller's own node (its pose thread, the pose read from its bytes, its checks and gate,
the prepared rates bytes, the state message, the timers), with ``Mission.update`` replaced by
one that hands zero rates out at once and returns an idle output. The controller's latency
minus this one's is what the control step (estimator and law) adds end to end. Runs from the
checkout's sources; takes the controller's ``--ros-args``. Not a test.
"""

from __future__ import annotations

import os

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_control.controller_node import ControllerNode
from helix_control.mission import MissionOutput, Stage
from helix_ros.node_main import run_node


def make_floor() -> ControllerNode:
    node = ControllerNode()
    mode = node.mission.params.mode
    idle = MissionOutput(rates_hz=np.zeros(3), stage=Stage.IDLE, law="none", mode=mode)

    def no_control(_t_s, _position, _orientation, now_s=None, on_rates=None) -> MissionOutput:
        if on_rates is not None:
            on_rates((0.0, 0.0, 0.0))
        return idle

    node.mission.update = no_control  # the node calls it as self._mission.update
    return node


if __name__ == "__main__":
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    raise SystemExit(run_node(make_floor, "controller_floor"))
