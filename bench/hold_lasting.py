"""Does HOLD hold? The robustness map's runs, flown on past their first HOLD.

Run from the repository root (after ``source env.sh``)::

    python bench/hold_lasting.py [--seeds 3] [--jobs 2] [--window-s 10] [--param NAME=VALUE ...]

The map (``bench/robustness_map.py``) ends each run at its first HOLD. Here each of its runs
(``sweeps/robustness_map.yaml``, shipped defaults, seeds 0..N-1) goes on for ``--window-s``
after that HOLD, through the same closed loop (``run_closed_loop`` on the resolved case). A
run holds if, at every frame of that window, the TRUE position error stays <= 10 um and the
TRUE approach error <= 0.1 deg (issue 13's bounds); the mission may leave HOLD to trim in
between. Prints a table per pose rate and disturbance: the runs that hold, the worst TRUE
errors over the window, the HOLD exits per run and the share of the window spent in HOLD;
then each run that does not hold (runs with no HOLD within the case's time are counted
apart). ``--param`` changes a mission parameter in every run (e.g. ``hold_bias_sigmas=0``),
for contrast with the shipped defaults.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)
from robustness_map import map_runs, swept

from helix_experiments.experiments import resolve, run_past_first_hold
from helix_experiments.sweep_spec import Run

POSITION_LIMIT_M = 10e-6
APPROACH_LIMIT_DEG = 0.1


def after_hold(run: Run, window_s: float, params: dict) -> tuple[Run, dict | None]:
    """One map run, with ``params`` on top, flown ``window_s`` past its first HOLD
    (``run_past_first_hold``)."""
    overrides = {**run.override_dict(), **params}
    return run, run_past_first_hold(resolve(run.case, run.law, run.mode, overrides), window_s)


def _holds(result: dict) -> bool:
    return (
        result["max_position_error_m"] <= POSITION_LIMIT_M
        and result["max_approach_error_deg"] <= APPROACH_LIMIT_DEG
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--window-s", type=float, default=10.0)
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args(argv)
    params = dict(item.split("=", 1) for item in args.param)
    runs = map_runs("kalman", args.seeds)
    print(
        f"command: python bench/hold_lasting.py --seeds {args.seeds} --window-s "
        f"{args.window_s:g}"
        + "".join(f" --param {item}" for item in args.param)
        + f"; {len(runs)} runs"
    )
    with multiprocessing.Pool(args.jobs) as pool:
        pairs = pool.starmap(
            after_hold, [(run, args.window_s, params) for run in runs], chunksize=4
        )
    no_hold = [run for run, result in pairs if result is None]
    results = [{"run": run, **result} for run, result in pairs if result is not None]
    print(
        f"{sum(map(_holds, results))}/{len(results)} runs stay within "
        f"{POSITION_LIMIT_M * 1e6:g} um and {APPROACH_LIMIT_DEG:g} deg for {args.window_s:g} s "
        f"after their first HOLD; {len(no_hold)} reach no HOLD"
    )
    print(
        "| pose rate | disturbance [rad/s] | hold | worst position [um] | worst approach [deg] "
        "| HOLD exits per run | time in HOLD |"
    )
    print("|---|---|---|---|---|---|---|")
    cells: dict[tuple, list] = {}
    for result in results:
        parameters = swept(result["run"])
        key = (float(parameters["pose_rate_hz"]), str(parameters["disturbance_omega_radps"]))
        cells.setdefault(key, []).append(result)
    for (rate, disturbance), cell in sorted(cells.items()):
        print(
            f"| {rate:g} Hz | {disturbance} | {sum(map(_holds, cell))}/{len(cell)} "
            f"| {max(r['max_position_error_m'] for r in cell) * 1e6:.2f} "
            f"| {max(r['max_approach_error_deg'] for r in cell):.3f} "
            f"| {np.mean([r['hold_exits'] for r in cell]):.1f} "
            f"| {np.mean([r['time_in_hold'] for r in cell]) * 100:.0f} % |"
        )
    for result in results:
        if not _holds(result):
            print(
                "DRIFTS",
                swept(result["run"]),
                f"seed {result['run'].seed}",
                f"{result['max_position_error_m'] * 1e6:.2f} um, "
                f"{result['max_approach_error_deg']:.3f} deg, {result['hold_exits']} exits",
            )
    for run in no_hold:
        print("NO HOLD", swept(run), f"seed {run.seed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
