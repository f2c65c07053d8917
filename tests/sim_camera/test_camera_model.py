"""The camera stand-in's ROS-free model: rate, latency bounds, ordering, drops, outages, noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_core.rotations import quat_to_matrix
from helix_sim.camera_model import CameraModel, CameraParams
from helix_sim.params import SensorParams

TRUTH_DT_S = 0.002  # the true pose arrives at 500 Hz
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def run(
    params: CameraParams, duration_s: float, position=(1e-3, -2e-3, 3e-3), orientation=IDENTITY
):
    """Offer a fixed true pose every TRUTH_DT_S; return (taken stamps, released frames with
    the time each was collected)."""
    model = CameraModel(params)
    taken, released = [], []
    for k in range(int(round(duration_s / TRUTH_DT_S))):
        t = k * TRUTH_DT_S
        frame = model.offer(t, position, orientation)
        if frame is not None:
            taken.append(frame.stamp_s)
        released.extend((t, f) for f in model.pop_due(t))
    return model, taken, released


def test_frame_rate_latency_bounds_and_order():
    params = CameraParams(frame_drop_probability=0.0, seed=3)
    model, taken, released = run(params, 20.0)
    stamps = np.array([f.stamp_s for _, f in released])
    latencies = np.array([f.latency_s for _, f in released])
    collected = np.array([t for t, _ in released])
    assert len(stamps) == pytest.approx(20.0 * 30.0, abs=2)
    assert np.all(np.diff(stamps) > 0), "released stamps increase"
    assert np.all(np.diff([f.release_s for _, f in released]) >= 0), "first in, first out"
    # Frames are period-spaced up to the input period (a frame is the first pose at or after
    # its frame time).
    assert_allclose(np.mean(np.diff(stamps)), 1.0 / 30.0, rtol=0.01)
    assert np.max(np.abs(np.diff(stamps) - 1.0 / 30.0)) <= TRUTH_DT_S + 1e-9
    assert latencies.min() >= 0.020 - 1e-12 and latencies.max() <= 0.050 + 1e-12
    # Uniform in [20, 50] ms: mean 35 ms, spread over the whole interval.
    assert_allclose(latencies.mean(), 0.035, atol=0.002)
    assert latencies.min() < 0.022 and latencies.max() > 0.048
    # Never collected before its release, and at most one input period after it.
    assert np.all(collected >= stamps + latencies - 1e-12)
    assert np.all(collected - (stamps + latencies) <= TRUTH_DT_S + 1e-12)
    assert model.counts.taken == model.counts.released + model.in_flight


def test_fifo_when_latency_spread_exceeds_the_frame_period():
    # 200 Hz with 20-50 ms: later frames would overtake earlier ones; the pipeline keeps order.
    params = CameraParams(pose_rate_hz=200.0, frame_drop_probability=0.0, seed=1)
    _, _, released = run(params, 2.0)
    assert np.all(np.diff([f.stamp_s for _, f in released]) > 0)
    assert np.all(np.diff([f.release_s for _, f in released]) >= 0)
    assert min(f.latency_s for _, f in released) >= 0.020 - 1e-12


@pytest.mark.parametrize("probability", [0.0, 0.05, 0.3])
def test_drop_rate(probability):
    params = CameraParams(frame_drop_probability=probability, seed=7)
    model, taken, released = run(params, 60.0)
    counts = model.counts
    assert counts.taken == len(taken) + counts.dropped
    rate = counts.dropped / counts.taken
    sigma = math.sqrt(probability * (1 - probability) / counts.taken)
    assert abs(rate - probability) <= 4 * sigma + 1e-12
    if probability == 0.0:
        assert counts.dropped == 0


def test_outage_loses_every_frame_in_its_window_and_only_those():
    params = CameraParams(frame_drop_probability=0.0, outage_start_s=2.0, outage_duration_s=1.5)
    model, _, released = run(params, 5.0)
    stamps = np.array([f.stamp_s for _, f in released])
    assert not np.any((stamps >= 2.0) & (stamps < 3.5))
    assert np.any((stamps > 1.9) & (stamps < 2.0)) and np.any((stamps >= 3.5) & (stamps < 3.6))
    assert model.counts.outage == pytest.approx(1.5 * 30, abs=1)


def test_outage_set_while_running_and_unbounded():
    """An outage of the largest duration the range allows (1e9 s) lasts for good."""
    model = CameraModel(CameraParams(frame_drop_probability=0.0))
    delivered = []
    for k in range(1500):
        t = k * TRUTH_DT_S
        if k == 500:
            model.set_params(model.params.replace(outage_start_s=t, outage_duration_s=1e9))
        model.offer(t, (0, 0, 0), IDENTITY)
        delivered.extend(f.stamp_s for f in model.pop_due(t))
    # Frames taken before the outage still arrive; none stamped after its start.
    assert max(delivered) < 1.0 and max(delivered) > 0.9


def test_an_outage_set_late_loses_its_frames_in_flight_and_none_can_start_before_a_delivery():
    """The frames of a newly set window that are still in flight are lost with it; a window
    that would begin at or before a frame already delivered is refused (that frame is out)."""
    model = CameraModel(
        CameraParams(frame_drop_probability=0.0, latency_s=0.045, latency_jitter_s=0.005)
    )
    delivered = []
    for k in range(500):
        t = k * TRUTH_DT_S
        model.offer(t, (0, 0, 0), IDENTITY)
        delivered.extend(f.stamp_s for f in model.pop_due(t))
    assert model.in_flight >= 1, "at 30 Hz with 40-50 ms of latency a frame is in flight"
    newest = delivered[-1]
    with pytest.raises(
        ValueError, match=r"would begin at or before the newest frame already delivered"
    ):
        model.set_params(model.params.replace(outage_start_s=newest, outage_duration_s=1.0))
    assert model.params.outage_duration_s == 0.0, "a refused change changes nothing"
    start = newest + 1e-6  # after the newest delivery, before the frames in flight
    in_window = model.in_flight
    model.set_params(model.params.replace(outage_start_s=start, outage_duration_s=1.0))
    assert model.in_flight == 0 and model.counts.outage == in_window

    def run_until(t_end_s):
        for k in range(round(model.next_capture_s / TRUTH_DT_S), round(t_end_s / TRUTH_DT_S)):
            t = k * TRUTH_DT_S
            model.offer(t, (0, 0, 0), IDENTITY)
            delivered.extend(f.stamp_s for f in model.pop_due(t))

    run_until(start + 0.5)
    # Lengthening the window that has begun: accepted.
    model.set_params(model.params.replace(outage_duration_s=2.0))
    assert model.params.outage_duration_s == 2.0
    run_until(start + 3.0)
    stamps = np.array(delivered)
    assert not np.any((stamps >= start) & (stamps < start + 2.0))
    assert np.any(stamps >= start + 2.0), "frames come back after the window"
    # Two steps as in docs/localizer.md, a start whose time has passed, then a length: the
    # second step is refused, since frames after that start are out.
    model.set_params(model.params.replace(outage_duration_s=0.0, outage_start_s=start + 2.5))
    with pytest.raises(ValueError, match="choose a later outage_start_s"):
        model.set_params(model.params.replace(outage_duration_s=1.5))


def test_noise_statistics():
    params = CameraParams(
        position_noise_m=2e-6, angle_noise_rad=0.002, frame_drop_probability=0.0, seed=11
    )
    true_position = np.array([1e-3, -2e-3, 3e-3])
    true_q = np.array([0.2, -0.1, 0.3, 0.9]) / np.linalg.norm([0.2, -0.1, 0.3, 0.9])
    _, _, released = run(params, 60.0, true_position, true_q)
    positions = np.array([f.position_m for _, f in released])
    errors = positions - true_position
    assert_allclose(errors.mean(axis=0), 0.0, atol=4 * 2e-6 / math.sqrt(len(errors)))
    assert_allclose(errors.std(axis=0), 2e-6, rtol=0.1)
    # Body-frame rotation error: R_true^T R_measured = exp([n]x), n ~ N(0, 0.002^2 I).
    true_r = quat_to_matrix(true_q)
    rotvecs = []
    for _, frame in released:
        q = frame.orientation_xyzw
        assert_allclose(np.linalg.norm(q), 1.0, atol=1e-12)
        delta = true_r.T @ quat_to_matrix(q)
        rotvecs.append(
            0.5
            * np.array(
                [delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0], delta[1, 0] - delta[0, 1]]
            )
        )  # ~ n for small angles
    rotvecs = np.array(rotvecs)
    assert_allclose(rotvecs.mean(axis=0), 0.0, atol=4 * 0.002 / math.sqrt(len(rotvecs)))
    assert_allclose(rotvecs.std(axis=0), 0.002, rtol=0.1)


def test_noise_free_camera_reports_the_truth():
    params = CameraParams(position_noise_m=0.0, angle_noise_rad=0.0, frame_drop_probability=0.0)
    q = np.array([0.0, 0.0, math.sin(0.3), math.cos(0.3)])
    _, _, released = run(params, 1.0, (1.0, 2.0, 3.0), q)
    for _, frame in released:
        assert_allclose(frame.position_m, (1.0, 2.0, 3.0))
        assert_allclose(frame.orientation_xyzw, q)


def test_same_seed_same_frames_and_drops_do_not_change_surviving_noise():
    a = run(CameraParams(seed=5, frame_drop_probability=0.0), 3.0)[2]
    b = run(CameraParams(seed=5, frame_drop_probability=0.0), 3.0)[2]
    c = run(CameraParams(seed=5, frame_drop_probability=0.3), 3.0)[2]
    d = run(CameraParams(seed=6, frame_drop_probability=0.0), 3.0)[2]
    assert [f.stamp_s for _, f in a] == [f.stamp_s for _, f in b]
    assert all(np.array_equal(fa.position_m, fb.position_m) for (_, fa), (_, fb) in zip(a, b))
    by_stamp = {f.stamp_s: f for _, f in a}
    assert len(c) < len(a)
    for _, frame in c:
        assert np.array_equal(frame.position_m, by_stamp[frame.stamp_s].position_m)
        assert frame.release_s == by_stamp[frame.stamp_s].release_s  # 30 Hz: no FIFO wait
    assert not np.array_equal(a[0][1].position_m, d[0][1].position_m)


def test_stale_and_repeated_inputs_are_ignored_and_gaps_restart_the_schedule():
    model = CameraModel(
        CameraParams(frame_drop_probability=0.0, latency_s=0.0, latency_jitter_s=0.0)
    )
    assert model.offer(1.0, (0, 0, 0), IDENTITY) is not None
    assert model.offer(1.0, (0, 0, 0), IDENTITY) is None  # repeated stamp
    assert model.offer(0.5, (0, 0, 0), IDENTITY) is None  # older stamp
    assert model.offer(1.01, (0, 0, 0), IDENTITY) is None  # before the next frame time
    assert model.offer(1.034, (0, 0, 0), IDENTITY) is not None
    frame = model.offer(5.0, (0, 0, 0), IDENTITY)  # after a gap: taken at once
    assert frame is not None and frame.stamp_s == 5.0
    assert model.offer(5.02, (0, 0, 0), IDENTITY) is None
    assert [f.stamp_s for f in model.pop_due(5.0)] == [1.0, 1.034, 5.0]


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"pose_rate_hz": 0.0}, "pose_rate_hz"),
        ({"pose_rate_hz": math.inf}, "pose_rate_hz"),
        ({"position_noise_m": -1e-6}, "position_noise_m"),
        ({"angle_noise_rad": math.nan}, "angle_noise_rad"),
        ({"latency_jitter_s": 0.04}, "latency_jitter_s"),
        ({"latency_s": -0.01}, "latency_s"),
        ({"frame_drop_probability": 1.0}, "frame_drop_probability"),
        ({"frame_drop_probability": -0.1}, "frame_drop_probability"),
        ({"outage_start_s": math.inf}, "outage_start_s"),
        ({"outage_duration_s": -1.0}, "outage_duration_s"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"pose_rate_hz": True}, "pose_rate_hz"),
    ],
)
def test_params_are_validated(changes, match):
    with pytest.raises(ValueError, match=match):
        CameraParams(**changes)


def test_bad_input_poses_raise():
    model = CameraModel()
    with pytest.raises(ValueError, match="position_m"):
        model.offer(0.0, (0.0, math.nan, 0.0), IDENTITY)
    with pytest.raises(ValueError):
        model.offer(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="stamp_s"):
        model.offer(math.nan, (0.0, 0.0, 0.0), IDENTITY)


def test_the_flat_namespace_sensor_is_the_same_model():
    """A CameraParams (the stand-in's parameters) is a SensorParams (the simulator's and
    experiment's) with a seed: the same values and seed give the same frames."""
    camera = CameraParams(seed=4)
    sensor = SensorParams(
        pose_rate_hz=30.0,
        latency_s=0.035,
        latency_jitter_s=0.015,
        frame_drop_probability=0.05,
        position_noise_m=2e-6,
        angle_noise_rad=0.002,
    )
    a, b = CameraModel(camera), CameraModel(sensor, seed=4)
    for k in range(3000):
        t = k * TRUTH_DT_S
        a.offer(t, (1e-3, 0.0, 0.0), IDENTITY)
        b.offer(t, (1e-3, 0.0, 0.0), IDENTITY)
        for fa, fb in zip(a.pop_due(t), b.pop_due(t), strict=True):
            assert fa.stamp_s == fb.stamp_s
            assert abs(fa.release_s - fb.release_s) < 1e-12
            np.testing.assert_array_equal(fa.position_m, fb.position_m)


def test_captures_fall_exactly_on_the_grid_when_offered_at_next_capture():
    """The event-driven runner offers the truth at next_capture_s: frames on k / rate."""
    model = CameraModel(SensorParams(pose_rate_hz=30.0, latency_s=0.05, latency_jitter_s=0.01))
    t = 0.0
    stamps = []
    for _ in range(200):
        frame = model.offer(t, (0.0, 0.0, 0.0), IDENTITY)
        if frame is not None:
            stamps.append(frame.stamp_s)
            assert 0.04 - 1e-12 <= frame.latency_s <= 0.06 + 1e-12
        t = model.next_capture_s
    assert_allclose(stamps, np.arange(len(stamps)) / 30.0, atol=1e-12)


def test_a_rate_change_keeps_the_next_capture_and_uses_the_new_period():
    model = CameraModel(SensorParams(pose_rate_hz=100.0))
    model.offer(0.0, (0.0, 0.0, 0.0), IDENTITY)
    assert model.next_capture_s == pytest.approx(0.01)
    model.set_params(SensorParams(pose_rate_hz=10.0))
    assert model.next_capture_s == pytest.approx(0.01)
    model.offer(0.01, (0.0, 0.0, 0.0), IDENTITY)
    assert model.next_capture_s == pytest.approx(0.11)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"latency_s": 0.01, "latency_jitter_s": 0.02}, "latency_jitter_s"),
        ({"pose_rate_hz": 2e4}, "pose_rate_hz"),
        ({"latency_s": 11.0}, "latency_s"),
        ({"frame_drop_probability": 1.0}, "frame_drop_probability"),
    ],
)
def test_sensor_params_are_validated(changes, match):
    with pytest.raises(ValueError, match=match):
        SensorParams(**changes)


