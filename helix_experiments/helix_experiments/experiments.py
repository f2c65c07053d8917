"""Headless closed-loop experiments: the paper's cases, a runner and the metrics.

The plant (:class:`helix_sim.plant.Plant`) is driven by the real controller core
(:mod:`helix_control`) through the one closed loop, :func:`helix_experiments.closed_loop.
run_closed_loop`: the plant's sensor (``SimConfig.sensor``: frame rate, latency, jitter,
drops, noise) delivers frames, the controller answers each one, and its rates act from the
delivery until the next answer.

- *Rotation* cases (Figs. 3-5, ``random``) run one orientation law directly (no mission): a
  pure rotation of body +X onto the target approach vector, for a fixed duration, so steady
  states are visible (the mission would stop the helices in HOLD).
- The *mission* case (Fig. 6) runs :class:`helix_control.mission.Mission` until HOLD.

Units: metres, seconds, radians (degrees only in metric names that say ``_deg``), Hz.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from helix_control.mission import Goal, MissionParams, Stage, mission_params_from_overrides
from helix_core.rotations import matrix_from_x_axis, matrix_to_quat
from helix_experiments.closed_loop import (
    MissionController,
    RotationController,
    Trace,
    run_closed_loop,
)
from helix_sim.params import SimConfig, config_from_overrides
from helix_sim.plant import Plant

__all__ = [
    "CASE_NAMES",
    "CASES",
    "Case",
    "Setup",
    "Trace",
    "resolve",
    "resolve_random",
    "run_mission",
    "run_past_first_hold",
    "run_random",
    "run_rotation",
    "run_setup",
    "split_overrides",
    "trace_metrics",
]

CONTROL_PERIOD_S = 0.01
RISE_FRACTION = 0.1
SETTLING_BAND_DEG = 0.5
CONVERGED_BAND_DEG = 0.1

_INV_SQRT3 = 1.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class Case:
    """One experiment.

    Attributes
    ----------
    name : str
    kind : str
        ``"rotation"`` (one law, pure rotation, fixed duration) or ``"mission"``.
    law : str
        Default orientation law (``--law`` overrides it).
    start_approach : tuple of 3 floats
        Initial body +X (the roll is set by :func:`matrix_from_x_axis`).
    target_approach : tuple of 3 floats
        Desired approach vector.
    goal_position_m : tuple of 3 floats
        Mission goal position [m] (start at the origin).
    duration_s : float
        Rotation cases: simulated time; mission: the time limit.
    sim_overrides : tuple of (name, value)
        Plant/disturbance parameters this case uses by default (``--param`` overrides).
    description : str
    """

    name: str
    kind: str
    law: str
    start_approach: tuple[float, float, float]
    target_approach: tuple[float, float, float]
    goal_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration_s: float = 20.0
    sim_overrides: tuple[tuple[str, object], ...] = ()
    description: str = ""


#: Disturbance used by the Fig. 3 / 5a cases: 0.05 rad/s about body pitch (body +Y).
PITCH_DISTURBANCE = (("disturbance_omega_radps", (0.0, 0.05, 0.0)),)
_DIAGONAL = (-_INV_SQRT3, _INV_SQRT3, _INV_SQRT3)

CASES: dict[str, Case] = {
    case.name: case
    for case in (
        Case(
            "fig3",
            "rotation",
            "p",
            (1.0, 0.0, 0.0),
            _DIAGONAL,
            sim_overrides=PITCH_DISTURBANCE,
            description="P only, [1,0,0] -> [-1,1,1]/sqrt3, 0.05 rad/s pitch disturbance",
        ),
        Case(
            "fig4",
            "rotation",
            "fuzzy_pi",
            (1.0, 0.0, 0.0),
            (-1.0, 0.0, 0.0),
            description="fuzzy-PI at every angle, [1,0,0] -> [-1,0,0] (180 degrees)",
        ),
        Case(
            "fig5a",
            "rotation",
            "proposed",
            (1.0, 0.0, 0.0),
            _DIAGONAL,
            sim_overrides=PITCH_DISTURBANCE,
            description="proposed, [1,0,0] -> [-1,1,1]/sqrt3, 0.05 rad/s pitch disturbance",
        ),
        Case(
            "fig5b",
            "rotation",
            "proposed",
            (1.0, 0.0, 0.0),
            (-1.0, 0.0, 0.0),
            description="proposed, [1,0,0] -> [-1,0,0] (180 degrees, through a singularity)",
        ),
        Case(
            "fig6",
            "mission",
            "proposed",
            (1.0, 0.0, 0.0),
            (4.0 / 9.0, 7.0 / 9.0, -4.0 / 9.0),
            goal_position_m=(-0.010, -0.015, 0.020),
            duration_s=60.0,
            description="5-DOF mission: [0,0,0] mm -> [-10,-15,20] mm, [1,0,0] -> [4,7,-4]/9",
        ),
    )
}
CASE_NAMES = tuple(CASES) + ("random",)


def _start_quaternion(approach) -> np.ndarray:
    return matrix_to_quat(matrix_from_x_axis(approach))


def run_rotation(
    law_params: MissionParams,
    sim: SimConfig,
    start_orientation_xyzw,
    target_approach,
    duration_s: float,
    stop_band_rad: float | None = None,
    stop_hold_s: float = 2.0,
) -> Trace:
    """Pure rotation under ``law_params.law`` toward ``target_approach`` for ``duration_s``,
    behind the sensor of ``sim.sensor`` (:func:`run_closed_loop`).

    If ``stop_band_rad`` is given the run ends early once the true heading error has stayed
    below it for ``stop_hold_s``.
    """
    plant = Plant(sim, initial_orientation_xyzw=start_orientation_xyzw)
    controller = RotationController(law_params, target_approach, sim.plant)
    return run_closed_loop(plant, controller, duration_s, None, stop_band_rad, stop_hold_s)


def run_mission(
    params: MissionParams,
    sim: SimConfig,
    start_orientation_xyzw,
    goal: Goal,
    duration_s: float,
) -> Trace:
    """The staged mission from the origin until HOLD (or ``duration_s``), behind the sensor
    of ``sim.sensor`` (:func:`run_closed_loop`)."""
    plant = Plant(sim, initial_orientation_xyzw=start_orientation_xyzw)
    return run_closed_loop(plant, MissionController(params, goal), duration_s)


def _first_time_at_or_below(t: np.ndarray, x: np.ndarray, level: float):
    idx = np.nonzero(x <= level)[0]
    return float(t[idx[0]]) if idx.size else None


def _settling_time(t: np.ndarray, x: np.ndarray, band: float):
    """Time after which ``x`` stays within ``band`` (None if it ends outside)."""
    if x.size == 0 or x[-1] > band:
        return None
    outside = np.nonzero(x > band)[0]
    return float(t[0]) if outside.size == 0 else float(t[min(outside[-1] + 1, t.size - 1)])


def _overshoot_deg(approach: np.ndarray, target: np.ndarray) -> float:
    """Largest swing past the target, about the axis of the first clear turn [deg].

    The axis ``n`` is ``X x X_d`` (normalised) at the first sample where it is longer than
    sin(1 deg); the signed error about it, ``asin((X x X_d) . n)``, starts positive and
    turns negative only if the approach vector passes the target.
    """
    cross = np.cross(approach, target)
    lengths = np.linalg.norm(cross, axis=1)
    clear = np.nonzero(lengths > math.sin(math.radians(1.0)))[0]
    if clear.size == 0:
        return 0.0
    axis = cross[clear[0]] / lengths[clear[0]]
    signed = np.arcsin(np.clip(cross[clear[0] :] @ axis, -1.0, 1.0))
    return float(max(0.0, -math.degrees(float(signed.min()))))


def _round(value, digits: int = 6):
    if value is None:
        return None
    return float(f"{value:.{digits}g}")


def trace_metrics(
    trace: Trace, target_approach, goal_position_m=None, angle_tolerance_rad: float | None = None
) -> dict[str, object]:
    """The metrics of one run.

    For a rotation run the orientation metrics cover the whole run; for a mission they cover
    the approach error from the last entry into ORIENT on (times relative to that entry),
    and ``total_time_s`` is the time HOLD was reached (None if it was not).

    Returns
    -------
    dict
        ``rise_time_s`` (first time the error is at most 10 % of its initial value),
        ``settling_time_s`` (stays within 0.5 deg), ``time_to_0p1_deg_s`` (stays within
        0.1 deg), ``final_heading_error_deg``, ``steady_state_error_deg`` (mean over the
        last 2 s of a rotation run), ``overshoot_deg``, ``stage_times_s`` (time spent in
        each stage), ``final_position_error_m``, ``total_time_s``, ``effort`` (sum of the
        integrals of ``|w_i|`` [rev]), ``duration_s``, ``converged``.
    """
    a = trace.arrays()
    t = a["time_s"]
    dt = np.diff(t)
    target = np.asarray(target_approach, dtype=float)
    target = target / np.linalg.norm(target)
    stage = a["stage"].astype(int)
    mission = bool(np.any(stage != int(Stage.ORIENT)))
    start = 0
    if mission:
        orient = stage == int(Stage.ORIENT)
        entries = np.nonzero(orient[1:] & ~orient[:-1])[0]
        start = int(entries[-1] + 1) if entries.size else 0
    t_seg = t[start:] - t[start]
    err_deg = np.degrees(a["approach_error_rad"][start:])
    rise = _first_time_at_or_below(t_seg, err_deg, RISE_FRACTION * err_deg[0])
    stage_times: dict[str, float] = {}
    for k in range(len(dt)):
        name = Stage(stage[k]).name
        stage_times[name] = stage_times.get(name, 0.0) + float(dt[k])
    final_position_error = None
    if goal_position_m is not None:
        final_position_error = float(
            np.linalg.norm(a["position_m"][-1] - np.asarray(goal_position_m))
        )
    effort = float(np.sum(np.abs(a["rates_hz"][:-1]).sum(axis=1) * dt)) if dt.size else 0.0
    tail = t >= t[-1] - 2.0
    tolerance_deg = None if angle_tolerance_rad is None else math.degrees(angle_tolerance_rad)
    if mission:
        hold = np.nonzero(stage == int(Stage.HOLD))[0]
        total = float(t[hold[0]]) if hold.size else None
        converged = total is not None
    else:
        total = (
            _settling_time(t, np.degrees(a["approach_error_rad"]), tolerance_deg)
            if tolerance_deg is not None
            else None
        )
        converged = (
            _settling_time(t, np.degrees(a["approach_error_rad"]), CONVERGED_BAND_DEG) is not None
        )
    return {
        "rise_time_s": _round(rise),
        "settling_time_s": _round(_settling_time(t_seg, err_deg, SETTLING_BAND_DEG)),
        "time_to_0p1_deg_s": _round(_settling_time(t_seg, err_deg, CONVERGED_BAND_DEG)),
        "final_heading_error_deg": _round(float(err_deg[-1])),
        "steady_state_error_deg": None
        if mission
        else _round(float(np.degrees(np.mean(a["approach_error_rad"][tail])))),
        "overshoot_deg": _round(_overshoot_deg(a["approach"][start:], target)),
        "stage_times_s": {name: _round(value) for name, value in stage_times.items()},
        "final_position_error_m": _round(final_position_error),
        "total_time_s": _round(total),
        "effort": _round(effort),
        "duration_s": _round(float(t[-1])),
        "converged": bool(converged),
    }


def split_overrides(overrides: Mapping[str, object]) -> tuple[dict, dict]:
    """Route ``NAME=VALUE`` overrides to the plant (``SimConfig``) and the mission.

    ``omega_max_hz`` exists in both and goes to both; any other name must be one of them.
    """
    from helix_control.mission import MISSION_PARAMETERS
    from helix_sim.params import PARAMETERS

    sim_names = {spec.name for spec in PARAMETERS}
    mission_names = {spec.name for spec in MISSION_PARAMETERS}
    unknown = sorted(set(overrides) - sim_names - mission_names)
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {', '.join(unknown)}; plant: "
            f"{', '.join(sorted(sim_names))}; mission: "
            f"{', '.join(sorted(mission_names))}"
        )
    sim = {k: v for k, v in overrides.items() if k in sim_names}
    mission = {k: v for k, v in overrides.items() if k in mission_names}
    return sim, mission


@dataclass(frozen=True)
class Setup:
    """A resolved run: the case plus the mission parameters and plant config it uses."""

    case: Case
    params: MissionParams
    sim: SimConfig

    @property
    def dt_s(self) -> float:
        """The sensor's frame period [s] (the controller answers every frame)."""
        return self.sim.sensor.period_s


