"""Kinematics of the three-helix robot: pure functions of (state, rates, dt, params).

Frames and signs
----------------
World frame: right-handed, metres. Body frame: +X is the approach vector (the helix axes are
parallel to it); helix 1 sits at +Z, helix 2 at -Y, helix 3 at +Y (see
``HELIX_OFFSETS_BODY``). Orientation is world-from-body, quaternions
``[x, y, z, w]`` (:mod:`helix_core.rotations`).

With helix rates ``w`` [Hz] the body moves along its own +X axis at ``C1 (w1 + w2 + w3)`` and
turns with the body-frame angular velocity::

    Omega = (C2 (w1 + w2 + w3),  C3 (2 w1 - w2 - w3),  C4 (w2 - w3))      [rad/s]

The signs follow from torque = r x F with each helix's thrust along +X: thrust on helix 1 (+Z)
gives positive pitch, which turns the nose toward -Z; thrust on helix 2 (-Y) gives positive
yaw, which turns the nose toward +Y. Eq 24 of the paper prints ``C4 (w3 - w2)``; that sign is
available as ``PlantParams.printed_yaw_sign`` to reproduce the paper's figures.

Two models
----------
- Rigid (:func:`rigid_step`): a rigid body with constant body twist over the step, integrated
  exactly: orientation by the exponential map on SO(3), position by the closed-form integral of
  the body velocity along the rotating body axes. The result does not depend on the step size.
- Euler (:func:`euler_step`): eqs 21-25 literally. ``Omega`` is taken as the rates of the ZYX
  Euler angles (roll, pitch, yaw) and the position moves along the approach vector of eq 25.
  This equals the rigid body for a straight swim, a pitch at roll 0, and a yaw at roll 0 and
  pitch 0; in general the Euler-angle rates are not the body angular velocity (the rigid body
  would need ``(roll' - yaw' sin(pitch), ...)``). Within a step of constant
  rates the angles are linear in time and the position integral is evaluated in closed form,
  so this model does not depend on the step size either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from helix_core.parameters import ParamSpec, check_fields, field_spec
from helix_core.rotations import quat_exp_floats, quat_multiply_floats

_HALF_SQRT3 = math.sqrt(3.0) / 2.0
#: Row ``i`` is the unit offset ``b_i / a`` of helix ``i`` in the body frame: helix 1 at +Z,
#: helix 2 at -Y, helix 3 at +Y, 120 degrees apart (eqs 3-4 of the paper); they sum to zero.
HELIX_OFFSETS_BODY = np.array(
    [
        [0.0, 0.0, 1.0],
        [0.0, -_HALF_SQRT3, -0.5],
        [0.0, _HALF_SQRT3, -0.5],
    ]
)
HELIX_OFFSETS_BODY.setflags(write=False)

MODELS = ("rigid", "euler")


@dataclass(frozen=True)
class PlantParams:
    """The kinematic model of eqs 21-24 and the actuator limit.

    Attributes
    ----------
    c1 : float
        Forward speed per unit rate sum [mm s^-1 Hz^-1]: ``X_dot = C1 (w1 + w2 + w3)``.
    c2 : float
        Roll rate per unit rate sum [rad s^-1 Hz^-1]: ``C2 (w1 + w2 + w3)``.
    c3 : float
        Pitch rate coefficient [rad s^-1 Hz^-1]: ``C3 (2 w1 - w2 - w3)``.
    c4 : float
        Yaw rate coefficient [rad s^-1 Hz^-1]: ``C4 (w2 - w3)`` (corrected sign; see
        ``printed_yaw_sign``).
    helix_offset_mm : float
        Distance ``a`` of each helix axis from the body X axis [mm] (the paper's length unit).
        The paper gives no value; the default is that of ``helix_sim.rft.PhysicalDesign()``.
        C1..C4 already contain it: the plant does not use it, the error of eq 27 does.
    omega_max_hz : float
        Physical limit of each helix rate [Hz]; commands are clipped to +-omega_max_hz.
    model : str
        ``"rigid"`` integrates orientation on SO(3) from the body angular velocity;
        ``"euler"`` integrates the paper's Euler angles literally (eqs 21-25).
    printed_yaw_sign : bool
        If True, use the yaw rate as printed in eq 24, ``C4 (w3 - w2)``, to reproduce the
        paper's figures; the default False uses ``C4 (w2 - w3)``, which the geometry gives.
    """

    c1: float = 0.0213
    c2: float = 0.0227
    c3: float = 0.0184
    c4: float = 0.0160
    helix_offset_mm: float = 0.5
    omega_max_hz: float = 50.0
    model: str = "rigid"
    printed_yaw_sign: bool = False

    def __post_init__(self) -> None:
        check_fields(self, PLANT_PARAMETERS)

    @cached_property  # read on every step of the plant and the estimator
    def c1_m_per_s_per_hz(self) -> float:
        """C1 in SI [m s^-1 Hz^-1]."""
        return self.c1 * 1.0e-3

    @property
    def helix_offset_m(self) -> float:
        """Helix axis offset ``a`` in SI [m]."""
        return self.helix_offset_mm * 1.0e-3

    @cached_property  # read on every step of the plant and the estimator
    def yaw_sign(self) -> float:
        """+1 for ``C4 (w2 - w3)``, -1 for the printed ``C4 (w3 - w2)``."""
        return -1.0 if self.printed_yaw_sign else 1.0


#: The specs of :class:`PlantParams` (ranges: what a mm-scale three-helix swimmer can be).
PLANT_PARAMETERS: tuple[ParamSpec, ...] = (
    field_spec(
        PlantParams,
        "c1",
        "float",
        "forward speed per unit rate sum (eq 21)",
        "mm/s/Hz",
        low=0.0,
        high=1.0,
        low_exclusive=True,
    ),
    field_spec(
        PlantParams,
        "c2",
        "float",
        "roll rate per unit rate sum (eq 22)",
        "rad/s/Hz",
        low=-1.0,
        high=1.0,
    ),
    field_spec(
        PlantParams,
        "c3",
        "float",
        "pitch rate per unit (2 w1 - w2 - w3) (eq 23)",
        "rad/s/Hz",
        low=0.0,
        high=1.0,
        low_exclusive=True,
    ),
    field_spec(
        PlantParams,
        "c4",
        "float",
        "yaw rate per unit (w2 - w3) (eq 24, sign fixed)",
        "rad/s/Hz",
        low=0.0,
        high=1.0,
        low_exclusive=True,
    ),
    field_spec(
        PlantParams,
        "helix_offset_mm",
        "float",
        "helix axis distance a from body X",
        "mm",
        low=0.0,
        high=10.0,
        low_exclusive=True,
    ),
    field_spec(
        PlantParams,
        "omega_max_hz",
        "float",
        "limit of each helix rate",
        "Hz",
        low=0.0,
        high=1000.0,
        low_exclusive=True,
    ),
    field_spec(
        PlantParams, "model", "str", "rigid (SO(3)) or euler (eqs 21-25 literally)", choices=MODELS
    ),
    field_spec(PlantParams, "printed_yaw_sign", "bool", "use eq 24 as printed: C4 (w3 - w2)"),
)


def body_twist(rates_hz, plant: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame velocity [m/s] and angular velocity [rad/s] of helix rates ``rates_hz`` [Hz].

    Eqs 21-24 with the corrected yaw sign (``plant.printed_yaw_sign`` flips it). The velocity is
    ``(C1 sum(w), 0, 0)``; rates are used as given (no limit applied here).
    """
    w1, w2, w3 = rates_hz
    velocity, omega = body_twist_floats(float(w1), float(w2), float(w3), plant)
    return np.array(velocity), np.array(omega)


def twist_displacement(velocity_body_mps, omega_body_radps, dt_s: float) -> np.ndarray:
    """Body-frame displacement [m] in ``dt_s`` under a constant body twist.

    A body velocity ``v`` held constant in the body frame while the body turns at the constant
    body-frame angular velocity ``omega`` moves the body by ``R0 @ V @ v`` (world frame, ``R0``
    the orientation at the start), with ``V = integral_0^dt exp(t [omega]x) dt``. In closed
    form::

        V v = dt v + (1 - cos(t)) / |w|^2  w x v + (dt - sin(t) / |w|) / |w|^2  w x (w x v)

    with ``t = |w| dt``; the two coefficients use their Taylor series for small ``t``.
    """
    return np.array(
        _twist_displacement(
            tuple(np.asarray(velocity_body_mps, dtype=float).tolist()),
            tuple(np.asarray(omega_body_radps, dtype=float).tolist()),
            dt_s,
        )
    )


def _twist_displacement(velocity, omega, dt_s: float) -> tuple[float, float, float]:
    """:func:`twist_displacement` on float tuples."""
    vx, vy, vz = velocity
    wx, wy, wz = omega
    theta2 = (wx * wx + wy * wy + wz * wz) * dt_s * dt_s
    if theta2 < 1e-4:
        first = dt_s * dt_s * (0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0)
        second = dt_s**3 * (1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0)
    else:
        theta = math.sqrt(theta2)
        first = dt_s * dt_s * (1.0 - math.cos(theta)) / theta2
        second = dt_s**3 * (theta - math.sin(theta)) / (theta2 * theta)
    cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
    ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    return (
        dt_s * vx + first * cx + second * ccx,
        dt_s * vy + first * cy + second * ccy,
        dt_s * vz + first * cz + second * ccz,
    )


def rigid_step(
    position_m, orientation_xyzw, velocity_body_mps, omega_body_radps, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact rigid-body step under a body twist held constant for ``dt_s``.

    Parameters
    ----------
    position_m : array_like, shape (3,)
        World position [m].
    orientation_xyzw : array_like, shape (4,)
        Unit quaternion, world-from-body.
    velocity_body_mps, omega_body_radps : array_like, shape (3,)
        Body-frame velocity [m/s] and angular velocity [rad/s].
    dt_s : float
        Step [s].

    Returns
    -------
    position_m, orientation_xyzw : np.ndarray
        The pose after ``dt_s``: ``q * exp(omega dt)`` (renormalised) and the position moved by
        :func:`twist_displacement` turned into the world frame.
    """
    position, orientation = rigid_step_floats(
        tuple(np.asarray(position_m, dtype=float).tolist()),
        tuple(np.asarray(orientation_xyzw, dtype=float).tolist()),
        tuple(np.asarray(velocity_body_mps, dtype=float).tolist()),
        tuple(np.asarray(omega_body_radps, dtype=float).tolist()),
        dt_s,
    )
    return np.array(position), np.array(orientation)


def rigid_step_floats(
    position_m: tuple,
    orientation_xyzw: tuple,
    velocity_body_mps: tuple,
    omega_body_radps: tuple,
    dt_s: float,
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """:func:`rigid_step` on float tuples: the one exact kinematics, for the per-step paths
    (the plant, the headless runner, the controller's estimator) where array calls cost more
    than the arithmetic."""
    x, y, z, w = orientation_xyzw
    dx, dy, dz = _twist_displacement(velocity_body_mps, omega_body_radps, dt_s)
    # World displacement R(q) d: d + w t + u x t with u = (x, y, z) and t = 2 u x d.
    tx, ty, tz = 2.0 * (y * dz - z * dy), 2.0 * (z * dx - x * dz), 2.0 * (x * dy - y * dx)
    px, py, pz = position_m
    position = (
        px + dx + w * tx + y * tz - z * ty,
        py + dy + w * ty + z * tx - x * tz,
        pz + dz + w * tz + x * ty - y * tx,
    )
    ox, oy, oz = omega_body_radps
    qx, qy, qz, qw = quat_multiply_floats(
        orientation_xyzw, quat_exp_floats(ox * dt_s, oy * dt_s, oz * dt_s)
    )
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return position, (qx / norm, qy / norm, qz / norm, qw / norm)


def body_twist_floats(
    w1: float, w2: float, w3: float, plant: PlantParams
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """:func:`body_twist` of the rates ``w1, w2, w3`` [Hz] as float tuples."""
    rate_sum = w1 + w2 + w3
    return (plant.c1_m_per_s_per_hz * rate_sum, 0.0, 0.0), (
        plant.c2 * rate_sum,
        plant.c3 * (2.0 * w1 - w2 - w3),
        plant.yaw_sign * plant.c4 * (w2 - w3),
    )


def approach_vector(pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Eq 25: ``[cos(pitch) cos(yaw), cos(pitch) sin(yaw), -sin(pitch)]`` (world frame)."""
    return np.array(
        [
            math.cos(pitch_rad) * math.cos(yaw_rad),
            math.cos(pitch_rad) * math.sin(yaw_rad),
            -math.sin(pitch_rad),
        ]
    )


def _mean_cos_sin(phase0: float, rate: float, dt_s: float) -> tuple[float, float]:
    """Means of ``cos`` and ``sin`` of ``phase0 + rate t`` over ``t`` in [0, dt]."""
    half = 0.5 * rate * dt_s
    sinc = math.sin(half) / half if abs(half) > 1e-8 else 1.0 - half * half / 6.0
    return math.cos(phase0 + half) * sinc, math.sin(phase0 + half) * sinc


def euler_step(
    position_m, euler_rpy_rad, speed_mps: float, euler_rates_radps, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Step of the paper's literal model (eqs 21-25) with rates held constant for ``dt_s``.

    Parameters
    ----------
    position_m : array_like, shape (3,)
        World position [m].
    euler_rpy_rad : array_like, shape (3,)
        ZYX Euler angles ``(roll, pitch, yaw)`` = the paper's ``(Omega_x, Omega_y, Omega_z)``
        [rad], ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
    speed_mps : float
        ``X_dot`` [m/s], along the approach vector of eq 25.
    euler_rates_radps : array_like, shape (3,)
        Rates of ``(roll, pitch, yaw)`` [rad/s]; eqs 22-24 give them from the helix rates
        (:func:`body_twist`'s angular velocity).
    dt_s : float
        Step [s].

    Returns
    -------
    position_m, euler_rpy_rad : np.ndarray
        After ``dt_s``; the angles are not wrapped.
    """
    angles = np.asarray(euler_rpy_rad, dtype=float)
    rates = np.asarray(euler_rates_radps, dtype=float)
    _, pitch, yaw = angles
    _, pitch_rate, yaw_rate = rates
    # cos(p) cos(y) and cos(p) sin(y) as half sums over the phases p - y and p + y.
    cos_diff, sin_diff = _mean_cos_sin(pitch - yaw, pitch_rate - yaw_rate, dt_s)
    cos_sum, sin_sum = _mean_cos_sin(pitch + yaw, pitch_rate + yaw_rate, dt_s)
    _, sin_pitch = _mean_cos_sin(pitch, pitch_rate, dt_s)
    mean_approach = np.array([0.5 * (cos_diff + cos_sum), 0.5 * (sin_sum - sin_diff), -sin_pitch])
    position = np.asarray(position_m, dtype=float) + speed_mps * dt_s * mean_approach
    return position, angles + rates * dt_s
