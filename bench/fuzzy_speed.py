"""Fuzzy gain scheduler speed: skfuzzy.control vs the exact evaluation vs the fast path.

Run from the repository root::

    .venv/bin/python bench/fuzzy_speed.py

Prints, in one run and on the same inputs: one ``skfuzzy.control`` evaluation (both outputs,
min implication: the only one it supports), one exact evaluation (both outputs, product and
min), and one full fast-path control step (both gains of both controllers, i.e. two surface
lookups, plus the rest of the fuzzy-PI update), with the ratios against skfuzzy.
"""

from __future__ import annotations

import math
import sys
import time
import warnings

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_control.fuzzy import FuzzySpec, GainSurface, control_system, exact_gains
from helix_control.geometry import helix_errors
from helix_control.mission import MissionParams, build_law


def _per_call(function, inputs, repeat=1):
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        for args in inputs:
            function(*args)
        best = min(best, (time.perf_counter() - start) / len(inputs))
    return best


def main() -> int:
    from skfuzzy import control as ctrl

    warnings.simplefilter("ignore", DeprecationWarning)
    spec_min = FuzzySpec(implication="min")
    spec_product = FuzzySpec()
    rng = np.random.default_rng(0)
    pairs = list(
        zip(
            rng.uniform(0, spec_min.error_max, 200),
            rng.uniform(-1, 1, 200) * spec_min.error_rate_max_per_s,
        )
    )

    simulation = ctrl.ControlSystemSimulation(control_system(spec_min), cache=False)

    def skfuzzy_call(e, r):
        simulation.input["error_abs"] = e
        simulation.input["error_rate"] = r
        simulation.compute()
        return simulation.output["kp"], simulation.output["ki"]

    t_skfuzzy = _per_call(skfuzzy_call, pairs[:100])
    t_exact_min = _per_call(lambda e, r: exact_gains(spec_min, e, r), pairs, repeat=2)
    t_exact_product = _per_call(lambda e, r: exact_gains(spec_product, e, r), pairs, repeat=2)
    surface = GainSurface(spec_product)
    t_lookup = _per_call(surface.gains, pairs * 50, repeat=3)

    # A full fuzzy-PI control step: filter, two lookups (both gains each), PI, saturation.
    law = build_law(MissionParams(law="fuzzy_pi"))
    errors = [
        helix_errors(np.eye(3), [1.0, 1e-3 * math.cos(a), 1e-3 * math.sin(a)])
        for a in rng.uniform(0, 2 * math.pi, 200)
    ]
    law.update(errors[0], 0.0)
    t_step = _per_call(lambda e: law.update(e, 0.01), [(e,) for e in errors] * 50, repeat=3)
    t_two_lookups = 2 * t_lookup

    rows = [
        ("skfuzzy.control, one call (Kp and Ki, min)", t_skfuzzy),
        ("exact evaluation, one call (Kp and Ki, min)", t_exact_min),
        ("exact evaluation, one call (Kp and Ki, product)", t_exact_product),
        ("fast path: both gains of both controllers (2 lookups)", t_two_lookups),
        ("fast path: full fuzzy-PI control step (update)", t_step),
    ]
    print("command: .venv/bin/python bench/fuzzy_speed.py")
    print(f"{'what':<58} {'per call':>12} {'vs skfuzzy':>11}")
    for label, seconds in rows:
        print(f"{label:<58} {seconds * 1e6:>9.1f} us {t_skfuzzy / seconds:>10.0f}x")
    print(
        f"fast path budget: full control step {t_step * 1e6:.1f} us "
        f"({'within' if t_step <= 20e-6 else 'OVER'} the 20 us budget)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