def _sensor_overrides(sim_over: dict, dt_s: float | None) -> dict:
    """``dt_s`` as ``pose_rate_hz = 1 / dt_s`` unless ``pose_rate_hz`` is overridden."""
    if dt_s is None or "pose_rate_hz" in sim_over:
        return sim_over
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"dt_s must be a positive number, got {dt_s!r}")
    return {**sim_over, "pose_rate_hz": 1.0 / dt_s}


def resolve(
    case_name: str,
    law: str | None = None,
    mode: str | None = None,
    overrides: Mapping[str, object] | None = None,
    dt_s: float | None = None,
) -> Setup:
    """Case defaults, then ``--law``/``--mode``, then ``--param`` overrides.

    ``dt_s`` [s] is the sensor's frame period (``--dt``): it sets ``pose_rate_hz = 1 /
    dt_s`` unless ``pose_rate_hz`` is among the overrides (which then wins); None keeps the
    sensor default (100 Hz).
    """
    if case_name not in CASES:
        raise ValueError(f"unknown case {case_name!r}; known: {', '.join(CASE_NAMES)}")
    case = CASES[case_name]
    sim_over, mission_over = split_overrides(dict(overrides or {}))
    sim_over = _sensor_overrides(sim_over, dt_s)
    sim = config_from_overrides({**dict(case.sim_overrides), **sim_over})
    base = {"law": law or case.law}
    if mode is not None:
        base["mode"] = mode
    params = mission_params_from_overrides({**base, **mission_over})
    return Setup(case, params, sim)


