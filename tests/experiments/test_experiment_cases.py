"""The headless experiments: what the paper's cases must show, metrics, the CLIs."""

import json
import math

import numpy as np
import pytest

from helix_experiments import experiment, paper_figures
from helix_experiments.experiments import (
    CASES,
    Trace,
    resolve,
    resolve_random,
    run_random,
    run_setup,
    split_overrides,
    trace_metrics,
)


@pytest.fixture(scope="module")
def fig6_runs():
    return {mode: run_setup(resolve("fig6", mode=mode))[1] for mode in ("steer", "paper")}


@pytest.mark.parametrize("mode", ["steer", "paper"])
def test_fig6_mission_meets_the_tolerances(fig6_runs, mode):
    m = fig6_runs[mode]
    assert m["converged"]
    assert m["final_position_error_m"] <= 10e-6
    assert m["final_heading_error_deg"] <= 0.1
    assert set(m["stage_times_s"]) >= {"ALIGN", "SWIM", "ORIENT"}


def test_fig6_steer_mode_is_the_faster_and_within_12_s(fig6_runs):
    assert fig6_runs["steer"]["total_time_s"] <= 12.0
    assert fig6_runs["steer"]["total_time_s"] < fig6_runs["paper"]["total_time_s"]


def test_disturbance_p_keeps_a_steady_state_error_and_proposed_removes_it():
    p = run_setup(resolve("fig3"))[1]
    proposed = run_setup(resolve("fig5a"))[1]
    assert p["law"] == "p" and proposed["law"] == "proposed"
    assert p["steady_state_error_deg"] >= 0.5
    assert proposed["steady_state_error_deg"] < 0.05


def test_without_the_disturbance_p_has_no_steady_state_error():
    m = run_setup(resolve("fig3", overrides={"disturbance_omega_radps": "0,0,0"}))[1]
    assert m["steady_state_error_deg"] < 0.01


@pytest.mark.parametrize("case, law", [("fig4", "fuzzy_pi"), ("fig5b", "proposed"), ("fig5b", "p")])
def test_180_degrees_does_not_stall(case, law):
    trace, m = run_setup(resolve(case, law))
    errors = np.degrees(trace.arrays()["heading_error_rad"])
    assert errors[0] == pytest.approx(180.0)
    assert errors[50] < 179.0  # moving after half a second
    assert m["final_heading_error_deg"] < 0.1


def test_random_subset_converges_within_20_s():
    params, sim = resolve_random()
    result = run_random(params, sim, count=12, seed=3)
    assert result["converged"] == 12
    assert result["worst"]["time_to_0p1_deg_s"] < 20.0
    assert result["worst"]["final_position_error_m"] < 1e-12  # pure rotations


def test_metrics_on_a_hand_made_trace():
    trace = Trace()
    target = np.array([1.0, 0.0, 0.0])
    for k, angle_deg in enumerate([10.0, 5.0, 0.9, -0.3, 0.2, 0.05]):
        a = math.radians(angle_deg)
        trace.time_s.append(0.1 * k)
        trace.position_m.append(np.zeros(3))
        trace.approach.append(np.array([math.cos(a), math.sin(a), 0.0]))
        trace.rates_hz.append(np.array([1.0, -0.5, -0.5]))
        trace.heading_error_rad.append(abs(a))
        trace.approach_error_rad.append(abs(a))
        trace.kp.append(0.0)
        trace.ki.append(0.0)
        trace.stage.append(3)
        trace.law.append("p")
    m = trace_metrics(trace, target, (0, 0, 0), math.radians(0.1))
    assert m["rise_time_s"] == pytest.approx(0.2)  # first at <= 1 deg
    assert m["settling_time_s"] == pytest.approx(0.3)  # within 0.5 deg from 0.3 s on
    assert m["time_to_0p1_deg_s"] == pytest.approx(0.5)
    assert m["overshoot_deg"] == pytest.approx(0.3)
    assert m["effort"] == pytest.approx(2.0 * 0.5)
    assert m["total_time_s"] == pytest.approx(0.5)


def test_overrides_are_routed_to_plant_and_mission():
    sim, mission = split_overrides({"c1": "0.02", "p_gain": "60", "omega_max_hz": "40"})
    assert sim == {"c1": "0.02", "omega_max_hz": "40"}
    assert mission == {"p_gain": "60", "omega_max_hz": "40"}
    setup = resolve("fig6", overrides={"omega_max_hz": "40"})
    assert setup.sim.plant.omega_max_hz == 40.0 and setup.params.omega_max_hz == 40.0
    with pytest.raises(ValueError, match="unknown parameter"):
        split_overrides({"warp": 9})


def test_cases_are_the_papers():
    assert CASES["fig6"].goal_position_m == (-0.010, -0.015, 0.020)
    assert np.allclose(np.linalg.norm(CASES["fig6"].target_approach), 1.0)
    assert CASES["fig3"].law == "p" and CASES["fig4"].law == "fuzzy_pi"


def test_experiment_cli_json(capsys):
    assert experiment.main(["fig5b", "--json", "--duration", "3"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in (
        "rise_time_s",
        "settling_time_s",
        "final_heading_error_deg",
        "overshoot_deg",
        "stage_times_s",
        "final_position_error_m",
        "total_time_s",
        "effort",
    ):
        assert key in result
    assert result["case"] == "fig5b" and result["duration_s"] == pytest.approx(3.0)


def test_experiment_cli_random_table(capsys):
    assert experiment.main(["random", "--count", "2", "--law", "p"]) == 0
    out = capsys.readouterr().out
    assert "worst.time_to_0p1_deg_s" in out and "converged" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["fig6", "--param", "nope=1"], "unknown parameter"),
        (["fig6", "--param", "p_gain"], "NAME=VALUE"),
        (["fig6", "--param", "p_gain=-3"], "p_gain must be in"),
        (["fig9"], "invalid choice"),
    ],
)
def test_experiment_cli_errors_exit_2(capsys, argv, message):
    assert experiment.main(argv) == 2
    assert message in capsys.readouterr().err


def test_paper_figures_tables_render():
    # The full run is a CLI job; here only the table code on a tiny stand-in of its data.
    _, m = run_setup(resolve("fig5b"), duration_s=2.0)
    data = {
        "runs": {("fig5b", "proposed", None): (None, m)},
        "variants": {("paper Kp/Ki ranges", "fig5b"): (None, m)},
        "randoms": {
            "proposed": {
                "converged": 1,
                "count": 1,
                "worst": {
                    "time_to_0p1_deg_s": 1.0,
                    "final_heading_error_deg": 0.01,
                    "overshoot_deg": 0.0,
                    "rise_time_s": 0.5,
                },
            }
        },
        "random_count": 1,
    }
    text = paper_figures.tables_markdown(data)
    assert "| fig5b | proposed | - |" in text
    assert "1/1" in text
