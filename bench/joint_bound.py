"""What one joint estimator could know of the rate bias after ORIENT's turn (issue 13: why a
cell cannot be met, with numbers).

Run from the repository root (after ``source env.sh``)::

    python bench/joint_bound.py [--param NAME=VALUE ...] [--allowance 0] [--angle-walk 2e-4]
        [--bias-walk 6.3e-4] [--efficiency-walk 3e-3]

Flies ``experiment fig6`` with the ``--param`` overrides (the shipped controller), then
propagates, over the run's frames (one per row of its trace, at the row's time) up to the
turn's end (the first frame of the last ORIENT with the TRUE approach error within 0.1 deg),
the covariance of ONE linearised Kalman filter of the attitude error, the body-rate bias
and the three helix efficiencies together (not the shipped estimator, which keeps attitude
and bias per axis and the efficiencies in a filter of their own). Per frame interval the
attitude error grows by dt x the bias error plus ``M(U)`` x the efficiency errors (``M``:
the columns of eqs 21-24 times each helix's commanded turn ``U_i`` over the interval, the
shipped estimator's efficiency rows), and each frame measures it with the per-axis noise
``estimator_angle_noise_rad``. Process noise per interval: ``--angle-walk`` [rad/sqrt(s)]
plus ``--allowance`` x 2 C3 x the helices' activity ``sum |U_i|`` as white noise on the
attitude (the shipped estimator's model allowance, 0.03 there), ``--bias-walk``
[rad/s/sqrt(s)] (default: the shipped walk at its still level, 2e-3 x sqrt 0.1),
``--efficiency-walk`` [1/sqrt(s)] (the shipped 3e-3). Priors as the shipped filter's: the
first frame's noise, 0.05 rad/s of bias, 0.3 of efficiency.

Prints the pitch and yaw bias std and attitude std at the turn's end and, from there, the
still time the same covariance needs, with a constant truth (every walk off: the Bayesian
Cramer-Rao bound, all correlations kept), for even odds that all 384 noisy runs of the map
end within 0.1 deg (an estimate centred on the goal, the 2-D error Rayleigh), and the time
HOLD could then open at the earliest.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import source_paths  # noqa: F401  (the helix sources on sys.path)
from settle_trace import MAP_TAILS, miss_chance

from helix_control.estimator import EstimatorParams
from helix_control.mission import Stage
from helix_core.kinematics import PlantParams
from helix_experiments.experiment import parse_overrides
from helix_experiments.experiments import resolve, run_setup

#: The shipped estimator's rate-bias prior [rad/s] (its ``PoseEstimator.reset``); the
#: attitude's is the first frame's noise, the efficiencies' ``EstimatorParams.efficiency_std``.
_BIAS_PRIOR_RADPS = 0.05
#: The shipped estimator's walks and priors, the defaults below.
_SHIPPED = EstimatorParams()


def efficiency_rows(plant: PlantParams, turns: tuple[float, float, float]) -> np.ndarray:
    """The body-frame attitude change [rad] per unit efficiency error of each helix over an
    interval in which helix ``i`` turned ``turns[i]`` [rev] (eqs 21-24's columns)."""
    u1, u2, u3 = turns
    c2, c3, yaw = plant.c2, plant.c3, plant.yaw_sign * plant.c4
    return np.array(
        [
            [c2 * u1, c2 * u2, c2 * u3],
            [2.0 * c3 * u1, -c3 * u2, -c3 * u3],
            [0.0, yaw * u2, -yaw * u3],
        ]
    )


def joint_step(
    covariance: np.ndarray,
    dt_s: float,
    turns: tuple[float, float, float],
    plant: PlantParams,
    noise_rad: float,
    allowance: float,
    angle_walk: float,
    bias_walk: float,
    efficiency_walk: float,
) -> np.ndarray:
    """The joint covariance (attitude 3 [rad], bias 3 [rad/s], efficiency 3 [-]) after one
    interval of ``dt_s`` [s] with the helices' turns ``turns`` [rev] and one frame."""
    transition = np.eye(9)
    transition[0:3, 3:6] = dt_s * np.eye(3)
    transition[0:3, 6:9] = efficiency_rows(plant, turns)
    unexplained = allowance * 2.0 * plant.c3 * sum(abs(turn) for turn in turns)
    process = np.diag(
        [angle_walk**2 * dt_s + unexplained**2] * 3
        + [bias_walk**2 * dt_s] * 3
        + [efficiency_walk**2 * dt_s] * 3
    )
    predicted = transition @ covariance @ transition.T + process
    # The frame measures the attitude error alone.
    gain = predicted[:, 0:3] @ np.linalg.inv(predicted[0:3, 0:3] + noise_rad**2 * np.eye(3))
    return predicted - gain @ predicted[0:3, :]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--allowance", type=float, default=0.0)
    parser.add_argument("--angle-walk", type=float, default=_SHIPPED.angle_process_radps)
    parser.add_argument(
        "--bias-walk",
        type=float,
        default=_SHIPPED.bias_process_radps2 * math.sqrt(_SHIPPED.still_bias_fraction),
    )
    parser.add_argument(
        "--efficiency-walk", type=float, default=_SHIPPED.efficiency_process_per_sqrt_s
    )
    args = parser.parse_args()
    setup = resolve("fig6", overrides=parse_overrides(args.param))
    trace, metrics = run_setup(setup)
    rows = trace.arrays()
    times, rates, stages = rows["time_s"], rows["rates_hz"], rows["stage"].astype(int)
    orient = np.nonzero(stages == int(Stage.ORIENT))[0]
    last_entry = int(orient[-1]) if orient.size else times.size  # the start of the last ORIENT
    while last_entry > 0 and stages[last_entry - 1] == int(Stage.ORIENT):
        last_entry -= 1
    within = np.nonzero(
        (np.arange(times.size) >= last_entry) & (rows["approach_error_rad"] <= math.radians(0.1))
    )[0]
    if within.size == 0:
        print("the run's last ORIENT never came within 0.1 deg: no turn's end to start from")
        return 1
    turn_end = int(within[0])
    plant = PlantParams()  # the nominal model the estimator knows
    noise = setup.params.estimator_angle_noise_rad
    covariance = np.diag(
        [noise**2] * 3 + [_BIAS_PRIOR_RADPS**2] * 3 + [_SHIPPED.efficiency_std**2] * 3
    )
    for row in range(1, turn_end + 1):
        dt_s = float(times[row] - times[row - 1])
        turns = tuple(float(rate) * dt_s for rate in rates[row - 1])
        covariance = joint_step(
            covariance,
            dt_s,
            turns,
            plant,
            noise,
            args.allowance,
            args.angle_walk,
            args.bias_walk,
            args.efficiency_walk,
        )
    stds = np.sqrt(np.diag(covariance))
    rate_hz = 1.0 / setup.dt_s
    # From there the truth stays constant (no walks) and the helices still: the bound.
    still, frames = covariance, 0
    while miss_chance(math.sqrt(0.5 * (still[1, 1] + still[2, 2]))) > MAP_TAILS[0]:
        still = joint_step(still, 1.0 / rate_hz, (0.0, 0.0, 0.0), plant, noise, 0.0, 0.0, 0.0, 0.0)
        frames += 1
    print(f"command: python bench/joint_bound.py {' '.join(sys.argv[1:])}")
    print(
        f"HOLD at {metrics['total_time_s']} s (shipped); the turn ends at {times[turn_end]:.2f} s"
    )
    print(
        f"joint filter there: pitch, yaw bias std {stds[4] * 1e3:.2f}, {stds[5] * 1e3:.2f} mrad/s; "
        f"attitude std {stds[1] * 1e3:.3f}, {stds[2] * 1e3:.3f} mrad; efficiency std "
        + ", ".join(f"{std:.4f}" for std in stds[6:9])
    )
    print(
        f"even odds then after {frames} still frames at {rate_hz:.0f} Hz "
        f"({frames / rate_hz:.2f} s): HOLD at {times[turn_end] + frames / rate_hz:.2f} s at the "
        "earliest"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