def run_setup(setup: Setup, duration_s: float | None = None) -> tuple[Trace, dict]:
    """Run a resolved case; returns the trace and its metrics."""
    case = setup.case
    duration = case.duration_s if duration_s is None else duration_s
    q0 = _start_quaternion(case.start_approach)
    if case.kind == "mission":
        goal = Goal(np.array(case.goal_position_m), np.array(case.target_approach))
        trace = run_mission(setup.params, setup.sim, q0, goal, duration)
        metrics = trace_metrics(
            trace, case.target_approach, case.goal_position_m, setup.params.angle_tolerance_rad
        )
    else:
        trace = run_rotation(setup.params, setup.sim, q0, case.target_approach, duration)
        metrics = trace_metrics(
            trace, case.target_approach, (0.0, 0.0, 0.0), setup.params.angle_tolerance_rad
        )
    metrics = {"case": case.name, "law": setup.params.law, "mode": setup.params.mode, **metrics}
    return trace, metrics


def run_past_first_hold(setup: Setup, seconds: float) -> dict | None:
    """A resolved mission case flown on for ``seconds`` [s] after its first HOLD (which it
    must reach within the case's duration; else None): what HOLD holds.

    Returns
    -------
    dict
        Over the frames from the first HOLD on: ``first_hold_s``, ``hold_exits`` (HOLD left
        for another stage), ``time_in_hold`` (share of the frames in HOLD),
        ``max_position_error_m`` and ``max_approach_error_deg`` (TRUE errors), and of the
        frames in HOLD ``hold_laws`` (the law labels, sorted) and ``max_hold_rate_hz``.
    """
    case = setup.case
    if case.kind != "mission":
        raise ValueError(f"case {case.name!r} is not a mission")
    goal = Goal(np.array(case.goal_position_m), np.array(case.target_approach))
    plant = Plant(setup.sim, initial_orientation_xyzw=_start_quaternion(case.start_approach))
    controller = MissionController(
        setup.params, goal, hold_for_s=math.inf, past_first_hold_s=seconds
    )
    trace = run_closed_loop(plant, controller, case.duration_s + seconds)
    first = controller.first_hold_s
    if first is None or first > case.duration_s:
        return None
    a = trace.arrays()
    after = a["time_s"] >= first
    in_hold = after & (a["stage"] == int(Stage.HOLD))
    hold = in_hold[after]
    position = np.linalg.norm(a["position_m"][after] - np.asarray(case.goal_position_m), axis=1)
    return {
        "first_hold_s": _round(first),
        "hold_exits": int(np.sum(hold[:-1] & ~hold[1:])),
        "time_in_hold": _round(float(np.mean(hold))),
        "max_position_error_m": _round(float(position.max())),
        "max_approach_error_deg": _round(float(np.degrees(a["approach_error_rad"][after]).max())),
        "hold_laws": sorted({law for law, held in zip(trace.law, in_hold) if held}),
        "max_hold_rate_hz": _round(float(np.abs(a["rates_hz"][in_hold]).max())),
    }


