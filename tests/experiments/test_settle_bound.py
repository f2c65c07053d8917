"""The least attitude std any estimator can leave after ORIENT's turn
(``bench/settle_trace.py --bound``, issue 13's "show why with numbers"): the closed forms
without a prior, and the shipped orientation filter reaching it when nothing wanders; and
the joint filter of ``bench/joint_bound.py``, which is the shipped per-axis filter when the
efficiencies are known."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from joint_bound import joint_step
from settle_trace import least_std

from helix_control.estimator import EstimatorParams, _AxisFilter
from helix_core.kinematics import PlantParams

NOISE_RAD = 2e-3


@pytest.mark.parametrize("frames", [2, 15, 30, 90])
def test_without_a_prior_it_is_the_least_squares_fit_s_end_point(frames):
    vague = 1e3  # a prior that tells nothing
    line = NOISE_RAD * math.sqrt((4 * frames - 2) / (frames * (frames + 1)))
    assert least_std(NOISE_RAD, 30.0, frames, vague, vague) == pytest.approx(line, rel=1e-6)
    constant = NOISE_RAD / math.sqrt(frames)
    assert least_std(NOISE_RAD, 30.0, frames, vague, 0.0) == pytest.approx(constant, rel=1e-6)


@pytest.mark.parametrize("correlation", [0.0, 0.4])
@pytest.mark.parametrize("rate_hz", [30.0, 60.0, 500.0])
def test_the_filter_reaches_the_bound_when_attitude_and_bias_stay_constant(rate_hz, correlation):
    params = EstimatorParams()
    prior_rad, prior_bias_radps = 1.8e-3, 8.8e-3
    cross = correlation * prior_rad * prior_bias_radps
    constant = _AxisFilter(params.angle_noise_rad, 0.0, 0.0, 0.0)
    shipped = _AxisFilter(
        params.angle_noise_rad, params.angle_process_radps, params.bias_process_radps2, 0.0
    )
    for axis_filter in (constant, shipped):
        axis_filter.p_ee, axis_filter.p_eb, axis_filter.p_bb = (
            prior_rad**2,
            cross,
            prior_bias_radps**2,
        )
    for frame in range(1, 91):
        for axis_filter in (constant, shipped):
            axis_filter.predict(1.0 / rate_hz, 0.0, params.still_bias_fraction)
            axis_filter.update()
        bound = least_std(
            params.angle_noise_rad, rate_hz, frame, prior_rad, prior_bias_radps, correlation
        )
        assert math.sqrt(constant.p_ee) == pytest.approx(bound, rel=1e-9)
        # The shipped filter lets attitude and bias wander, so it claims no less than the bound.
        assert math.sqrt(shipped.p_ee) >= bound


def test_the_joint_filter_with_known_efficiencies_is_the_shipped_axis_filter():
    params, dt_s = EstimatorParams(), 1.0 / 30.0
    walks = (params.angle_process_radps, params.bias_process_radps2)
    axis_filter = _AxisFilter(params.angle_noise_rad, *walks, 0.05)
    joint = np.diag([params.angle_noise_rad**2] * 3 + [0.05**2] * 3 + [0.0] * 3)
    for _ in range(60):
        axis_filter.predict(dt_s, 0.0)
        axis_filter.update()
        joint = joint_step(
            joint, dt_s, (1.5, -0.8, 0.4), PlantParams(), params.angle_noise_rad, 0.0, *walks, 0.0
        )
        for axis in range(3):
            assert joint[axis, axis] == pytest.approx(axis_filter.p_ee, rel=1e-9)
            assert joint[3 + axis, 3 + axis] == pytest.approx(axis_filter.p_bb, rel=1e-9)


def test_unknown_efficiencies_leave_the_bias_less_known_under_turning_helices():
    noise, plant = 2e-3, PlantParams()
    known = np.diag([noise**2] * 3 + [0.05**2] * 3 + [0.0] * 3)
    unknown = np.diag([noise**2] * 3 + [0.05**2] * 3 + [0.3**2] * 3)
    for _ in range(30):
        known, unknown = (
            joint_step(c, 1.0 / 30.0, (1.5, 1.6, 1.7), plant, noise, 0.0, 2e-4, 6e-4, 3e-3)
            for c in (known, unknown)
        )
    assert np.all(np.diag(unknown)[3:6] > np.diag(known)[3:6])
