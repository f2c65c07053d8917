"""The one headless closed loop: plant, a pluggable pose sensor, a controller core, events.

:func:`run_closed_loop` steps the plant exactly from event to event: a frame capture (the
sensor's next grid time), a frame delivery (the controller runs on it, and the rates it
returns act from that instant, as in the graph under lockstep), the end of the run. The rigid
kinematics is exact for any step (:func:`helix_core.kinematics.rigid_step_floats`), so no
fixed integration grid is needed and a run costs one plant step per event.

The sensor is anything with the interface of :class:`helix_sim.camera_model.CameraModel`
(``offer``, ``pop_due``, ``next_capture_s``, ``next_release_s``); the default is the plant's
own, seeded from the plant config. Controllers (:class:`MissionController`,
:class:`RotationController`) turn a delivered frame into rates and one trace row.

Every run is a pure function of its inputs: the plant and sensor are seeded from
``SimConfig.seed``, nothing reads a clock.

Units: metres, seconds, radians, Hz; frames as in :mod:`helix_core.rotations`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from helix_control.estimator import PoseEstimator
from helix_control.geometry import heading_error_unchecked, helix_errors_unchecked
from helix_control.mission import Goal, Mission, MissionParams, Stage, build_law
from helix_core.kinematics import PlantParams
from helix_core.rotations import quat_to_axes
from helix_sim.plant import Plant

_TIME_EPS_S = 1e-9
#: Stage lookups hoisted out of the per-frame path (an enum member lookup costs ~0.5 us).
_HOLD, _FAULT = Stage.HOLD, Stage.FAULT


@dataclass
class Trace:
    """What a run recorded, one row per controller update (at a frame delivery, before the
    plant moves on under the new rates).

    ``time_s`` is the delivery time; ``position_m`` and ``approach`` are the TRUE pose then.
    ``heading_error_rad`` is what the controller saw toward its current target (goal
    direction in ALIGN/SWIM, approach otherwise); ``approach_error_rad`` is the TRUE angle to
    the approach vector.
    """

    time_s: list = field(default_factory=list)
    position_m: list = field(default_factory=list)
    approach: list = field(default_factory=list)
    rates_hz: list = field(default_factory=list)
    heading_error_rad: list = field(default_factory=list)
    approach_error_rad: list = field(default_factory=list)
    kp: list = field(default_factory=list)
    ki: list = field(default_factory=list)
    stage: list = field(default_factory=list)
    law: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The numeric columns as numpy arrays."""
        return {
            name: np.asarray(getattr(self, name), dtype=float)
            for name in (
                "time_s",
                "position_m",
                "approach",
                "rates_hz",
                "heading_error_rad",
                "approach_error_rad",
                "kp",
                "ki",
                "stage",
            )
        }


class Step(NamedTuple):
    """A controller's answer to one frame: the rates and what the trace records (a named
    tuple: one per frame)."""

    rates_hz: tuple
    heading_error_rad: float
    kp: float
    ki: float
    stage: int
    law: str
    done: bool = False


class MissionController:
    """The staged mission (:class:`helix_control.mission.Mission`) toward ``goal``; done at
    FAULT, or once HOLD has lasted ``hold_for_s`` [s] (0: at the first HOLD), or, with
    ``past_first_hold_s`` [s] set, that long after the first HOLD began whatever the stages
    did since."""

    def __init__(
        self,
        params: MissionParams,
        goal: Goal,
        plant: PlantParams | None = None,
        hold_for_s: float = 0.0,
        past_first_hold_s: float | None = None,
    ):
        self.mission = Mission(params, plant)
        self.mission.set_goal(goal)
        self.target = tuple(goal.approach.tolist())
        self.hold_for_s = float(hold_for_s)
        self.past_first_hold_s = past_first_hold_s
        self.hold_since_s: float | None = None
        self.first_hold_s: float | None = None
        self.stage_changes = 0
        self._stage = self.mission.stage

    def update(self, stamp_s: float, position, orientation, now_s: float) -> Step:
        out = self.mission.update(stamp_s, position, orientation, now_s)
        stage = out.stage
        if stage != self._stage:
            self._stage, self.stage_changes = stage, self.stage_changes + 1
        if stage == _HOLD:
            self.hold_since_s = now_s if self.hold_since_s is None else self.hold_since_s
            self.first_hold_s = now_s if self.first_hold_s is None else self.first_hold_s
        else:
            self.hold_since_s = None
        done = (
            stage == _FAULT
            or (self.hold_since_s is not None and now_s - self.hold_since_s >= self.hold_for_s)
            or (
                self.past_first_hold_s is not None
                and self.first_hold_s is not None
                and now_s - self.first_hold_s >= self.past_first_hold_s
            )
        )
        return Step(
            tuple(out.rates_hz.tolist()),
            out.heading_error_rad,
            out.kp,
            out.ki,
            int(stage),
            out.law,
            done,
        )