def random_orientations(count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` (start quaternion, target approach) pairs, uniform on SO(3) and S^2."""
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(count):
        q = rng.standard_normal(4)
        target = rng.standard_normal(3)
        pairs.append((q / np.linalg.norm(q), target / np.linalg.norm(target)))
    return pairs


#: Metrics whose largest value (None = not reached = worst) ``random`` reports.
WORST_OF = (
    "rise_time_s",
    "settling_time_s",
    "time_to_0p1_deg_s",
    "final_heading_error_deg",
    "overshoot_deg",
    "effort",
    "total_time_s",
    "final_position_error_m",
)


def run_random(
    params: MissionParams,
    sim: SimConfig,
    count: int = 500,
    seed: int = 0,
    duration_s: float = 20.0,
    progress=None,
) -> dict[str, object]:
    """``count`` pure rotations between random orientations (random roll too).

    Each run stops early once the error has stayed below ``angle_tolerance_rad`` for 2 s.

    Returns
    -------
    dict
        ``count``, ``seed``, ``converged`` (how many stayed within 0.1 deg),
        ``worst`` (metric -> worst value, None counts as worst), ``worst_index`` (metric ->
        the run index) and ``worst_case`` (the start quaternion and target of the run with
        the longest ``time_to_0p1_deg_s``).
    """
    worst_key: dict[str, float] = {}
    worst_index: dict[str, int] = {}
    converged = 0
    pairs = random_orientations(count, seed)
    for index, (q0, target) in enumerate(pairs):
        trace = run_rotation(
            params, sim, q0, target, duration_s, stop_band_rad=params.angle_tolerance_rad
        )
        metrics = trace_metrics(trace, target, (0.0, 0.0, 0.0), params.angle_tolerance_rad)
        converged += bool(metrics["converged"])
        for name in WORST_OF:
            value = metrics[name]
            key = math.inf if value is None else float(value)  # type: ignore[arg-type]
            if name not in worst_key or key > worst_key[name]:
                worst_key[name], worst_index[name] = key, index
        if progress is not None:
            progress(index, metrics)
    worst = {name: (None if key == math.inf else key) for name, key in worst_key.items()}
    k = worst_index.get("time_to_0p1_deg_s", 0)
    return {
        "case": "random",
        "law": params.law,
        "mode": params.mode,
        "count": count,
        "seed": seed,
        "converged": converged,
        "worst": worst,
        "worst_index": worst_index,
        "worst_case": {
            "start_orientation_xyzw": pairs[k][0].round(6).tolist(),
            "target_approach": pairs[k][1].round(6).tolist(),
        }
        if pairs
        else None,
    }


def resolve_random(
    law: str | None = None,
    mode: str | None = None,
    overrides: Mapping[str, object] | None = None,
    dt_s: float | None = None,
) -> tuple[MissionParams, SimConfig]:
    """Mission parameters and plant config for ``random`` (default law: proposed); ``dt_s``
    as in :func:`resolve`."""
    sim_over, mission_over = split_overrides(dict(overrides or {}))
    sim_over = _sensor_overrides(sim_over, dt_s)
    base = {"law": law or "proposed"}
    if mode is not None:
        base["mode"] = mode
    return (
        mission_params_from_overrides({**base, **mission_over}),
        config_from_overrides(sim_over),
    )
