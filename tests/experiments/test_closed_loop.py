"""The one closed-loop runner: today's Fig. 6 numbers with estimator=none and a perfect
100 Hz sensor, event-driven stepping on the sensor's own clock, identical runs for one seed."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from helix_control.mission import Goal
from helix_experiments.closed_loop import MissionController, run_closed_loop
from helix_experiments.experiments import resolve, run_setup
from helix_sim.camera_model import CameraModel, CameraParams
from helix_sim.params import SensorParams, config_from_overrides
from helix_sim.plant import Plant
from support.cameras import ISSUE_CAMERA as CAMERA


def test_fig6_with_a_perfect_sensor_and_no_estimator_is_todays_run():
    _, metrics = run_setup(resolve("fig6", overrides={"estimator": "none"}))
    assert metrics["total_time_s"] == pytest.approx(11.14, abs=1e-9)
    assert metrics["final_position_error_m"] == pytest.approx(3.96295e-6, rel=1e-5)
    assert metrics["final_heading_error_deg"] == pytest.approx(0.037508, rel=1e-4)
    assert metrics["stage_times_s"] == pytest.approx({"ALIGN": 0.79, "SWIM": 8.57, "ORIENT": 1.78})


def test_the_controller_answers_each_delivered_frame_at_its_delivery():
    trace, _ = run_setup(resolve("fig6", overrides={"pose_rate_hz": 30.0, "latency_s": 0.02}))
    times = np.array(trace.time_s)
    # Frames on a 1/30 s grid from 0, each delivered 20 ms after it was true.
    assert np.allclose((times - 0.02) * 30.0, np.round((times - 0.02) * 30.0), atol=1e-6)
    assert np.all(np.diff(times) > 0)


def test_one_seed_one_run_another_seed_another():
    first, a = run_setup(resolve("fig6", overrides={**CAMERA, "seed": 4}))
    again, b = run_setup(resolve("fig6", overrides={**CAMERA, "seed": 4}))
    other, c = run_setup(resolve("fig6", overrides={**CAMERA, "seed": 5}))
    assert a == b
    assert_array_equal(first.arrays()["position_m"], again.arrays()["position_m"])
    assert a["final_position_error_m"] != c["final_position_error_m"]


def test_a_pluggable_sensor_the_camera_stand_in_s_model():
    """The camera stand-in's parameters are a SensorParams and a seed: the same values and
    seed fly the same mission."""
    setup = resolve("fig6")
    camera = CameraParams(seed=2)
    sensor_values = {name: getattr(camera, name) for name in SensorParams.__dataclass_fields__}
    goal = Goal(np.array(setup.case.goal_position_m), np.array(setup.case.target_approach))
    traces = []
    for sensor in (CameraModel(camera), CameraModel(SensorParams(**sensor_values), seed=2)):
        plant = Plant(config_from_overrides({}))
        traces.append(run_closed_loop(plant, MissionController(setup.params, goal), 30.0, sensor))
    assert_array_equal(traces[0].arrays()["position_m"], traces[1].arrays()["position_m"])
    assert traces[0].stage[-1] == 4  # HOLD
