"""Error geometry (eq 27): offsets, zero sum, the paper's p_i, 0/90/180 degree behaviour."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_control.geometry import (
    error_magnitude,
    heading_error_from_errors_rad,
    heading_error_rad,
    helix_errors,
)
from helix_core.kinematics import HELIX_OFFSETS_BODY
from helix_core.rotations import euler_zyx_to_matrix, matrix_from_x_axis

RNG = np.random.default_rng(7)
EULERS = [tuple(RNG.uniform(-math.pi, math.pi, 3) * (1.0, 0.45, 1.0)) for _ in range(12)]


def _paper_p(roll, pitch, yaw):
    """p_1..p_3 written out from eq 27's columns (R = Rz Ry Rx applied to b_i / a)."""
    sx, cx, sy, cy, sz, cz = (
        math.sin(roll),
        math.cos(roll),
        math.sin(pitch),
        math.cos(pitch),
        math.sin(yaw),
        math.cos(yaw),
    )
    p1 = np.array([sx * sz + cx * cz * sy, cx * sz * sy - cz * sx, cx * cy])
    col_y = np.array([cz * sy * sx - sz * cx, sz * sy * sx + cz * cx, cy * sx])
    h = math.sqrt(3.0) / 2.0
    return p1, -h * col_y - 0.5 * p1, h * col_y - 0.5 * p1


def test_offsets_are_unit_120_degrees_apart_and_sum_to_zero():
    assert_allclose(np.linalg.norm(HELIX_OFFSETS_BODY, axis=1), 1.0)
    assert_allclose(HELIX_OFFSETS_BODY.sum(axis=0), 0.0, atol=1e-15)
    assert_allclose(
        HELIX_OFFSETS_BODY @ HELIX_OFFSETS_BODY.T,
        [[1, -0.5, -0.5], [-0.5, 1, -0.5], [-0.5, -0.5, 1]],
        atol=1e-15,
    )
    assert_allclose(HELIX_OFFSETS_BODY[:, 0], 0.0)


@pytest.mark.parametrize("euler", EULERS)
def test_matches_eq27_written_with_the_papers_p_i(euler):
    rotation = euler_zyx_to_matrix(*euler)
    x = rotation[:, 0]
    target = RNG.standard_normal(3)
    target -= min(0.0, float(target @ x)) * 1.5 * x  # keep within 90 degrees
    target /= np.linalg.norm(target)
    assert target @ x >= 0.0
    ps = _paper_p(*euler)
    expected = [p @ np.cross(np.cross(target, x), x) for p in ps]
    assert_allclose(helix_errors(rotation, target), expected, atol=1e-12)


@pytest.mark.parametrize("euler", EULERS)
def test_errors_sum_to_zero_and_magnitude_is_sine(euler):
    rotation = euler_zyx_to_matrix(*euler)
    target = RNG.standard_normal(3) * 3.0
    errors = helix_errors(rotation, target)
    assert errors.sum() == pytest.approx(0.0, abs=1e-12)
    angle = heading_error_rad(rotation, target)
    expected = math.sin(angle) if angle <= math.pi / 2 else 1.0
    assert error_magnitude(errors) == pytest.approx(expected, abs=1e-12)
    assert heading_error_from_errors_rad(errors) == pytest.approx(min(angle, math.pi / 2), abs=1e-6)


def test_zero_at_zero_degrees():
    rotation = matrix_from_x_axis([0.3, -0.2, 0.9])
    assert_allclose(helix_errors(rotation, rotation[:, 0] * 4.0), 0.0, atol=1e-15)
    assert heading_error_rad(rotation, rotation[:, 0]) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("roll", [0.0, 0.7, -2.5])
def test_at_180_degrees_picks_a_pitch_toward_body_z(roll):
    rotation = euler_zyx_to_matrix(roll, 0.3, -1.2)
    errors = helix_errors(rotation, -rotation[:, 0])
    # Turn toward body +Z: helix 1 (at +Z) runs backward and the other two forward, so
    # the nose pitches up (negative body pitch rate), a pure pitch.
    assert_allclose(errors, [-1.0, 0.5, 0.5], atol=1e-12)
    assert heading_error_rad(rotation, -rotation[:, 0]) == pytest.approx(math.pi)


def test_beyond_90_degrees_keeps_direction_with_unit_length_and_is_continuous():
    rotation = np.eye(3)
    just_below = helix_errors(rotation, [math.cos(1.5707), 0.3, math.sin(1.5707)])
    just_above = helix_errors(rotation, [math.cos(1.5709), 0.3, math.sin(1.5709)])
    assert_allclose(just_below, just_above, atol=2e-3)
    far = helix_errors(rotation, [-0.99, 0.0, math.sqrt(1 - 0.99**2)])
    assert error_magnitude(far) == pytest.approx(1.0)
    assert_allclose(far, [-1.0, 0.5, 0.5], atol=1e-12)  # target toward +Z: nose up


def test_sign_turns_the_nose_toward_the_target():
    # Body pitch rate C3 (2 w1 - w2 - w3) and yaw rate C4 (w2 - w3) with w = E must rotate
    # body +X toward the target (positive pitch moves the nose to -Z, positive yaw to +Y).
    for target in ([1.0, 0.2, 0.0], [1.0, 0.0, 0.2], [1.0, -0.3, -0.1]):
        w = helix_errors(np.eye(3), target)
        omega = np.array([0.0, 2 * w[0] - w[1] - w[2], w[1] - w[2]])
        nose_velocity = np.cross(omega, [1.0, 0.0, 0.0])
        assert nose_velocity @ np.asarray(target) > 0.0


@pytest.mark.parametrize(
    "bad, match",
    [
        (([0.0, 0.0, 0.0]), "non-zero"),
        (([1.0, math.nan, 0.0]), "finite"),
        (([1.0, 0.0]), "3-vector"),
    ],
)
def test_bad_target_raises(bad, match):
    with pytest.raises(ValueError, match=match):
        helix_errors(np.eye(3), bad)
    with pytest.raises(ValueError, match=match):
        heading_error_rad(np.eye(3), bad)


def test_bad_rotation_raises():
    with pytest.raises(ValueError, match="3x3"):
        helix_errors(np.eye(2), [1.0, 0.0, 0.0])
