"""The ROS-free Rerun scene: what it writes, read back with Rerun's own reader."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from rrd_contents import read_recording

from helix_rerun.rerun_scene import (
    ENTITY_APPROACH,
    ENTITY_HELICES,
    ENTITY_RATES,
    ENTITY_ROBOT,
    ENTITY_STAGE_LOG,
    ENTITY_TRAIL,
    ENTITY_TRUTH,
    ENTITY_TRUTH_BODY,
    RATE_SERIES_NAMES,
    RerunScene,
    SceneConfig,
    Trail,
    attach_sinks,
    new_recording,
)

pytest.importorskip("rerun")


def test_trail_decimates_and_stays_bounded():
    trail = Trail(max_points=5, min_step_m=1.0)
    assert trail.add([0, 0, 0])
    assert not trail.add([0.5, 0, 0])  # closer than the step to the last kept point
    assert trail.add([1.0, 0, 0])
    for k in range(2, 100):
        trail.add([float(k), 0, 0])
    assert len(trail) == 5
    assert_allclose(trail.points[:, 0], [95, 96, 97, 98, 99])


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("trail_max_points", 1, "trail_max_points"),
        ("trail_min_step_m", -1.0, "trail_min_step_m"),
        ("time_kind", "seconds", "time_kind"),
        ("body_radius_m", 0.0, "body_radius_m"),
    ],
)
def test_scene_config_rejects_bad_values(field, value, match):
    with pytest.raises(ValueError, match=match):
        SceneConfig(**{field: value})


def test_sinks_reject_unknown_or_incomplete_choices():
    recording = new_recording()
    with pytest.raises(ValueError, match="sink must be one of"):
        attach_sinks(recording, "printer")
    with pytest.raises(ValueError, match="recording_path"):
        attach_sinks(recording, "save", "")


def _write(path, config=None, truth=False):
    config = SceneConfig() if config is None else config
    recording = new_recording()
    attach_sinks(recording, "save", str(path))
    scene = RerunScene(recording, config)
    scene.log_static()
    scene.log_static()  # idempotent
    stamps = [1_000_000_007 + 10_000_000 * k for k in range(50)]
    positions = [np.array([1e-4 * k, -2e-4 * k, 3e-4 * k]) for k in range(50)]
    quat = np.array([0.0, math.sin(0.2), 0.0, math.cos(0.2)])
    stages = ["ALIGN"] * 10 + ["SWIM"] * 20 + ["ORIENT"] * 10 + ["FAULT"] * 2 + ["HOLD"] * 8
    for k, (t, p, stage) in enumerate(zip(stamps, positions, stages)):
        scene.log_pose(t, p, quat)
        if truth:
            scene.log_truth(t, p + 1e-6, quat)
        scene.log_rates(t, [k, -k, 0.5 * k])
        scene.log_state(
            t,
            stage,
            0.1,
            0.02,
            1.0,
            0.5,
            law="p",
            fault_reason="stale pose" if stage == "FAULT" else "",
        )
    recording.flush()
    recording.disconnect()
    return stamps, positions, quat


def test_recording_holds_what_was_logged(tmp_path):
    path = tmp_path / "scene.rrd"
    stamps, positions, quat = _write(path)
    rec = read_recording(path)
    assert rec.has_footer and rec.blueprints == 1 and rec.application_id == "helix"
    assert rec.timeline_type == "duration[ns]"
    # static parts, logged once
    assert "Ellipsoids3D:half_sizes" in rec.static[ENTITY_ROBOT]
    for entity in ENTITY_HELICES:
        assert len(rec.static[entity]["LineStrips3D:strips"][0]) > 10
    assert "Arrows3D:vectors" in rec.static[ENTITY_APPROACH]
    assert rec.static[ENTITY_RATES]["SeriesLines:names"] == list(RATE_SERIES_NAMES)
    assert ENTITY_TRUTH not in rec.rows and ENTITY_TRUTH_BODY not in rec.static
    # the pose, at its stamps (translation is float32 in Rerun)
    times, translations = rec.series(ENTITY_ROBOT, "Transform3D:translation")
    assert times == stamps
    assert_allclose(np.array(translations).reshape(-1, 3), positions, rtol=1e-6, atol=1e-9)
    _, quats = rec.series(ENTITY_ROBOT, "Transform3D:quaternion")
    assert_allclose(np.array(quats).reshape(-1, 4), np.tile(quat, (50, 1)), atol=1e-7)
    # three rate series in one entity
    times, rates = rec.series(ENTITY_RATES, "Scalars:scalars")
    assert times == stamps
    assert_allclose(rates, [[k, -k, 0.5 * k] for k in range(50)])
    # stage changes only, faults at ERROR
    entries = [
        (t, c["TextLog:text"][0], c["TextLog:level"][0]) for t, c in rec.rows[ENTITY_STAGE_LOG]
    ]
    assert [e[1].split()[0].rstrip(":") for e in entries] == [
        "ALIGN",
        "SWIM",
        "ORIENT",
        "FAULT",
        "HOLD",
    ]
    assert [e[0] for e in entries] == [stamps[0], stamps[10], stamps[30], stamps[40], stamps[42]]
    assert entries[3][1] == "FAULT: stale pose" and entries[3][2] == "ERROR"
    assert {e[2] for e in entries[:3] + entries[4:]} == {"INFO"}


def test_trail_in_the_recording_is_decimated_and_bounded(tmp_path):
    path = tmp_path / "trail.rrd"
    # positions step 3.7e-4 m per sample; keep a point per >= 7e-4 m, at most 8 points
    _, positions, _ = _write(path, SceneConfig(trail_max_points=8, trail_min_step_m=7e-4))
    rec = read_recording(path)
    _, strips = rec.series(ENTITY_TRAIL, "LineStrips3D:strips")
    assert 1 < len(strips) < len(positions)
    assert max(len(s[0]) for s in strips) == 8
    last = np.array(strips[-1][0])
    assert np.all(np.linalg.norm(np.diff(last, axis=0), axis=1) >= 7e-4 * (1 - 1e-6))
    # the trail lags the body by less than one step (the body sphere hides it)
    assert np.linalg.norm(last[-1] - positions[-1]) < 7e-4


def test_truth_appears_only_when_logged_and_timestamps_can_be_epoch(tmp_path):
    path = tmp_path / "truth.rrd"
    stamps, positions, _ = _write(path, SceneConfig(time_kind="timestamp"), truth=True)
    rec = read_recording(path)
    assert rec.timeline_type == "timestamp[ns]"
    assert "Ellipsoids3D:half_sizes" in rec.static[ENTITY_TRUTH_BODY]
    times, translations = rec.series(ENTITY_TRUTH, "Transform3D:translation")
    assert times == stamps
    assert_allclose(
        np.array(translations).reshape(-1, 3), np.array(positions) + 1e-6, rtol=1e-6, atol=1e-9
    )
