"""Where a Fig. 6 run's ORIENT time goes, frame by frame: the TRUE approach error against the
filtered one the HOLD check reads, the filter's std, and the two waits of that check.

Run from the repository root (after ``source env.sh``)::

    python bench/settle_trace.py [--param NAME=VALUE ...] [--from-s 0] [--every 1] [--estimates]
    python bench/settle_trace.py --bound

Runs ``experiment fig6`` with the same ``--param`` overrides through the same closed loop
(what :func:`helix_experiments.experiments.run_mission` builds) and prints one line per
ORIENT frame from ``--from-s`` on (every ``--every``-th): the time the rates act [s]; the
TRUE approach error and the filtered one at the newest stamp (``Mission.filtered_pose``)
[deg]; the filter's per-axis std there [deg]; the bias settle ratio (HOLD waits while it
exceeds ``hold_settle_factor``) and the innovation noise ratio (the wait is skipped below
0.1); the law's Kp and Ki. HOLD opens once the filtered error plus ``hold_confidence_sigmas``
x sqrt 2 x the std is within the angle tolerance on ``hold_confirm_frames`` frames in a row.

``--estimates`` prints, instead, one line per frame of every stage from ``--from-s`` on: the
commanded helix rates [Hz], the estimator's body-rate bias [mrad/s] and its per-axis std,
the correlation of the attitude and bias errors in its covariance (the prior a bound from
that frame on starts from: ``least_std``), the estimated helix efficiencies, and the TRUE
error of the filtered approach at its stamp [deg] (the filter's own error, without the
prediction over the latency). Beside a known disturbance (``disturbance_omega_radps``) it
shows what the bias estimate takes in.

``--bound`` runs no mission: it steps the shipped estimator's orientation filter (the
``_AxisFilter`` of :class:`helix_control.estimator.PoseEstimator`, shipped noise model) over
still frames at 30, 60, 100 and 500 Hz from its state after ORIENT's turn (std 1.8 mrad, rate
bias std 8.8 mrad/s, from a trace of a 30 Hz run) and prints its per-axis std after 0.5, 1
and 3 s (and at 30 Hz for a filter that knew the rate bias), beside the std of its actual
error when the true attitude and bias stay constant (the filter's gains applied to the
frames' noise alone: its own std assumes a wandering bias), each with the chance that an
estimate centred on the goal (filtered error 0) leaves the TRUE approach error beyond 0.1
deg: the 2-D error is then Rayleigh, ``exp(-(r / std)^2 / 2)`` with ``r`` = 0.1 deg.
Under each rate it prints the least std ANY estimator can leave from the same prior and
those frames, the attitude and the rate bias being constant (the Bayesian Cramer-Rao bound;
without a prior it is the end point of a straight-line least-squares fit, ``sigma sqrt((4N -
2) / (N (N + 1)))`` over ``N`` frames of per-axis noise ``sigma``, and ``sigma / sqrt(N)``
when the bias is known; the shipped filter's actual error is at it), and the still time
that bound needs for P(true > 0.1 deg) <= 0.18 % and <= 0.013 %: even odds, and 19 in 20,
that all 384 noisy runs of the map pass (``ln 2 / 384``, ``-ln 0.95 / 384``).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)

from helix_control.estimator import EstimatorParams, _AxisFilter
from helix_control.geometry import heading_error_unchecked
from helix_control.mission import Goal, Stage
from helix_core.rotations import quat_x_axis_floats
from helix_experiments.closed_loop import MissionController, run_closed_loop
from helix_experiments.experiment import parse_overrides
from helix_experiments.experiments import _start_quaternion, resolve, trace_metrics
from helix_sim.plant import Plant


class _Recorder(MissionController):
    """The mission controller, keeping what the HOLD check saw at each frame."""

    def __init__(self, *args):
        super().__init__(*args)
        self.frames: list[tuple] = []
        self.estimates: list[tuple] = []

    def update(self, stamp_s, position, orientation, now_s):
        step = super().update(stamp_s, position, orientation, now_s)
        mission, seen = self.mission, self.mission.filtered_pose
        estimator = mission.estimator
        if seen is not None and estimator is not None:
            filtered = heading_error_unchecked(quat_x_axis_floats(seen[1]), self.target)
            self.frames.append(
                (
                    now_s,
                    step.stage,
                    filtered,
                    seen[2],
                    estimator.bias_settle_ratio,
                    estimator.innovation_noise_ratio,
                    step.kp,
                    step.ki,
                )
            )
            self.estimates.append(
                (
                    now_s,
                    stamp_s,
                    step.stage,
                    tuple(step.rates_hz),
                    estimator.omega_bias_radps,
                    estimator.omega_bias_std_radps,
                    _attitude_bias_correlation(estimator),
                    estimator.efficiency,
                    quat_x_axis_floats(seen[1]),
                )
            )
        return step


def _attitude_bias_correlation(estimator) -> float:
    """The correlation of the attitude and rate-bias errors in the estimator's orientation
    filter (its private ``_AxisFilter``, as ``--bound`` steps it)."""
    axis = estimator._angle_filter
    return axis.p_eb / math.sqrt(axis.p_ee * axis.p_bb)


class _TruthAtCapture:
    """The plant's sensor, keeping the TRUE orientation it was offered at each time [s]."""

    def __init__(self, sensor):
        self._sensor = sensor
        self.orientation_at: dict[float, tuple] = {}

    def offer(self, stamp_s, position_m, orientation_xyzw):
        self.orientation_at[stamp_s] = tuple(orientation_xyzw)
        return self._sensor.offer(stamp_s, position_m, orientation_xyzw)

    def __getattr__(self, name):
        return getattr(self._sensor, name)


