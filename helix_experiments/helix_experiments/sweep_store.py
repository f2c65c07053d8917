"""The results of a sweep: a Parquet dataset of whole files, one row per run, and its summary.

Layout under the output directory ``OUT``::

    OUT/runs/part-<ns>-<pid>.parquet   rows, appended as runs finish (merged into one file
                                       when a sweep ends)
    OUT/summary.csv                    one line per grid cell (rewritten at the end of a sweep)
    OUT/.lock                          held while a sweep writes (one sweep per directory)

A part is written to a hidden ``.tmp`` file and renamed into place, so a reader (or a sweep
stopped by Ctrl-C, SIGTERM or a crash) only ever sees whole files; a stale ``.tmp`` left by a killed
process is removed when the directory is next opened. Rows are read back deduplicated by
``run_id`` (first file wins), which is what makes a resumed sweep skip finished runs.
"""

from __future__ import annotations

import collections
import contextlib
import csv
import fcntl
import math
import os
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

RUNS_DIR = "runs"
PARAM_PREFIX = "param."
METRIC_PREFIX = "metric."
#: Metrics whose percentiles the per-cell summary gives.
SUMMARY_METRICS = ("total_time_s", "final_position_error_m", "final_heading_error_deg")
PERCENTILES = (50, 90)


#: The signals that stop a sweep cleanly: Ctrl-C, and what batch systems and timeouts send.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def stop_deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM until the block is done, then raise it as KeyboardInterrupt.

    Outside the main thread (where signals cannot be handled) the block runs as is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = {
        signum: signal.signal(signum, lambda number, frame: received.append(number))
        for signum in STOP_SIGNALS
    }
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if received:
        raise KeyboardInterrupt


def _columns(rows: Sequence[dict]) -> dict[str, list]:
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    return {name: [row.get(name) for row in rows] for name in names}


