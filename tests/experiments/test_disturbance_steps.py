"""What the estimator's steps in SWIM and ORIENT buy, with the shipped defaults and a
perfect sensor (docs/control.md): SWIM's steering integral keeps the heading on the goal
under the robustness map's 0.05 rad/s pitch disturbance, ORIENT's bias feedforward settles
without waiting for the fuzzy-PI's integral to learn that turn, and zeroing that integral
at its error's first crossing ends the overshoot's creep at 30 Hz and 100 ms."""

import numpy as np

from helix_control.mission import Stage
from helix_experiments.experiments import resolve, run_setup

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
    # Without it the approach creeps for a second longer just outside 0.05 deg while the
    # law's integral builds up against the disturbance (4.2 s against 3.17 s).
    assert orient_off_s > 4.0
    assert orient_s < 3.5
    assert metrics["converged"] and metrics["final_heading_error_deg"] <= 0.1


def test_zeroing_the_integral_at_the_first_crossing_ends_the_creep():
    """30 Hz, 100 ms +-20 ms, nominal plant, seed 1 (docs/robustness_map.md): the turn
    overshoots; the integral wound up on the way in then held the approach back for
    seconds (ORIENT 5.33 s, 17.01 s in all; with the reset 2.46 s, 14.14 s)."""
    sensor = {"pose_rate_hz": 30, "latency_s": 0.1, "latency_jitter_s": 0.02, "seed": 1}
    _, metrics = run_setup(resolve("fig6", overrides=sensor))
    _, metrics_off = run_setup(
        resolve("fig6", overrides={**sensor, "fuzzy_integral_reset": "none"})
    )
    assert metrics_off["stage_times_s"]["ORIENT"] > 4.5
    assert metrics["stage_times_s"]["ORIENT"] < 3.0
    assert metrics["converged"] and metrics["total_time_s"] <= 16.0
    assert metrics["final_heading_error_deg"] <= 0.1
