"""``open_loop``: fly the plant with given helix rates and print where it ends up.

Examples::

    open_loop --rates 50 50 50 --duration 2
    open_loop --rates 20 -10 -10 --duration 1 --model euler --trajectory --csv
    open_loop --csv-in schedule.csv --param flow_mps=0,1e-5,0 --initial-approach 0 1 0

A schedule CSV has rows ``time_s, w1, w2, w3`` (an optional header line is skipped): the rates
of a row hold from its time until the next row's time (piecewise constant); the first row must
be at time 0; the run ends at ``--duration`` or, without it, at the last row's time. Steps of at
most ``--dt`` end exactly on every change of rate, so with the rigid model the result does not
depend on ``--dt``.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import sys

import numpy as np

from helix_core.cli import Parser, UsageError, parse_overrides
from helix_core.kinematics import MODELS
from helix_core.parameters import help_text
from helix_core.rotations import matrix_from_x_axis, matrix_to_quat
from helix_sim.params import PARAMETERS, config_from_overrides
from helix_sim.plant import Plant

CSV_COLUMNS = (
    "time_s",
    "x_m",
    "y_m",
    "z_m",
    "qx",
    "qy",
    "qz",
    "qw",
    "approach_x",
    "approach_y",
    "approach_z",
    "w1_hz",
    "w2_hz",
    "w3_hz",
)


def _build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="open_loop",
        description="Apply helix rates to the simulated robot from an initial pose and print "
        "the final pose (or the trajectory) as JSON or CSV. Units: m, s, rad, Hz.",
        epilog=help_text(PARAMETERS, "plant, disturbance and sensor parameters"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    schedule = parser.add_mutually_exclusive_group(required=True)
    schedule.add_argument(
        "--rates",
        nargs=3,
        type=float,
        metavar=("W1", "W2", "W3"),
        help="constant helix rates [Hz] (needs --duration)",
    )
    schedule.add_argument(
        "--csv-in", metavar="FILE", help="piecewise-constant schedule: rows time_s,w1,w2,w3"
    )
    parser.add_argument("--duration", type=float, metavar="S", help="run time [s]")
    parser.add_argument(
        "--dt", type=float, default=1e-3, metavar="S", help="largest step [s] (default 0.001)"
    )
    parser.add_argument("--model", choices=MODELS, help="shorthand for --param model=...")
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a plant parameter (repeatable); names below",
    )
    parser.add_argument(
        "--initial-position",
        nargs=3,
        type=float,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="initial world position [m] (default 0)",
    )
    orientation = parser.add_mutually_exclusive_group()
    orientation.add_argument(
        "--initial-approach",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        help="initial approach vector (body +X), world frame (default 1 0 0)",
    )
    orientation.add_argument(
        "--initial-orientation",
        nargs=4,
        type=float,
        metavar=("X", "Y", "Z", "W"),
        help="initial world-from-body quaternion",
    )
    parser.add_argument(
        "--trajectory", action="store_true", help="print every step, not only the final pose"
    )
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="JSON output (the default)")
    output.add_argument("--csv", action="store_true", help="CSV output")
    return parser


def _read_schedule(path: str) -> list[tuple[float, np.ndarray]]:
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = [row for row in csv.reader(handle) if row and any(c.strip() for c in row)]
    except OSError as error:
        raise UsageError(f"cannot read {path}: {error.strerror}") from None
    schedule: list[tuple[float, np.ndarray]] = []
    for number, row in enumerate(rows, start=1):
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            if number == 1 and not schedule:
                continue  # header
            raise UsageError(f"{path}:{number}: expected numbers time_s,w1,w2,w3") from None
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise UsageError(f"{path}:{number}: expected 4 finite numbers time_s,w1,w2,w3")
        if schedule and values[0] <= schedule[-1][0]:
            raise UsageError(f"{path}:{number}: times must increase")
        schedule.append((values[0], np.array(values[1:])))
    if not schedule:
        raise UsageError(f"{path}: no rows")
    if schedule[0][0] != 0.0:
        raise UsageError(f"{path}: the first row must be at time 0")
    return schedule


def _segments(args) -> list[tuple[float, float, np.ndarray]]:
    """``(start_s, end_s, rates_hz)`` of the run."""
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError("--duration must be a finite positive number")
    if args.rates is not None:
        if args.duration is None:
            raise UsageError("--rates needs --duration")
        return [(0.0, args.duration, np.array(args.rates))]
    schedule = _read_schedule(args.csv_in)
    end_s = schedule[-1][0] if args.duration is None else args.duration
    if end_s <= 0.0:
        raise UsageError("the schedule ends at time 0: give --duration")
    bounds = [t for t, _ in schedule[1:]] + [math.inf]
    return [
        (start, min(stop, end_s), rates)
        for (start, rates), stop in zip(schedule, bounds)
        if start < end_s
    ]


def _initial_orientation(args) -> np.ndarray:
    if args.initial_orientation is not None:
        return np.array(args.initial_orientation)
    if args.initial_approach is not None:
        return matrix_to_quat(matrix_from_x_axis(args.initial_approach))
    return np.array([0.0, 0.0, 0.0, 1.0])


def _record(plant: Plant) -> dict[str, object]:
    return {
        "time_s": plant.time_s,
        "position_m": plant.position_m.tolist(),
        "orientation_xyzw": plant.orientation_xyzw.tolist(),
        "approach": plant.rotation[:, 0].tolist(),
        "rates_hz": plant.rates_hz.tolist(),
        "model": plant.config.plant.model,
    }


def simulate(args) -> list[dict[str, object]]:
    """Run the plant for parsed ``args``; the records of every step (or only the last)."""
    overrides = parse_overrides(args.param)
    if args.model is not None:
        overrides["model"] = args.model
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise UsageError("--dt must be a finite positive number")
    segments = _segments(args)
    plant = Plant(
        config_from_overrides(overrides), args.initial_position, _initial_orientation(args)
    )
    records = [_record(plant)]
    for start_s, end_s, rates in segments:
        steps = max(1, math.ceil((end_s - start_s) / args.dt - 1e-9))
        for _ in range(steps):
            plant.step(rates, (end_s - start_s) / steps)
            if args.trajectory:
                records.append(_record(plant))
    return records if args.trajectory else [_record(plant)]


def _format_csv(records) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for record in records:
        writer.writerow(
            [
                repr(float(v))
                for v in [
                    record["time_s"],
                    *record["position_m"],
                    *record["orientation_xyzw"],
                    *record["approach"],
                    *record["rates_hz"],
                ]
            ]
        )
    return buffer.getvalue()


def main(argv=None) -> int:
    """Entry point; returns the exit status (2 for bad input, with one error line)."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
        records = simulate(args)
    except (UsageError, ValueError) as error:
        print(f"open_loop: error: {error}", file=sys.stderr)
        return 2
    text = (
        _format_csv(records)
        if args.csv
        else json.dumps(records if args.trajectory else records[0], indent=2) + "\n"
    )
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:  # piped into head: silence the flush at exit (Python docs recipe)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


if __name__ == "__main__":
    sys.exit(main())
