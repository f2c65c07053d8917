"""What the estimator's steps in SWIM and ORIENT buy, with the shipped defaults and a
perfect sensor (docs/control.md): SWIM's steering integral keeps the heading on the goal
under the robustness map's 0.05 rad/s pitch disturbance, ORIENT's bias feedforward settles
without waiting for the fuzzy-PI's integral to learn that turn, zeroing that integral at its
error's first crossing ends the overshoot's creep at 30 Hz and 100 ms, and SWIM's stop
scheduled for a gap of two frames does not carry the robot past the goal, and HOLD stays
still against the disturbance."""

import numpy as np
import pytest

from helix_control.mission import Stage
from helix_experiments.experiments import resolve, run_past_first_hold, run_setup

DISTURBED = {"thrust_efficiency": "0.8,0.8,0.8", "disturbance_omega_radps": "0,0.05,0"}


def _run(**overrides):
    return run_setup(resolve("fig6", overrides={**DISTURBED, **overrides}))


def _swim_heading_error_rad(trace) -> float:
    """Median heading error over SWIM but its first and last 2 s [rad]."""
    a = trace.arrays()
    t, swim = a["time_s"], a["stage"] == int(Stage.SWIM)
    middle = swim & (t > t[swim][0] + 2.0) & (t < t[swim][-1] - 2.0)
    return float(np.median(a["heading_error_rad"][middle]))


def test_the_steering_integral_keeps_the_heading_on_the_goal():
    trace, metrics = _run()
    trace_off, metrics_off = _run(steer_integral_time_s=0.0)
    # Proportional steering only: the disturbance holds the heading ~10 mrad off the goal,
    # and the swim ends in a turn in place near the goal.
    assert _swim_heading_error_rad(trace_off) > 8e-3
    assert _swim_heading_error_rad(trace) < 1e-3
    swim_s, swim_off_s = metrics["stage_times_s"]["SWIM"], metrics_off["stage_times_s"]["SWIM"]
    assert swim_s < swim_off_s - 0.4
    assert metrics["converged"] and metrics["final_heading_error_deg"] <= 0.1


def test_the_bias_feedforward_settles_orient_at_30_hz():
    _, metrics = _run(pose_rate_hz=30)
    _, metrics_off = _run(pose_rate_hz=30, bias_feedforward=0.0)
    orient_s, orient_off_s = (m["stage_times_s"]["ORIENT"] for m in (metrics, metrics_off))
    # Without it the approach creeps longer just outside 0.05 deg while the law's integral
    # builds up against the disturbance: 3.53 s against 3.40 s since the rate-bias walk
    # follows the helices (the bias estimate sheds the turn's model error more slowly);
    # 3.6 s against 3.03 s with the walk in full at all times.
    assert orient_off_s > 3.45
    assert orient_s < orient_off_s - 0.1
    assert metrics["converged"] and metrics["final_heading_error_deg"] <= 0.1


def test_zeroing_the_integral_at_the_first_crossing_ends_the_creep():
    """30 Hz, 100 ms +-20 ms, nominal plant, seed 1 (docs/robustness_map.md): the turn
    overshoots; the integral wound up on the way in then holds the approach back (ORIENT
    3.17 s, 12.75 s in all; with the reset 2.01 s, 11.60 s)."""
    sensor = {"pose_rate_hz": 30, "latency_s": 0.1, "latency_jitter_s": 0.02, "seed": 1}
    _, metrics = run_setup(resolve("fig6", overrides=sensor))
    _, metrics_off = run_setup(
        resolve("fig6", overrides={**sensor, "fuzzy_integral_reset": "none"})
    )
    assert metrics_off["stage_times_s"]["ORIENT"] > 2.9
    assert metrics["stage_times_s"]["ORIENT"] < 2.3
    assert metrics["converged"] and metrics["total_time_s"] <= 16.0
    assert metrics["final_heading_error_deg"] <= 0.1


