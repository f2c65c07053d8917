"""Resistive-force theory: the plant coefficients C1..C4 from a physical design.

The paper (Pourmand et al. 2018, eqs 1-20) balances, at zero Reynolds number, the drag on a
sphere against the thrust and torque of three helices whose axes are parallel to the body X
axis, at distance ``a`` from it and 120 degrees apart. This module sets up exactly those terms
with every sign derived from the geometry (torque = r x F, drag opposes motion; the printed signs
of eqs 6 and 17-20 are inconsistent) and solves the balance as a linear system in the unknown
body twist ``(X_dot, Omega_x, Omega_y, Omega_z)`` for each unit helix rate.

Conventions
-----------
- Body frame: +X the approach vector (the helix axes are parallel to it); helix ``i`` sits at
  ``b_i`` (see :func:`helix_offsets_body_m`), so helix 1 is at +Z and helix 2 at -Y.
- Helix rate ``w_i`` [Hz] is the motor rate of helix ``i`` relative to the body. The helices are
  left-handed and a positive rate turns helix ``i`` about -X relative to the body at
  ``2 pi w_i`` rad/s; that pushes the robot toward +X and, by reaction, rolls the body about +X.
  This is the reading under which the paper's C1 > 0 and C2 > 0 both hold (the printed
  ``w_i - Omega_x`` of eqs 11-12 is the helix's spin relative to the fluid in this sense).
- SI units throughout this module (m, s, Pa s, rad); :func:`coefficients` converts to the
  paper's units (C1 in mm s^-1 Hz^-1, C2..C4 in rad s^-1 Hz^-1).

Terms (paper numbering; ``mu`` viscosity, ``rho`` sphere radius, ``r`` helix radius, ``lambda``
wavelength, ``N`` turns, ``d`` filament thickness (diameter), ``tan(beta) = 2 pi r / lambda``
(eq 8), filament length ``N lambda / cos(beta)``):

- sphere: force ``-6 pi mu rho X_dot`` (eq 5), torque ``-8 pi mu rho^3 Omega`` (eq 6);
- filament rotlet on each helix, from the body roll: ``-N pi lambda mu d^2 cos(beta) Omega_x``
  (eq 7);
- helix ``i`` axial force and axial torque (eqs 9-16), with spin relative to the fluid
  ``s_i = 2 pi w_i - Omega_x``::

      F_i = -A X_dot + B s_i,          T_i = -B X_dot + D s_i
      A = N lambda (C_n sin^2(beta) sec(beta) + C_s cos(beta))
      B = r N lambda (C_n - C_s) sin(beta)
      D = r^2 N lambda (C_s sin^2(beta) sec(beta) + C_n cos(beta))

  ``F_i`` acts along +X at ``b_i`` and so also exerts ``b_i x (F_i, 0, 0)`` on the body
  (eqs 3-4).

Like the paper, the model leaves out the drag on the helices from the body's own rotation
(their axial motion under pitch/yaw, their orbit under roll), the helices' distance behind the
sphere, and hydrodynamic interaction between the parts.

Drag coefficients: Gray & Hancock (1955), "The propulsion of sea-urchin spermatozoa", J. Exp.
Biol. 32:802-814, with filament radius ``b = d / 2``::

    C_n = 4 pi mu / (ln(2 lambda / b) + 1/2),      C_s = 2 pi mu / (ln(2 lambda / b) - 1/2)

The paper cites Chwang & Wu (1971) for C_n and C_s without giving a formula.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from helix_core.kinematics import HELIX_OFFSETS_BODY, PlantParams


@dataclass(frozen=True)
class PhysicalDesign:
    """Physical parameters of the robot and fluid, SI units.

    The default is an illustrative millimetre-scale robot in water (the paper does not give the
    design behind its C1..C4), chosen from round numbers to reproduce the printed C1, C2 and C3
    within 4 percent: C1..C4 = 0.02121, 0.02298, 0.01900, 0.03290. No design reproduces the
    printed C4: the geometry forces ``C4 = sqrt(3) C3`` (see ``docs/plant.md``).

    Attributes
    ----------
    viscosity_pa_s : float
        Dynamic viscosity mu [Pa s].
    sphere_radius_m : float
        Body sphere radius rho [m].
    helix_radius_m : float
        Helix radius r [m].
    wavelength_m : float
        Helix wavelength (axial pitch) lambda [m].
    turns : float
        Number of turns N (helix axial length N lambda).
    filament_thickness_m : float
        Filament thickness (diameter) d [m].
    helix_offset_m : float
        Distance a of each helix axis from the body X axis [m].
    """

    viscosity_pa_s: float = 1.0e-3
    sphere_radius_m: float = 0.7e-3
    helix_radius_m: float = 0.07e-3
    wavelength_m: float = 0.6e-3
    turns: float = 5.0
    filament_thickness_m: float = 0.01e-3
    helix_offset_m: float = 0.5e-3

    def __post_init__(self) -> None:
        for name in (
            "viscosity_pa_s",
            "sphere_radius_m",
            "helix_radius_m",
            "wavelength_m",
            "turns",
            "filament_thickness_m",
            "helix_offset_m",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite positive number, got {value!r}")
        if self.filament_thickness_m >= self.wavelength_m:
            raise ValueError(
                "filament_thickness_m must be smaller than wavelength_m (slender-filament theory)"
            )

    @property
    def pitch_angle_rad(self) -> float:
        """Helix pitch angle beta [rad], ``tan(beta) = 2 pi r / lambda`` (eq 8)."""
        return math.atan2(2.0 * math.pi * self.helix_radius_m, self.wavelength_m)


def helix_offsets_body_m(helix_offset_m: float) -> np.ndarray:
    """Helix axis positions ``b_i = a HELIX_OFFSETS_BODY[i]`` in the body frame [m], one row
    per helix (read off the paper's eqs 3-4); they sum to zero."""
    return helix_offset_m * HELIX_OFFSETS_BODY


def drag_coefficients(design: PhysicalDesign) -> tuple[float, float]:
    """Normal and tangential drag per unit filament length ``(C_n, C_s)`` [Pa s].

    Gray & Hancock (1955): ``C_n = 4 pi mu / (ln(2 lambda / b) + 1/2)`` and
    ``C_s = 2 pi mu / (ln(2 lambda / b) - 1/2)`` with ``b = d / 2`` the filament radius.
    """
    log_term = math.log(2.0 * design.wavelength_m / (0.5 * design.filament_thickness_m))
    mu = design.viscosity_pa_s
    return 4.0 * math.pi * mu / (log_term + 0.5), 2.0 * math.pi * mu / (log_term - 0.5)


def helix_resistance(design: PhysicalDesign) -> tuple[float, float, float]:
    """Helix resistance coefficients ``(A, B, D)`` of eqs 15-16.

    Returns
    -------
    A : float
        Axial drag [N s/m]: force ``-A X_dot`` on a helix translating along its axis.
    B : float
        Thrust-translation coupling [N s]: force ``B s`` for spin ``s`` [rad/s] relative to the
        fluid in the propulsive sense, torque ``-B X_dot``.
    D : float
        Rotational drag [N m s]: torque ``D s`` on the body from spin ``s`` (reaction).
    """
    c_n, c_s = drag_coefficients(design)
    beta = design.pitch_angle_rad
    sin_b, cos_b = math.sin(beta), math.cos(beta)
    n_lambda = design.turns * design.wavelength_m
    r = design.helix_radius_m
    a_axial = n_lambda * (c_n * sin_b**2 / cos_b + c_s * cos_b)
    b_coupling = r * n_lambda * (c_n - c_s) * sin_b
    d_rotation = r * r * n_lambda * (c_s * sin_b**2 / cos_b + c_n * cos_b)
    return a_axial, b_coupling, d_rotation


def net_wrench(design: PhysicalDesign, twist, rates_hz) -> np.ndarray:
    """Net hydrodynamic ``(F_x, T_x, T_y, T_z)`` on the robot [N, N m], body frame.

    Parameters
    ----------
    twist : array_like, shape (4,)
        ``(X_dot [m/s], Omega_x, Omega_y, Omega_z [rad/s])``, body frame.
    rates_hz : array_like, shape (3,)
        Helix rates ``w_i`` [Hz] relative to the body.

    The robot swims where this is zero (eqs 1-4); it is linear in both arguments.
    """
    x_dot, omega_x, omega_y, omega_z = np.asarray(twist, dtype=float)
    rates = np.asarray(rates_hz, dtype=float)
    mu, rho = design.viscosity_pa_s, design.sphere_radius_m
    a_axial, b_coupling, d_rotation = helix_resistance(design)
    rotlet = (
        design.turns
        * math.pi
        * design.wavelength_m
        * mu
        * design.filament_thickness_m**2
        * math.cos(design.pitch_angle_rad)
    )
    sphere_rotation = 8.0 * math.pi * mu * rho**3

    force_x = -6.0 * math.pi * mu * rho * x_dot
    torque = -sphere_rotation * np.array([omega_x, omega_y, omega_z])
    torque[0] -= 3.0 * rotlet * omega_x
    for offset, rate in zip(helix_offsets_body_m(design.helix_offset_m), rates):
        spin = 2.0 * math.pi * rate - omega_x
        thrust = -a_axial * x_dot + b_coupling * spin
        force_x += thrust
        torque[0] += -b_coupling * x_dot + d_rotation * spin
        torque += np.cross(offset, [thrust, 0.0, 0.0])
    return np.concatenate([[force_x], torque])


def rate_matrix(design: PhysicalDesign) -> np.ndarray:
    """Map from helix rates [Hz] to the body twist, shape (4, 3).

    ``(X_dot [m/s], Omega_x, Omega_y, Omega_z [rad/s]) = M @ (w1, w2, w3)``, found by solving
    the force/torque balance ``net_wrench(twist, w) = 0`` (eqs 1-4) for each unit rate.
    """
    twist_matrix = np.column_stack([net_wrench(design, unit, np.zeros(3)) for unit in np.eye(4)])
    rates_matrix = np.column_stack([net_wrench(design, np.zeros(4), unit) for unit in np.eye(3)])
    return np.linalg.solve(twist_matrix, -rates_matrix)


def coefficients(design: PhysicalDesign) -> dict[str, float]:
    """The paper's C1..C4 of a design, in the units of :class:`PlantParams`.

    Read off :func:`rate_matrix` (helix 1 alone for C1..C3, helix 2 for C4): C1 in
    mm s^-1 Hz^-1, C2..C4 in rad s^-1 Hz^-1, so ``PlantParams(**coefficients(design))`` is
    a plant of that design. The structure of eqs 21-24 is not assumed here; the tests check it.
    """
    matrix = rate_matrix(design)
    return {
        "c1": float(matrix[0, 0]) * 1.0e3,
        "c2": float(matrix[1, 0]),
        "c3": float(matrix[2, 0]) / 2.0,
        "c4": float(matrix[3, 1]),
    }


def plant_params(design: PhysicalDesign, **overrides) -> PlantParams:
    """A :class:`PlantParams` with the C1..C4 and helix offset of ``design``."""
    values = coefficients(design) | {"helix_offset_mm": design.helix_offset_m * 1.0e3}
    return PlantParams(**(values | overrides))
