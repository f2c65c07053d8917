"""A re-alignment near the goal with a weak helix (shipped defaults): ALIGN's turn is a turn
in place of the actual helices (``in_place_rates``, with the estimated efficiencies). With
the nominal zero-sum rates the turn swam with helix 2 at 0.9 (net thrust ~2.5 Hz of one
helix, ~43 um/s, while turning at ~2.7 rad/s), so a robot that had swum a few um past the
goal circled it: the robustness map's case below (seed 6 of the held-out seeds 6-11), which
re-aligns since the estimator's efficiency sensitivities, then spent 43.7 s in ALIGN and
reached HOLD after 54.3 s (before both steps another case, seed 11 at 30 Hz with noise,
took 44.7 s)."""

import numpy as np

from helix_control.mission import Stage
from helix_experiments.experiments import resolve, run_setup

CASE = {
    "pose_rate_hz": 60.0,
    "latency_s": 0.1,
    "latency_jitter_s": 0.02,
    "thrust_efficiency": "1,0.9,1",
    "seed": 6,
}


def test_a_realignment_near_the_goal_with_a_weak_helix_turns_in_place():
    trace, metrics = run_setup(resolve("fig6", overrides=CASE))
    stages = trace.arrays()["stage"]
    swim = np.flatnonzero(stages == int(Stage.SWIM))
    assert swim.size and (stages[swim[0] :] == int(Stage.ALIGN)).any(), "no re-alignment"
    assert metrics["converged"], metrics["stage_times_s"]
    assert metrics["stage_times_s"]["ALIGN"] < 3.0
    assert metrics["total_time_s"] <= 16.0
    assert metrics["final_position_error_m"] <= 10e-6
    assert metrics["final_heading_error_deg"] <= 0.1