def test_block_draws_are_the_numbers_of_one_draw_per_frame():
    """The model draws its random numbers in blocks; across block boundaries every frame's
    latency, drop and noise are those of one numpy call per frame on the same streams."""
    sensor = SensorParams(
        pose_rate_hz=100.0,
        latency_s=0.02,
        latency_jitter_s=0.01,
        frame_drop_probability=0.3,
        position_noise_m=1e-6,
        angle_noise_rad=0.0,
    )
    model = CameraModel(sensor, seed=7)
    noise_rng, latency_rng, drop_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(7).spawn(3)
    )
    position = (1e-3, -2e-3, 3e-3)
    last_release = -math.inf
    for k in range(700):  # more than two blocks of 256 frames
        t = k * 0.01
        frame = model.offer(t, position, IDENTITY)
        noise = noise_rng.standard_normal(6)
        latency = latency_rng.uniform(0.01, 0.03)
        dropped = drop_rng.random() < 0.3
        assert (frame is None) == dropped, k
        if frame is not None:
            last_release = max(t + latency, last_release)  # first in, first out
            assert frame.release_s == pytest.approx(last_release, abs=1e-15), k
            assert_allclose(frame.position_m, np.array(position) + 1e-6 * noise[:3], rtol=0, atol=0)
        model.pop_due(t)
