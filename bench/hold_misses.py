"""Why runs of the robustness map end beyond 0.1 deg: the estimator's error at HOLD against
its own std, and the frame noise just before.

Run from the repository root (after ``source env.sh``)::

    python bench/hold_misses.py [--seeds 3] [--jobs 2] [--window-s 0.3]

Runs the noisy half of the robustness map (the runs of ``sweeps/robustness_map.yaml`` with
2 um / 2 mrad per frame, shipped defaults, seeds 0..N-1) through the same closed loop as the
map (``run_closed_loop`` on the resolved case), recording at each frame the TRUE orientation at
the frame's stamp, the measured one, and the mission's filtered one with its std
(``Mission.filtered_pose``, what the HOLD check reads). At HOLD, per run:

- ``e_yz``: the size of the filtered-minus-true rotation about body y and z (the two axes
  that move the approach vector, body +X) [mrad], and its ratio to the filter's own per-axis
  std ``sigma`` (for a consistent filter that ratio is Rayleigh-distributed: median 1.18,
  90th percentile 2.15);
- ``n_yz``: the mean frame noise about body y and z over the last ``--window-s`` [mrad]; the
  per-axis std of such a mean is ``angle_noise_rad / sqrt(frames)``, printed beside it.

A miss with ``n_yz`` of about twice that std or more followed a run of like-signed frame
noise (the filter averaged it, as it should); one with a small ``n_yz`` and a large
``e_yz / sigma`` is the filter's own lag behind a robot that the nominal model, the
efficiencies and the bias do not yet describe. Prints each run whose TRUE approach error
exceeds 0.1 deg, and percentiles of ``e_yz / sigma`` over all runs.
"""

from __future__ import annotations

import argparse
import functools
import math
import multiprocessing
import sys

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)
from robustness_map import map_runs, swept
from scipy.spatial.transform import Rotation

from helix_control.mission import Goal
from helix_experiments.closed_loop import MissionController, run_closed_loop
from helix_experiments.experiments import _start_quaternion, resolve, trace_metrics
from helix_experiments.sweep_spec import Run
from helix_sim.plant import Plant

APPROACH_LIMIT_DEG = 0.1


class _TruthRecorder:
    """The plant's sensor, recording the true orientation offered at each stamp."""

    def __init__(self, sensor):
        self.sensor = sensor
        self.truth: dict[float, tuple] = {}

    def offer(self, stamp_s, position, orientation):
        self.truth[stamp_s] = orientation
        return self.sensor.offer(stamp_s, position, orientation)

    def pop_due(self, now_s):
        return self.sensor.pop_due(now_s)

    @property
    def next_capture_s(self):
        return self.sensor.next_capture_s

    @property
    def next_release_s(self):
        return self.sensor.next_release_s


class _RecordingController(MissionController):
    """The map's mission controller, keeping (stamp, measured, filtered pose) per frame."""

    def __init__(self, params, goal):
        super().__init__(params, goal)
        self.frames: list[tuple] = []

    def update(self, stamp_s, position, orientation, now_s):
        step = super().update(stamp_s, position, orientation, now_s)
        self.frames.append((stamp_s, orientation, self.mission.filtered_pose))
        return step


def _body_residual(q_from, q_to) -> np.ndarray:
    """Body-frame rotation vector ``log(q_from^-1 q_to)`` [rad]."""
    return (Rotation.from_quat(q_from).inv() * Rotation.from_quat(q_to)).as_rotvec()


def at_hold(run: Run, window_s: float) -> dict:
    """One map run, instrumented; its figures at the end (HOLD, or the time limit)."""
    overrides = run.override_dict()
    setup = resolve(run.case, run.law, run.mode, overrides)
    case = setup.case
    plant = Plant(setup.sim, initial_orientation_xyzw=_start_quaternion(case.start_approach))
    goal = Goal(np.array(case.goal_position_m), np.array(case.target_approach))
    controller = _RecordingController(setup.params, goal)
    sensor = _TruthRecorder(plant.sensor)
    duration = case.duration_s if run.duration_s is None else run.duration_s
    trace = run_closed_loop(plant, controller, duration, sensor=sensor)
    metrics = trace_metrics(
        trace, case.target_approach, case.goal_position_m, setup.params.angle_tolerance_rad
    )
    stamp_s, _, (_, filtered, std_rad) = controller.frames[-1]
    error = _body_residual(sensor.truth[stamp_s], filtered)
    count = max(3, round(window_s * float(overrides["pose_rate_hz"])))
    noise = np.mean(
        [
            _body_residual(sensor.truth[t], measured)
            for t, measured, _ in controller.frames[-count:]
        ],
        axis=0,
    )
    return {
        "run": run,
        "approach_deg": metrics["final_heading_error_deg"],
        "total_s": metrics["total_time_s"],
        "e_yz_mrad": float(np.hypot(error[1], error[2]) * 1e3),
        "sigma_mrad": std_rad * 1e3,
        "n_yz_mrad": float(np.hypot(noise[1], noise[2]) * 1e3),
        "mean_std_mrad": float(overrides["angle_noise_rad"]) / math.sqrt(count) * 1e3,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--window-s", type=float, default=0.3)
    args = parser.parse_args(argv)
    runs = [run for run in map_runs("kalman", args.seeds) if run.override_dict()["angle_noise_rad"]]
    print(
        f"command: python bench/hold_misses.py --seeds {args.seeds} --window-s {args.window_s}; "
        f"{len(runs)} noisy runs"
    )
    with multiprocessing.Pool(args.jobs) as pool:
        results = pool.map(functools.partial(at_hold, window_s=args.window_s), runs, chunksize=4)
    print(
        "run | TRUE approach [deg] | total [s] | e_yz [mrad] | sigma [mrad] | e_yz / sigma "
        f"| n_yz over {args.window_s:g} s [mrad] | its per-axis std [mrad]"
    )
    misses = [r for r in results if r["approach_deg"] > APPROACH_LIMIT_DEG]
    for r in misses:
        print(
            f"{swept(r['run'])} seed {r['run'].seed} | {r['approach_deg']:.3f} | "
            f"{r['total_s']} | {r['e_yz_mrad']:.2f} | {r['sigma_mrad']:.2f} | "
            f"{r['e_yz_mrad'] / r['sigma_mrad']:.1f} | {r['n_yz_mrad']:.2f} | "
            f"{r['mean_std_mrad']:.2f}"
        )
    ratios = np.array([r["e_yz_mrad"] / r["sigma_mrad"] for r in results])
    streaks = sum(r["n_yz_mrad"] >= 2.0 * r["mean_std_mrad"] for r in misses)
    print(
        f"{len(misses)} of {len(results)} runs beyond {APPROACH_LIMIT_DEG} deg; {streaks} of them "
        f"after frame noise averaging >= 2 per-axis std over the last {args.window_s:g} s"
    )
    print(
        "e_yz / sigma at HOLD over all runs: median "
        f"{np.median(ratios):.2f}, 90th percentile {np.percentile(ratios, 90):.2f}, "
        f"max {ratios.max():.2f} (a consistent filter: median 1.18, 90th 2.15)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
