"""Headless speed: the Fig. 6 mission (controller at 100 Hz) against real time.

Run from the repository root::

    .venv/bin/python bench/headless_speed.py

Times the closed loop (Plant.measure, Mission.update, Plant.step per 10 ms step) for the
Fig. 6 mission in both modes, best of a few repeats, after one warm-up run that builds the
fuzzy surface (its one-off cost is printed too). Also prints, for scale, what one
``skfuzzy.control`` evaluation per controller per step would cost.
"""

from __future__ import annotations

import sys
import time
import warnings

import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_experiments.experiments import resolve, run_setup


def main() -> int:
    warnings.simplefilter("ignore", DeprecationWarning)
    print("command: .venv/bin/python bench/headless_speed.py")
    start = time.perf_counter()
    run_setup(resolve("fig6"))
    print(f"first run incl. building the fuzzy surface: {time.perf_counter() - start:.3f} s")
    for mode in ("steer", "paper"):
        best = None
        for _ in range(5):
            start = time.perf_counter()
            trace, metrics = run_setup(resolve("fig6", mode=mode))
            wall = time.perf_counter() - start
            best = wall if best is None else min(best, wall)
        simulated = metrics["duration_s"]
        steps = len(trace.time_s)
        print(
            f"fig6 {mode}: {simulated:.2f} s simulated, {steps} control steps, "
            f"{best:.3f} s wall -> {simulated / best:.0f}x real time "
            f"({best / steps * 1e6:.0f} us per step)"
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
