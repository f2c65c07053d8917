"""Sweep scaling: runs per second, the in-process loop against a 2-worker LocalCluster.

Run from the repository root::

    .venv/bin/python bench/sweep_scaling.py [--runs N]

The same grid of Fig. 6 missions (coarse_p_gain x swim_gain_hz_per_m, with camera noise so
the seeds differ) runs twice in this one process: as the plain loop of ``sweep --workers 0``
and on the LocalCluster ``sweep`` starts (2 worker processes, one thread each). The two arms
alternate in ``--rounds`` parts of the grid (loop, cluster, loop, cluster, ...), so a change
of the machine's load hits both; each part runs in the batches a sweep of all the runs would
use. Both are warmed (one run, which builds the fuzzy surface), and the cluster's start is
not timed. Prints runs per second of both and their ratio (target >= 1.7 on 2 workers), and
the scheduling overhead per run against the mean Fig. 6 run of the loop (target <= 5 %),
measured two ways:

- wall: 2 x the distributed wall time minus the runs' own wall time inside the workers, per
  run (idle workers count as overhead; other processes on the machine inflate it);
- CPU: the CPU time this process (client + scheduler) and the worker processes spend
  beyond the runs' own CPU time, per run, against a run's CPU time (what the scheduling
  costs, whatever else the machine is doing).

The machine's load average is printed beside the figures.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_experiments.sweep_dask import dask_client
from helix_experiments.sweep_run import batch_size, execute, run_one
from helix_experiments.sweep_spec import expand, spec_from_mapping

WORKERS = 2


def _runs(count: int):
    gains = [100, 200, 300, 500, 750, 1000, 1500, 2000]
    swims = [1e5, 2e5, 5e5, 1e6, 2e6]
    seeds = max(1, -(-count // (len(gains) * len(swims))))
    spec = {
        "case": "fig6",
        "seeds": seeds,
        "params": {"angle_noise_rad": 1e-4, "position_noise_m": 5e-7},
        "grid": {"coarse_p_gain": gains, "swim_gain_hz_per_m": swims},
    }
    return expand(spec_from_mapping(spec))[:count]


def _timed(runs, client=None, runs_per_task=None) -> tuple[float, list[dict]]:
    rows: list[dict] = []
    start = time.perf_counter()
    execute(runs, rows.append, client, runs_per_task)
    return time.perf_counter() - start, rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=120, help="runs per arm (default 120)")
    parser.add_argument(
        "--rounds", type=int, default=3, help="alternations of the two arms (default 3)"
    )
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore", DeprecationWarning)
    print(
        f"command: .venv/bin/python bench/sweep_scaling.py --runs {args.runs} "
        f"--rounds {args.rounds}"
    )
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    runs = _runs(args.runs)
    warm = _runs(args.runs + 1)[-1]
    run_one(warm)
    sequential_s = distributed_s = client_cpu_s = workers_cpu_s = 0.0
    sequential: list[dict] = []
    distributed: list[dict] = []
    for part in (runs[k :: args.rounds] for k in range(args.rounds)):
        wall, rows = _timed(part)
        sequential_s += wall
        sequential += rows
        with dask_client(None, WORKERS) as client:
            client.run(run_one, warm)
            workers_before = sum(client.run(time.process_time).values())
            client_before = time.process_time()
            wall, rows = _timed(part, client, batch_size(len(runs), WORKERS))
            client_cpu_s += time.process_time() - client_before
            workers_cpu_s += sum(client.run(time.process_time).values()) - workers_before
        distributed_s += wall
        distributed += rows
    assert all(row["status"] == "ok" for row in sequential + distributed)
    n = len(runs)
    mean_run_s = sum(row["wall_time_s"] for row in sequential) / n
    mean_run_cpu_s = sum(row["cpu_time_s"] for row in sequential) / n
    busy_s = sum(row["wall_time_s"] for row in distributed)
    overhead_s = (WORKERS * distributed_s - busy_s) / n
    run_cpu_s = sum(row["cpu_time_s"] for row in distributed)
    overhead_cpu_s = (client_cpu_s + workers_cpu_s - run_cpu_s) / n
    print(f"grid: fig6, {n} runs (coarse_p_gain x swim_gain_hz_per_m x seeds, camera noise)")
    print(f"sequential loop:          {sequential_s:7.2f} s wall, {n / sequential_s:6.2f} runs/s")
    print(
        f"LocalCluster, {WORKERS} workers:  {distributed_s:7.2f} s wall, "
        f"{n / distributed_s:6.2f} runs/s"
    )
    print(f"speed-up: {sequential_s / distributed_s:.2f}x (target >= 1.7x)")
    print(
        f"mean Fig. 6 run (loop): {mean_run_s * 1e3:.1f} ms; mean run inside a worker: "
        f"{busy_s / n * 1e3:.1f} ms"
    )
    print(
        f"scheduling overhead per run, wall: {overhead_s * 1e3:.2f} ms = "
        f"{100 * overhead_s / mean_run_s:.1f} % of a Fig. 6 run (target <= 5 %)"
    )
    print(
        f"scheduling overhead per run, CPU: {overhead_cpu_s * 1e3:.2f} ms "
        f"(client + scheduler {client_cpu_s / n * 1e3:.2f} ms, workers "
        f"{(workers_cpu_s - run_cpu_s) / n * 1e3:.2f} ms) = "
        f"{100 * overhead_cpu_s / mean_run_cpu_s:.1f} % of a Fig. 6 run's "
        f"{mean_run_cpu_s * 1e3:.1f} ms CPU (target <= 5 %)"
    )
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
