"""The discrete-loop stability bound of docs/control.md and the gain schedule built on it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from helix_control.mission import (
    Goal,
    MissionParams,
    gain_scale,
    loop_rate_per_s,
    scaled_gains,
    swim_gain_scale,
)
from helix_core.kinematics import PlantParams
from helix_experiments.closed_loop import MissionController, run_closed_loop
from helix_experiments.experiments import _start_quaternion, resolve
from helix_sim.plant import Plant

PLANT = PlantParams()


def _sampled_loop_grows(loop_gain: float, delay_frames: int, frames: int = 4000) -> bool:
    """theta_{k+1} = theta_k - loop_gain * theta_{k-d}: does a unit error grow?"""
    history = [1.0] * (delay_frames + 1)
    for _ in range(frames):
        history.append(history[-1] - loop_gain * history[-1 - delay_frames])
    return abs(history[-1]) > 1.0


@pytest.mark.parametrize("delay_frames", [0, 1, 3, 6])
def test_the_sampled_bound(delay_frames):
    bound = 2.0 * math.sin(math.pi / (2.0 * (2 * delay_frames + 1)))
    assert not _sampled_loop_grows(0.97 * bound, delay_frames)
    assert _sampled_loop_grows(1.03 * bound, delay_frames)


def test_the_loop_rate_of_the_defaults():
    params = MissionParams()
    # The fuzzy-PI's top Kp (25 x 24 = 600 Hz) on pitch: 3 C3 Kp.
    assert loop_rate_per_s(params, PLANT) == pytest.approx(3 * 0.0184 * 600.0)
    assert loop_rate_per_s(scaled_gains(params, 0.5), PLANT) == pytest.approx(
        0.5 * 3 * 0.0184 * 600.0
    )


def test_the_schedule_meets_both_products_and_stays_1_where_it_can():
    params = MissionParams()
    rate = loop_rate_per_s(params, PLANT)
    for pose_rate_hz in (30.0, 60.0, 100.0, 500.0, 1000.0):
        for latency_s in (0.0, 0.02, 0.05, 0.1):
            g = gain_scale(params, PLANT, pose_rate_hz, latency_s, 0.05)
            assert 0.0 < g <= 1.0
            assert g * rate / pose_rate_hz <= params.schedule_sample_product + 1e-12
            assert g * rate * 0.05 * latency_s <= params.schedule_latency_product + 1e-12
            assert g == 1.0 or pose_rate_hz < rate  # only where the sampled bound needs it
    assert gain_scale(params, PLANT, 30.0, 0.0, 0.05) == pytest.approx(30.0 / rate)
    assert gain_scale(params, PLANT, 1000.0, 1.0, 0.5) == pytest.approx(0.5 / (rate * 0.5))
    assert gain_scale(params, PLANT, 0.0, 0.0, 0.05) == 1.0  # rate not known yet


def test_the_swim_stop_keeps_a_gap_of_two_periods_overshoot_free():
    """SWIM's stop: g_s 3 C1 K_s schedule_gap_periods / f <= schedule_sample_product, at most
    the common factor, equal to it where the bound allows (100 Hz and up)."""
    params = MissionParams()
    swim_rate = 3.0 * PLANT.c1_m_per_s_per_hz * params.swim_gain_hz_per_m  # 32 /s
    for pose_rate_hz in (30.0, 60.0, 100.0, 500.0, 1000.0):
        g = gain_scale(params, PLANT, pose_rate_hz, 0.05, 0.05)
        g_s = swim_gain_scale(params, PLANT, pose_rate_hz, g)
        product = g_s * swim_rate * params.schedule_gap_periods / pose_rate_hz
        assert 0.0 < g_s <= g
        assert product <= params.schedule_sample_product + 1e-12
        assert g_s == g or product == pytest.approx(params.schedule_sample_product)
    assert swim_gain_scale(params, PLANT, 30.0, 1.0) == pytest.approx(30.0 / (2.0 * swim_rate))
    assert swim_gain_scale(params, PLANT, 100.0, 1.0) == 1.0
    assert swim_gain_scale(params, PLANT, 0.0, 0.9) == 0.9  # rate not known yet
    scaled = scaled_gains(params, 0.9, 0.5)
    assert scaled.swim_gain_hz_per_m == 0.5 * params.swim_gain_hz_per_m
    assert scaled.hold_gain_hz_per_m == 0.9 * params.hold_gain_hz_per_m


def test_the_mission_schedules_from_the_measured_rate():
    setup = resolve("fig6", overrides={"pose_rate_hz": 30.0, "latency_s": 0.05})
    case = setup.case
    controller = MissionController(
        setup.params, Goal(np.array(case.goal_position_m), np.array(case.target_approach))
    )
    plant = Plant(setup.sim, initial_orientation_xyzw=_start_quaternion(case.start_approach))
    run_closed_loop(plant, controller, 30.0)
    rate = loop_rate_per_s(setup.params, PLANT)
    assert controller.mission.gain_scale == pytest.approx(30.0 / rate, rel=0.05)
    swim_rate = 3.0 * PLANT.c1_m_per_s_per_hz * setup.params.swim_gain_hz_per_m
    assert controller.mission.swim_gain_scale == pytest.approx(30.0 / (2 * swim_rate), rel=0.05)
    assert controller.mission.estimator.pose_rate_hz == pytest.approx(30.0, rel=1e-6)
    assert controller.mission.estimator.latency_s == pytest.approx(0.05, rel=1e-6)
