"""``sweep``: run an experiment case over a grid of parameters and seeds, on Dask.

Examples::

    sweep sweeps/fig6_gains.yaml --out out/sweeps/fig6_gains
    sweep --case fig3 --grid p_gain=20,50,100 --grid thrust_efficiency=1:1:1,0.8:1:1 \\
          --seeds 3 --duration 5 --out out/sweeps/fig3
    sweep sweeps/fig6_gains.yaml --out out/sweeps/fig6_gains --scheduler tcp://127.0.0.1:8786
    sweep plot out/sweeps/fig6_gains --x coarse_p_gain --y swim_gain_hz_per_m \\
          --metric total_time_s --out docs/figures/sweep_fig6_gains.png
    sweep summary out/sweeps/fig6_gains

A spec (YAML, see ``docs/sweep.md``) names a case, optional law/mode/duration/fixed params, a
``grid`` (cartesian product), optional ``zip`` groups and ``seeds``; command-line options
override or extend it. Runs go to an embedded ``LocalCluster`` (one worker process per core,
one thread each, listening on 127.0.0.1 only, no dashboard), to an existing scheduler
(``--scheduler``), or stay in this process (``--workers 0``). Rows are appended to
``OUT/runs/*.parquet`` as runs finish; a rerun of the same spec skips the rows already there,
and refuses an ``OUT`` whose rows other code made (:mod:`helix_experiments.code_digest`).

Exit status: 0 every run finished, 1 some runs failed (their rows say why), 2 bad input or
an ``OUT`` of other code (nothing ran), 130 stopped by Ctrl-C or SIGTERM (the rows written
are whole; rerun to resume).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from helix_control.mission import LAWS, MODES
from helix_core.cli import Parser, UsageError, parse_overrides
from helix_experiments.code_digest import code_digest
from helix_experiments.experiments import CASE_NAMES
from helix_experiments.sweep_plot import AGGREGATES, plot_heat_map
from helix_experiments.sweep_run import Progress, execute
from helix_experiments.sweep_spec import (
    SpecError,
    expand,
    parse_grid_option,
    read_spec_file,
    spec_from_mapping,
)
from helix_experiments.sweep_store import (
    STOP_SIGNALS,
    ResultStore,
    code_digests,
    done_ids,
    format_summary,
    summarize,
    write_summary_csv,
)

if TYPE_CHECKING:
    import pyarrow as pa

EXIT_FAILED_RUNS = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def _cores() -> int:
    return len(os.sched_getaffinity(0))


def _run_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="sweep",
        description="Run an experiment case over a parameter grid and seeds on Dask; "
        "'sweep plot DIR ...' draws a heat map, 'sweep summary DIR' prints the cells.",
        epilog=__doc__.split("Examples::")[1].split("A spec (YAML")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("spec", nargs="?", type=Path, help="YAML spec file (docs/sweep.md)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="results dir")
    parser.add_argument("--case", choices=CASE_NAMES, metavar="CASE", help="experiment case")
    parser.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help="an axis of the grid (repeatable); a vector's components joined by ':'",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a fixed parameter for every run (repeatable; vectors as X,Y,Z)",
    )
    parser.add_argument(
        "--seeds", metavar="N|S1,S2,...", help="seeds 0..N-1 or a list (default: the spec's or 1)"
    )
    parser.add_argument("--duration", type=float, metavar="S", help="duration_s of every run")
    parser.add_argument("--law", choices=LAWS, help="orientation law (default: the case's)")
    parser.add_argument("--mode", choices=MODES, help="mission mode (default: steer)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing scheduler")
    where.add_argument(
        "--workers",
        type=int,
        default=_cores(),
        metavar="N",
        help=f"LocalCluster worker processes (default: one per core, {_cores()}); 0: no Dask, "
        "run in this process",
    )
    return parser


def _seeds_option(text: str):
    try:
        if "," in text:
            return [int(part) for part in text.split(",")]
        return int(text)
    except ValueError:
        raise SpecError(f"--seeds expects N or S1,S2,..., got {text!r}") from None


def build_spec(args):
    """The spec file (if any) with the command-line options applied on top."""
    data: dict = {}
    if args.spec is not None:
        data = read_spec_file(args.spec)
    elif args.case is None:
        raise UsageError("give a spec file or --case CASE --grid NAME=V1,V2,...")
    for key, value in (("case", args.case), ("law", args.law), ("mode", args.mode)):
        if value is not None:
            data[key] = value
    if args.seeds is not None:
        data["seeds"] = _seeds_option(args.seeds)
    if args.duration is not None:
        data["duration_s"] = args.duration
    if args.grid:
        data["grid"] = {**(data.get("grid") or {}), **dict(map(parse_grid_option, args.grid))}
    if args.param:
        data["params"] = {**(data.get("params") or {}), **parse_overrides(args.param)}
    return spec_from_mapping(data)


def run_sweep(args) -> int:
    """``sweep [SPEC] --out DIR ...``; returns the exit status."""
    if args.workers < 0:
        raise UsageError("--workers must be >= 0")
    spec = build_spec(args)
    runs = expand(spec)
    store = ResultStore(args.out)
    try:
        store.open_for_writing()
    except RuntimeError as error:
        raise UsageError(str(error)) from None
    interrupted = False
    try:
        table = store.read_table()
        _refuse_other_code(table, args.out)
        done = done_ids(table)
        todo = [run for run in runs if run.run_id not in done]
        where = (
            args.scheduler
            if args.scheduler
            else "this process"
            if args.workers == 0
            else f"a LocalCluster of {args.workers} workers"
        )
        print(
            f"sweep: {spec.case}, {len(runs)} runs ({spec.cell_count()} cells x "
            f"{len(spec.seeds)} seeds); {len(runs) - len(todo)} already in {args.out}, "
            f"{len(todo)} to run on {where}",
            file=sys.stderr,
        )
        progress = Progress(len(todo))

        def on_row(row: dict) -> None:
            store.add(row)
            progress.update(row)

        try:
            if todo and args.workers == 0 and args.scheduler is None:
                execute(todo, on_row)
            elif todo:
                from helix_experiments.sweep_dask import dask_client

                with dask_client(args.scheduler, args.workers) as client:
                    execute(todo, on_row, client)
        except KeyboardInterrupt:
            interrupted = True
        progress.close()
        if not interrupted:
            store.flush()
            store.compact()
    finally:
        store.close()
    if interrupted:
        print(
            f"sweep: stopped (Ctrl-C/SIGTERM) after {progress.done} of {len(todo)} runs; the rows "
            f"written are whole: run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    summary = summarize(store.read_table(), [run.run_id for run in runs])
    write_summary_csv(summary, args.out / "summary.csv")
    print(format_summary(summary))
    failed = sum(entry["failed"] for entry in summary)
    if failed:
        print(f"sweep: {failed} runs failed (status/error columns)", file=sys.stderr)
    return EXIT_FAILED_RUNS if failed else 0


def _refuse_other_code(table: pa.Table, out: Path) -> None:
    """Raise ``UsageError`` if ``table`` (the rows in ``out``) holds rows that other code
    made: a resume would mix them with this code's, and the ids match (they hash the runs'
    inputs, not the code)."""
    current = code_digest()
    others = {digest: count for digest, count in code_digests(table).items() if digest != current}
    if others:
        made_by = ", ".join(
            f"{count} by {'code that did not record it' if digest is None else digest}"
            for digest, count in sorted(others.items(), key=lambda item: str(item[0]))
        )
        raise UsageError(
            f"{out} holds runs of other code ({made_by}; this code is {current}): a sweep "
            f"there would mix their rows with this code's. Give another --out, or delete "
            f"{out / 'runs'} to start over"
        )


def _dir_parser(prog: str, description: str) -> argparse.ArgumentParser:
    parser = Parser(prog=prog, description=description)
    parser.add_argument("dir", type=Path, metavar="DIR", help="a sweep's --out directory")
    return parser


def _read(directory: Path):
    store = ResultStore(directory)
    if not store.part_files():
        raise UsageError(f"{directory} holds no sweep results ({directory}/runs/*.parquet)")
    return store.read_table()


def plot_main(argv) -> int:
    """``sweep plot DIR --x NAME --y NAME --metric NAME [--agg A] [--out FILE.png]``."""
    parser = _dir_parser("sweep plot", "Heat map of a metric over two axes of a sweep.")
    parser.add_argument("--x", required=True, metavar="NAME", help="axis (parameter or seed)")
    parser.add_argument("--y", required=True, metavar="NAME", help="axis (parameter or seed)")
    parser.add_argument("--metric", required=True, metavar="NAME", help="e.g. total_time_s")
    parser.add_argument("--agg", choices=AGGREGATES, default="median", help="default: median")
    parser.add_argument("--out", type=Path, metavar="FILE.png", help="default: DIR/NAME.png")
    args = parser.parse_args(argv)
    table = _read(args.dir)
    out = args.out or args.dir / f"sweep_{args.metric}_{args.x}_{args.y}.png"
    print(plot_heat_map(table, args.x, args.y, args.metric, out, args.agg))
    return 0


def summary_main(argv) -> int:
    """``sweep summary DIR``: print the per-cell summary of what is in DIR."""
    args = _dir_parser("sweep summary", "Per-cell summary of a sweep's results.").parse_args(argv)
    print(format_summary(summarize(_read(args.dir)), limit=10**9))
    return 0


def main(argv=None) -> int:
    """Entry point; returns the exit status (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if threading.current_thread() is threading.main_thread():
        # Ctrl-C stops a sweep cleanly even where the shell started it with SIGINT ignored,
        # and SIGTERM (a batch system, a timeout) the same way.
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.default_int_handler)
    commands = {"plot": plot_main, "summary": summary_main}
    try:
        if argv and argv[0] in commands:
            return commands[argv[0]](argv[1:])
        return run_sweep(_run_parser().parse_args(argv))
    except (UsageError, ValueError) as error:
        print(f"sweep: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # before the runs started (or while plotting): nothing to keep
        print("sweep: stopped (Ctrl-C/SIGTERM)", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
