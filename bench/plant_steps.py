"""Benchmark: plant steps per second, rigid vs Euler, with and without disturbances.

Run from the repository root:

    .venv/bin/python bench/plant_steps.py [--steps N]

Each case steps one Plant with rates that change every step (as under closed-loop control)
at dt = 1 ms, and reports the best of three runs. "all on" enables every disturbance and the
sensor model, and calls measure() after each step.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_sim.params import config_from_overrides
from helix_sim.plant import Plant

ALL_ON = {
    "flow_mps": (1e-6, 0, 0),
    "disturbance_omega_radps": (0, 0.01, 0),
    "thrust_efficiency": (1, 0.9, 1.1),
    "brownian_translation_m2ps": 1e-12,
    "brownian_rotation_rad2ps": 1e-3,
    "actuator_time_constant_s": 0.02,
    "position_noise_m": 1e-6,
    "angle_noise_rad": 1e-3,
    "latency_s": 0.02,
}


def steps_per_second(overrides: dict, steps: int, measure: bool) -> float:
    rates = np.random.default_rng(0).uniform(-50.0, 50.0, (steps, 3))
    best = 0.0
    for _ in range(3):
        plant = Plant(config_from_overrides(overrides))
        start = time.perf_counter()
        for command in rates:
            plant.step(command, 1e-3)
            if measure:
                plant.measure()
        best = max(best, steps / (time.perf_counter() - start))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    steps = parser.parse_args().steps
    print(
        "command: .venv/bin/python bench/plant_steps.py"
        + (f" --steps {steps}" if steps != 20000 else "")
    )
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
        f"{steps} steps per run, best of 3"
    )
    for model in ("rigid", "euler"):
        for label, overrides, measure in (("nominal", {}, False), ("all on", ALL_ON, True)):
            rate = steps_per_second({"model": model, **overrides}, steps, measure)
            print(f"  {model:<6} {label:<8} {rate:>9,.0f} steps/s  ({1e6 / rate:5.1f} us/step)")


if __name__ == "__main__":
    main()
