"""Robustness map: Fig. 6 with the shipped defaults behind imperfect sensors and plants.

Run from the repository root (after ``source env.sh``)::

    python bench/robustness_map.py [--estimator kalman|none] [--seeds 3] [--jobs 2]
        [--out docs/robustness_map_kalman.md] [--figure docs/figures/robustness_map_kalman.png]

The grid is that of ``sweeps/robustness_map.yaml`` (issue 13): pose rate {30, 60, 100, 500}
Hz x latency {0, 20, 50, 100} ms (jitter 20 % of it) x noise {none; 2 um and 2 mrad} x
thrust efficiency {0.8, 1.0, 1.2 on all helices; 0.9 on helix 2} x pitch disturbance
{0, 0.05 rad/s}, seeds 0..N-1. A run passes if it reaches HOLD with the TRUE final position
error <= 10 um, TRUE approach error <= 0.1 deg and total time <= 16 s (<= 12 s in the ideal
cell). Prints one line per failing run and a summary; ``--out`` writes a markdown table of
the worst run per (rate, latency) cell, ``--figure`` a heat map of the runs passing.
Evaluated with the same ``resolve``/``run_setup`` the ``experiment`` command uses.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
import sys
import time

import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_experiments.experiments import resolve, run_setup

RATES_HZ = (30.0, 60.0, 100.0, 500.0)
LATENCIES_S = (0.0, 0.02, 0.05, 0.1)
NOISES = ((0.0, 0.0), (2e-6, 2e-3))
EFFICIENCIES = ("0.8,0.8,0.8", "1,1,1", "1.2,1.2,1.2", "1,0.9,1")
DISTURBANCES = ("0,0,0", "0,0.05,0")


def cell_overrides(rate, latency, noise, efficiency, disturbance, seed, estimator) -> dict:
    """The ``--param`` overrides of one run."""
    return {
        "pose_rate_hz": rate,
        "latency_s": latency,
        "latency_jitter_s": 0.2 * latency,
        "position_noise_m": noise[0],
        "angle_noise_rad": noise[1],
        "thrust_efficiency": efficiency,
        "disturbance_omega_radps": disturbance,
        "seed": seed,
        "estimator": estimator,
    }


def run_one(key):
    """Run one cell; ``(key, metrics, passed)``."""
    rate, latency, noise, efficiency, disturbance, seed, estimator = key[:7]
    overrides = cell_overrides(rate, latency, noise, efficiency, disturbance, seed, estimator)
    overrides.update(key[7] if len(key) > 7 else {})
    _, metrics = run_setup(resolve("fig6", overrides=overrides))
    ideal = (
        latency == 0.0
        and noise == (0.0, 0.0)
        and efficiency == "1,1,1"
        and disturbance == "0,0,0"
        and rate == 100.0
    )
    limit_s = 12.0 if ideal else 16.0
    total = metrics["total_time_s"]
    passed = (
        bool(metrics["converged"])
        and total is not None
        and total <= limit_s
        and metrics["final_position_error_m"] <= 10e-6
        and metrics["final_heading_error_deg"] <= 0.1
    )
    return key, metrics, passed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimator", default="kalman", choices=("kalman", "none"))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", help="markdown file for the table")
    parser.add_argument("--figure", help="PNG file for the heat map (passed runs per cell)")
    args = parser.parse_args(argv)
    keys = [
        (*cell, seed, args.estimator)
        for cell in itertools.product(RATES_HZ, LATENCIES_S, NOISES, EFFICIENCIES, DISTURBANCES)
        for seed in range(args.seeds)
    ]
    print(
        f"command: python bench/robustness_map.py --estimator {args.estimator} "
        f"--seeds {args.seeds}; {len(keys)} runs"
    )
    started = time.perf_counter()
    with multiprocessing.Pool(args.jobs) as pool:
        results = pool.map(run_one, keys, chunksize=4)
    wall = time.perf_counter() - started
    failed = [(key, metrics) for key, metrics, passed in results if not passed]
    for key, metrics in failed:
        print(
            "FAIL",
            key[:6],
            metrics["total_time_s"],
            metrics["final_position_error_m"],
            metrics["final_heading_error_deg"],
        )
    worst: dict[tuple, dict] = {}
    for key, metrics, passed in results:
        cell = worst.setdefault(
            key[:2], {"runs": 0, "passed": 0, "time": 0.0, "position": 0.0, "angle": 0.0}
        )
        cell["runs"] += 1
        cell["passed"] += passed
        total = metrics["total_time_s"]
        cell["time"] = max(cell["time"], float("inf") if total is None else total)
        cell["position"] = max(cell["position"], metrics["final_position_error_m"] or 0.0)
        cell["angle"] = max(cell["angle"], metrics["final_heading_error_deg"] or 0.0)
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

    fraction = [
        [worst[(rate, latency)]["passed"] / worst[(rate, latency)]["runs"] for rate in RATES_HZ]
        for latency in LATENCIES_S
    ]
    figure, axes = plt.subplots(figsize=(5.2, 3.6))
    image = axes.imshow(fraction, vmin=0.0, vmax=1.0, cmap="RdYlGn", origin="lower")
    for i, latency in enumerate(LATENCIES_S):
        for j, rate in enumerate(RATES_HZ):
            cell = worst[(rate, latency)]
            axes.text(j, i, f"{cell['passed']}/{cell['runs']}", ha="center", va="center")
    axes.set_xticks(range(len(RATES_HZ)), [f"{rate:g}" for rate in RATES_HZ])
    axes.set_yticks(range(len(LATENCIES_S)), [f"{latency * 1e3:g}" for latency in LATENCIES_S])
    axes.set_xlabel("pose rate [Hz]")
    axes.set_ylabel("latency [ms] (jitter +-20 %)")
    axes.set_title(f"Fig. 6, shipped defaults, estimator={estimator}: runs passing", fontsize=9)
    figure.colorbar(image, ax=axes, label="fraction passing")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


if __name__ == "__main__":
    sys.exit(main())
