"""The main job's summary is the one metrics function applied to the controller states: a
headless Fig. 6 run, turned into states and poses as the graph delivers them, gives exactly
the metrics of `experiment fig6`. ROS-free."""

from __future__ import annotations

import pytest

from helix_bringup.summary import (
    PoseSample,
    StateSample,
    format_summary,
    graph_metrics,
    pose_at,
)
from helix_control.mission import Stage
from helix_core.rotations import matrix_from_x_axis, matrix_to_quat
from helix_experiments.experiments import resolve, run_setup


@pytest.fixture(scope="module")
def fig6():
    setup = resolve("fig6")
    trace, metrics = run_setup(setup)
    return setup, trace, metrics


def as_graph(trace, offset_s: float = 7.25):
    """The trace as the monitor records it: one state and one pose per step, sim time later."""
    states, poses = [], []
    for k, t in enumerate(trace.time_s):
        stamp = offset_s + t
        stage = int(trace.stage[k])
        states.append(
            StateSample(
                stamp,
                stage,
                Stage(stage).name,
                trace.law[k],
                float(trace.heading_error_rad[k]),
                0.0,
                float(trace.kp[k]),
                float(trace.ki[k]),
                tuple(trace.rates_hz[k]),
            )
        )
        orientation = matrix_to_quat(matrix_from_x_axis(trace.approach[k]))
        poses.append(PoseSample(stamp, tuple(trace.position_m[k]), tuple(orientation)))
    return states, poses


def test_the_graph_summary_of_a_headless_run_is_its_metrics(fig6):
    setup, trace, metrics = fig6
    case = setup.case
    with pytest.raises(ValueError, match="no controller states"):
        graph_metrics([], [], case.goal_position_m, case.target_approach, 1e-3)
    states, poses = as_graph(trace)
    summary = graph_metrics(
        states,
        poses,
        case.goal_position_m,
        case.target_approach,
        setup.params.angle_tolerance_rad,
    )
    expected = {k: v for k, v in metrics.items() if k not in ("case", "law", "mode")}
    assert summary == expected
    # Fig. 6 with the shipped defaults: 11.17 s (11.14 s without the estimator; its HOLD is
    # confirmed on hold_confirm_frames = 3 frames; behind these perfect frames it does not
    # wait for hold_settle_factor, docs/control.md).
    assert summary["converged"] and summary["total_time_s"] == pytest.approx(11.17, abs=0.01)


def test_a_state_takes_the_pose_it_answered_or_the_one_before():
    poses = [PoseSample(t, (t, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)) for t in (0.01, 0.02, 0.03)]
    assert pose_at(poses, 0.02).stamp_s == 0.02
    assert pose_at(poses, 0.025).stamp_s == 0.02
    assert pose_at(poses, 0.0).stamp_s == 0.01  # before the first: the first


def test_the_table_shows_both_columns(fig6):
    _, _, metrics = fig6
    text = format_summary(metrics, None)
    assert "total time to HOLD" in text and text.splitlines()[0].split() == ["graph", "headless"]
    total = f"{metrics['total_time_s']:.4g}"
    assert f"{total} s  -" in text
    both = format_summary(metrics, metrics).splitlines()
    assert any(line.split()[-4:] == [total, "s", total, "s"] for line in both)


def test_the_headless_reference_of_another_goal_flies_that_goal():
    """`make demo DEMO_ARGS="--position ... --approach ..."` compares with a headless run of
    that goal (not Fig. 6), through the same closed loop."""
    from helix_bringup.main_job import build_parser, headless_reference, make_plan

    args = build_parser().parse_args(["--position", "0.004", "0", "0", "--approach", "0", "1", "0"])
    plan = make_plan(args)
    assert not plan.is_fig6
    metrics = headless_reference(plan)
    assert metrics["converged"] and metrics["total_time_s"] < 10.0
    assert metrics["final_position_error_m"] < 5e-6
    assert metrics["final_heading_error_deg"] < 0.05
