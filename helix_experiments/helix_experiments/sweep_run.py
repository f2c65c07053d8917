"""Running a sweep's runs: one row per run, in process or on a Dask cluster, with progress.

:func:`run_one` is the task a worker executes: it resolves the run, runs it headless and
returns its row (a run that raises gives a row with ``status = "failed"`` and the error, never
an exception). :func:`execute` feeds rows to a callback as runs finish, from an in-process loop
(``client=None``) or from a ``dask.distributed`` client; a task whose worker dies is retried by
the scheduler on another worker, and a task that can not be completed at all (Dask's
``KilledWorker``) becomes a failed row, so every run gives exactly one row.
"""

from __future__ import annotations

import datetime
import functools
import importlib.metadata
import math
import socket
import sys
import time
from collections.abc import Callable, Sequence

from helix_experiments.code_digest import code_digest
from helix_experiments.experiments import resolve, resolve_random, run_random, run_setup
from helix_experiments.sweep_spec import Run
from helix_experiments.sweep_store import METRIC_PREFIX, PARAM_PREFIX

#: Most runs one Dask task runs (see :func:`batch_size`).
MAX_RUNS_PER_TASK = 8
#: Duration of a ``random`` row when the spec gives none [s] (as ``experiment random``).
RANDOM_DURATION_S = 20.0


