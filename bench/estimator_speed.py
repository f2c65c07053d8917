"""Estimator cost per pose (issue 13: <= 50 us), against the mission step it sits in front of.

Run from the repository root::

    .venv/bin/python bench/estimator_speed.py

Feeds :class:`helix_control.estimator.PoseEstimator` the frames of a Fig. 6 run behind a
30 Hz camera with 50 ms latency (and a 100 Hz perfect sensor), with the commands the mission
gave, and times ``update`` + ``command`` per pose, best of 10 rounds. Baseline in the same
rounds (the two take turns): ``Mission.update`` with ``estimator=none`` on the same poses (the
rest of the per-pose controller work).
"""

from __future__ import annotations

import math
import sys
import time

import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_control.estimator import PoseEstimator
from helix_control.mission import Goal, Mission, MissionParams
from helix_core.kinematics import PlantParams
from helix_experiments.closed_loop import MissionController, run_closed_loop
from helix_experiments.experiments import _start_quaternion, resolve
from helix_sim.plant import Plant

REPEATS = 10


class _Recorder(MissionController):
    """The mission controller, keeping every input and answer for the replay."""

    def __init__(self, *args):
        super().__init__(*args)
        self.calls = []

    def update(self, stamp_s, position, orientation, now_s):
        step = super().update(stamp_s, position, orientation, now_s)
        self.calls.append((stamp_s, position, orientation, now_s, step.rates_hz))
        return step


def _calls(overrides: dict):
    setup = resolve("fig6", overrides=overrides)
    case = setup.case
    goal = Goal(case.goal_position_m, case.target_approach)
    recorder = _Recorder(setup.params, goal)
    plant = Plant(setup.sim, initial_orientation_xyzw=_start_quaternion(case.start_approach))
    run_closed_loop(plant, recorder, 60.0)
    return recorder.calls, goal


def _best_per_call(functions, count: int) -> list[float]:
    """Best wall time per call of each function over ``REPEATS`` rounds, the functions taking
    turns within each round (the machine's speed drifts: both see the same moments)."""
    best = [math.inf] * len(functions)
    for _ in range(REPEATS):
        for index, function in enumerate(functions):
            start = time.perf_counter()
            function()
            best[index] = min(best[index], time.perf_counter() - start)
    return [wall / count for wall in best]


def main() -> int:
    print("command: .venv/bin/python bench/estimator_speed.py")
    for label, overrides in (
        (
            "30 Hz camera, 50 ms, noise",
            {
                "pose_rate_hz": 30,
                "latency_s": 0.05,
                "position_noise_m": 2e-6,
                "angle_noise_rad": 2e-3,
            },
        ),
        ("100 Hz perfect sensor", {}),
    ):
        calls, goal = _calls(overrides)

        def estimate(calls=calls):
            estimator = PoseEstimator(PlantParams())
            for stamp, position, orientation, now, rates in calls:
                estimator.update(stamp, position, orientation, now)
                estimator.command(now, rates)

        def mission_only(calls=calls, goal=goal):
            mission = Mission(MissionParams(estimator="none"))
            mission.set_goal(goal)
            for k, (_, position, orientation, _, _) in enumerate(calls):
                mission.update(k * 0.01, position, orientation)

        estimator_s, mission_s = _best_per_call((estimate, mission_only), len(calls))
        print(
            f"{label}: {len(calls)} poses; estimator {estimator_s * 1e6:.1f} us per pose "
            f"(target <= 50 us); Mission.update without it {mission_s * 1e6:.1f} us "
            f"(ratio {estimator_s / mission_s:.2f})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
