"""The pose estimator: exact prediction with the nominal model, noise reduction, dropped,
late and out-of-order frames, latency and rate measurement, restart on a jump."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_control.estimator import EstimatorParams, PoseEstimator
from helix_control.mission import Goal, Mission, MissionParams, Stage
from helix_core.kinematics import PlantParams
from helix_core.rotations import quat_exp_floats
from helix_sim.params import config_from_overrides
from helix_sim.plant import Plant

START = (0.0, 0.0, 0.0, 1.0)


def _rates(k: int) -> tuple[float, float, float]:
    """A command that changes every step (turning and swimming)."""
    return (30.0 + 15.0 * math.sin(0.3 * k), 25.0 * math.sin(0.7 * k), 20.0 * math.cos(0.2 * k))


def _pose(plant: Plant):
    position, orientation = plant.pose_floats
    return position, orientation


def test_prediction_over_the_latency_is_exact_with_the_nominal_model():
    """Perfect frames 50-110 ms old, commands every 10 ms: the prediction is the truth now."""
    plant = Plant(config_from_overrides({}))
    estimator = PoseEstimator(PlantParams())
    stamps = {}
    worst_m = worst_rad = 0.0
    for k in range(200):
        stamps[k] = (plant.time_s, *_pose(plant))
        now = plant.time_s
        if k >= 12 and k % 3 == 0:
            # A frame whose latency grows (late frames) and with gaps (drops).
            age = 5 + (k % 7)
            stamp, position, orientation = stamps[k - age]
            estimate = estimator.update(stamp, position, orientation, now)
            true_position, true_orientation = _pose(plant)
            worst_m = max(
                worst_m, float(np.linalg.norm(np.subtract(estimate.position_m, true_position)))
            )
            dot = abs(float(np.dot(estimate.orientation_xyzw, true_orientation)))
            worst_rad = max(worst_rad, 2.0 * math.acos(min(1.0, dot)))
        rates = _rates(k)
        estimator.command(now, rates)
        plant.step(rates, 0.01)
    assert worst_m < 1e-12
    assert worst_rad < 1e-7  # acos near 1: 1e-7 rad is the resolution of this check


def test_noise_is_reduced_on_a_still_robot():
    rng = np.random.default_rng(3)
    estimator = PoseEstimator(PlantParams())
    errors_rad, errors_m, raw_rad = [], [], []
    for k in range(300):
        stamp = k / 30.0
        noise = 2e-3 * rng.standard_normal(3)
        angle = float(np.linalg.norm(noise))
        axis = noise / angle
        measured = (*(math.sin(0.5 * angle) * axis), math.cos(0.5 * angle))
        position = tuple(2e-6 * rng.standard_normal(3))
        estimate = estimator.update(stamp, position, measured, stamp + 0.05)
        estimator.command(stamp + 0.05, (0.0, 0.0, 0.0))
        if k >= 100:
            w = min(1.0, abs(estimate.orientation_xyzw[3]))
            errors_rad.append(2.0 * math.acos(w))
            errors_m.append(float(np.linalg.norm(estimate.position_m)))
            raw_rad.append(angle)
    # At least three times less noise than each frame has (30 Hz, still robot).
    assert np.sqrt(np.mean(np.square(errors_rad))) < np.sqrt(np.mean(np.square(raw_rad))) / 3.0
    assert np.sqrt(np.mean(np.square(errors_m))) < 2e-6 * math.sqrt(3.0) / 3.0


def test_a_constant_disturbance_is_learned_as_a_bias():
    """0.05 rad/s about body pitch, helices still: the prediction 100 ms ahead converges."""
    config = config_from_overrides({"disturbance_omega_radps": (0.0, 0.05, 0.0)})
    plant = Plant(config)
    estimator = PoseEstimator(PlantParams())
    history = []
    for k in range(400):
        history.append((plant.time_s, *_pose(plant)))
        if k % 10 == 0 and k >= 30:
            stamp, position, orientation = history[k - 10]
            estimate = estimator.update(stamp, position, orientation, plant.time_s)
            dot = abs(float(np.dot(estimate.orientation_xyzw, plant.pose_floats[1])))
            error_rad = 2.0 * math.acos(min(1.0, dot))
        estimator.command(plant.time_s, (0.0, 0.0, 0.0))
        plant.step((0.0, 0.0, 0.0), 0.01)
    assert error_rad < 2e-4  # without the bias: 0.05 rad/s x 0.1 s = 5e-3 rad


def test_the_bias_settle_ratio_is_one_when_still_and_decays_after_a_fast_turn():
    """Perfect 30 Hz frames: 1 s of a 50 Hz turn inflates the bias std (the model's
    uncertainty times that motion) past the mission's ``hold_settle_factor``; with still
    helices it is back at 1 within 2.5 s (2 s while the bias wandered in full with still
    helices too: the smaller walk forgets the turn more slowly)."""
    plant = Plant(config_from_overrides({}))
    estimator = PoseEstimator(PlantParams())
    ratios = []
    for k in range(135):
        rates = (50.0, -25.0, -25.0) if 30 <= k < 60 else (0.0, 0.0, 0.0)
        estimator.update(plant.time_s, *_pose(plant))
        estimator.command(plant.time_s, rates)
        ratios.append(estimator.bias_settle_ratio)
        plant.step(rates, 1.0 / 30.0)
    assert ratios[29] == pytest.approx(1.0)
    assert ratios[60] > 1.5 > MissionParams().hold_settle_factor
    assert ratios[-1] < 1.05
    assert all(r >= 1.0 - 1e-12 for r in ratios)


@pytest.mark.parametrize("rates_hz", [(0.0, 0.0, 0.0), (10.0, -5.0, -5.0)])
def test_the_bias_wanders_less_with_still_helices_only(rates_hz):
    """3 s of noisy 30 Hz frames of a robot under ``rates_hz``: with still helices the
    shipped filter's bias std ends below that of one whose bias wanders in full at any
    activity; with the helices at ``bias_full_activity_hz`` (here 20 Hz) the two agree."""
    shipped = EstimatorParams()
    full = EstimatorParams(still_bias_fraction=1.0)
    assert shipped.still_bias_fraction < 1.0
    assert sum(map(abs, rates_hz)) in (0.0, 2.0 * shipped.bias_full_activity_hz)
    camera = {"pose_rate_hz": 30.0, "angle_noise_rad": 2e-3, "position_noise_m": 2e-6}
    plant = Plant(config_from_overrides(camera))
    estimators = [PoseEstimator(PlantParams(), shipped), PoseEstimator(PlantParams(), full)]
    for _ in range(90):
        frame = plant.measure()
        for estimator in estimators:
            estimator.update(frame.stamp_s, frame.position_m, frame.orientation_xyzw)
            estimator.command(plant.time_s, rates_hz)
        plant.step(rates_hz, 1.0 / 30.0)
    assert all(estimator.restarts == 0 for estimator in estimators)
    still_std, full_std = (estimator.omega_bias_std_radps for estimator in estimators)
    if any(rates_hz):
        assert still_std == full_std
    else:
        assert still_std < 0.8 * full_std


@pytest.mark.parametrize("angle_noise_rad", [0.0, 2e-3])
def test_the_innovation_noise_ratio_measures_the_noise_against_the_assumed(angle_noise_rad):
    """Still robot, 30 Hz: frames with the assumed 2 mrad give a ratio near 1, perfect frames
    one near 0; it starts at 1."""
    estimator = PoseEstimator(PlantParams())
    assert estimator.innovation_noise_ratio == 1.0
    rng = np.random.default_rng(3)
    ratios = []
    for k in range(150):
        turn = rng.normal(0.0, angle_noise_rad, 3)
        estimator.update(k / 30.0, (0.0, 0.0, 0.0), quat_exp_floats(*turn))
        ratios.append(estimator.innovation_noise_ratio)
    if angle_noise_rad > 0.0:
        assert all(0.7 < r < 1.3 for r in ratios[60:])
    else:  # nothing but the decay of the start value: below the mission's 0.1 in 3 s
        assert ratios[-1] < 0.1 and ratios == sorted(ratios, reverse=True)


@pytest.mark.parametrize("efficiency", [(1.2, 1.2, 1.2), (1.0, 0.9, 1.0), (0.8, 0.8, 0.8)])
def test_the_helix_efficiencies_are_learned_and_predicted(efficiency):
    """Perfect frames 50 ms old at 30 Hz, commands changing every frame: the estimator learns
    the plant's thrust_efficiency and then predicts the truth now."""
    plant = Plant(config_from_overrides({"thrust_efficiency": efficiency}))
    estimator = PoseEstimator(PlantParams())
    history = []
    worst_m = worst_rad = 0.0
    for k in range(900):
        history.append((plant.time_s, *_pose(plant)))
        if k % 10 == 0 and k >= 15:
            stamp, position, orientation = history[k - 15]
            estimate = estimator.update(stamp, position, orientation, plant.time_s)
            if k >= 600:
                true_position, true_orientation = _pose(plant)
                error_m = np.linalg.norm(np.subtract(estimate.position_m, true_position))
                dot = abs(float(np.dot(estimate.orientation_xyzw, true_orientation)))
                worst_m = max(worst_m, float(error_m))
                worst_rad = max(worst_rad, 2.0 * math.acos(min(1.0, dot)))
        if k % 10 == 0:
            estimator.command(plant.time_s, _rates(k // 10))
        plant.step(_rates(k // 10), 1.0 / 300.0)
    assert_allclose(estimator.efficiency, efficiency, atol=0.01)
    # Over 50 ms the robot moves up to ~150 um and turns up to ~0.1 rad.
    assert worst_m < 1e-6
    assert worst_rad < 1e-4


def test_after_a_swim_the_bias_holds_the_disturbance_not_an_efficiency_error():
    """Helices at 0.8 and 0.05 rad/s about body pitch, perfect 30 Hz frames: 1 s of changing
    rates, 8 s of a swim at 50 Hz on every helix, then still helices. Under the swim's
    steady rates an efficiency error and a rate bias look the same; the efficiencies come out
    within 0.005 and, 0.2 s after the stop, the bias is within 5 mrad/s of the disturbance
    (without the sensitivities the efficiencies were 0.012 off and the bias kept the swim's
    share of that: 20 mrad/s)."""
    disturbance = (0.0, 0.05, 0.0)
    config = {"thrust_efficiency": (0.8, 0.8, 0.8), "disturbance_omega_radps": disturbance}
    plant = Plant(config_from_overrides({**config, "pose_rate_hz": 30.0}))
    estimator = PoseEstimator(PlantParams())
    for k in range(276):
        rates = _rates(k) if k < 30 else (50.0, 50.0, 50.0) if k < 270 else (0.0, 0.0, 0.0)
        frame = plant.measure()
        estimator.update(frame.stamp_s, frame.position_m, frame.orientation_xyzw)
        estimator.command(plant.time_s, rates)
        plant.step(rates, 1.0 / 30.0)
    assert estimator.restarts == 0
    assert_allclose(estimator.efficiency, (0.8, 0.8, 0.8), atol=0.005)
    bias_error = np.subtract(estimator.omega_bias_radps, disturbance)
    assert np.linalg.norm(bias_error) < 5e-3


class _FullPropagation(PoseEstimator):
    """The estimator without the reuse of the last prediction's path: every correction
    propagates from the newest stamp."""

    def _correct(self, *args) -> None:
        self._path = []
        super()._correct(*args)


def test_the_correction_from_the_last_prediction_gives_the_same_floats():
    """A correction that starts from the last prediction's state at a command start ends on
    the same floats as one that propagates the whole interval, also after a command replaced
    one the prediction went through, when a prediction ends between commands, and with
    out-of-order frames in between."""
    rng = np.random.default_rng(5)
    plant = Plant(config_from_overrides({"thrust_efficiency": "1.1,0.9,1", "seed": 2}))
    reused, full = PoseEstimator(PlantParams()), _FullPropagation(PlantParams())
    history = []
    for k in range(400):
        history.append((plant.time_s, *_pose(plant)))
        now = plant.time_s
        if k >= 12 and k % 3 == 0:  # frames 0-110 ms old, in and out of order
            stamp, position, orientation = history[k - int(rng.integers(0, 12))]
            noisy = tuple(c + 2e-6 * rng.standard_normal() for c in position)
            # Every other prediction ends between two commands, not at one.
            until = now + 0.004 * (k % 2)
            assert reused.update(stamp, noisy, orientation, until) == full.update(
                stamp, noisy, orientation, until
            )
        rates = _rates(k)
        for estimator in (reused, full):
            if k % 50 == 25:  # a command for an earlier time replaces the newest ones
                estimator.command(now - 0.025, rates)
            estimator.command(now, rates)
        plant.step(rates, 0.01)
    assert reused.efficiency == full.efficiency
    assert reused.rejected == full.rejected > 0


def test_out_of_order_and_repeated_frames_are_ignored():
    estimator = PoseEstimator(PlantParams())
    estimator.update(1.0, (1e-3, 0.0, 0.0), START, 1.05)
    newer = estimator.update(1.1, (1e-3, 0.0, 0.0), START, 1.15)
    old = estimator.update(1.05, (5e-3, 0.0, 0.0), START, 1.16)
    repeated = estimator.update(1.1, (5e-3, 0.0, 0.0), START, 1.17)
    assert newer.accepted and not old.accepted and not repeated.accepted
    assert estimator.rejected == 2
    assert_allclose(old.position_m, newer.position_m, atol=1e-15)
    assert estimator.stamp_s == 1.1


def test_latency_and_pose_rate_are_measured_and_can_be_fixed():
    estimator = PoseEstimator(PlantParams())
    for k in range(100):
        stamp = k / 30.0
        estimate = estimator.update(stamp, (0.0, 0.0, 0.0), START, stamp + 0.05)
    assert estimate.latency_s == pytest.approx(0.05, abs=1e-9)
    assert estimate.pose_rate_hz == pytest.approx(30.0, rel=1e-6)
    fixed = PoseEstimator(PlantParams(), EstimatorParams(latency_s=0.02, pose_rate_hz=60.0))
    estimate = fixed.update(0.0, (0.0, 0.0, 0.0), START)
    assert estimate.time_s == pytest.approx(0.02)
    assert (estimate.latency_s, estimate.pose_rate_hz) == (0.02, 60.0)


def test_a_jump_restarts_the_filter_at_the_measurement():
    estimator = PoseEstimator(PlantParams())
    for k in range(50):
        estimator.update(k / 30.0, (0.0, 0.0, 0.0), START, k / 30.0)
    estimate = estimator.update(50 / 30.0, (1e-3, 0.0, 0.0), START, 50 / 30.0)
    assert estimator.restarts == 1
    assert_allclose(estimate.position_m, (1e-3, 0.0, 0.0))
    assert estimate.innovation_m == pytest.approx(1e-3)


def test_mission_with_the_estimator_copes_with_old_stamps_and_reports_its_figures():
    mission = Mission()
    mission.set_goal(Goal([0.01, 0.0, 0.0], [1.0, 0.0, 0.0]))
    first = mission.update(1.0, [0, 0, 0], START, now_s=1.05)
    late = mission.update(0.9, [0, 0, 0], START, now_s=1.06)
    assert first.stage == late.stage == Stage.SWIM
    assert late.latency_s == pytest.approx(0.05)
    backwards = mission.update(1.0, [0, 0, 0], START, now_s=1.055)
    assert backwards.stage == Stage.FAULT and "not increasing" in backwards.fault_reason
    assert Mission(MissionParams(estimator="none")).estimator is None
