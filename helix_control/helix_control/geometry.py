"""Error geometry of the three-helix swimmer (eq 27 of the paper), ROS-free.

Frames and conventions
----------------------
- ``rotation`` is the world-from-body rotation matrix (see :mod:`helix_core.rotations`):
  ``R[:, 0]`` is the approach vector X (body +X) in world coordinates.
- Helix ``i`` sits at body offset ``b_i = a * HELIX_OFFSETS_BODY[i]``; its world offset is
  ``p_i = R b_i / a``, so the current roll is included.
- ``target_direction`` is any non-zero world vector (goal direction or desired approach); it
  is normalised here.

Errors
------
Eq 27 reads ``E_i = p_i . ((X_d x X) x X) / a``. Since ``(X_d x X) x X = X (X_d . X) - X_d``
and ``p_i`` is perpendicular to ``X``, ``E_i = -p_i . X_perp`` with ``X_perp`` the part of
``X_d`` perpendicular to ``X`` (length ``sin(theta)``, ``theta`` the heading error). The three
unit offsets sum to zero, so ``E1 + E2 + E3 = 0`` always, and equal gains on the three errors
give a pure rotation. Sign: positive ``E1`` (helix 1 "behind" the turn) asks helix 1 to spin
up, which pitches the nose toward ``-p_1``, i.e. toward ``X_d``.

Two departures from the printed formula, both only beyond 90 degrees:

- For ``theta > 90 deg`` the perpendicular part shrinks again (``sin(theta)``) and eq 27 would
  slow the turn down the further the robot is from the target. :func:`helix_errors` keeps the
  direction of eq 27 but uses a unit-length ``X_perp`` there, so ``|E|`` is monotonic in the
  heading error and continuous at 90 degrees.
- At 180 degrees (``X_d = -X``) eq 27 is zero: every axis perpendicular to X is a shortest
  turn. The function then picks one itself: it turns the nose toward body +Z, a pure pitch,
  which is the fastest axis of this robot (``3 C3 > sqrt(3) C4``). So a start at exactly
  180 degrees never stalls. At 0 degrees the errors are zero, as they should be.
"""

from __future__ import annotations

import math

import numpy as np

from helix_core.kinematics import HELIX_OFFSETS_BODY

_OFFSETS = tuple(tuple(row) for row in HELIX_OFFSETS_BODY.tolist())

#: Below this length of ``X_perp`` (with ``X . X_d < 0``) the target counts as antipodal.
ANTIPODAL_TOLERANCE = 1e-9


def _unit(vector, name: str) -> tuple[float, float, float]:
    try:
        x, y, z = map(float, vector)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite 3-vector, got {vector!r}") from None
    norm = math.sqrt(x * x + y * y + z * z)
    if not math.isfinite(norm):
        raise ValueError(f"{name} must be a finite 3-vector, got {vector!r}")
    if norm < 1e-12:
        raise ValueError(f"{name} must be non-zero")
    return x / norm, y / norm, z / norm


def _check_rotation(rotation) -> np.ndarray:
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3) or not np.isfinite(r).all():
        raise ValueError(f"rotation must be a finite 3x3 matrix, got shape {r.shape}")
    return r


def heading_error_rad(rotation, target_direction) -> float:
    """Angle between the approach vector ``R[:, 0]`` and ``target_direction``.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        World-from-body rotation matrix.
    target_direction : array_like, shape (3,)
        World-frame direction, any non-zero length.

    Returns
    -------
    float
        The heading error in [0, pi] [rad] (computed with ``atan2`` so it is accurate near
        0 and pi).
    """
    return heading_error_unchecked(
        tuple(_check_rotation(rotation)[:, 0].tolist()), _unit(target_direction, "target_direction")
    )


def _axes(rotation: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    """The columns of a checked rotation matrix as float tuples (see ``quat_to_axes``)."""
    return tuple(tuple(column) for column in rotation.T.tolist())


def heading_error_unchecked(x_axis, unit_direction) -> float:
    """:func:`heading_error_rad` in plain floats, without checks: ``x_axis`` is body +X in
    world coordinates (``R[:, 0]``), ``unit_direction`` has length 1."""
    x0, x1, x2 = x_axis
    d0, d1, d2 = unit_direction
    c0, c1, c2 = x1 * d2 - x2 * d1, x2 * d0 - x0 * d2, x0 * d1 - x1 * d0
    return math.atan2(math.sqrt(c0 * c0 + c1 * c1 + c2 * c2), x0 * d0 + x1 * d1 + x2 * d2)


def helix_errors(rotation, target_direction) -> np.ndarray:
    """The helix errors ``E_1..E_3`` of eq 27 (dimensionless), ``E1 + E2 + E3 = 0``.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        World-from-body rotation matrix (roll included).
    target_direction : array_like, shape (3,)
        World-frame target direction, any non-zero length.

    Returns
    -------
    numpy.ndarray, shape (3,)
        ``E_i = -p_i . u`` with ``u`` the unit-offset-free perpendicular part of the target:
        exactly eq 27 up to 90 degrees of heading error; unit length beyond (so ``|E|``
        does not fade toward 180 degrees); body +Z at 180 degrees (see the module notes).
        ``sqrt(2/3 * sum(E**2))`` is ``sin(theta)`` up to 90 degrees and 1 beyond.
    """
    return np.array(
        helix_errors_unchecked(
            _axes(_check_rotation(rotation)), _unit(target_direction, "target_direction")
        )
    )


def helix_errors_unchecked(axes, unit_direction) -> tuple[float, float, float]:
    """:func:`helix_errors` in plain floats, without checks: ``axes`` are the body axes X, Y,
    Z in world coordinates (the columns of ``R``, see ``quat_to_axes``), ``unit_direction``
    has length 1."""
    (x0, x1, x2), (y0, y1, y2), (z0, z1, z2) = axes
    d0, d1, d2 = unit_direction
    cos_theta = x0 * d0 + x1 * d1 + x2 * d2
    u0, u1, u2 = d0 - cos_theta * x0, d1 - cos_theta * x1, d2 - cos_theta * x2
    if cos_theta < 0.0:
        length = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if length < ANTIPODAL_TOLERANCE:
            u0, u1, u2 = z0, z1, z2
        else:
            u0, u1, u2 = u0 / length, u1 / length, u2 / length
    # p_i . perp with p_i = R b_i: the body-frame components of perp, dotted with b_i.
    bx = x0 * u0 + x1 * u1 + x2 * u2
    by = y0 * u0 + y1 * u1 + y2 * u2
    bz = z0 * u0 + z1 * u1 + z2 * u2
    return tuple(-(b0 * bx + b1 * by + b2 * bz) for b0, b1, b2 in _OFFSETS)


def error_magnitude(errors) -> float:
    """``sqrt(2/3 * sum(E**2))``: ``sin(heading error)`` up to 90 degrees, 1 beyond."""
    e0, e1, e2 = map(float, errors)
    return math.sqrt(2.0 / 3.0 * (e0 * e0 + e1 * e1 + e2 * e2))


def heading_error_from_errors_rad(errors) -> float:
    """Heading error implied by :func:`helix_errors` output [rad], valid up to 90 degrees.

    Returns ``asin(error_magnitude(errors))``, so anything at or beyond 90 degrees reads
    as pi/2. Enough for a law to decide whether it is inside a small switch angle.
    """
    return math.asin(min(1.0, error_magnitude(errors)))