#: The filter's per-axis attitude std [rad] and rate-bias std [rad/s] after ORIENT's turn
#: (a trace of a 30 Hz run): where the bound starts.
_TURN_END_STD_RAD, _TURN_END_BIAS_STD_RADPS = 1.8e-3, 8.8e-3

#: Chances per run of a TRUE approach error beyond 0.1 deg that leave even odds, and 19 in
#: 20, that all 384 noisy runs of the map pass.
MAP_TAILS = (math.log(2.0) / 384, -math.log(0.95) / 384)

_BAND_RAD = math.radians(0.1)


def miss_chance(std_rad: float) -> float:
    """P(TRUE approach error > 0.1 deg) for an estimate centred on the goal with per-axis
    std ``std_rad``: the 2-D error is Rayleigh."""
    return math.exp(-0.5 * (_BAND_RAD / std_rad) ** 2)


def least_std(
    noise_rad: float,
    rate_hz: float,
    frames: int,
    prior_rad: float,
    prior_bias_radps: float,
    prior_correlation: float = 0.0,
) -> float:
    """The least per-axis std [rad] any estimator can leave of the attitude at the last of
    ``frames`` still frames (``rate_hz``, per-axis noise ``noise_rad``), a constant true
    attitude and rate bias, from a Gaussian prior (std ``prior_rad`` on the attitude just
    before the first frame, ``prior_bias_radps`` on the bias, 0 = known; their correlation
    ``prior_correlation``): the Bayesian Cramer-Rao bound, which a least-squares fit of the
    frames and the prior reaches."""
    times = np.arange(1, frames + 1) / rate_hz
    if prior_bias_radps == 0.0:
        return 1.0 / math.sqrt(frames / noise_rad**2 + 1.0 / prior_rad**2)
    rows = np.stack([np.ones(frames), times], axis=1)
    cross = prior_correlation * prior_rad * prior_bias_radps
    prior = np.array([[prior_rad**2, cross], [cross, prior_bias_radps**2]])
    information = rows.T @ rows / noise_rad**2 + np.linalg.inv(prior)
    at_end = np.array([1.0, times[-1]])
    return math.sqrt(float(at_end @ np.linalg.solve(information, at_end)))


def print_bound() -> None:
    """The ``--bound`` table (see the module docstring)."""
    params = EstimatorParams()
    noise = params.angle_noise_rad
    noise_variance = noise**2
    print("command: python bench/settle_trace.py --bound")
    print(
        "pose rate  per-axis std [mrad] the filter reports / its actual error with a constant "
        "true bias, and P(true > 0.1 deg) for each, after still frames for"
    )
    for rate_hz, bias_known in [(rate, False) for rate in (30, 60, 100, 500)] + [(30, True)]:
        # The shipped filter, or one that knows the rate bias (no bias std, no bias walk).
        bias_process = 0.0 if bias_known else params.bias_process_radps2
        angle = _AxisFilter(params.angle_noise_rad, params.angle_process_radps, bias_process, 0.0)
        prior_bias = 0.0 if bias_known else _TURN_END_BIAS_STD_RADPS
        angle.p_ee, angle.p_eb, angle.p_bb = _TURN_END_STD_RAD**2, 0.0, prior_bias**2
        # The actual covariance of (attitude error, bias error) under the filter's gains when
        # the true attitude and bias stay constant (no walk, only the frames' noise).
        actual = np.diag([angle.p_ee, angle.p_bb])
        dt_s = 1.0 / rate_hz
        carry = np.array([[1.0, dt_s], [0.0, 1.0]])
        cells, frame = [], 0
        for settle_s in (0.5, 1.0, 3.0):
            while frame < round(settle_s * rate_hz):
                angle.predict(dt_s, 0.0, params.still_bias_fraction)  # still helices
                k_error, k_bias = angle.update()
                correct = np.array([[1.0 - k_error, 0.0], [-k_bias, 1.0]])
                gains = np.array([[k_error], [k_bias]])
                actual = correct @ carry @ actual @ carry.T @ correct.T
                actual += noise_variance * (gains @ gains.T)
                frame += 1
            stds = math.sqrt(angle.p_ee), math.sqrt(actual[0, 0])
            chances = [miss_chance(std) for std in stds]
            cells.append(
                f"{settle_s:g} s: {stds[0] * 1e3:.3f} / {stds[1] * 1e3:.3f} "
                f"({chances[0]:.2%} / {chances[1]:.2%})"
            )
        label = f"{rate_hz:6d} Hz" + (", bias known" if bias_known else "")
        print(f"{label}  " + "   ".join(cells))
        prior = (_TURN_END_STD_RAD, prior_bias)
        least_cells = []
        for settle_s in (0.5, 1.0, 3.0):
            std = least_std(noise, rate_hz, round(settle_s * rate_hz), *prior)
            least_cells.append(f"{settle_s:g} s: {std * 1e3:.3f} ({miss_chance(std):.2%})")
        needed = []
        for tail in MAP_TAILS:
            frames = 1
            while miss_chance(least_std(noise, rate_hz, frames, *prior)) > tail:
                frames += 1
            needed.append(f"P <= {tail:.3%} after {frames} frames ({frames / rate_hz:.2f} s)")
        print(
            "    least any estimator can leave  "
            + "   ".join(least_cells)
            + "; "
            + ", ".join(needed)
        )


