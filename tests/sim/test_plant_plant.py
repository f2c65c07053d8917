"""The Plant object: input checks, actuator, disturbances, sensing, seeding."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.linalg import expm

from helix_core.kinematics import PlantParams, body_twist
from helix_core.rotations import quat_from_rotvec, quat_to_matrix
from helix_sim.params import SimConfig, config_from_overrides
from helix_sim.plant import Measurement, Plant


def make(**overrides):
    return Plant(config_from_overrides(overrides))


@pytest.mark.parametrize(
    "rates, dt_s, match",
    [
        ((1.0, 2.0), 0.01, "commanded_rates_hz must be 3 finite numbers"),
        ((1.0, 2.0, 3.0, 4.0), 0.01, "commanded_rates_hz must be 3 finite numbers"),
        ((1.0, math.nan, 3.0), 0.01, "commanded_rates_hz must be 3 finite numbers"),
        ((1.0, 2.0, math.inf), 0.01, "commanded_rates_hz must be 3 finite numbers"),
        ((1.0, 2.0, 3.0), 0.0, "dt_s must be a finite positive number"),
        ((1.0, 2.0, 3.0), -0.01, "dt_s must be a finite positive number"),
        ((1.0, 2.0, 3.0), math.nan, "dt_s must be a finite positive number"),
        ((1.0, 2.0, 3.0), math.inf, "dt_s must be a finite positive number"),
        ((1.0, 2.0, 3.0), "fast", "dt_s must be a finite positive number"),
    ],
)
def test_step_rejects_bad_input(rates, dt_s, match):
    plant = make()
    with pytest.raises(ValueError, match=match):
        plant.step(rates, dt_s)
    assert plant.time_s == 0.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"initial_position_m": (0, 0)}, "initial_position_m must be 3 finite numbers"),
        ({"initial_position_m": (0, math.nan, 0)}, "initial_position_m must be 3 finite numbers"),
        ({"initial_orientation_xyzw": (0, 0, 0, 0)}, "quaternion has zero norm"),
        ({"initial_orientation_xyzw": (0, 0, 1)}, "quaternion must be 4 finite numbers"),
    ],
)
def test_the_initial_pose_is_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Plant(SimConfig(), **kwargs)


def test_rates_are_clipped_to_the_physical_limit():
    plant = make(omega_max_hz=25.0)
    plant.step((100.0, -40.0, 10.0), 0.1)
    assert_array_equal(plant.rates_hz, [25.0, -25.0, 10.0])
    reference = make(omega_max_hz=25.0)
    reference.step((25.0, -25.0, 10.0), 0.1)
    assert_array_equal(plant.position_m, reference.position_m)
    assert_array_equal(plant.orientation_xyzw, reference.orientation_xyzw)


def test_the_actuator_lag_is_first_order():
    tau_s = 0.05
    plant = make(actuator_time_constant_s=tau_s)
    for _ in range(30):
        plant.step((30.0, 30.0, 30.0), 0.01)
    assert_allclose(plant.rates_hz, 30.0 * (1.0 - math.exp(-0.3 / tau_s)), rtol=1e-12)
    # The distance swum is the integral of the lagged speed: step-size independent.
    duration_s = 0.3
    expected = 3 * 0.0213e-3 * 30.0 * (duration_s - tau_s * (1.0 - math.exp(-duration_s / tau_s)))
    assert_allclose(plant.position_m, [expected, 0, 0], rtol=1e-12, atol=1e-18)
    coarse = make(actuator_time_constant_s=tau_s)
    coarse.step((30.0, 30.0, 30.0), duration_s)
    assert_allclose(coarse.position_m, plant.position_m, rtol=1e-12)


def test_reset_clears_the_lag_and_restores_the_initial_pose():
    start = quat_from_rotvec([0.0, 0.3, 0.0])
    plant = Plant(config_from_overrides({"actuator_time_constant_s": 0.1}), (1.0, 2.0, 3.0), start)
    plant.step((20.0, -5.0, 7.0), 0.2)
    plant.reset()
    assert plant.time_s == 0.0
    assert_array_equal(plant.rates_hz, 0.0)
    assert_array_equal(plant.position_m, [1.0, 2.0, 3.0])
    assert_allclose(plant.orientation_xyzw, start, rtol=1e-15)
    plant.reset(position_m=(0, 0, 0), orientation_xyzw=(0, 0, 2, 0))
    assert_allclose(plant.orientation_xyzw, [0, 0, 1, 0])
    assert_allclose(plant.rotation[:, 0], [-1, 0, 0], atol=1e-15)


def test_thrust_efficiency_scales_each_helix():
    weak = make(thrust_efficiency=(1.0, 0.5, 0.0))
    weak.step((20.0, 20.0, 20.0), 0.5)
    nominal = make()
    nominal.step((20.0, 10.0, 0.0), 0.5)
    assert_allclose(weak.position_m, nominal.position_m, rtol=1e-15)
    assert_allclose(weak.orientation_xyzw, nominal.orientation_xyzw, rtol=1e-15)
    assert_array_equal(weak.rates_hz, [20.0, 20.0, 20.0])


def test_background_flow_carries_the_robot_in_the_world_frame():
    flow = (1e-5, -2e-5, 3e-5)
    start = quat_from_rotvec([0.4, -1.0, 2.0])
    plant = Plant(config_from_overrides({"flow_mps": flow}), initial_orientation_xyzw=start)
    still = Plant(SimConfig(), initial_orientation_xyzw=start)
    for _ in range(100):
        plant.step((10.0, -3.0, 8.0), 0.02)
        still.step((10.0, -3.0, 8.0), 0.02)
    assert_allclose(plant.position_m - still.position_m, np.multiply(flow, 2.0), rtol=1e-9)
    assert_allclose(plant.orientation_xyzw, still.orientation_xyzw, rtol=1e-15)


def test_the_disturbance_angular_velocity_is_in_the_body_frame():
    omega = np.array([0.2, -0.1, 0.3])
    start = quat_from_rotvec([0.0, 0.0, 1.0])
    plant = Plant(
        config_from_overrides({"disturbance_omega_radps": tuple(omega)}),
        initial_orientation_xyzw=start,
    )
    for _ in range(50):
        plant.step((0.0, 0.0, 0.0), 0.04)
    expected = quat_to_matrix(start) @ expm(
        2.0
        * np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]])
    )
    assert_allclose(plant.rotation, expected, atol=1e-12)
    assert_array_equal(plant.position_m, 0.0)


@pytest.mark.parametrize("model", ["rigid", "euler"])
def test_brownian_translation_has_the_diffusion_variance(model):
    d_t, dt_s, steps = 1e-12, 0.01, 20000
    plant = make(brownian_translation_m2ps=d_t, model=model, seed=3)
    positions = np.empty((steps, 3))
    for k in range(steps):
        plant.step((0.0, 0.0, 0.0), dt_s)
        positions[k] = plant.position_m
    increments = np.diff(positions, axis=0, prepend=np.zeros((1, 3)))
    # 3 x 20000 samples: the sample variance is within 3 % of 2 D dt with this seed (and with
    # overwhelming probability with any seed).
    assert_allclose(increments.var(axis=0), 2 * d_t * dt_s, rtol=0.03)
    assert_allclose(plant.orientation_xyzw, [0, 0, 0, 1])


def test_brownian_rotation_has_the_diffusion_variance():
    d_r, dt_s, steps = 0.5, 0.001, 20000
    plant = make(brownian_rotation_rad2ps=d_r, seed=4)
    kicks = np.empty((steps, 3))
    for k in range(steps):
        before = plant.rotation
        plant.step((0.0, 0.0, 0.0), dt_s)
        relative = before.T @ plant.rotation
        kicks[k] = 0.5 * np.array(
            [
                relative[2, 1] - relative[1, 2],
                relative[0, 2] - relative[2, 0],
                relative[1, 0] - relative[0, 1],
            ]
        )
    assert_allclose(kicks.var(axis=0), 2 * d_r * dt_s, rtol=0.03)
    assert_allclose(np.linalg.norm(plant.orientation_xyzw), 1.0, atol=1e-15)


NOISY = {
    "brownian_translation_m2ps": 1e-12,
    "brownian_rotation_rad2ps": 1e-2,
    "position_noise_m": 1e-6,
    "angle_noise_rad": 0.01,
    "latency_s": 0.03,
    "actuator_time_constant_s": 0.02,
    "flow_mps": (1e-6, 0, 0),
    "disturbance_omega_radps": (0, 0.01, 0),
    "thrust_efficiency": (1, 0.9, 1.1),
}


def trace(plant, steps=200):
    rows = []
    for k in range(steps):
        plant.step((30.0 * math.sin(0.05 * k), -10.0, 25.0), 0.005)
        measured = plant.measure()
        rows.append(
            np.concatenate(
                [
                    [plant.time_s],
                    plant.position_m,
                    plant.orientation_xyzw,
                    [measured.stamp_s],
                    measured.position_m,
                    measured.orientation_xyzw,
                ]
            )
        )
    return np.array(rows)


@pytest.mark.parametrize("model", ["rigid", "euler"])
def test_two_runs_with_one_seed_are_bit_identical(model):
    first = trace(make(model=model, seed=11, **NOISY))
    assert_array_equal(trace(make(model=model, seed=11, **NOISY)), first)
    assert not np.array_equal(trace(make(model=model, seed=12, **NOISY)), first)
    plant = make(model=model, seed=11, **NOISY)
    trace(plant, 50)
    plant.reset()
    assert_array_equal(trace(plant), first)


def test_measuring_does_not_change_the_truth():
    measured, unmeasured = make(seed=5, **NOISY), make(seed=5, **NOISY)
    for _ in range(100):
        measured.step((20.0, -5.0, 3.0), 0.01)
        measured.measure()
        unmeasured.step((20.0, -5.0, 3.0), 0.01)
    assert_array_equal(measured.position_m, unmeasured.position_m)
    assert_array_equal(measured.orientation_xyzw, unmeasured.orientation_xyzw)


def test_a_perfect_sensor_reports_the_truth_now():
    plant = make()
    plant.step((20.0, 5.0, -3.0), 0.1)
    measured = plant.measure()
    assert isinstance(measured, Measurement)
    assert measured.stamp_s == plant.time_s
    assert_array_equal(measured.position_m, plant.position_m)
    assert_array_equal(measured.orientation_xyzw, plant.orientation_xyzw)


def test_latency_reports_the_truth_of_latency_s_ago_at_the_frame_rate():
    plant = make(latency_s=0.05, pose_rate_hz=100.0)
    assert plant.measure().stamp_s == 0.0
    truth = {0: (plant.position_m, plant.orientation_xyzw)}
    for k in range(1, 301):
        plant.step((20.0, 5.0, -3.0), 0.001)
        truth[k] = (plant.position_m, plant.orientation_xyzw)
        measured = plant.measure()
        # Frames every 10 ms, each delivered 50 ms after its stamp; held in between.
        shown = 0 if k < 50 else 10 * ((k - 50) // 10)
        assert_allclose(measured.stamp_s, shown * 0.001, atol=1e-12)
        assert_array_equal(measured.position_m, truth[shown][0])
        assert_array_equal(measured.orientation_xyzw, truth[shown][1])
    assert plant.sensor.in_flight <= 6


def test_sensor_noise_has_the_configured_spread():
    plant = make(position_noise_m=2e-6, angle_noise_rad=0.02, pose_rate_hz=1000.0, seed=9)
    positions, angles = [], []
    for _ in range(5000):
        plant.step((10.0, 0.0, 0.0), 0.001)
        truth_position, truth_rotation = plant.position_m, plant.rotation
        measured = plant.measure()
        assert measured.stamp_s == plant.time_s
        positions.append(measured.position_m - truth_position)
        relative = truth_rotation.T @ quat_to_matrix(measured.orientation_xyzw)
        angles.append(
            0.5
            * np.array(
                [
                    relative[2, 1] - relative[1, 2],
                    relative[0, 2] - relative[2, 0],
                    relative[1, 0] - relative[0, 1],
                ]
            )
        )
        assert_allclose(np.linalg.norm(measured.orientation_xyzw), 1.0, atol=1e-15)
    assert_allclose(np.std(positions, axis=0), 2e-6, rtol=0.05)
    assert_allclose(np.std(angles, axis=0), 0.02, rtol=0.05)


def test_the_euler_model_reports_the_orientation_of_its_angles():
    plant = make(model="euler")
    plant.step((30.0, -10.0, 5.0), 0.4)
    _, omega = body_twist((30.0, -10.0, 5.0), PlantParams())
    roll, pitch, yaw = omega * 0.4
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    assert_allclose(plant.rotation, rz @ ry @ rx, atol=1e-14)


def test_state_arrays_are_copies():
    plant = make()
    plant.position_m[0] = 1.0
    plant.orientation_xyzw[3] = 5.0
    plant.rates_hz[1] = 3.0
    assert_array_equal(plant.position_m, 0.0)
    assert_array_equal(plant.orientation_xyzw, [0, 0, 0, 1])
    assert_array_equal(plant.rates_hz, 0.0)
