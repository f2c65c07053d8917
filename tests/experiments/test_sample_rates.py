"""One set of shipped defaults from 30 Hz to 1 kHz (issue 13, item 3): Fig. 6 behind a
noise-free sensor at each pose rate, without latency and with 50 +- 10 ms of it, reaches
HOLD with the robustness map's bounds on the TRUE errors (10 um, 0.1 deg) and within 16 s.
The gain schedule's own bounds are checked in ``tests/control/test_gain_schedule.py``; the
noisy cells are the robustness map's (``bench/robustness_map.py``)."""

import pytest

from helix_experiments.experiments import resolve, run_setup


@pytest.mark.parametrize("latency_s", [0.0, 0.05])
@pytest.mark.parametrize("pose_rate_hz", [30.0, 60.0, 100.0, 500.0, 1000.0])
def test_fig6_reaches_hold_within_the_map_s_bounds(pose_rate_hz, latency_s):
    sensor = {
        "pose_rate_hz": pose_rate_hz,
        "latency_s": latency_s,
        "latency_jitter_s": latency_s / 5,
    }
    _, metrics = run_setup(resolve("fig6", overrides=sensor))
    assert metrics["converged"], metrics["stage_times_s"]
    assert metrics["total_time_s"] <= 16.0
    assert metrics["final_position_error_m"] <= 10e-6
    assert metrics["final_heading_error_deg"] <= 0.1
