"""Orientation laws: saturation, P, PI with anti-windup, fuzzy-PI, the proposed switch."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helix_control.fuzzy import FuzzySpec, GainSurface
from helix_control.geometry import helix_errors
from helix_control.laws import (
    FuzzyPILaw,
    PILaw,
    PLaw,
    SwitchedLaw,
    bias_cancelling_rates,
    in_place_rates,
    pi_output,
    pi_state_update,
    saturate_about,
    saturate_rates,
)
from helix_core.kinematics import PlantParams, body_twist_floats
from helix_core.rotations import matrix_from_x_axis

SPEC = FuzzySpec(
    error_max=math.sin(math.radians(0.2)), error_rate_max_per_s=5 * math.sin(math.radians(0.2))
)


def _fuzzy(kp_scale=24.0, ki_scale=1000.0):
    return FuzzyPILaw(SPEC, kp_scale, ki_scale, 50.0, 0.05, 0.1, GainSurface(SPEC))


def _errors(angle_deg, azimuth=0.3):
    target = [
        math.cos(math.radians(angle_deg)),
        math.sin(math.radians(angle_deg)) * math.cos(azimuth),
        math.sin(math.radians(angle_deg)) * math.sin(azimuth),
    ]
    return helix_errors(np.eye(3), target)


@pytest.mark.parametrize(
    "rates, expected",
    [
        ([10.0, -4.0, -6.0], [10.0, -4.0, -6.0]),
        ([100.0, -40.0, -60.0], [50.0, -20.0, -30.0]),
        ([-30.0, 90.0, -60.0], [-50.0 / 3, 50.0, -100.0 / 3]),
    ],
)
def test_saturate_rates_scales_and_keeps_the_zero_sum(rates, expected):
    out = saturate_rates(rates, 50.0)
    assert_allclose(out, expected)
    assert sum(out) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    "common, deviation, expected",
    [
        (40.0, [5.0, -2.5, -2.5], [45.0, 37.5, 37.5]),
        (40.0, [20.0, -10.0, -10.0], [50.0, 35.0, 35.0]),  # deviation halved
        (50.0, [20.0, -10.0, -10.0], [50.0, 50.0, 50.0]),  # no headroom at all
        (70.0, [0.0, 0.0, 0.0], [50.0, 50.0, 50.0]),  # common clipped
    ],
)
def test_saturate_about_keeps_the_sum_and_the_limit(common, deviation, expected):
    out = saturate_about(common, deviation, 50.0)
    assert_allclose(out, expected)
    assert np.max(np.abs(out)) <= 50.0 + 1e-12


def test_pi_split_output_and_state_update():
    assert pi_output(2.0, 0.5, 0.25) == pytest.approx(1.0)
    # ki * e * dt plus back-calculation (sat - unsat) / T * dt.
    assert pi_state_update(0.5, 0.25, 4.0, 0.1, -1.0, 0.5) == pytest.approx(0.5 + 0.1 - 0.2)


def test_p_law_is_proportional_then_saturated():
    law = PLaw(50.0, 50.0)
    e = _errors(3.0)
    assert_allclose(law.update(e, 0.01), 50.0 * e)
    big = law.update(_errors(120.0, azimuth=math.pi / 2), 0.01)  # |E1| = 1
    assert np.max(np.abs(big)) == pytest.approx(50.0)
    assert sum(big) == pytest.approx(0.0, abs=1e-12)
    assert law.gains == (50.0, 0.0) and law.active == "p"


def test_pi_law_integrates_and_its_windup_is_bounded():
    law = PILaw(100.0, 100.0, 50.0, 0.1)
    e = _errors(2.0)
    first = law.update(e, 0.01)
    second = law.update(e, 0.01)
    assert_allclose(np.subtract(second, first), 100.0 * 0.01 * e, rtol=1e-9)
    # Held at a large error the output saturates; back-calculation keeps the integral near
    # the saturation point instead of growing ~ ki * e * t without bound.
    big = _errors(60.0)
    for _ in range(2000):
        rates = law.update(big, 0.01)
    assert np.max(np.abs(rates)) == pytest.approx(50.0)
    assert np.max(np.abs(law._integral_hz)) < 50.0
    law.reset()
    assert_allclose(law.update(e, 0.01), 100.0 * e)


def test_fuzzy_pi_has_two_controllers_and_w3_closes_the_sum():
    law = _fuzzy()
    e = _errors(0.1)
    rates = law.update(e, 0.0)
    assert rates[2] == pytest.approx(-rates[0] - rates[1])
    (kp1, _), (kp2, _) = law.gains_per_controller
    assert rates[0] == pytest.approx(kp1 * e[0])
    assert rates[1] == pytest.approx(kp2 * e[1])
    assert 0.0 < kp1 <= 25.0 * 24.0


def test_fuzzy_pi_integral_starts_at_zero_and_dt_zero_freezes_it():
    law = _fuzzy()
    e = _errors(0.1)
    law.update(e, 0.01)
    law.update(e, 0.01)
    assert law.integrals_hz != (0.0, 0.0)
    frozen = law.integrals_hz
    law.update(e, 0.0)
    assert law.integrals_hz == frozen
    law.reset()
    assert law.integrals_hz == (0.0, 0.0)


@pytest.mark.parametrize("reset", [True, False])
def test_fuzzy_pi_integral_is_zeroed_at_the_first_crossing_only_if_asked(reset):
    law = FuzzyPILaw(SPEC, 24.0, 1000.0, 50.0, 0.05, 0.1, GainSurface(SPEC), reset)
    e = _errors(0.1)
    for _ in range(3):
        law.update(e, 0.01)
    wound_up = law.integrals_hz
    assert all(i != 0.0 for i in wound_up)
    law.update(-e, 0.01)  # both errors change sign: the overshoot
    after = law.integrals_hz
    for k in range(2):
        if reset:
            # Zeroed, then this step's ki * e * dt only (opposite sign to the wound-up part).
            assert abs(after[k]) < abs(wound_up[k]) and after[k] * wound_up[k] < 0.0
        else:
            assert after[k] * wound_up[k] > 0.0
    for _ in range(3):
        law.update(e, 0.01)
    law.update(-e, 0.01)  # a second crossing keeps the integral either way
    assert law.integrals_hz != (0.0, 0.0)
    kept = law.integrals_hz
    law.update(e, 0.0)
    assert law.integrals_hz == kept


def test_fuzzy_pi_scales_multiply_the_gains():
    base, scaled = _fuzzy(1.0, 1.0), _fuzzy(3.0, 7.0)
    e = _errors(0.15)
    base.update(e, 0.0)
    scaled.update(e, 0.0)
    assert_allclose(scaled.gains, (3.0 * base.gains[0], 7.0 * base.gains[1]))


def test_fuzzy_pi_rejects_bad_settings():
    with pytest.raises(ValueError, match="kp_scale"):
        FuzzyPILaw(SPEC, 0.0, 1.0, 50.0, 0.05, 0.1)


def test_switched_law_uses_p_outside_and_fuzzy_inside_with_hysteresis():
    law = SwitchedLaw(PLaw(500.0, 50.0), _fuzzy(), math.radians(6.0), math.radians(0.5))
    law.update(_errors(30.0), 0.01)
    assert law.active == "p"
    law.update(_errors(5.9), 0.01)
    assert law.active == "fuzzy_pi"
    law.update(_errors(6.3), 0.01)  # inside the hysteresis band: stays fuzzy
    assert law.active == "fuzzy_pi"
    law.update(_errors(6.6), 0.01)
    assert law.active == "p"


def test_switched_law_resets_the_fuzzy_integral_on_every_entry():
    law = SwitchedLaw(PLaw(500.0, 50.0), _fuzzy(), math.radians(6.0), 0.0)
    for _ in range(20):
        law.update(_errors(1.0), 0.01)
    assert law.fine.integrals_hz != (0.0, 0.0)
    law.update(_errors(20.0), 0.01)
    law.update(_errors(1.0), 0.01)  # re-entry: reset, then one step of integration
    assert max(abs(v) for v in law.fine.integrals_hz) < 1.0


@pytest.mark.parametrize(
    "make", [lambda: PLaw(50.0, 50.0), lambda: PILaw(80.0, 50.0, 50.0, 0.1), _fuzzy]
)
def test_every_law_gives_a_pure_rotation_within_the_limit(make):
    """... as three plain floats (the per-pose path builds no arrays)."""
    law = make()
    rng = np.random.default_rng(5)
    for _ in range(50):
        target = rng.standard_normal(3)
        rotation = matrix_from_x_axis(rng.standard_normal(3))
        rates = law.update(helix_errors(rotation, target), 0.01)
        assert isinstance(rates, tuple) and [type(v) for v in rates] == [float] * 3
        assert sum(rates) == pytest.approx(0.0, abs=1e-9)
        assert np.max(np.abs(rates)) <= 50.0 + 1e-9


@pytest.mark.parametrize("rates", [(0.0, 0.0, 0.0), (1.5, -0.5, -1.0), (20.0, 25.0, 30.0)])
def test_bias_cancelling_rates_turn_the_bias_away_and_keep_the_sum(rates):
    plant = PlantParams()
    bias = (0.3, 0.05, -0.02)  # rad/s, body frame; the roll (x) is left alone
    out = bias_cancelling_rates(rates, bias, plant, 1.0, 50.0)
    _, (_, wy, wz) = body_twist_floats(*rates, plant)
    _, (_, oy, oz) = body_twist_floats(*out, plant)
    assert oy + bias[1] == pytest.approx(wy) and oz + bias[2] == pytest.approx(wz)
    assert sum(out) == pytest.approx(sum(rates))
    half = bias_cancelling_rates(rates, bias, plant, 0.5, 50.0)
    _, (_, hy, _) = body_twist_floats(*half, plant)
    assert hy == pytest.approx(wy - 0.5 * bias[1])


def test_bias_cancelling_rates_cancel_the_bias_on_the_actual_helices():
    """With the helices' efficiencies given, the rates the actual helices make (efficiency x
    rate) turn the bias away and have zero net thrust; the nominal cancel on those helices
    leaves part of the bias."""
    plant, bias, efficiency = PlantParams(), (0.0, 0.05, -0.02), (0.8, 1.1, 0.9)
    out = bias_cancelling_rates((0.0, 0.0, 0.0), bias, plant, 1.0, 50.0, efficiency)
    (vx, _, _), (_, oy, oz) = body_twist_floats(*(e * w for e, w in zip(efficiency, out)), plant)
    assert (oy, oz) == pytest.approx((-bias[1], -bias[2]))
    assert vx == pytest.approx(0.0, abs=1e-15)
    nominal = bias_cancelling_rates((0.0, 0.0, 0.0), bias, plant, 1.0, 50.0)
    _, (_, ny, _) = body_twist_floats(*(e * w for e, w in zip(efficiency, nominal)), plant)
    assert ny != pytest.approx(-bias[1], rel=0.05)  # 9 % of it left


@pytest.mark.parametrize("efficiency", [(1.0, 0.9, 1.0), (0.8, 1.1, 0.9)])
def test_in_place_rates_turn_the_actual_helices_without_thrust(efficiency):
    """A zero-sum turn: on the actual helices (efficiency x rate) it has zero net thrust and
    the nominal turn's axis; without the correction a weak helix makes it swim."""
    plant, rates = PlantParams(), (40.0, -25.0, -15.0)
    out = in_place_rates(rates, efficiency, 50.0)
    (vx, _, _), turn = body_twist_floats(*(e * w for e, w in zip(efficiency, out)), plant)
    _, nominal_turn = body_twist_floats(*rates, plant)
    assert vx == pytest.approx(0.0, abs=1e-15)
    assert_allclose(np.cross(turn, nominal_turn), 0.0, atol=1e-15)
    assert np.dot(turn, nominal_turn) > 0.0
    (drift, _, _), _ = body_twist_floats(*(e * w for e, w in zip(efficiency, rates)), plant)
    assert abs(drift) > 1e-5  # m/s: the uncorrected turn swims


def test_in_place_rates_keep_equal_helices_and_the_limit():
    rates = (50.0, -25.0, -25.0)
    assert in_place_rates(rates, (0.8, 0.8, 0.8), 50.0) == pytest.approx(rates)
    out = in_place_rates(rates, (1.0, 0.25, 1.0), 50.0)  # helix 2 would need 75 Hz
    assert max(np.abs(out)) == pytest.approx(50.0)
    assert out[1] == pytest.approx(4.0 * out[2])  # all scaled together: the ratios kept


def test_bias_cancelling_rates_respect_the_limit():
    out = bias_cancelling_rates((50.0, 50.0, 50.0), (0.0, 0.5, 0.0), PlantParams(), 1.0, 50.0)
    assert max(np.abs(out)) <= 50.0 + 1e-9
    assert sum(out) == pytest.approx(150.0)  # the swim kept; no room left for the turn
