"""Kinematics: signs from the geometry, exact constant-rate steps, rigid vs Euler."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.linalg import expm

from helix_core.kinematics import (
    PlantParams,
    approach_vector,
    body_twist,
    euler_step,
    rigid_step,
    twist_displacement,
)
from helix_core.rotations import (
    euler_zyx_to_matrix,
    matrix_to_quat,
    quat_from_rotvec,
    quat_to_matrix,
)
from helix_sim.params import config_from_overrides
from helix_sim.plant import Plant
from helix_sim.rft import helix_offsets_body_m


def run(rates_hz, duration_s, dt_s, initial_orientation=(0, 0, 0, 1), **overrides):
    plant = Plant(config_from_overrides(overrides), initial_orientation_xyzw=initial_orientation)
    for _ in range(round(duration_s / dt_s)):
        plant.step(rates_hz, dt_s)
    return plant


def hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def test_body_twist_is_eqs_21_to_24_with_the_corrected_yaw_sign():
    plant = PlantParams()
    velocity, omega = body_twist((10.0, 3.0, -1.0), plant)
    assert_allclose(velocity, [0.0213e-3 * 12.0, 0, 0], rtol=1e-15)
    assert_allclose(omega, [0.0227 * 12.0, 0.0184 * 18.0, 0.0160 * 4.0], rtol=1e-15)
    _, printed = body_twist((10.0, 3.0, -1.0), PlantParams(printed_yaw_sign=True))
    assert_allclose(printed, omega * [1, 1, -1], rtol=1e-15)


@pytest.mark.parametrize("model", ["rigid", "euler"])
@pytest.mark.parametrize(
    "helix, axis, sign",
    [
        (0, 2, -1.0),  # thrust at +Z pitches the nose toward -Z
        (1, 1, +1.0),  # thrust at -Y yaws the nose toward +Y
        (2, 1, -1.0),  # thrust at +Y yaws the nose toward -Y
    ],
)
def test_each_helix_alone_turns_the_nose_the_way_the_geometry_says(model, helix, axis, sign):
    rates = np.zeros(3)
    rates[helix] = 20.0
    approach = run(rates, 0.1, 0.01, model=model).rotation[:, 0]
    assert sign * approach[axis] > 0.02
    if helix == 0:  # yawed only through the roll that helix 1 alone also causes
        assert abs(approach[1]) < 0.1 * abs(approach[2])


def test_the_printed_yaw_sign_turns_the_nose_the_other_way():
    approach = run((0.0, 20.0, 0.0), 0.1, 0.01, printed_yaw_sign=True).rotation[:, 0]
    assert approach[1] < -0.02


def angle_between(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


def p_control_errors(plant, desired_approach, gain_hz):
    """Eq 27 with p_i = R b_i (the roll included), and w_i = K E_i."""
    rotation = plant.rotation
    offset_m = plant.config.plant.helix_offset_m
    approach = rotation[:, 0]
    positions = helix_offsets_body_m(offset_m) @ rotation.T
    direction = np.cross(np.cross(desired_approach, approach), approach)
    return gain_hz * positions @ direction / offset_m


def p_control_angles(
    model, roll_rad, desired_approach, steps=400, dt_s=0.02, gain_hz=50.0, **overrides
):
    start = matrix_to_quat(euler_zyx_to_matrix(roll_rad, 0.0, 0.0))
    plant = Plant(
        config_from_overrides({"model": model, **overrides}), initial_orientation_xyzw=start
    )
    angles = [angle_between(plant.rotation[:, 0], desired_approach)]
    for _ in range(steps):
        rates = p_control_errors(plant, desired_approach, gain_hz)
        assert abs(rates.sum()) < 1e-12
        plant.step(rates, dt_s)
        angles.append(angle_between(plant.rotation[:, 0], desired_approach))
    assert_allclose(plant.position_m, 0.0, atol=1e-12)
    return np.array(angles)


SMALL_YAW = approach_vector(0.0, 0.1)
SMALL_PITCH = approach_vector(0.1, 0.0)


@pytest.mark.parametrize("roll_rad", [0.0, 0.7, math.pi / 2, 2.0, -2.8, math.pi])
@pytest.mark.parametrize("desired", [SMALL_YAW, SMALL_PITCH], ids=["yaw", "pitch"])
def test_p_control_shrinks_a_small_error_monotonically_at_any_roll(roll_rad, desired):
    angles = p_control_angles("rigid", roll_rad, desired)
    assert np.all(np.diff(angles) < 0)
    assert angles[-1] < 1e-3 * angles[0]


def test_p_control_with_the_printed_yaw_sign_grows_a_yaw_error():
    angles = p_control_angles("euler", 0.0, SMALL_YAW, steps=50, printed_yaw_sign=True)
    assert np.all(np.diff(angles) > 0)


def test_p_control_on_the_euler_model_fails_once_rolled():
    # The Euler model applies the body-frame pitch and yaw to the world-frame Euler angles:
    # fine at roll 0, sideways at roll 90 degrees (the error wanders and grows), backwards at
    # roll 180 degrees (the nose runs to the opposite direction).
    assert p_control_angles("euler", 0.0, SMALL_YAW)[-1] < 1e-3 * 0.1
    sideways = p_control_angles("euler", math.pi / 2, SMALL_YAW, steps=1000)
    assert sideways[-1] > 2.0 * sideways[0] and np.any(np.diff(sideways) > 0)
    backwards = p_control_angles("euler", math.pi, SMALL_YAW)
    assert np.all(np.diff(backwards[:50]) > 0) and backwards[-1] > 3.1


@pytest.mark.parametrize("model", ["rigid", "euler"])
@pytest.mark.parametrize("initial_rotvec", [[0, 0, 0], [0.3, -0.8, 1.9]])
def test_equal_rates_swim_a_straight_line_at_three_c1_w(model, initial_rotvec):
    start = quat_from_rotvec(initial_rotvec)
    plant = run((40.0, 40.0, 40.0), 2.0, 0.01, initial_orientation=start, model=model)
    expected = 3 * 0.0213e-3 * 40.0 * 2.0 * quat_to_matrix(start)[:, 0]
    assert_allclose(plant.position_m, expected, rtol=1e-12, atol=1e-17)
    assert_allclose(plant.rotation[:, 0], quat_to_matrix(start)[:, 0], atol=1e-12)


@pytest.mark.parametrize("model", ["rigid", "euler"])
@pytest.mark.parametrize("rates", [(20.0, -10.0, -10.0), (0.0, 30.0, -30.0), (31.0, -7.5, -23.5)])
def test_rates_summing_to_zero_do_not_translate(model, rates):
    assert_allclose(run(rates, 5.0, 0.01, model=model).position_m, 0.0, atol=1e-12)


def closed_form(velocity, omega, duration_s):
    """Pose after ``duration_s`` from the identity, by the SE(3) matrix exponential."""
    twist = np.zeros((4, 4))
    twist[:3, :3], twist[:3, 3] = hat(omega), velocity
    pose = expm(twist * duration_s)
    return pose[:3, 3], pose[:3, :3]


@pytest.mark.parametrize("steps", [1, 3, 100, 2500])
@pytest.mark.parametrize("rates", [(45.0, -12.0, 30.0), (1e-6, 0.0, 2e-6), (50.0, 50.0, 50.0)])
def test_constant_rates_match_the_closed_form_at_any_step_size(rates, steps):
    duration_s = 2.5
    plant = PlantParams()
    velocity, omega = body_twist(rates, plant)
    position, orientation = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    for _ in range(steps):
        position, orientation = rigid_step(
            position, orientation, velocity, omega, duration_s / steps
        )
    expected_position, expected_rotation = closed_form(velocity, omega, duration_s)
    assert_allclose(quat_to_matrix(orientation), expected_rotation, atol=1e-9)
    assert_allclose(position, expected_position, atol=1e-9 * np.linalg.norm(velocity) + 1e-18)


@pytest.mark.parametrize("omega", [[0, 0, 0], [1e-7, 0, 0], [0.0, 3e-3, -1e-3], [2.0, -5.0, 1.0]])
def test_twist_displacement_is_the_integral_of_the_turning_velocity(omega):
    velocity, dt_s = np.array([1.0, -0.3, 0.2]), 0.7
    expected, _ = closed_form(velocity, omega, dt_s)
    assert_allclose(twist_displacement(velocity, omega, dt_s), expected, rtol=1e-13, atol=1e-15)


def test_the_plant_is_step_size_independent():
    rates = (33.0, -5.0, 12.0)
    coarse, fine = run(rates, 3.0, 0.5), run(rates, 3.0, 0.001)
    assert_allclose(coarse.position_m, fine.position_m, atol=1e-12)
    assert_allclose(coarse.rotation, fine.rotation, atol=1e-9)


def test_the_euler_step_is_exact_for_constant_rates():
    speed, rates, duration_s = 1e-3, np.array([0.3, -0.7, 1.1]), 2.0
    start_angles, start_position = np.array([0.1, 0.4, -0.5]), np.array([1.0, 2.0, 3.0])
    position, angles = euler_step(start_position, start_angles, speed, rates, duration_s)
    for steps in (7, 1000):
        p, a = start_position, start_angles
        for _ in range(steps):
            p, a = euler_step(p, a, speed, rates, duration_s / steps)
        assert_allclose(p, position, atol=1e-15)
        assert_allclose(a, angles, atol=1e-13)

    def approach(t, k):
        _, pitch, yaw = start_angles + rates * t
        return approach_vector(pitch, yaw)[k]

    expected = [
        start_position[k] + speed * quad(approach, 0, duration_s, args=(k,))[0] for k in range(3)
    ]
    assert_allclose(position, expected, atol=1e-14)
    assert_allclose(angles, start_angles + rates * duration_s, atol=1e-15)


def test_approach_vector_is_the_first_column_of_the_zyx_rotation():
    assert_allclose(
        approach_vector(0.4, -2.0), euler_zyx_to_matrix(1.3, 0.4, -2.0)[:, 0], atol=1e-15
    )


@pytest.mark.parametrize(
    "rates",
    [
        (40.0, 40.0, 40.0),  # swim: roll only
        (30.0, -15.0, -15.0),  # pitch only
        (0.0, 25.0, -25.0),  # yaw only
    ],
)
def test_rigid_and_euler_agree_while_roll_stays_zero_and_one_axis_turns(rates):
    rigid, euler = run(rates, 2.0, 0.01), run(rates, 2.0, 0.01, model="euler")
    assert_allclose(euler.position_m, rigid.position_m, atol=1e-13)
    assert_allclose(euler.rotation, rigid.rotation, atol=1e-12)


def test_rigid_and_euler_part_to_second_order_when_pitch_and_yaw_combine():
    # Turning about body Y and Z at once, roll 0: Rz(yaw) Ry(pitch) differs from the exponential
    # of the body rate by a second-order roll (the commutator of the two rotations), which
    # moves the approach vector only at third order.
    rotation_gaps, approach_gaps = [], []
    for duration_s in (0.05, 0.1):
        rigid = run((10.0, -20.0, 10.0), duration_s, 0.01)
        euler = run((10.0, -20.0, 10.0), duration_s, 0.01, model="euler")
        relative = rigid.rotation.T @ euler.rotation
        rotation_gaps.append(math.acos(min(1.0, (np.trace(relative) - 1.0) / 2.0)))
        approach_gaps.append(angle_between(rigid.rotation[:, 0], euler.rotation[:, 0]))
    assert 0 < rotation_gaps[0] < 1e-3 and 0 < approach_gaps[0] < 1e-4
    assert rotation_gaps[1] / rotation_gaps[0] == pytest.approx(4.0, rel=0.05)
    assert approach_gaps[1] / approach_gaps[0] == pytest.approx(8.0, rel=0.05)


def test_rigid_and_euler_part_once_the_robot_has_rolled():
    # Swim until roll = 90 degrees, then fire helix 1 (at body +Z, now world -Y): the rigid
    # body turns its nose toward world +Y, the Euler model still toward world -Z.
    swim_s = (math.pi / 2) / (0.0227 * 150.0)
    for model, axis, sign in (("rigid", 1, +1.0), ("euler", 2, -1.0)):
        plant = Plant(config_from_overrides({"model": model}))
        plant.step((50.0, 50.0, 50.0), swim_s)
        before = plant.rotation[:, 0]
        plant.step((30.0, -15.0, -15.0), 0.2)
        turn = plant.rotation[:, 0] - before
        assert sign * turn[axis] > 0.5 * np.linalg.norm(turn) > 0


def test_the_quaternion_stays_normalised_over_a_million_steps():
    rng = np.random.default_rng(1)
    velocities = rng.normal(0.0, 1e-3, (1000, 3))
    omegas = rng.normal(0.0, 3.0, (1000, 3))
    position, orientation = np.zeros(3), quat_from_rotvec([0.3, 0.2, 0.1])
    worst = 0.0
    for k in range(1_000_000):
        position, orientation = rigid_step(
            position, orientation, velocities[k % 1000], omegas[k % 997], 1e-3
        )
        if k % 1000 == 0:
            worst = max(worst, abs(float(orientation @ orientation) - 1.0))
    assert worst < 1e-14
    assert abs(float(orientation @ orientation) - 1.0) < 1e-14
