"""The fuzzy gain scheduler: exact vs skfuzzy.control, vs a per-rule reference, fast path."""

import math

import numpy as np
import pytest
import skfuzzy
from numpy.testing import assert_allclose

from helix_control.fuzzy import (
    ERROR_TERMS,
    KI_TABLE,
    KI_TERMS,
    KP_TABLE,
    KP_TERMS,
    RATE_TERMS,
    FuzzySpec,
    GainSurface,
    control_system,
    exact_gains,
    uniform_terms,
)

SPEC = FuzzySpec()  # default universes: sin(6 deg) and 0.15 /s


def _random_inputs(spec, count, seed, margin=0.1):
    rng = np.random.default_rng(seed)
    e = rng.uniform(-margin * spec.error_max, (1 + margin) * spec.error_max, count)
    r = rng.uniform(-(1 + margin), 1 + margin, count) * spec.error_rate_max_per_s
    return e, r


def _reference(spec, e, r):
    """Straightforward Mamdani, rule by rule (any implication), skfuzzy membership + defuzz."""
    e = min(max(e, 0.0), spec.error_max)
    r = min(max(r, -spec.error_rate_max_per_s), spec.error_rate_max_per_s)
    error_terms = uniform_terms(0.0, spec.error_max, 4)
    rate_terms = uniform_terms(-spec.error_rate_max_per_s, spec.error_rate_max_per_s, 7)
    outputs = []
    for table, names, out_range in (
        (KP_TABLE, KP_TERMS, spec.kp_range),
        (KI_TABLE, KI_TERMS, spec.ki_range),
    ):
        universe = np.linspace(*out_range, spec.output_points)
        out_terms = uniform_terms(*out_range, len(names))
        aggregate = np.zeros_like(universe)
        for row in range(7):
            for col in range(4):
                strength = min(
                    skfuzzy.trimf(np.array([r]), rate_terms[row])[0],
                    skfuzzy.trimf(np.array([e]), error_terms[col])[0],
                )
                mf = skfuzzy.trimf(universe, out_terms[names.index(table[row][col])])
                implied = strength * mf if spec.implication == "product" else np.fmin(strength, mf)
                aggregate = np.fmax(aggregate, implied)
        outputs.append(skfuzzy.defuzz(universe, aggregate, "centroid"))
    return outputs


def test_tables_use_only_declared_terms_and_have_paper_shape():
    for table, terms in ((KP_TABLE, KP_TERMS), (KI_TABLE, KI_TERMS)):
        assert len(table) == len(RATE_TERMS)
        assert all(len(row) == len(ERROR_TERMS) for row in table)
        assert {name for row in table for name in row} <= set(terms)
    # The five rules spelled out in the paper's text.
    rate, err = RATE_TERMS.index, ERROR_TERMS.index
    assert KP_TABLE[rate("NB")][err("PS")] == "B"
    assert KP_TABLE[rate("NS")][err("PM")] == "S"
    assert KP_TABLE[rate("ZO")][err("PB")] == "SS"
    assert KP_TABLE[rate("PS")][err("PS")] == "S"
    assert KP_TABLE[rate("PB")][err("ZO")] == "BB"


def test_uniform_terms_are_spread_evenly_with_half_triangles_at_the_ends():
    terms = uniform_terms(0.0, 25.0, 6)
    assert_allclose(terms[:, 1], [0, 5, 10, 15, 20, 25])
    assert_allclose(terms[0], [0, 0, 5])
    assert_allclose(terms[-1], [20, 25, 25])
    x = np.linspace(0, 25, 251)
    total = sum(skfuzzy.trimf(x, abc) for abc in terms)
    assert_allclose(total, 1.0, atol=1e-12)  # a partition of unity


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # inside skfuzzy.control
def test_exact_min_matches_skfuzzy_control_on_500_random_inputs():
    from skfuzzy import control as ctrl

    spec = FuzzySpec(implication="min")
    simulation = ctrl.ControlSystemSimulation(control_system(spec))
    e, r = _random_inputs(spec, 500, seed=1)
    expected = []
    for ei, ri in zip(e, r):
        simulation.input["error_abs"] = ei
        simulation.input["error_rate"] = ri
        simulation.compute()
        expected.append((simulation.output["kp"], simulation.output["ki"]))
    expected = np.array(expected)
    kp, ki = exact_gains(spec, e, r)
    assert np.max(np.abs(kp - expected[:, 0])) <= 1e-6 * 25.0
    assert np.max(np.abs(ki - expected[:, 1])) <= 1e-6 * 2.0


