"""Resistive-force theory: structure of eqs 21-24, low-Re scaling, symmetry, signs."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_core.kinematics import PlantParams
from helix_sim.rft import (
    PhysicalDesign,
    coefficients,
    drag_coefficients,
    helix_offsets_body_m,
    net_wrench,
    plant_params,
    rate_matrix,
)

DESIGNS = [
    PhysicalDesign(),
    PhysicalDesign(
        viscosity_pa_s=0.05,
        sphere_radius_m=2e-6,
        helix_radius_m=0.4e-6,
        wavelength_m=2.5e-6,
        turns=3.0,
        filament_thickness_m=0.1e-6,
        helix_offset_m=1.5e-6,
    ),
    PhysicalDesign(
        sphere_radius_m=1e-3,
        helix_radius_m=0.3e-3,
        wavelength_m=0.8e-3,
        turns=2.5,
        filament_thickness_m=0.05e-3,
        helix_offset_m=1.2e-3,
    ),
]


@pytest.mark.parametrize("design", DESIGNS)
def test_the_derived_model_has_the_structure_of_eqs_21_to_24(design):
    matrix = rate_matrix(design)
    forward, roll, pitch, yaw = matrix
    scale = np.abs(matrix).max(axis=1)
    # Forward speed and roll depend only on the sum of the rates.
    assert_allclose(forward, forward[0], rtol=1e-12)
    assert_allclose(roll, roll[0], rtol=1e-12)
    # Pitch on 2 w1 - w2 - w3, yaw on w2 - w3.
    assert_allclose(pitch, pitch[0] * np.array([1.0, -0.5, -0.5]), atol=1e-12 * scale[2])
    assert_allclose(yaw, yaw[1] * np.array([0.0, 1.0, -1.0]), atol=1e-12 * scale[3])
    assert np.all(scale > 0)


@pytest.mark.parametrize("design", DESIGNS)
def test_a_symmetric_design_has_the_expected_zero_couplings(design):
    matrix = rate_matrix(design)
    # Equal rates: no pitch, no yaw. Rates summing to zero: no translation, no roll.
    assert_allclose(matrix[2:] @ np.ones(3), 0.0, atol=1e-12 * np.abs(matrix[2:]).max())
    for rates in ([2.0, -1.0, -1.0], [0.0, 1.0, -1.0], [0.3, 0.5, -0.8]):
        assert_allclose(matrix[:2] @ rates, 0.0, atol=1e-12 * np.abs(matrix[:2]).max())
    # Helix 1 alone does not yaw; the 120-degree geometry ties yaw to pitch: C4 = sqrt(3) C3.
    c = coefficients(design)
    assert abs(matrix[3, 0]) <= 1e-12 * abs(matrix[3, 1])
    assert_allclose(c["c4"], math.sqrt(3.0) * c["c3"], rtol=1e-12)


@pytest.mark.parametrize("design", DESIGNS)
def test_the_solution_balances_force_and_torque(design):
    rates = np.array([13.0, -4.0, 27.0])
    twist = rate_matrix(design) @ rates
    thrust_alone = net_wrench(design, np.zeros(4), rates)
    assert_allclose(net_wrench(design, twist, rates), 0.0, atol=1e-12 * np.abs(thrust_alone).max())


@pytest.mark.parametrize("design", DESIGNS)
def test_doubling_the_viscosity_leaves_the_kinematics_unchanged(design):
    thicker = dataclasses.replace(design, viscosity_pa_s=2.0 * design.viscosity_pa_s)
    assert_allclose(rate_matrix(thicker), rate_matrix(design), rtol=1e-12, atol=0)
    assert_allclose(
        net_wrench(thicker, [1e-4, 0.1, 0.2, 0.3], [1, 2, 3]),
        2.0 * net_wrench(design, [1e-4, 0.1, 0.2, 0.3], [1, 2, 3]),
        rtol=1e-12,
    )


@pytest.mark.parametrize("design", DESIGNS)
def test_signs_follow_the_geometry(design):
    # Positive rates push the robot toward +X and (by reaction) roll it about +X; thrust on
    # helix 1 (+Z) pitches positively (nose toward -Z), on helix 2 (-Y) yaws positively.
    c = coefficients(design)
    assert c["c1"] > 0 and c["c2"] > 0 and c["c3"] > 0 and c["c4"] > 0
    held = net_wrench(design, np.zeros(4), [1.0, 0.0, 0.0])
    assert held[0] > 0 and held[1] > 0 and held[2] > 0 and held[3] == 0
    held = net_wrench(design, np.zeros(4), [0.0, 1.0, 0.0])
    assert held[3] > 0
    # Drag opposes motion: moving or turning the robot with the helices stopped costs work.
    for k in range(4):
        assert net_wrench(design, np.eye(4)[k], np.zeros(3))[k] < 0


def test_pitch_and_yaw_scale_with_the_helix_offset_and_nothing_else_does():
    design = PhysicalDesign()
    wider = dataclasses.replace(design, helix_offset_m=2.0 * design.helix_offset_m)
    c, c_wide = coefficients(design), coefficients(wider)
    assert_allclose([c_wide["c1"], c_wide["c2"]], [c["c1"], c["c2"]], rtol=1e-12)
    assert_allclose([c_wide["c3"], c_wide["c4"]], [2 * c["c3"], 2 * c["c4"]], rtol=1e-12)


def test_gray_hancock_coefficients():
    design = PhysicalDesign(viscosity_pa_s=1e-3, wavelength_m=0.6e-3, filament_thickness_m=1e-5)
    c_n, c_s = drag_coefficients(design)
    log_term = math.log(2 * 0.6e-3 / 0.5e-5)  # ln(2 lambda / b), b = d / 2 = 5 um
    assert_allclose(log_term, 5.480638923341991, rtol=1e-15)
    assert_allclose(c_n, 4 * math.pi * 1e-3 / (log_term + 0.5), rtol=1e-15)
    assert_allclose(c_s, 2 * math.pi * 1e-3 / (log_term - 0.5), rtol=1e-15)
    assert 1.6 < c_n / c_s < 1.7


def test_the_default_design_reproduces_the_printed_c1_c2_c3_but_no_design_the_printed_c4():
    printed = PlantParams()
    c = coefficients(PhysicalDesign())
    assert_allclose([c["c1"], c["c2"], c["c3"]], [printed.c1, printed.c2, printed.c3], rtol=0.04)
    # The printed C4/C3 = 0.87 is about sqrt(3)/2, half what the geometry gives.
    assert_allclose(printed.c4 / printed.c3, math.sqrt(3) / 2, rtol=0.01)
    assert_allclose(c["c4"] / c["c3"], math.sqrt(3), rtol=1e-12)


def test_plant_params_of_a_design():
    design = PhysicalDesign()
    plant = plant_params(design, model="euler")
    c = coefficients(design)
    assert (plant.c1, plant.c2, plant.c3, plant.c4) == (c["c1"], c["c2"], c["c3"], c["c4"])
    assert_allclose(plant.helix_offset_m, design.helix_offset_m, rtol=1e-15)
    assert plant.model == "euler"
    assert_allclose(plant.c1_m_per_s_per_hz, rate_matrix(design)[0, 0], rtol=1e-15)


def test_helix_offsets():
    offsets = helix_offsets_body_m(2.0)
    assert_allclose(offsets.sum(axis=0), 0.0, atol=1e-15)
    assert_allclose(np.linalg.norm(offsets, axis=1), 2.0, rtol=1e-15)
    assert_allclose(offsets[0], [0, 0, 2])
    assert offsets[1, 1] < 0 and offsets[2, 1] > 0 and np.all(offsets[:, 0] == 0)


def test_the_pitch_angle_follows_eq_8():
    design = PhysicalDesign(helix_radius_m=0.1e-3, wavelength_m=0.2e-3 * math.pi)
    assert_allclose(math.tan(design.pitch_angle_rad), 1.0, rtol=1e-14)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"viscosity_pa_s": 0.0}, "viscosity_pa_s must be a finite positive number"),
        ({"turns": math.nan}, "turns must be a finite positive number"),
        ({"helix_offset_m": -1e-3}, "helix_offset_m must be a finite positive number"),
        ({"filament_thickness_m": 1e-3, "wavelength_m": 1e-3}, "must be smaller than wavelength_m"),
    ],
)
def test_invalid_designs_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PhysicalDesign(**kwargs)
