"""Headless speed: the Fig. 6 mission (perfect 100 Hz sensor) against real time.

Run from the repository root::

    .venv/bin/python bench/headless_speed.py

Times :func:`helix_experiments.experiments.run_setup` (the event-driven closed loop: one
plant step per frame event, the estimator, the mission) for the Fig. 6 mission, with the
estimator (the default) and without, best of a few repeats, after one warm-up run that
builds the fuzzy surface (its one-off cost is printed too). Baseline in the same run: the
fixed-period loop this project used before (``Plant.measure``, ``Mission.update``,
``Plant.step`` every 10 ms, no estimator, a list of arrays per row), on the same cores.
Also prints a 30 Hz / 50 ms camera run and, for scale, what one ``skfuzzy.control``
evaluation per controller per step would cost.
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_control.mission import Goal, Mission, Stage
from helix_experiments.experiments import _start_quaternion, resolve, run_setup
from helix_sim.plant import Plant

REPEATS = 5


def _best(function) -> tuple[float, object]:
    best, result = None, None
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = function()
        wall = time.perf_counter() - start
        best = wall if best is None else min(best, wall)
    return best, result


def fixed_period_loop(setup, dt_s: float = 0.01) -> float:
    """The loop before the event-driven runner; returns the simulated time at HOLD."""
    case = setup.case
    mission = Mission(setup.params)
    plant = Plant(setup.sim, initial_orientation_xyzw=_start_quaternion(case.start_approach))
    mission.set_goal(Goal(np.array(case.goal_position_m), np.array(case.target_approach)))
    rows = []
    for _ in range(int(round(60.0 / dt_s)) + 1):
        measurement = plant.measure()
        out = mission.update(plant.time_s, measurement.position_m, measurement.orientation_xyzw)
        rows.append((plant.time_s, plant.position_m, plant.rotation[:, 0], out.rates_hz))
        if out.stage in (Stage.HOLD, Stage.FAULT):
            break
        plant.step(out.rates_hz, dt_s)
    return plant.time_s


def main() -> int:
    warnings.simplefilter("ignore", DeprecationWarning)
    print("command: .venv/bin/python bench/headless_speed.py")
    start = time.perf_counter()
    run_setup(resolve("fig6"))
    print(f"first run incl. building the fuzzy surface: {time.perf_counter() - start:.3f} s")
    none = resolve("fig6", overrides={"estimator": "none"})
    baseline_wall, simulated = _best(lambda: fixed_period_loop(none))
    print(
        f"baseline, fixed 10 ms loop, estimator none: {simulated:.2f} s simulated, "
        f"{baseline_wall:.3f} s wall -> {simulated / baseline_wall:.0f}x real time"
    )
    runs = (
        ("event-driven, estimator none", none),
        ("event-driven, estimator kalman (default)", resolve("fig6")),
        (
            "event-driven, kalman, 30 Hz / 50 ms camera",
            resolve("fig6", overrides={"pose_rate_hz": 30, "latency_s": 0.05}),
        ),
    )
    for label, setup in runs:
        wall, (trace, metrics) = _best(lambda setup=setup: run_setup(setup))
        simulated = metrics["duration_s"]
        steps = len(trace.time_s)
        print(
            f"{label}: {simulated:.2f} s simulated, {steps} frames, {wall:.3f} s wall -> "
            f"{simulated / wall:.0f}x real time ({wall / steps * 1e6:.0f} us per frame; "
            f"{baseline_wall / wall:.2f}x the baseline's speed)"
        )

    from skfuzzy import control as ctrl

    from helix_control.fuzzy import FuzzySpec, control_system

    simulation = ctrl.ControlSystemSimulation(
        control_system(FuzzySpec(implication="min")), cache=False
    )
    start = time.perf_counter()
    for k in range(50):
        simulation.input["error_abs"] = 0.01 + 1e-4 * k
        simulation.input["error_rate"] = 0.01
        simulation.compute()
    per_call = (time.perf_counter() - start) / 50
    print(
        f"for scale: skfuzzy.control takes {per_call * 1e3:.1f} ms a call; two per step "
        f"would cap a 100 Hz loop at {0.01 / (2 * per_call):.2f}x real time inside the "
        "fuzzy region"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