def print_estimates(estimates: list[tuple], truth: dict, from_s: float, every: int) -> None:
    """The ``--estimates`` table (see the module docstring); ``truth``: the TRUE orientation
    at each frame's stamp."""
    print(
        "time [s]  stage  rates w1 w2 w3 [Hz]  bias x y z [mrad/s]  bias std [mrad/s]  "
        "correlation  efficiency 1 2 3  filtered approach's TRUE error [deg]"
    )
    for index, row in enumerate(estimates):
        now_s, stamp_s, stage, rates, bias, bias_std, correlation, efficiency, seen_x = row
        if now_s < from_s or index % every:
            continue
        error = heading_error_unchecked(seen_x, quat_x_axis_floats(truth[stamp_s]))
        print(
            f"{now_s:8.3f}  {Stage(stage).name:6s} {rates[0]:6.1f} {rates[1]:6.1f} {rates[2]:6.1f}"
            f"  {bias[0] * 1e3:6.1f} {bias[1] * 1e3:6.1f} {bias[2] * 1e3:6.1f}  "
            f"{bias_std * 1e3:6.1f}  {correlation:6.3f}  "
            f"{efficiency[0]:.3f} {efficiency[1]:.3f} {efficiency[2]:.3f}"
            f"  {math.degrees(error):.3f}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--from-s", type=float, default=0.0, metavar="S")
    parser.add_argument("--every", type=int, default=1, metavar="N")
    parser.add_argument("--bound", action="store_true", help="the filter's bound, no mission")
    parser.add_argument(
        "--estimates", action="store_true", help="the estimator's bias and efficiencies, per frame"
    )
    args = parser.parse_args()
    if args.bound:
        print_bound()
        return 0
    setup = resolve("fig6", overrides=parse_overrides(args.param))
    case = setup.case
    goal = Goal(np.array(case.goal_position_m), np.array(case.target_approach))
    recorder = _Recorder(setup.params, goal)
    plant = Plant(setup.sim, initial_orientation_xyzw=_start_quaternion(case.start_approach))
    sensor = _TruthAtCapture(plant.sensor)
    trace = run_closed_loop(plant, recorder, 60.0, sensor=sensor)
    metrics = trace_metrics(
        trace, case.target_approach, case.goal_position_m, setup.params.angle_tolerance_rad
    )
    print(f"command: python bench/settle_trace.py {' '.join('--param ' + p for p in args.param)}")
    print(f"stage times {metrics['stage_times_s']}, HOLD at {metrics['total_time_s']} s")
    if args.estimates:
        print_estimates(recorder.estimates, sensor.orientation_at, args.from_s, args.every)
        return 0
    arrays = trace.arrays()
    true_deg = np.degrees(arrays["approach_error_rad"])
    print("time [s]  true [deg]  filtered [deg]  std [deg]  bias settle  innovation  Kp  Ki")
    orient = [frame for frame in recorder.frames if frame[1] == int(Stage.ORIENT)]
    for index, (now_s, _, filtered, std, settle, innovation, kp, ki) in enumerate(orient):
        if now_s < args.from_s or index % args.every:
            continue
        row = min(int(np.searchsorted(arrays["time_s"], now_s)), true_deg.size - 1)
        print(
            f"{now_s:8.3f}  {true_deg[row]:10.3f}  {math.degrees(filtered):14.3f}  "
            f"{math.degrees(std):9.3f}  {settle:11.2f}  {innovation:10.2f}  {kp:5.0f}  {ki:5.0f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
