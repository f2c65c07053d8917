"""Parameters: defaults as printed, validation, the flat namespace."""

import dataclasses
import math

import pytest
from numpy.testing import assert_allclose

from helix_core.kinematics import PlantParams
from helix_sim.params import (
    PARAMETERS,
    DisturbanceParams,
    SensorParams,
    SimConfig,
    config_from_overrides,
    config_to_flat,
)


def test_defaults_are_the_printed_coefficients_and_all_disturbances_are_off():
    config = SimConfig()
    plant = config.plant
    assert (plant.c1, plant.c2, plant.c3, plant.c4) == (0.0213, 0.0227, 0.0184, 0.0160)
    assert plant.omega_max_hz == 50.0 and plant.model == "rigid" and not plant.printed_yaw_sign
    assert config.disturbance == DisturbanceParams(
        flow_mps=(0, 0, 0),
        disturbance_omega_radps=(0, 0, 0),
        thrust_efficiency=(1, 1, 1),
        brownian_translation_m2ps=0,
        brownian_rotation_rad2ps=0,
        actuator_time_constant_s=0,
    )
    assert config.sensor == SensorParams(pose_rate_hz=100.0, latency_s=0.0, position_noise_m=0.0)
    assert config.sensor.is_perfect
    assert config.seed == 0


def test_millimetre_lengths_convert_to_si():
    plant = PlantParams(c1=0.0213, helix_offset_mm=0.5)
    assert_allclose(plant.c1_m_per_s_per_hz, 2.13e-5, rtol=1e-15)
    assert_allclose(plant.helix_offset_m, 5e-4, rtol=1e-15)


@pytest.mark.parametrize(
    "kind, kwargs, match",
    [
        (PlantParams, {"c1": math.nan}, r"c1 must be in \(0, 1\] mm/s/Hz, got nan"),
        (PlantParams, {"c4": "0.1"}, "c4 must be a number"),
        (PlantParams, {"omega_max_hz": 0.0}, r"omega_max_hz must be in \(0, 1000\] Hz"),
        (PlantParams, {"omega_max_hz": -5.0}, r"omega_max_hz must be in \(0, 1000\] Hz"),
        (PlantParams, {"helix_offset_mm": 0.0}, r"helix_offset_mm must be in \(0, 10\] mm"),
        (PlantParams, {"model": "quaternion"}, "model must be one of rigid, euler"),
        (PlantParams, {"printed_yaw_sign": 1}, "printed_yaw_sign must be true or false"),
        (DisturbanceParams, {"flow_mps": (0.0, 1.0)}, "flow_mps must be 3 numbers"),
        (DisturbanceParams, {"flow_mps": "0,0,0"}, "flow_mps must be 3 numbers"),
        (
            DisturbanceParams,
            {"disturbance_omega_radps": (0, math.inf, 0)},
            r"disturbance_omega_radps\[1\] must be in \[-10, 10\] rad/s, got inf",
        ),
        (
            DisturbanceParams,
            {"thrust_efficiency": (1, -0.1, 1)},
            r"thrust_efficiency\[1\] must be in \[0, 2\], got -0.1",
        ),
        (DisturbanceParams, {"brownian_translation_m2ps": -1e-12}, r"must be in \[0, 1e-09\]"),
        (DisturbanceParams, {"brownian_rotation_rad2ps": math.nan}, "got nan"),
        (DisturbanceParams, {"actuator_time_constant_s": -0.01}, r"must be in \[0, 10\] s"),
        (SensorParams, {"position_noise_m": -1e-6}, r"position_noise_m must be in \[0, 0.001\] m"),
        (
            SensorParams,
            {"angle_noise_rad": math.nan},
            r"angle_noise_rad must be in \[0, 0.5\] rad, got nan",
        ),
        (SensorParams, {"latency_s": -0.1}, r"latency_s must be in \[0, 10\] s"),
        (SimConfig, {"seed": -1}, r"seed must be in \[0, 2.14748e\+09\]"),
        (SimConfig, {"seed": 1.5}, "seed must be an integer"),
        (SimConfig, {"plant": DisturbanceParams()}, "plant must be a PlantParams"),
    ],
)
def test_invalid_values_raise_a_clear_error(kind, kwargs, match):
    with pytest.raises(ValueError, match=match):
        kind(**kwargs)