@pytest.mark.parametrize("implication", ["product", "min"])
def test_exact_matches_the_per_rule_reference(implication):
    spec = FuzzySpec(implication=implication, output_points=301)
    e, r = _random_inputs(spec, 60, seed=2)
    kp, ki = exact_gains(spec, e, r)
    expected = np.array([_reference(spec, ei, ri) for ei, ri in zip(e, r)])
    # min: the exact path adds the cut points to the universe (as skfuzzy.control does),
    # the reference does not, so they agree to the universe's resolution only.
    tolerance = 1e-9 if implication == "product" else 2e-3
    assert_allclose(kp, expected[:, 0], atol=tolerance * 25.0)
    assert_allclose(ki, expected[:, 1], atol=tolerance * 2.0)


def test_product_and_min_differ():
    e, r = _random_inputs(SPEC, 50, seed=3)
    kp_product, _ = exact_gains(SPEC, e, r)
    kp_min, _ = exact_gains(FuzzySpec(implication="min"), e, r)
    assert np.max(np.abs(kp_product - kp_min)) > 0.1


def test_corner_values_follow_the_tables():
    # At a term peak only one rule fires, so the output is that term's centroid.
    kp, ki = exact_gains(SPEC, [0.0, SPEC.error_max], [0.0, 0.0])
    step = 5.0
    assert kp[0] == pytest.approx(15.0, abs=1e-9)  # ZO, ZO -> M
    assert kp[1] == pytest.approx(5.0, abs=1e-9)  # PB, ZO -> SS
    assert ki[0] == pytest.approx(0.0, abs=1e-9)  # ZO, ZO -> ZO
    assert ki[1] == pytest.approx(2.0 / 3.0, abs=1e-9)  # PB, ZO -> PM
    kp_bb, _ = exact_gains(SPEC, 0.0, SPEC.error_rate_max_per_s)  # ZO, PB -> BB (half)
    assert kp_bb == pytest.approx(25.0 - step / 3.0, abs=1e-9)


def test_inputs_outside_the_universes_are_clipped():
    kp, ki = exact_gains(SPEC, [-1.0, 10.0], [-5.0, 5.0])
    kp_edge, ki_edge = exact_gains(
        SPEC, [0.0, SPEC.error_max], [-SPEC.error_rate_max_per_s, SPEC.error_rate_max_per_s]
    )
    assert_allclose(kp, kp_edge)
    assert_allclose(ki, ki_edge)


@pytest.mark.parametrize("implication", ["product", "min"])
def test_fast_path_within_half_a_percent_everywhere(implication):
    spec = FuzzySpec(error_max=0.01, error_rate_max_per_s=0.05, implication=implication)
    surface = GainSurface(spec)
    # A dense grid that includes points between the table's nodes, plus random points
    # concentrated where the surface is most curved (small |E|).
    # (The min variant's exact evaluation is slower, so it gets a coarser check.)
    n = 1 if implication == "product" else 2
    grid_e, grid_r = np.meshgrid(np.linspace(0, 1, 156 // n + 1), np.linspace(-1, 1, 300 // n + 1))
    rng = np.random.default_rng(4)
    e = np.concatenate(
        [grid_e.ravel(), rng.uniform(0, 0.1, 8000 // n), rng.uniform(0, 1, 8000 // n)]
    )
    r = np.concatenate([grid_r.ravel(), rng.uniform(-1, 1, 16000 // n)])
    e, r = e * spec.error_max, r * spec.error_rate_max_per_s
    kp, ki = exact_gains(spec, e, r)
    fast = np.array([surface.gains(a, b) for a, b in zip(e, r)])
    assert np.max(np.abs(fast[:, 0] - kp)) <= 0.005 * 25.0
    assert np.max(np.abs(fast[:, 1] - ki)) <= 0.005 * 2.0


def test_fast_path_scales_with_the_output_ranges_and_clips():
    scaled = FuzzySpec(kp_range=(0.0, 250.0), ki_range=(-10.0, 10.0))
    base, big = GainSurface(SPEC), GainSurface(scaled)
    for e, r in ((0.01, 0.02), (0.05, -0.1), (0.2, 0.3), (-1.0, -1.0)):
        kp, ki = base.gains(e, r)
        assert_allclose(big.gains(e, r), (10 * kp, 10 * ki), rtol=1e-12)
    assert base.gains(-1.0, -1.0) == base.gains(0.0, -SPEC.error_rate_max_per_s)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"error_max": 0.0}, "error_max"),
        ({"error_rate_max_per_s": math.inf}, "error_rate_max_per_s"),
        ({"kp_range": (5.0, 1.0)}, "kp_range"),
        ({"implication": "sum"}, "implication"),
        ({"output_points": 100}, "output_points"),
    ],
)
def test_spec_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FuzzySpec(**kwargs)


def test_surface_resolution_validation():
    with pytest.raises(ValueError, match="multiple of 6"):
        GainSurface(SPEC, error_cells=10)


def test_control_system_refuses_product():
    with pytest.raises(ValueError, match="min implication"):
        control_system(SPEC)
