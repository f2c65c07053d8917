"""The rotation helpers helix_sim appended to helix_core.rotations."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_core.rotations import (
    euler_zyx_to_matrix,
    matrix_to_euler_zyx,
    quat_from_rotvec,
    quat_rotate,
    quat_to_matrix,
)


@pytest.mark.parametrize("rotvec", [[0.0, 0.0, 0.0], [0.3, -1.2, 2.0], [3.0, 0.1, -0.2]])
@pytest.mark.parametrize("vector", [[1.0, 0.0, 0.0], [0.2, -3.0, 0.7]])
def test_quat_rotate_matches_the_matrix(rotvec, vector):
    q = quat_from_rotvec(rotvec)
    assert_allclose(quat_rotate(q, vector), quat_to_matrix(q) @ vector, atol=1e-15)


@pytest.mark.parametrize(
    "roll, pitch, yaw",
    [
        (0.3, -1.2, 2.9),
        (-2.5, 0.4, -3.0),
        (3.1, 1.5, 0.0),
        (0.0, 0.0, 0.0),
    ],
)
def test_matrix_to_euler_zyx_inverts_euler_zyx_to_matrix(roll, pitch, yaw):
    assert_allclose(
        matrix_to_euler_zyx(euler_zyx_to_matrix(roll, pitch, yaw)), [roll, pitch, yaw], atol=1e-12
    )


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_matrix_to_euler_zyx_at_gimbal_lock_keeps_the_rotation(pitch):
    rotation = euler_zyx_to_matrix(0.4, pitch, -1.1)
    roll_out, pitch_out, yaw_out = matrix_to_euler_zyx(rotation)
    assert roll_out == 0.0 and pitch_out == pytest.approx(pitch)
    assert_allclose(euler_zyx_to_matrix(roll_out, pitch_out, yaw_out), rotation, atol=1e-12)


@pytest.mark.parametrize(
    "roll, pitch, yaw", [(0.3, -1.2, 2.9), (-2.5, 0.4, -3.0), (3.1, 1.5, 0.0), (0.0, 0.0, 0.0)]
)
def test_quat_from_euler_zyx_floats_is_the_matrix_quaternion(roll, pitch, yaw):
    from helix_core.rotations import matrix_to_quat, quat_from_euler_zyx_floats

    assert_allclose(
        quat_from_euler_zyx_floats(roll, pitch, yaw),
        matrix_to_quat(euler_zyx_to_matrix(roll, pitch, yaw)),
        atol=1e-15,
    )