def test_vectors_are_stored_as_float_tuples_and_params_are_frozen():
    disturbance = DisturbanceParams(flow_mps=[0, 0.001, 0.002])
    assert disturbance.flow_mps == (0.0, 0.001, 0.002) and isinstance(disturbance.flow_mps, tuple)
    with pytest.raises(dataclasses.FrozenInstanceError):
        disturbance.flow_mps = (0.0, 0.0, 0.0)


def test_parameter_names_are_exactly_the_dataclass_fields():
    fields = {
        f.name
        for kind in (PlantParams, DisturbanceParams, SensorParams)
        for f in dataclasses.fields(kind)
    } | {"seed"}
    names = [spec.name for spec in PARAMETERS]
    assert len(names) == len(set(names))
    assert set(names) == fields
    assert config_to_flat(SimConfig()) == {spec.name: spec.default for spec in PARAMETERS}


@pytest.mark.parametrize(
    "name, text, value",
    [
        ("c3", "0.05", 0.05),
        ("omega_max_hz", "25", 25.0),
        ("model", "euler", "euler"),
        ("printed_yaw_sign", "true", True),
        ("printed_yaw_sign", "0", False),
        ("flow_mps", "0,0.05,0", (0.0, 0.05, 0.0)),
        ("flow_mps", "[0, 0.05, 0]", (0.0, 0.05, 0.0)),
        ("thrust_efficiency", "1 0.9 1.1", (1.0, 0.9, 1.1)),
        ("latency_s", "0.02", 0.02),
        ("seed", "42", 42),
    ],
)
def test_overrides_parse_strings(name, text, value):
    assert config_to_flat(config_from_overrides({name: text}))[name] == value


def test_overrides_accept_typed_values_and_keep_the_base():
    base = config_from_overrides({"c1": 0.03, "seed": 7})
    config = config_from_overrides({"flow_mps": (1e-6, 0, 0), "angle_noise_rad": 0.01}, base)
    flat = config_to_flat(config)
    assert flat["c1"] == 0.03 and flat["seed"] == 7
    assert flat["flow_mps"] == (1e-6, 0.0, 0.0) and flat["angle_noise_rad"] == 0.01
    assert config_from_overrides(config_to_flat(config)) == config


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"c5": "1"}, r"unknown parameter\(s\) c5; known: c1, c2, c3, c4, helix_offset_mm"),
        ({"c1": "fast"}, "c1: cannot read 'fast' as float"),
        ({"seed": "1.5"}, "seed: cannot read '1.5' as int"),
        ({"printed_yaw_sign": "maybe"}, "printed_yaw_sign: cannot read 'maybe' as bool"),
        ({"flow_mps": "1,2"}, "flow_mps must be 3 numbers"),
        ({"flow_mps": "1,x,2"}, "flow_mps: cannot read"),
        ({"omega_max_hz": "-1"}, r"omega_max_hz must be in \(0, 1000\] Hz"),
        ({"model": "magic"}, "model must be one of"),
    ],
)
def test_bad_overrides_raise(overrides, match):
    with pytest.raises(ValueError, match=match):
        config_from_overrides(overrides)


def test_every_number_has_a_finite_range_that_holds_its_default():
    for spec in PARAMETERS:
        if spec.type_name in ("float", "int") or spec.is_array:
            assert math.isfinite(spec.low) and math.isfinite(spec.high), spec.name
            assert spec.check(spec.default) == spec.default


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"c1": "-1"}, r"c1 must be in \(0, 1\] mm/s/Hz, got -1"),
        ({"latency_s": "1e9"}, r"latency_s must be in \[0, 10\] s, got 1000000000"),
        ({"thrust_efficiency": "1,1,1e9"}, r"thrust_efficiency\[2\] must be in \[0, 2\]"),
    ],
)
def test_values_outside_the_range_are_refused_and_a_good_one_is_taken(overrides, match):
    with pytest.raises(ValueError, match=match):
        config_from_overrides(overrides)
    name = next(iter(overrides))
    good = {"c1": "0.03", "latency_s": "0.05", "thrust_efficiency": "1,1,0.9"}[name]
    assert config_to_flat(config_from_overrides({name: good}))[name] == PARAMETERS[
        [s.name for s in PARAMETERS].index(name)
    ].parse(good)