@functools.cache
def _version() -> str:
    try:
        return importlib.metadata.version("helix_experiments")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _column_value(value):
    """Numbers as floats (one Parquet type per column), bools and strings as they are."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


def _metrics(run: Run) -> dict:
    overrides = run.override_dict()
    if run.case == "random":
        params, sim = resolve_random(run.law, run.mode, overrides)
        captured: list[dict] = []
        run_random(
            params,
            sim,
            count=1,
            seed=run.seed,
            duration_s=run.duration_s or RANDOM_DURATION_S,
            progress=lambda index, metrics: captured.append(metrics),
        )
        return {"law": params.law, "mode": params.mode, **captured[0]}
    _, metrics = run_setup(resolve(run.case, run.law, run.mode, overrides), run.duration_s)
    return metrics


def _flatten(metrics: dict) -> dict:
    flat = {}
    for name, value in metrics.items():
        if name == "case":
            continue
        if isinstance(value, dict):
            flat.update({f"{METRIC_PREFIX}{name}.{k}": _column_value(v) for k, v in value.items()})
        else:
            flat[METRIC_PREFIX + name] = _column_value(value)
    return flat


def base_row(run: Run) -> dict:
    """The columns that say which run a row is (ids, case, law, mode, parameters, seed)."""
    row = {
        "run_id": run.run_id,
        "cell_id": run.cell_id,
        "case": run.case,
        "law": run.law,
        "mode": run.mode,
        "duration_s": run.duration_s,
        "seed": run.seed,
    }
    row.update({PARAM_PREFIX + name: _column_value(value) for name, value in run.overrides})
    return row


def _provenance() -> dict:
    """The columns that say what made a row and where: package version, code digest, host,
    time of finishing (UTC)."""
    return {
        "version": _version(),
        "code_digest": code_digest(),
        "host": socket.gethostname(),
        "finished_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(),
    }


def failed_row(run: Run, error: BaseException, wall_time_s: float | None = None) -> dict:
    """The row of a run that did not finish: ``status = "failed"`` and the error."""
    return {
        **base_row(run),
        "status": "failed",
        "error": f"{type(error).__name__}: {error}",
        "wall_time_s": wall_time_s,
        **_provenance(),
    }


def run_one(run: Run) -> dict:
    """Run ``run`` and return its row (never raises for an error of the run itself)."""
    started, cpu_started = time.perf_counter(), time.process_time()
    try:
        metrics = _metrics(run)
    except Exception as error:  # any error of a run is its row's result
        return failed_row(run, error, time.perf_counter() - started)
    return {
        **base_row(run),
        "status": "ok",
        "error": None,
        **_flatten(metrics),
        "wall_time_s": time.perf_counter() - started,
        "cpu_time_s": time.process_time() - cpu_started,
        **_provenance(),
    }


def run_batch(runs: Sequence[Run]) -> list[dict]:
    """The rows of ``runs``, run one after the other (one Dask task)."""
    return [run_one(run) for run in runs]


def batch_size(run_count: int, worker_count: int) -> int:
    """Runs per Dask task: at most :data:`MAX_RUNS_PER_TASK`, and at least 8 tasks a worker
    (``worker_count``: the cluster's worker threads).

    A task costs the scheduler, client and worker a few ms of CPU; a Fig. 6 run is ~0.1 s,
    so batches keep that cost near 1 % while every worker still has tasks queued to the end.
    """
    return max(1, min(MAX_RUNS_PER_TASK, run_count // (8 * max(1, worker_count))))


def execute(
    runs: Sequence[Run], on_row: Callable[[dict], None], client=None, runs_per_task=None
) -> None:
    """Run ``runs`` and hand each row to ``on_row`` as it finishes.

    Parameters
    ----------
    runs : sequence of Run
    on_row : callable
        Called once per run: in order when ``client`` is None, else a task's rows together
        as the task finishes.
    client : distributed.Client, optional
        Run on its cluster; None: in this process.
    runs_per_task : int, optional
        Runs per Dask task (default :func:`batch_size` for the cluster's worker count).

    A KeyboardInterrupt cancels the tasks not yet finished and propagates.
    """
    if client is None:
        for run in runs:
            on_row(run_one(run))
        return
    from distributed import as_completed

    size = runs_per_task or batch_size(len(runs), sum(client.nthreads().values()))
    batches = [list(runs[i : i + size]) for i in range(0, len(runs), size)]
    by_key = {f"helix-runs-{batch[0].run_id}-{len(batch)}": batch for batch in batches}
    futures = client.map(run_batch, list(by_key.values()), key=list(by_key))
    try:
        for future in as_completed(futures):
            batch = by_key[future.key]
            try:
                rows = future.result()
            except Exception as error:  # e.g. KilledWorker: the result of each of its runs
                rows = [failed_row(run, error) for run in batch]
            future.release()
            for row in rows:
                on_row(row)
    finally:
        client.cancel([future for future in futures if not future.done()])


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, seconds = divmod(rest, 60)
    return f"{hours}h{minutes:02d}m{seconds:02d}s" if hours else f"{minutes}m{seconds:02d}s"


class Progress:
    """A progress line with rate and ETA on ``stream``.

    On a terminal one line is redrawn (at most 10 times a second); otherwise a plain line is
    printed at most every ``plain_interval_s`` and at the end.
    """

    def __init__(self, total: int, stream=None, plain_interval_s: float = 10.0) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval_s = 0.1 if self.tty else plain_interval_s
        self.started = time.monotonic()
        self._last = -math.inf

    def line(self) -> str:
        """``done/total, percent, failed, runs/s, elapsed, ETA``."""
        elapsed = time.monotonic() - self.started
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        percent = 100.0 * self.done / self.total if self.total else 100.0
        width = 24
        filled = int(width * percent / 100.0)
        bar = "#" * filled + "." * (width - filled)
        return (
            f"[{bar}] {self.done}/{self.total} ({percent:.0f} %), {self.failed} failed, "
            f"{rate:.1f} runs/s, elapsed {_duration(elapsed)}, ETA {_duration(eta)}"
        )

    def update(self, row: dict) -> None:
        """Count a finished row and redraw when due."""
        self.done += 1
        self.failed += row.get("status") != "ok"
        now = time.monotonic()
        if self.done == self.total or now - self._last >= self.interval_s:
            self._last = now
            self._write()

    def _write(self) -> None:
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the line on a terminal."""
        if self.tty:
            self._write()
            self.stream.write("\n")
            self.stream.flush()
