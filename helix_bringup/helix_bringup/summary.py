"""The main job's summary: the controller states it saw, as the input of the one metrics
function (:func:`helix_experiments.experiments.trace_metrics`), and the table it prints.

ROS-free: the monitor node turns messages into :class:`StateSample` / :class:`PoseSample`.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from helix_control.geometry import heading_error_rad
from helix_core.rotations import quat_to_matrix
from helix_experiments.experiments import Trace, trace_metrics


@dataclass(frozen=True)
class StateSample:
    """One ``controller_state``: stamp [s, sim time], stage number, law, errors, gains, rates."""

    stamp_s: float
    stage: int
    stage_name: str
    law: str
    heading_error_rad: float
    distance_m: float
    kp: float
    ki: float
    rates_hz: tuple[float, ...]
    fault_reason: str = ""


@dataclass(frozen=True)
class PoseSample:
    """One pose: stamp [s], position [m], world-from-body quaternion x, y, z, w."""

    stamp_s: float
    position_m: tuple[float, float, float]
    orientation_xyzw: tuple[float, float, float, float]


def pose_at(poses: Sequence[PoseSample], stamp_s: float) -> PoseSample:
    """The newest pose stamped at or before ``stamp_s`` (the first one if none is)."""
    stamps = [p.stamp_s for p in poses]
    index = bisect.bisect_right(stamps, stamp_s + 1e-9) - 1
    return poses[max(index, 0)]


def trace_from_states(
    states: Sequence[StateSample], poses: Sequence[PoseSample], goal_approach
) -> Trace:
    """The mission as a :class:`~helix_experiments.experiments.Trace`, one row per state.

    Times are relative to the first state; each row's pose is the one the state answered
    (its stamp), so position and approach error are those of the pose (the true pose when
    ``poses`` are the simulator's ``pose_truth``). Each state's rates hold until the next
    state, as the headless runner holds them one period.
    """
    if not states or not poses:
        raise ValueError("no controller states or no poses to summarize")
    approach = np.asarray(goal_approach, float)
    approach = approach / np.linalg.norm(approach)
    start_s = states[0].stamp_s
    trace = Trace()
    for state in states:
        pose = pose_at(poses, state.stamp_s)
        rotation = quat_to_matrix(pose.orientation_xyzw)
        trace.time_s.append(state.stamp_s - start_s)
        trace.position_m.append(np.asarray(pose.position_m, float))
        trace.approach.append(rotation[:, 0])
        trace.rates_hz.append(np.asarray(state.rates_hz, float))
        trace.heading_error_rad.append(state.heading_error_rad)
        trace.approach_error_rad.append(heading_error_rad(rotation, approach))
        trace.kp.append(state.kp)
        trace.ki.append(state.ki)
        trace.stage.append(state.stage)
        trace.law.append(state.law)
    return trace


def graph_metrics(
    states: Sequence[StateSample],
    poses: Sequence[PoseSample],
    goal_position_m,
    goal_approach,
    angle_tolerance_rad: float,
) -> dict:
    """:func:`~helix_experiments.experiments.trace_metrics` of the states (same keys as
    ``experiment --json``)."""
    trace = trace_from_states(states, poses, goal_approach)
    return trace_metrics(trace, goal_approach, goal_position_m, angle_tolerance_rad)


def format_summary(summary: dict, headless: dict | None) -> str:
    """The graph's metrics beside the headless run's, one row each."""

    def fmt(value, unit="", scale=1.0, digits=4):
        return "-" if value is None else f"{value * scale:.{digits}g}{unit}"

    h = headless or {}
    stages = list(dict.fromkeys([*summary["stage_times_s"], *h.get("stage_times_s", {})]))
    rows = [("", "graph", "headless")]
    for stage in stages:
        rows.append(
            (
                f"time in {stage}",
                fmt(summary["stage_times_s"].get(stage), " s"),
                fmt(h.get("stage_times_s", {}).get(stage), " s"),
            )
        )
    for label, key, unit, scale, digits in (
        ("total time to HOLD", "total_time_s", " s", 1.0, 4),
        ("final position error", "final_position_error_m", " um", 1e6, 4),
        ("final approach error", "final_heading_error_deg", " deg", 1.0, 4),
        ("control effort", "effort", " rev", 1.0, 6),
    ):
        rows.append(
            (
                label,
                fmt(summary.get(key), unit, scale, digits),
                fmt(h.get(key), unit, scale, digits),
            )
        )
    width = max(len(r[0]) for r in rows)
    cols = max(len(r[1]) for r in rows)
    return "\n".join(f"  {a:<{width}}  {b:>{cols}}  {c}" for a, b, c in rows)
