"""What the helix graph looks like in Rerun: entities, styles, the default blueprint (ROS-free).

:class:`RerunScene` takes plain numpy data (positions [m], quaternions ``[x, y, z, w]``,
rates [Hz], controller state fields) with message stamps in integer nanoseconds, and logs it to
the :class:`rerun.RecordingStream` it is given (never the global one). Every ``log_*`` call sets
the ``ros_time`` timeline first: Rerun's time cursor is per thread *and* per recording, so each
callback states its own time.

Entities (world frame, metres; REP 103)
---------------------------------------
==========================  ===================================================================
``world/robot``             Transform3D from the pose (translation + world-from-body rotation);
                            the body sphere (``Ellipsoids3D``), static, in the body frame
``world/robot/helix_1..3``  the three helices (``LineStrips3D``, static, body frame): axes
                            parallel to body +X at ``helix_offset_m * HELIX_OFFSETS_BODY[i]``
``world/robot/approach``    the approach vector (body +X) as an arrow, static, body frame
``world/trail``             the trajectory: one ``LineStrips3D``, decimated and bounded
                            (:class:`Trail`), re-logged when a point is added
``world/goal``              goal position (``Points3D``, radius = position tolerance if given)
``world/goal/approach``     goal approach vector as an arrow from the goal position
``world/truth``             true pose when the sensor is noisy (``pose_truth``): a wireframe
                            ghost body and its approach arrow; absent without noise
``plots/rates``             one ``Scalars`` entity with three series "helix 1/2/3 [Hz]"
``plots/heading_error_deg`` heading error [deg] (to the goal direction, or the approach)
``plots/distance_mm``       distance to the goal position [mm]
``plots/kp``, ``plots/ki``  gains in use [Hz], [Hz/s]
``log/stage``               ``TextLog``: one entry per stage change, text starting with the
                            stage name (``ALIGN`` ...); faults at level ERROR
``log/bridge``              ``TextLog``: what the bridge skipped (bad messages), level WARN
==========================  ===================================================================

Static parts (body, helices, arrows' shapes, series styles) are logged once with
``static=True``; per-message data is temporal on ``ros_time``.

The ``ros_time`` timeline is a *duration* (seconds since the ROS clock's zero: right for
simulated time, which starts at 0) or a *timestamp* (seconds since the Unix epoch: right for
wall-clock stamps); :class:`SceneConfig.time_kind` picks one for the whole recording.

``rerun`` is imported lazily (an optional heavy dependency): importing this module is cheap.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from helix_core.kinematics import HELIX_OFFSETS_BODY
from helix_core.validation import positive_number

TIMELINE = "ros_time"
TIME_KINDS = ("duration", "timestamp")
SINKS = ("save", "spawn", "connect", "serve")

APPLICATION_ID = "helix"

RATE_SERIES_NAMES = ("helix 1 [Hz]", "helix 2 [Hz]", "helix 3 [Hz]")
RATE_SERIES_COLORS = ((230, 85, 60), (60, 170, 90), (70, 120, 230))

ENTITY_ROBOT = "world/robot"
ENTITY_APPROACH = "world/robot/approach"
ENTITY_HELICES = tuple(f"world/robot/helix_{k}" for k in (1, 2, 3))
ENTITY_TRAIL = "world/trail"
ENTITY_GOAL = "world/goal"
ENTITY_GOAL_APPROACH = "world/goal/approach"
ENTITY_TRUTH = "world/truth"
ENTITY_TRUTH_BODY = "world/truth/body"
ENTITY_TRUTH_APPROACH = "world/truth/approach"
ENTITY_RATES = "plots/rates"
ENTITY_HEADING = "plots/heading_error_deg"
ENTITY_DISTANCE = "plots/distance_mm"
ENTITY_KP = "plots/kp"
ENTITY_KI = "plots/ki"
ENTITY_STAGE_LOG = "log/stage"
ENTITY_BRIDGE_LOG = "log/bridge"

_ROBOT_COLOR = (240, 190, 60)
_APPROACH_COLOR = (240, 80, 60)
_GOAL_COLOR = (60, 200, 120)
_TRUTH_COLOR = (160, 160, 255, 160)
_TRAIL_COLOR = (120, 200, 255)


def _rerun():
    import rerun  # lazy: optional heavy import

    return rerun


@dataclass(frozen=True)
class SceneConfig:
    """Geometry and limits of the scene (SI units).

    The body and helix defaults are those of ``helix_sim.rft.PhysicalDesign()`` (a
    millimetre-scale robot); they only shape the picture, not the data.

    Attributes
    ----------
    body_radius_m : float
        Sphere radius [m].
    helix_offset_m : float
        Distance ``a`` of each helix axis from the body X axis [m].
    helix_radius_m, helix_wavelength_m : float
        Helix radius and axial pitch [m].
    helix_turns : float
        Turns per helix (axial length ``turns * wavelength``); the helices trail the body
        (towards body -X).
    approach_arrow_m : float
        Length of the approach arrows [m].
    trail_max_points : int
        Most points the trail keeps (oldest dropped first); bounds memory on long runs.
    trail_min_step_m : float
        A new trail point is kept only this far from the last kept one [m] (decimation).
    time_kind : str
        ``"duration"`` or ``"timestamp"`` (see the module docstring).
    """

    body_radius_m: float = 0.7e-3
    helix_offset_m: float = 0.5e-3
    helix_radius_m: float = 0.07e-3
    helix_wavelength_m: float = 0.6e-3
    helix_turns: float = 5.0
    approach_arrow_m: float = 3.0e-3
    trail_max_points: int = 2000
    trail_min_step_m: float = 1.0e-4
    time_kind: str = "duration"

    def __post_init__(self) -> None:
        for name in (
            "body_radius_m",
            "helix_offset_m",
            "helix_radius_m",
            "helix_wavelength_m",
            "helix_turns",
            "approach_arrow_m",
        ):
            positive_number(name, getattr(self, name))
        if (
            isinstance(self.trail_max_points, bool)
            or not isinstance(self.trail_max_points, int)
            or self.trail_max_points < 2
        ):
            raise ValueError(
                f"trail_max_points must be an integer >= 2, got {self.trail_max_points!r}"
            )
        step = self.trail_min_step_m
        if (
            isinstance(step, bool)
            or not isinstance(step, (int, float))
            or not math.isfinite(step)
            or step < 0
        ):
            raise ValueError(f"trail_min_step_m must be finite and >= 0, got {step!r}")
        if self.time_kind not in TIME_KINDS:
            raise ValueError(
                f"time_kind must be one of {', '.join(TIME_KINDS)}, got {self.time_kind!r}"
            )


class Trail:
    """A bounded, decimated polyline of positions.

    A point is kept only if it is at least ``min_step_m`` from the last kept point; at most
    ``max_points`` are kept (the oldest go first). Memory is O(``max_points``) however long
    the run.
    """

    def __init__(self, max_points: int, min_step_m: float):
        self._points: deque[np.ndarray] = deque(maxlen=int(max_points))
        self._min_step_sq = float(min_step_m) ** 2

    def add(self, position_m) -> bool:
        """Offer a position [m]; returns True if it was kept (the trail changed)."""
        p = np.asarray(position_m, dtype=float).reshape(3)
        if self._points:
            d = p - self._points[-1]
            if float(d @ d) < self._min_step_sq or (self._min_step_sq == 0.0 and not d.any()):
                return False
        self._points.append(p.copy())
        return True

    def __len__(self) -> int:
        return len(self._points)

    @property
    def points(self) -> np.ndarray:
        """The kept points, oldest first, shape (n, 3) [m]."""
        return np.array(self._points).reshape(-1, 3)


def helix_curve_body(config: SceneConfig, offset_body, samples_per_turn: int = 24) -> np.ndarray:
    """Points of one helix in the body frame [m], shape (n, 3).

    The helix axis is parallel to body +X through ``offset_body`` (metres, in the body Y-Z
    plane); it starts at the back of the sphere and runs ``turns * wavelength`` towards -X.
    """
    offset = np.asarray(offset_body, dtype=float)
    n = max(2, int(math.ceil(config.helix_turns * samples_per_turn)) + 1)
    phase = np.linspace(0.0, 2.0 * math.pi * config.helix_turns, n)
    x = -config.body_radius_m * 0.5 - phase / (2.0 * math.pi) * config.helix_wavelength_m
    y = offset[1] + config.helix_radius_m * np.cos(phase)
    z = offset[2] + config.helix_radius_m * np.sin(phase)
    return np.column_stack([x, y, z])


def framing_eye(start_m, goal_m):
    """An orbital eye that frames the segment ``start_m`` -> ``goal_m`` (world +Z up).

    Returns ``(position, look_target)`` [m]: looking at the midpoint from 1.6 segment
    lengths away, from the side and above.
    """
    start = np.asarray(start_m, dtype=float)
    goal = np.asarray(goal_m, dtype=float)
    target = 0.5 * (start + goal)
    span = max(float(np.linalg.norm(goal - start)), 5e-3)
    offset = np.array([1.0, -1.4, 0.9])
    return target + 1.6 * span * offset / np.linalg.norm(offset), target


def blueprint(eye=None):
    """The default layout: the 3-D scene beside the time series and the stage log.

    ``eye`` is ``(position, look_target)`` [m] for the 3-D view (see :func:`framing_eye`);
    None lets the viewer frame the scene itself.
    """
    import rerun.blueprint as rrb

    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin=ENTITY_RATES, name="helix rates [Hz]"),
        rrb.TimeSeriesView(origin=ENTITY_HEADING, name="heading error [deg]"),
        rrb.TimeSeriesView(origin=ENTITY_DISTANCE, name="distance to goal [mm]"),
        rrb.TimeSeriesView(
            origin="plots", contents=[f"/{ENTITY_KP}", f"/{ENTITY_KI}"], name="Kp [Hz], Ki [Hz/s]"
        ),
        rrb.TextLogView(origin="log", name="stages and faults"),
        row_shares=[3, 2, 2, 2, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin="world",
                name="scene [m]",
                eye_controls=None
                if eye is None
                else rrb.EyeControls3D(
                    kind=rrb.Eye3DKind.Orbital,
                    position=eye[0],
                    look_target=eye[1],
                    eye_up=[0.0, 0.0, 1.0],
                ),
            ),
            plots,
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, expanded=True),
        rrb.BlueprintPanel(expanded=False),
        rrb.SelectionPanel(expanded=False),
    )


class RerunScene:
    """Logs the helix graph's data to one recording.

    Parameters
    ----------
    recording : rerun.RecordingStream
        Where to log; its sinks are set by the caller (see :func:`attach_sinks`).
    config : SceneConfig
    """

    def __init__(self, recording, config: SceneConfig = SceneConfig()):
        if not isinstance(config, SceneConfig):
            raise ValueError("config must be a SceneConfig")
        self.recording = recording
        self.config = config
        self.trail = Trail(config.trail_max_points, config.trail_min_step_m)
        self._last_stage: str | None = None
        self._last_fault: str | None = None
        self._truth_static_logged = False
        self._static_logged = False
        self._framed = False
        self._last_position: np.ndarray | None = None

    # -- time ----------------------------------------------------------------------------

    def set_time(self, stamp_ns: int) -> None:
        """Set ``ros_time`` on this thread for this recording to ``stamp_ns`` [ns]."""
        stamp_ns = int(stamp_ns)
        if self.config.time_kind == "duration":
            self.recording.set_time(TIMELINE, duration=np.timedelta64(stamp_ns, "ns"))
        else:
            self.recording.set_time(TIMELINE, timestamp=np.datetime64(stamp_ns, "ns"))

    # -- static parts --------------------------------------------------------------------

    def log_static(self) -> None:
        """Body, helices, approach arrow and plot styles; once (later calls do nothing)."""
        if self._static_logged:
            return
        rr = _rerun()
        rec, cfg = self.recording, self.config
        rec.log(
            ENTITY_ROBOT,
            rr.Ellipsoids3D(
                half_sizes=[[cfg.body_radius_m] * 3],
                colors=[_ROBOT_COLOR],
                fill_mode=rr.components.FillMode.Solid,
            ),
            static=True,
        )
        for k, entity in enumerate(ENTITY_HELICES):
            curve = helix_curve_body(cfg, cfg.helix_offset_m * HELIX_OFFSETS_BODY[k])
            rec.log(
                entity,
                rr.LineStrips3D(
                    [curve],
                    radii=[cfg.helix_radius_m * 0.25],
                    colors=[RATE_SERIES_COLORS[k]],
                    labels=[f"helix {k + 1}"],
                    show_labels=False,
                ),
                static=True,
            )
        rec.log(
            ENTITY_APPROACH,
            rr.Arrows3D(
                vectors=[[cfg.approach_arrow_m, 0.0, 0.0]],
                colors=[_APPROACH_COLOR],
                radii=[cfg.body_radius_m * 0.12],
                labels=["approach"],
                show_labels=False,
            ),
            static=True,
        )
        rec.log(
            ENTITY_RATES,
            rr.SeriesLines(names=list(RATE_SERIES_NAMES), colors=list(RATE_SERIES_COLORS)),
            static=True,
        )
        rec.log(ENTITY_HEADING, rr.SeriesLines(names=["heading error [deg]"]), static=True)
        rec.log(ENTITY_DISTANCE, rr.SeriesLines(names=["distance to goal [mm]"]), static=True)
        rec.log(ENTITY_KP, rr.SeriesLines(names=["Kp [Hz]"]), static=True)
        rec.log(ENTITY_KI, rr.SeriesLines(names=["Ki [Hz/s]"]), static=True)
        self._static_logged = True

    def _log_truth_static(self) -> None:
        rr = _rerun()
        cfg = self.config
        self.recording.log(
            ENTITY_TRUTH_BODY,
            rr.Ellipsoids3D(
                half_sizes=[[cfg.body_radius_m] * 3],
                colors=[_TRUTH_COLOR],
                fill_mode=rr.components.FillMode.MajorWireframe,
            ),
            static=True,
        )
        self.recording.log(
            ENTITY_TRUTH_APPROACH,
            rr.Arrows3D(
                vectors=[[cfg.approach_arrow_m, 0.0, 0.0]],
                colors=[_TRUTH_COLOR],
                radii=[cfg.body_radius_m * 0.08],
                labels=["true approach"],
                show_labels=False,
            ),
            static=True,
        )
        self._truth_static_logged = True

    # -- per message ---------------------------------------------------------------------

    def log_pose(self, stamp_ns: int, position_m, orientation_xyzw) -> None:
        """The measured pose: moves the robot (body, helices, approach) and extends the trail."""
        rr = _rerun()
        self.set_time(stamp_ns)
        p = np.asarray(position_m, dtype=float)
        self._last_position = p
        self.recording.log(
            ENTITY_ROBOT,
            rr.Transform3D(
                translation=p, quaternion=rr.Quaternion(xyzw=np.asarray(orientation_xyzw, float))
            ),
        )
        if self.trail.add(p):
            self.recording.log(
                ENTITY_TRAIL,
                rr.LineStrips3D(
                    [self.trail.points],
                    radii=[self.config.body_radius_m * 0.1],
                    colors=[_TRAIL_COLOR],
                ),
            )

    def log_truth(self, stamp_ns: int, position_m, orientation_xyzw) -> None:
        """The true pose (only published when the sensor is noisy): a ghost body."""
        rr = _rerun()
        if not self._truth_static_logged:
            self._log_truth_static()
        self.set_time(stamp_ns)
        self.recording.log(
            ENTITY_TRUTH,
            rr.Transform3D(
                translation=np.asarray(position_m, dtype=float),
                quaternion=rr.Quaternion(xyzw=np.asarray(orientation_xyzw, float)),
            ),
        )

    def log_goal(
        self, stamp_ns: int, position_m, approach, position_tolerance_m: float = 0.0
    ) -> None:
        """The goal position and its approach arrow (approach normalised here).

        The first goal also re-sends the blueprint with a 3-D eye framing the robot and the
        goal (later goals leave the user's view alone).
        """
        rr = _rerun()
        self.set_time(stamp_ns)
        p = np.asarray(position_m, dtype=float)
        a = np.asarray(approach, dtype=float)
        a = a / np.linalg.norm(a)
        radius = max(position_tolerance_m, self.config.body_radius_m * 0.5)
        self.recording.log(
            ENTITY_GOAL,
            rr.Points3D(
                [p], radii=[radius], colors=[_GOAL_COLOR], labels=["goal"], show_labels=True
            ),
        )
        self.recording.log(
            ENTITY_GOAL_APPROACH,
            rr.Arrows3D(
                origins=[p],
                vectors=[a * self.config.approach_arrow_m],
                colors=[_GOAL_COLOR],
                radii=[self.config.body_radius_m * 0.12],
                labels=["goal approach"],
                show_labels=False,
            ),
        )
        if not self._framed:
            start = self._last_position if self._last_position is not None else np.zeros(3)
            self.recording.send_blueprint(
                blueprint(framing_eye(start, p)), make_active=True, make_default=True
            )
            self._framed = True

    def log_rates(self, stamp_ns: int, rates_hz) -> None:
        """The three commanded helix rates [Hz] on one entity (three series)."""
        rr = _rerun()
        self.set_time(stamp_ns)
        self.recording.log(ENTITY_RATES, rr.Scalars(np.asarray(rates_hz, dtype=float)))

    def log_state(
        self,
        stamp_ns: int,
        stage_name: str,
        heading_error_rad: float,
        distance_m: float,
        kp: float,
        ki: float,
        law: str = "",
        fault_reason: str = "",
    ) -> str | None:
        """Controller state: the scalar plots, and a log entry on a stage change or fault.

        Returns the text of the ``log/stage`` entry written, or None if none was.
        """
        rr = _rerun()
        rec = self.recording
        self.set_time(stamp_ns)
        rec.log(ENTITY_HEADING, rr.Scalars(math.degrees(heading_error_rad)))
        rec.log(ENTITY_DISTANCE, rr.Scalars(distance_m * 1e3))
        rec.log(ENTITY_KP, rr.Scalars(kp))
        rec.log(ENTITY_KI, rr.Scalars(ki))
        faulted = stage_name == "FAULT"
        detail = None
        if stage_name != self._last_stage or (faulted and fault_reason != self._last_fault):
            detail = (
                f"{stage_name}: {fault_reason}"
                if faulted
                else f"{stage_name} (law {law or '-'}, distance {distance_m * 1e3:.3f} mm, "
                f"heading error {math.degrees(heading_error_rad):.2f} deg)"
            )
            rec.log(
                ENTITY_STAGE_LOG,
                rr.TextLog(
                    detail, level=rr.TextLogLevel.ERROR if faulted else rr.TextLogLevel.INFO
                ),
            )
        self._last_stage = stage_name
        self._last_fault = fault_reason if faulted else None
        return detail

    def log_note(self, stamp_ns: int | None, text: str, level: str = "WARN") -> None:
        """A bridge message (e.g. a skipped bad message) on ``log/bridge``.

        With ``stamp_ns`` None the entry goes at the thread's current time on ``ros_time``.
        """
        rr = _rerun()
        if stamp_ns is not None:
            self.set_time(stamp_ns)
        self.recording.log(ENTITY_BRIDGE_LOG, rr.TextLog(text, level=level))


def new_recording(application_id: str = APPLICATION_ID, recording_id: str | None = None):
    """A fresh :class:`rerun.RecordingStream` (not made the global or thread default)."""
    rr = _rerun()
    return rr.RecordingStream(application_id, recording_id=recording_id)


def attach_sinks(
    recording,
    sink: str,
    recording_path: str = "",
    connect_url: str = "",
    grpc_port: int = 9876,
    bind_ip: str = "127.0.0.1",
    memory_limit: str = "1GiB",
) -> dict[str, str]:
    """Point ``recording`` at its sink(s) and send the default blueprint with them.

    Parameters
    ----------
    sink : str
        ``save`` (an ``.rrd`` file only), ``spawn`` (start a native viewer and stream to it),
        ``connect`` (stream to a running viewer at ``connect_url``), ``serve`` (host a gRPC
        server on ``bind_ip:grpc_port``; the web viewer for it is
        :class:`helix_rerun.web_viewer.WebViewerServer`, started by the caller).
    recording_path : str
        The ``.rrd`` file. Required for ``save``; for the other sinks, if given, the file is
        written as well (tee).
    connect_url : str
        ``connect``: the viewer's URL (empty: ``rerun+http://127.0.0.1:9876/proxy``).
    bind_ip : str
        ``serve`` and ``spawn``: the address the gRPC server listens on (default
        ``127.0.0.1``: this machine only; ``0.0.0.0``: every interface).
    memory_limit : str
        ``serve``: what the gRPC server buffers for late viewers; ``spawn``: the viewer's
        server buffer. The oldest data goes first; static data is kept.

    Returns
    -------
    dict
        What was attached: ``file`` (path), ``grpc`` (URL to give ``rerun``).
    """
    rr = _rerun()
    if sink not in SINKS:
        raise ValueError(f"sink must be one of {', '.join(SINKS)}, got {sink!r}")
    if sink == "save" and not recording_path:
        raise ValueError("sink 'save' needs a recording_path")
    sinks = []
    info: dict[str, str] = {}
    if recording_path:
        sinks.append(rr.FileSink(str(recording_path)))
        info["file"] = str(recording_path)
    if sink == "spawn":
        import rerun_bindings  # rr.spawn has no bind address; the binding takes extra args

        rerun_bindings.spawn(
            port=grpc_port,
            memory_limit="75%",
            server_memory_limit=memory_limit,
            hide_welcome_screen=True,
            executable_name="rerun",
            extra_args=["--bind", bind_ip],
            extra_env=[("RERUN_APP_ONLY", "true")],
        )
        url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        sinks.append(rr.GrpcSink(url))
        info["grpc"] = url
    elif sink == "connect":
        url = connect_url or "rerun+http://127.0.0.1:9876/proxy"
        sinks.append(rr.GrpcSink(url))
        info["grpc"] = url
    elif sink == "serve":
        sinks.append(
            rr.GrpcServerSink(bind_ip=bind_ip, port=grpc_port, server_memory_limit=memory_limit)
        )
        host = "127.0.0.1" if bind_ip in ("0.0.0.0", "") else bind_ip
        url = f"rerun+http://{host}:{grpc_port}/proxy"
        info["grpc"] = url
    recording.set_sinks(*sinks, default_blueprint=blueprint())
    return info
