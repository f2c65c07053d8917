"""The controller behind the camera stand-in's model, headless, with the SHIPPED defaults.

The camera: 30 Hz, 2 um / 2 mrad noise, 20-50 ms latency, 5 % drops (``CameraParams()``).
The estimator predicts over the latency and filters the noise, so the defaults settle; with
``estimator=none`` (the laws on raw poses) the same camera keeps the mission from settling.
"""

from __future__ import annotations

import math

import pytest
from camera_headless import ISSUE_APPROACH_DEG, ISSUE_POSITION_M, run_mission

from helix_sim.camera_model import CameraParams

# TRUE errors once HOLD has lasted 1 s (issue 13: 10 um, 0.1 deg).
POSITION_TOLERANCE_M = ISSUE_POSITION_M
APPROACH_TOLERANCE_RAD = math.radians(ISSUE_APPROACH_DEG)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shipped_defaults_settle_behind_the_camera(seed):
    outcome = run_mission(CameraParams(seed=seed))
    assert outcome.held, outcome
    assert outcome.hold_time_s < 20.0
    assert outcome.position_error_m < POSITION_TOLERANCE_M
    assert outcome.approach_error_rad < APPROACH_TOLERANCE_RAD


def test_without_the_estimator_a_50_ms_camera_does_not_settle():
    camera = CameraParams(
        position_noise_m=0.0,
        angle_noise_rad=0.0,
        latency_s=0.05,
        latency_jitter_s=0.0,
        frame_drop_probability=0.0,
    )
    outcome = run_mission(camera, {"estimator": "none"}, time_limit_s=25.0)
    assert not outcome.held
    assert outcome.stage_changes > 10  # it keeps re-aligning: a limit cycle, not a stall
    assert math.isfinite(outcome.position_error_m)
