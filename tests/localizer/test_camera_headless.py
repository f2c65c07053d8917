"""The controller behind the camera model, headless: why the camera needs its own tuning.

The defaults are tuned for the simulator's perfect 100 Hz sensor; with 20-50 ms of latency
the swim and coarse-P loops overshoot and the mission never settles. The camera tuning of
``docs/localizer.md`` (``CAMERA_TUNING``) settles for every seed tried.
"""

from __future__ import annotations

import math

import pytest
from camera_headless import CAMERA_TUNING, run_mission

from helix_sim.camera_model import CameraParams

# The tolerance the stand-in test states (docs/localizer.md): HOLD lasts while the *measured*
# errors stay within reacquire_factor (2) x the tolerances (5 um, 0.005 rad), and the truth is
# off the measurement by the camera noise.
POSITION_TOLERANCE_M = 10e-6
APPROACH_TOLERANCE_RAD = 0.01


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_camera_tuning_settles_behind_the_camera(seed):
    outcome = run_mission(CameraParams(seed=seed), CAMERA_TUNING)
    assert outcome.held, outcome
    assert outcome.hold_time_s < 20.0
    assert outcome.position_error_m < POSITION_TOLERANCE_M
    assert outcome.approach_error_rad < APPROACH_TOLERANCE_RAD


def test_default_tuning_does_not_settle_with_50_ms_latency():
    camera = CameraParams(
        position_noise_m=0.0,
        angle_noise_rad=0.0,
        latency_min_s=0.05,
        latency_max_s=0.05,
        drop_probability=0.0,
    )
    outcome = run_mission(camera, {}, time_limit_s=25.0)
    assert not outcome.held
    assert outcome.stage_changes > 10  # it keeps re-aligning: a limit cycle, not a stall
    assert math.isfinite(outcome.position_error_m)