class RotationController:
    """One orientation law turning body +X onto ``target`` (no mission: it never stops), with
    the mission's estimator in front when ``params.estimator`` is not ``none``.

    Without the estimator the law's step is the time between stamps (as the mission's); with
    it, the time between rate changes.
    """

    def __init__(self, params: MissionParams, target, plant: PlantParams | None = None):
        self.law = build_law(params)
        norm = math.sqrt(sum(float(c) ** 2 for c in target))
        self.target = tuple(float(c) / norm for c in target)
        self.estimator = (
            None
            if params.estimator == "none"
            else PoseEstimator(PlantParams() if plant is None else plant, params.estimator_params)
        )
        self._last_s: float | None = None

    def update(self, stamp_s: float, position, orientation, now_s: float) -> Step:
        estimator = self.estimator
        if estimator is not None:
            orientation = estimator.update(stamp_s, position, orientation, now_s).orientation_xyzw
            t = now_s
        else:
            t = stamp_s
        dt = 0.0 if self._last_s is None else t - self._last_s
        self._last_s = t
        axes = quat_to_axes(orientation)
        rates = self.law.update(helix_errors_unchecked(axes, self.target), dt)
        if estimator is not None:
            estimator.command(now_s, rates)
        kp, ki = self.law.gains
        return Step(
            rates,
            heading_error_unchecked(axes[0], self.target),
            kp,
            ki,
            int(Stage.ORIENT),
            self.law.active,
        )


def _true_approach_error(orientation: tuple, target: tuple) -> tuple[tuple, float]:
    """The true approach vector (body +X) and its angle to ``target`` [rad]."""
    x, y, z, w = orientation
    approach = (1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w))
    return approach, heading_error_unchecked(approach, target)


def _trace(rows: list[tuple]) -> Trace:
    """The trace of ``(time, true position, true approach, true error, step)`` rows."""
    steps = [row[4] for row in rows]
    return Trace(
        time_s=[row[0] for row in rows],
        position_m=[row[1] for row in rows],
        approach=[row[2] for row in rows],
        rates_hz=[step.rates_hz for step in steps],
        heading_error_rad=[step.heading_error_rad for step in steps],
        approach_error_rad=[row[3] for row in rows],
        kp=[step.kp for step in steps],
        ki=[step.ki for step in steps],
        stage=[step.stage for step in steps],
        law=[step.law for step in steps],
    )


def run_closed_loop(
    plant: Plant,
    controller,
    duration_s: float,
    sensor=None,
    stop_band_rad: float | None = None,
    stop_hold_s: float = 2.0,
) -> Trace:
    """Fly ``controller`` on ``plant`` behind ``sensor`` for up to ``duration_s`` [s].

    Parameters
    ----------
    plant : Plant
        The truth, at its initial pose; stepped here.
    controller : MissionController or RotationController
        Anything with ``update(stamp_s, position, orientation, now_s) -> Step`` and a
        ``target`` approach vector (for the true approach error).
    duration_s : float
        Time limit [s]; the last events handled are those at ``duration_s``.
    sensor : CameraModel-like, optional
        Default: ``plant.sensor``.
    stop_band_rad : float, optional
        End once the TRUE approach error has stayed below this for ``stop_hold_s`` [s].

    Returns
    -------
    Trace
        One row per frame delivered; the run ends after the row of a ``done`` step.
    """
    sensor = plant.sensor if sensor is None else sensor
    target = controller.target
    rates = (0.0, 0.0, 0.0)
    rows: list[tuple] = []
    below_since: float | None = None
    end_s = float(duration_s)
    while True:
        now = plant.time_s
        position, orientation = plant.pose_floats
        sensor.offer(now, position, orientation)
        for frame in sensor.pop_due(now):
            step = controller.update(
                frame.stamp_s,
                tuple(frame.position_m.tolist()),
                tuple(frame.orientation_xyzw.tolist()),
                now,
            )
            rates = step.rates_hz
            approach, error = _true_approach_error(orientation, target)
            rows.append((now, position, approach, error, step))
            if step.done:
                return _trace(rows)
            if stop_band_rad is not None:
                if error < stop_band_rad:
                    below_since = now if below_since is None else below_since
                    if now - below_since >= stop_hold_s:
                        return _trace(rows)
                else:
                    below_since = None
        if now >= end_s - _TIME_EPS_S:
            return _trace(rows)
        next_s = sensor.next_capture_s
        release_s = sensor.next_release_s
        if release_s is not None and release_s < next_s:
            next_s = release_s
        plant.step(rates, min(next_s, end_s) - now)