class ResultStore:
    """Rows of one sweep directory: read what is there, append whole files.

    Parameters
    ----------
    out_dir : path
        The sweep's output directory (created if missing).
    flush_interval_s : float
        A buffered row is written at most this long after :meth:`add` (wall time).
    flush_rows : int
        ... or as soon as this many rows are buffered.
    """

    def __init__(self, out_dir, flush_interval_s: float = 1.0, flush_rows: int = 256) -> None:
        self.out_dir = Path(out_dir)
        self.runs_dir = self.out_dir / RUNS_DIR
        self.flush_interval_s = flush_interval_s
        self.flush_rows = flush_rows
        self._buffer: list[dict] = []
        self._oldest = 0.0
        self._lock_file: IO[str] | None = None

    def open_for_writing(self) -> None:
        """Create the directory, take its lock and remove partial files of a killed run.

        Raises
        ------
        RuntimeError
            If another sweep is writing into the same directory.
        """
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        lock_file = open(self.out_dir / ".lock", "w")  # held until close()
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock_file.close()
            raise RuntimeError(f"another sweep is writing into {self.out_dir}") from None
        self._lock_file = lock_file
        for stale in self.runs_dir.glob(".*.tmp"):
            stale.unlink()

    def close(self) -> None:
        """Write what is buffered and release the directory."""
        self.flush()
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None

    def part_files(self) -> list[Path]:
        """The whole part files, oldest first."""
        return sorted(self.runs_dir.glob("part-*.parquet")) if self.runs_dir.is_dir() else []

    def read_table(self) -> pa.Table:
        """Every row written so far, one per ``run_id`` (empty table if none)."""
        tables = [pq.read_table(path) for path in self.part_files()]
        if not tables:
            return pa.table({"run_id": pa.array([], pa.string())})
        table = pa.concat_tables(tables, promote_options="permissive")
        ids = table.column("run_id").to_pylist()
        first: dict[str, int] = {}
        for index, run_id in enumerate(ids):
            first.setdefault(run_id, index)
        if len(first) == len(ids):
            return table
        return table.take(pa.array(sorted(first.values())))

    def compact(self) -> None:
        """Merge the part files into one (a long sweep leaves one per second of running).

        The merged file is renamed into place before the parts are deleted; a crash between
        the two leaves rows twice, which :meth:`read_table` reads once.
        """
        parts = self.part_files()
        if len(parts) < 2:
            return
        table = self.read_table()
        with stop_deferred():
            self._write(table)
            for path in parts:
                path.unlink()

    def _write(self, table: pa.Table) -> None:
        name = f"part-{time.time_ns():020d}-{os.getpid()}.parquet"
        temporary = self.runs_dir / f".{name}.tmp"
        pq.write_table(table, temporary)
        os.replace(temporary, self.runs_dir / name)

    def add(self, row: dict) -> None:
        """Buffer a finished row; write the buffer when it is due."""
        if not self._buffer:
            self._oldest = time.monotonic()
        self._buffer.append(row)
        if (
            len(self._buffer) >= self.flush_rows
            or time.monotonic() - self._oldest >= self.flush_interval_s
        ):
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one whole part file (a stop signal waits for the rename)."""
        if not self._buffer:
            return
        with stop_deferred():
            self._write(pa.table(_columns(self._buffer)))
            self._buffer = []


def done_ids(table: pa.Table) -> set[str]:
    """``run_id`` of every row of ``table`` (:meth:`ResultStore.read_table`; finished or
    failed)."""
    return set(table.column("run_id").to_pylist())


def code_digests(table: pa.Table) -> dict[str | None, int]:
    """How many rows of ``table`` each ``code_digest`` made (``None``: rows that do not
    record it)."""
    if table.num_rows == 0:
        return {}
    if "code_digest" not in table.column_names:
        return {None: table.num_rows}
    return dict(collections.Counter(table.column("code_digest").to_pylist()))


def _percentile(values: list, q: float) -> float | None:
    numbers = [float(v) for v in values if v is not None and not math.isnan(float(v))]
    return float(np.percentile(numbers, q)) if numbers else None


def summarize(table: pa.Table, run_ids: Sequence[str] | None = None) -> list[dict]:
    """One summary row per grid cell (``cell_id``), in the order cells first appear.

    Each gives the cell's swept and fixed parameters, ``runs``, ``failed``,
    ``converged_fraction`` (of the runs that finished) and the 50th/90th percentiles of
    :data:`SUMMARY_METRICS` over the finished runs that have a value (``total_time_s`` of a
    mission exists only where HOLD was reached). ``run_ids`` limits it to those runs, with
    the cells in their order (a spec's order); otherwise cells come in the order rows do.
    """
    if table.num_rows == 0:
        return []
    rows = table.to_pylist()
    if run_ids is not None:
        position = {run_id: index for index, run_id in enumerate(run_ids)}
        rows = sorted(
            (row for row in rows if row["run_id"] in position),
            key=lambda row: position[row["run_id"]],
        )
    cells: dict[str, list[dict]] = {}
    for row in rows:
        cells.setdefault(row["cell_id"], []).append(row)
    summary = []
    for cell_rows in cells.values():
        first = cell_rows[0]
        ok = [row for row in cell_rows if row["status"] == "ok"]
        entry = {"case": first["case"]}
        entry.update({k: v for k, v in first.items() if k.startswith(PARAM_PREFIX)})
        entry["runs"] = len(cell_rows)
        entry["failed"] = len(cell_rows) - len(ok)
        converged = [bool(row.get(METRIC_PREFIX + "converged")) for row in ok]
        entry["converged_fraction"] = sum(converged) / len(converged) if converged else None
        for metric in SUMMARY_METRICS:
            values = [row.get(METRIC_PREFIX + metric) for row in ok]
            for q in PERCENTILES:
                entry[f"{metric}_p{q}"] = _percentile(values, q)
        summary.append(entry)
    return summary


def write_summary_csv(summary: list[dict], path: Path) -> None:
    """The summary as CSV (written whole, then renamed into place)."""
    names = list(_columns(summary)) if summary else ["case"]
    temporary = path.with_name(f".{path.name}.tmp")
    with open(temporary, "w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=names)
        writer.writeheader()
        writer.writerows(summary)
    os.replace(temporary, path)


def format_summary(summary: list[dict], limit: int = 40) -> str:
    """A text table of the summary (at most ``limit`` cells; the CSV has them all)."""
    if not summary:
        return "no runs"
    columns = _columns(summary)
    fixed = [
        name
        for name, values in columns.items()
        if name.startswith(PARAM_PREFIX) and len(summary) > 1 and len(set(values)) == 1
    ]
    names = [name for name in columns if name not in fixed]
    shown = [[_short(entry.get(name)) for name in names] for entry in summary[:limit]]
    headers = [name.removeprefix(PARAM_PREFIX) for name in names]
    widths = [max(len(h), *(len(row[i]) for row in shown)) for i, h in enumerate(headers)]
    lines = []
    if fixed:
        shown_fixed = ", ".join(
            f"{n.removeprefix(PARAM_PREFIX)}={_short(columns[n][0])}" for n in fixed
        )
        lines.append(f"every cell: {shown_fixed}")
    lines.append("  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)))
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)) for row in shown]
    if len(summary) > limit:
        lines.append(f"... {len(summary) - limit} more cells in summary.csv")
    return "\n".join(lines)


def _short(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