def _realignments(trace) -> int:
    stage = trace.arrays()["stage"]
    return int(((stage[:-1] == int(Stage.SWIM)) & (stage[1:] == int(Stage.ALIGN))).sum())


def test_the_swim_stop_does_not_overshoot_when_frames_bunch():
    """30 Hz, 100 ms +-20 ms, efficiency 0.8, seed 3 (docs/control.md): frames held back to
    keep their order arrive 27-64 ms apart; with the stop dead-beat on the mean period
    (``schedule_gap_periods=1``) a 64 ms gap carries the robot 12 um past the goal, and SWIM
    hands over to ALIGN twice (17.12 s in all); scheduled for two periods, it stops."""
    sensor = {
        "pose_rate_hz": 30,
        "latency_s": 0.1,
        "latency_jitter_s": 0.02,
        "thrust_efficiency": "0.8,0.8,0.8",
        "seed": 3,
    }
    trace, metrics = run_setup(resolve("fig6", overrides=sensor))
    trace_one, metrics_one = run_setup(
        resolve("fig6", overrides={**sensor, "schedule_gap_periods": 1.0})
    )
    assert _realignments(trace_one) >= 2 and metrics_one["total_time_s"] > 16.0
    assert _realignments(trace) == 0
    assert metrics["converged"] and metrics["total_time_s"] <= 16.0
    assert metrics["final_heading_error_deg"] <= 0.1


@pytest.mark.parametrize(
    "overrides",
    [
        {"disturbance_omega_radps": "0,0.05,0"},
        {**DISTURBED, "pose_rate_hz": 30, "latency_s": 0.05, "latency_jitter_s": 0.01},
    ],
    ids=["100Hz", "30Hz-50ms-efficiency0.8"],
)
def test_hold_stays_still_against_a_steady_disturbance(overrides):
    """20 s past the first HOLD under the map's 0.05 rad/s pitch disturbance: HOLD cancels
    the turn the estimator measured (divided by the estimated efficiencies) and holds the
    position along body +X, so it is not left and the TRUE errors stay within 0.1 deg and
    10 um. With zero rates in HOLD (``hold_bias_sigmas`` out of reach) the robot turns away
    at 0.05 rad/s until the mean of HOLD's frames sees it, and HOLD cycles (2026-12-21:
    95 exits and 0.31 deg at 100 Hz, 30 exits and 1.09 deg at 30 Hz; with the cancel 0.031
    and 0.014 deg)."""
    held = run_past_first_hold(resolve("fig6", overrides=overrides), 20.0)
    assert held is not None and held["hold_exits"] == 0
    assert held["max_approach_error_deg"] <= 0.1 and held["max_position_error_m"] <= 10e-6
    still = run_past_first_hold(
        resolve("fig6", overrides={**overrides, "hold_bias_sigmas": 100.0}), 20.0
    )
    assert still is not None and still["hold_exits"] >= 10
    assert still["max_approach_error_deg"] > 0.2


def test_hold_keeps_its_rates_at_zero_without_a_disturbance():
    """Behind 30 Hz frames with 2 um / 2 mrad of noise and no disturbance, the estimated
    bias is the filter's noise, within the shipped ``hold_bias_sigmas`` (4) of its std, so
    for 10 s past the first HOLD its rates stay exactly zero and the robot still; with the
    threshold at 0 HOLD turns the helices against that noise instead."""
    camera = {"pose_rate_hz": 30, "position_noise_m": 2e-6, "angle_noise_rad": 2e-3}
    shipped = run_past_first_hold(resolve("fig6", overrides=camera), 10.0)
    assert shipped is not None
    assert shipped["hold_laws"] == ["none"] and shipped["max_hold_rate_hz"] == 0.0
    always = run_past_first_hold(
        resolve("fig6", overrides={**camera, "hold_bias_sigmas": 0.0}), 10.0
    )
    assert always is not None
    assert "bias" in always["hold_laws"] and always["max_hold_rate_hz"] > 0.01
