"""Robustness map: Fig. 6 with the shipped defaults behind imperfect sensors and plants.

Run from the repository root (after ``source env.sh``)::

    python bench/robustness_map.py [--estimator kalman|none] [--seeds 3] [--jobs 2]
        [--out docs/robustness_map_kalman.md] [--figure docs/figures/robustness_map_kalman.png]

The runs are those of ``sweeps/robustness_map.yaml`` (issue 13), expanded by the ``sweep``
tool's own :func:`~helix_experiments.sweep_spec.expand` and run by its ``run_one``: pose rate
{30, 60, 100, 500} Hz x latency {0, 20, 50, 100} ms (jitter 20 % of it) x noise {none; 2 um
and 2 mrad} x thrust efficiency {0.8, 1.0, 1.2 on all helices; 0.9 on helix 2} x pitch
disturbance {0, 0.05 rad/s}, seeds 0..N-1, with ``estimator`` set. A run passes if it reaches
HOLD with the TRUE final position error <= 10 um, TRUE approach error <= 0.1 deg and total
time <= 16 s (<= 12 s in the ideal cell). Prints one line per failing run and a summary;
``--out`` writes a markdown table of the worst run per (rate, latency) cell, ``--figure`` a
heat map of the runs passing.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path

import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_experiments.sweep_run import run_one
from helix_experiments.sweep_spec import Run, expand, read_spec_file, spec_from_mapping
from helix_experiments.sweep_store import METRIC_PREFIX

SPEC = Path(__file__).resolve().parents[1] / "sweeps" / "robustness_map.yaml"

#: The ideal cell (its budget is 12 s, every other cell's 16 s).
IDEAL = {
    "pose_rate_hz": 100,
    "latency_s": 0.0,
    "angle_noise_rad": 0.0,
    "position_noise_m": 0.0,
    "thrust_efficiency": "1,1,1",
    "disturbance_omega_radps": "0,0,0",
}


def map_runs(estimator: str, seeds: int) -> list[Run]:
    """The spec's runs with ``estimator`` fixed and seeds 0..``seeds``-1."""
    data = read_spec_file(SPEC)
    data["seeds"] = seeds
    data["params"] = {**(data.get("params") or {}), "estimator": estimator}
    return expand(spec_from_mapping(data))


def swept(run: Run) -> dict[str, object]:
    """The run's parameters but the fixed ``estimator``."""
    return {name: value for name, value in run.overrides if name != "estimator"}


def judge(run: Run) -> tuple[Run, dict, bool]:
    """Run one map run; ``(run, metrics, passed)``."""
    row = run_one(run)
    metrics = {
        name.removeprefix(METRIC_PREFIX): value
        for name, value in row.items()
        if name.startswith(METRIC_PREFIX)
    }
    if row["status"] != "ok":
        print(f"ERROR {swept(run)} seed {run.seed}: {row['error']}", flush=True)
        return run, metrics, False
    parameters = swept(run)
    ideal = all(parameters[name] == value for name, value in IDEAL.items())
    total = metrics["total_time_s"]
    passed = (
        bool(metrics["converged"])
        and total is not None
        and total <= (12.0 if ideal else 16.0)
        and metrics["final_position_error_m"] <= 10e-6
        and metrics["final_heading_error_deg"] <= 0.1
    )
    return run, metrics, passed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimator", default="kalman", choices=("kalman", "none"))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", help="markdown file for the table")
    parser.add_argument("--figure", help="PNG file for the heat map (passed runs per cell)")
    args = parser.parse_args(argv)
    runs = map_runs(args.estimator, args.seeds)
    print(
        f"command: python bench/robustness_map.py --estimator {args.estimator} "
        f"--seeds {args.seeds}; {len(runs)} runs"
    )
    started = time.perf_counter()
    with multiprocessing.Pool(args.jobs) as pool:
        results = pool.map(judge, runs, chunksize=4)
    wall = time.perf_counter() - started
    failed = [(run, metrics) for run, metrics, passed in results if not passed]
    for run, metrics in failed:
        print(
            "FAIL",
            swept(run),
            f"seed {run.seed}",
            metrics.get("total_time_s"),
            metrics.get("final_position_error_m"),
            metrics.get("final_heading_error_deg"),
        )
    worst: dict[tuple, dict] = {}
    for run, metrics, passed in results:
        parameters = swept(run)
        cell = worst.setdefault(
            (float(parameters["pose_rate_hz"]), float(parameters["latency_s"])),
            {"runs": 0, "passed": 0, "time": 0.0, "position": 0.0, "angle": 0.0},
        )
        cell["runs"] += 1
        cell["passed"] += passed
        total = metrics.get("total_time_s")
        cell["time"] = max(cell["time"], float("inf") if total is None else total)
        cell["position"] = max(cell["position"], metrics.get("final_position_error_m") or 0.0)
        cell["angle"] = max(cell["angle"], metrics.get("final_heading_error_deg") or 0.0)
    lines = [
        f"estimator={args.estimator}: {len(results) - len(failed)}/{len(results)} runs pass "
        f"({wall:.0f} s wall, {args.jobs} processes)",
        "",
        "| pose rate | latency | passed | worst total [s] | worst position [um] "
        "| worst approach [deg] |",
        "|---|---|---|---|---|---|",
    ]
    for (rate, latency), cell in sorted(worst.items()):
        lines.append(
            f"| {rate:g} Hz | {latency * 1e3:g} ms | {cell['passed']}/{cell['runs']} "
            f"| {cell['time']:.2f} | {cell['position'] * 1e6:.2f} | {cell['angle']:.3f} |"
        )
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w") as handle:
            handle.write(text + "\n")
    if args.figure:
        heat_map(worst, args.estimator, args.figure)
    return 0


def heat_map(worst: dict, estimator: str, path: str) -> None:
    """Passed fraction per (pose rate, latency) cell, annotated with passed/runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = sorted({rate for rate, _ in worst})
    latencies = sorted({latency for _, latency in worst})
    fraction = [
        [worst[(rate, latency)]["passed"] / worst[(rate, latency)]["runs"] for rate in rates]
        for latency in latencies
    ]
    figure, axes = plt.subplots(figsize=(5.2, 3.6))
    image = axes.imshow(fraction, vmin=0.0, vmax=1.0, cmap="RdYlGn", origin="lower")
    for i, latency in enumerate(latencies):
        for j, rate in enumerate(rates):
            cell = worst[(rate, latency)]
            axes.text(j, i, f"{cell['passed']}/{cell['runs']}", ha="center", va="center")
    axes.set_xticks(range(len(rates)), [f"{rate:g}" for rate in rates])
    axes.set_yticks(range(len(latencies)), [f"{latency * 1e3:g}" for latency in latencies])
    axes.set_xlabel("pose rate [Hz]")
    axes.set_ylabel("latency [ms] (jitter +-20 %)")
    axes.set_title(f"Fig. 6, shipped defaults, estimator={estimator}: runs passing", fontsize=9)
    figure.colorbar(image, ax=axes, label="fraction passing")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


if __name__ == "__main__":
    sys.exit(main())
