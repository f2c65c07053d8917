"""``experiment CASE``: run one of the paper's closed-loop cases headless and print metrics.

Examples::

    experiment fig6                                   # 5-DOF mission, proposed law, steer
    experiment fig6 --mode paper --json
    experiment fig3 --law proposed --param disturbance_omega_radps=0,0,0
    experiment fig6 --param fuzzy_kp_scale=1 --param fuzzy_ki_scale=1   # paper's ranges
    experiment random --count 500 --seed 0 --json

``--param NAME=VALUE`` takes plant/disturbance/sensor names (as ``open_loop``) and mission
parameter names (as the controller node); ``omega_max_hz`` sets both the plant's limit and the
controller's. Cases: fig3, fig4, fig5a, fig5b (pure rotations, fixed duration), fig6
(mission until HOLD), random (a batch of pure rotations between random orientations; the
worst value of each metric is reported).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from helix_control.mission import LAWS, MISSION_PARAMETERS, MODES
from helix_core.cli import Parser, UsageError, parse_overrides
from helix_core.parameters import help_text
from helix_experiments.experiments import (
    CASE_NAMES,
    CASES,
    resolve,
    resolve_random,
    run_random,
    run_setup,
)
from helix_sim.params import PARAMETERS


def _epilog() -> str:
    lines = ["cases:"]
    lines += [f"  {case.name:<8} {case.description}" for case in CASES.values()]
    lines.append("  random   pure rotations between random orientations (--count, --seed)")
    lines += ["", help_text(MISSION_PARAMETERS, "mission parameters")]
    lines += ["", help_text(PARAMETERS, "plant, disturbance and sensor parameters")]
    return "\n".join(lines)


def _build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="experiment",
        description="Run a closed-loop case of the paper headless (plant + "
        "controller core, no ROS) and print its metrics.",
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "case", choices=CASE_NAMES, metavar="CASE", help=f"one of {', '.join(CASE_NAMES)}"
    )
    parser.add_argument("--law", choices=LAWS, help="orientation law (default: the case's)")
    parser.add_argument("--mode", choices=MODES, help="mission mode (default: steer)")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="plant or mission parameter override (repeatable)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated time (rotation) or time limit (mission) [s]",
    )
    parser.add_argument(
        "--dt",
        type=float,
        metavar="S",
        help="sensor frame period [s] = 1 / pose_rate_hz (the controller answers every "
        "frame; default: pose_rate_hz, 100 Hz; --param pose_rate_hz wins)",
    )
    parser.add_argument("--count", type=int, default=500, help="random: number of runs")
    parser.add_argument("--seed", type=int, default=0, help="random: seed of the orientations")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of a table")
    return parser


def _format_value(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return ", ".join(f"{k} {_format_value(v)}" for k, v in value.items())
    return str(value)


def format_table(result: dict) -> str:
    """Two-column text table of a result (nested dicts flattened one level)."""
    rows = []
    for key, value in result.items():
        if isinstance(value, dict) and key in ("worst", "worst_index"):
            rows += [(f"{key}.{k}", _format_value(v)) for k, v in value.items()]
        else:
            rows.append((key, _format_value(value)))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def run(args) -> dict:
    """Run what the parsed arguments ask for; returns the result object."""
    overrides = parse_overrides(args.param)
    started = time.perf_counter()
    if args.case == "random":
        if args.count <= 0:
            raise UsageError("--count must be positive")
        params, sim = resolve_random(args.law, args.mode, overrides, dt_s=args.dt)
        result = run_random(
            params, sim, count=args.count, seed=args.seed, duration_s=args.duration or 20.0
        )
    else:
        setup = resolve(args.case, args.law, args.mode, overrides, dt_s=args.dt)
        _, result = run_setup(setup, args.duration)
    wall = time.perf_counter() - started
    result["wall_time_s"] = round(wall, 4)
    return result


def main(argv=None) -> int:
    """Entry point; returns the exit status (0 ok, 2 usage or parameter error)."""
    try:
        args = _build_parser().parse_args(argv)
        result = run(args)
    except (UsageError, ValueError) as error:
        print(f"experiment: error: {error}", file=sys.stderr)
        return 2
    print(json.dumps(result) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
