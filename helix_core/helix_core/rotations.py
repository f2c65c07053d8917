"""Rotation helpers shared by the plant and the controller (ROS-free, numpy).

Conventions
-----------
- Quaternions are ``[x, y, z, w]`` (ROS / geometry_msgs order), Hamilton product, and rotate
  body-frame vectors into the world frame: ``v_world = R(q) @ v_body``.
- Rotation matrices are world-from-body: column ``k`` is body axis ``k`` in world
  coordinates, so ``R[:, 0]`` is the approach vector (body +X).
- Rotation vectors are axis * angle [rad].

Conversions off the per-pose path use ``scipy.spatial.transform.Rotation``; the functions the
controller and the plant call on every step (``quat_to_axes``, ``quat_x_axis_floats``,
``quat_multiply``, ``quat_from_rotvec``, ``quat_rotate``) are plain floats, where array calls
cost more than the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

IDENTITY_XYZW = np.array([0.0, 0.0, 0.0, 1.0])


def quat_normalize(q_xyzw) -> np.ndarray:
    """Return ``q / |q|``; raises ``ValueError`` for a zero or non-finite quaternion."""
    q = np.asarray(q_xyzw, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise ValueError(f"quaternion must be 4 finite numbers, got {q_xyzw!r}")
    norm = np.linalg.norm(q)
    if norm < 1e-12:
        raise ValueError("quaternion has zero norm")
    return q / norm


def quat_multiply_floats(a: tuple, b: tuple) -> tuple[float, float, float, float]:
    """Hamilton product ``a * b`` of ``[x, y, z, w]`` float tuples (apply ``b`` first)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_exp_floats(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """The quaternion of the rotation vector ``(rx, ry, rz)`` [rad] (exponential map), with
    the Taylor series of ``sin(half) / angle`` near zero so tiny rotations stay exact."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    half = 0.5 * angle
    scale = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    return rx * scale, ry * scale, rz * scale, math.cos(half)


def quat_multiply(a_xyzw, b_xyzw) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``), as an array."""
    return np.array(quat_multiply_floats(tuple(map(float, a_xyzw)), tuple(map(float, b_xyzw))))


def quat_from_rotvec(rotvec) -> np.ndarray:
    """Exponential map: the quaternion of a rotation by ``|rotvec|`` rad about ``rotvec``."""
    rx, ry, rz = map(float, rotvec)
    return np.array(quat_exp_floats(rx, ry, rz))


def quat_to_axes(q_xyzw) -> tuple[tuple[float, float, float], ...]:
    """The body axes X, Y, Z of a unit quaternion ``[x, y, z, w]`` in world coordinates (the
    columns of :func:`quat_to_matrix`), as float tuples: plain floats for the controller's
    per-pose path, where array calls cost more than the arithmetic."""
    x, y, z, w = map(float, q_xyzw)
    return (
        quat_x_axis_floats((x, y, z, w)),
        (2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)),
        (2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)),
    )


def quat_x_axis_floats(q_xyzw: tuple) -> tuple[float, float, float]:
    """Body +X (the approach vector) of a unit quaternion float tuple ``(x, y, z, w)`` in
    world coordinates: the first column of :func:`quat_to_axes`, for the per-pose paths that
    need no other axis."""
    x, y, z, w = q_xyzw
    return (1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w))


def quat_to_matrix(q_xyzw) -> np.ndarray:
    """World-from-body rotation matrix of a unit quaternion ``[x, y, z, w]``."""
    return np.array(quat_to_axes(q_xyzw)).T


def matrix_to_quat(rotation) -> np.ndarray:
    """Unit quaternion ``[x, y, z, w]`` (w >= 0) of a rotation matrix."""
    q = Rotation.from_matrix(np.asarray(rotation, dtype=float)).as_quat()
    return -q if q[3] < 0 else q


def euler_zyx_to_matrix(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)``: the paper's (Omega_x, Omega_y, Omega_z) convention.

    Built from the three elementary rotations (not through a quaternion), so that at pitch =
    +-pi/2 the matrix has its exact gimbal-lock entries.
    """
    cr, sr = np.cos(roll_rad), np.sin(roll_rad)
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def quat_from_euler_zyx_floats(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> tuple[float, float, float, float]:
    """The unit quaternion ``[x, y, z, w]`` (w >= 0, as :func:`matrix_to_quat`) of ``Rz(yaw)
    Ry(pitch) Rx(roll)``, in plain floats (the Euler-model plant converts every step)."""
    cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    q = (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )
    return q if q[3] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def matrix_from_x_axis(x_axis) -> np.ndarray:
    """A world-from-body rotation whose body +X is the (normalised) ``x_axis``.

    The roll about X is fixed by keeping body +Y in the world X-Y plane where possible
    (body +Z then points "up" as far as it can). Raises ``ValueError`` for a zero vector.
    """
    x = np.asarray(x_axis, dtype=float)
    norm = np.linalg.norm(x)
    if x.shape != (3,) or not np.all(np.isfinite(x)) or norm < 1e-12:
        raise ValueError(f"x_axis must be a finite non-zero 3-vector, got {x_axis!r}")
    x = x / norm
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def matrix_to_euler_zyx(rotation) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] with ``R = Rz(yaw) Ry(pitch) Rx(roll)``; inverse of
    :func:`euler_zyx_to_matrix`.

    Pitch is in [-pi/2, pi/2], roll and yaw in (-pi, pi]. At pitch = +-pi/2 (gimbal lock) only
    yaw - roll (or yaw + roll) is defined; roll is then set to 0.
    """
    m = np.asarray(rotation, dtype=float)
    pitch = float(np.arcsin(np.clip(-m[2, 0], -1.0, 1.0)))
    if abs(m[2, 0]) < 1.0 - 1e-12:
        return float(np.arctan2(m[2, 1], m[2, 2])), pitch, float(np.arctan2(m[1, 0], m[0, 0]))
    return 0.0, pitch, float(np.arctan2(-m[0, 1], m[1, 1]))


def quat_rotate(q_xyzw, vector) -> np.ndarray:
    """``R(q) @ vector`` for a unit quaternion ``[x, y, z, w]``, without forming ``R``."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float).tolist()
    vx, vy, vz = np.asarray(vector, dtype=float).tolist()
    # v + w t + u x t with u = (x, y, z) and t = 2 u x v.
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.array(
        [
            vx + w * tx + y * tz - z * ty,
            vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx,
        ]
    )
