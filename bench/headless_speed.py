"""Headless speed: the Fig. 6 mission against real time, and against the code issue 12 timed.

Run from the repository root (needs the git history: not a shallow clone)::

    .venv/bin/python bench/headless_speed.py [--rounds 5] [--repeats 5]

Issue 12 timed Fig. 6 behind the perfect 100 Hz sensor at 169x real time (0.066 s of wall
time for 11.1 s): the code of revision ``9107db2`` (a fixed 10 ms loop of ``Plant.measure``,
``Mission.update``, ``Plant.step``; no estimator), and asked for >= 300x, i.e. 300 / 169 =
1.78x its speed. This machine's speed drifts 2-3x within a day, so the bench times that
revision (in a temporary git worktree) and this checkout in the same run: in turn, in child
processes, ``--rounds`` times, each the best CPU time (``time.process_time``) of
``--repeats`` runs after one warm-up run. It prints the real-time factors measured here, each
case's speed as a multiple of the issue's code, and that multiple applied to the issue's 169x
(what the case would make on the machine as it ran when the issue was filed). Cases of this
checkout (``bench/headless_against.py``'s): ``estimator=none`` (the issue's setting), the
default estimator, and a 30 Hz / 50 ms noisy camera. Also prints the one-off cost of building
the fuzzy surface, and for scale what one ``skfuzzy.control`` evaluation per controller per
step would cost.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import source_paths  # noqa: F401  (the helix sources on sys.path)
from checkout import ROOT, worktree
from headless_against import keep_fastest, measure_checkout

#: The revision whose Fig. 6 run issue 12 timed (its cores were in helix_sim), and the figures
#: the issue states.
ISSUE_REVISION = "9107db2"
ISSUE_MODULE = "helix_sim.experiments"
ISSUE_REAL_TIME_X = 169.0
TARGET_REAL_TIME_X = 300.0


def _mission(figures: dict) -> str:
    return (
        f"HOLD at {figures['total_time_s']:.2f} s, {figures['final_position_error_m'] * 1e6:.3f} "
        f"um, {figures['final_heading_error_deg']:.4f} deg"
    )


def _fuzzy_for_scale() -> str:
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
    return (
        f"for scale: skfuzzy.control takes {per_call * 1e3:.1f} ms a call; two per step "
        f"would cap a 100 Hz loop at {0.01 / (2 * per_call):.2f}x real time inside the "
        "fuzzy region"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore", DeprecationWarning)
    print(
        f"command: .venv/bin/python bench/headless_speed.py --rounds {args.rounds} "
        f"--repeats {args.repeats}"
    )
    from helix_experiments.experiments import resolve, run_setup

    start = time.perf_counter()
    run_setup(resolve("fig6"))
    print(f"first run incl. building the fuzzy surface: {time.perf_counter() - start:.3f} s")

    issue: dict | None = None
    now: dict[str, dict] = {}
    with worktree(ISSUE_REVISION) as issue_root:
        for _ in range(args.rounds):
            [figures] = measure_checkout(issue_root, args.repeats, {"": {}}, ISSUE_MODULE).values()
            issue = keep_fastest(issue, figures)
            for name, figures in measure_checkout(ROOT, args.repeats).items():
                now[name] = keep_fastest(now.get(name), figures)
    assert issue is not None
    issue_x = issue["duration_s"] / issue["cpu_s"]
    print(
        f"the code issue 12 timed ({ISSUE_REVISION}, fixed 10 ms loop, 100 Hz perfect sensor): "
        f"{_mission(issue)}; {issue['cpu_s'] * 1e3:.1f} ms CPU -> {issue_x:.0f}x real time "
        f"here (the issue: {ISSUE_REAL_TIME_X:.0f}x)"
    )
    for name, figures in now.items():
        ratio = issue["cpu_s"] / figures["cpu_s"]
        print(
            f"this checkout, {name}: {_mission(figures)}; {figures['cpu_s'] * 1e3:.1f} ms CPU "
            f"-> {figures['duration_s'] / figures['cpu_s']:.0f}x real time here; "
            f"{ratio:.2f}x the issue's code -> {ratio * ISSUE_REAL_TIME_X:.0f}x on the "
            "issue's machine"
        )
    ratio = issue["cpu_s"] / now["100 Hz, estimator none"]["cpu_s"]
    needed = TARGET_REAL_TIME_X / ISSUE_REAL_TIME_X
    verdict = "met" if ratio >= needed else "NOT met"
    print(
        f"issue 12: >= {TARGET_REAL_TIME_X:.0f}x asks {needed:.2f}x the speed of the code it "
        f"timed at {ISSUE_REAL_TIME_X:.0f}x; estimator none runs at {ratio:.2f}x: {verdict}"
    )
    print(_fuzzy_for_scale())
    return 0


if __name__ == "__main__":
    sys.exit(main())
