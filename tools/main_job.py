#!/usr/bin/env python3
"""The main job: the paper's Fig. 6 mission through the whole node graph, recorded for Rerun.

    make demo                                    # set up if needed, then run this
    make demo DEMO_ARGS="--serve"                # ... and watch it in the web viewer
    tools/in_env.sh python tools/main_job.py [options]

What it does
------------
1. Checks the environment (the venv and the built workspace; ``make demo`` sets both up).
2. Starts the ``simulator``, ``controller`` and ``rerun_bridge`` executables of the workspace
   as separate processes in the namespace ``/helix``, in a private DDS domain
   (``ROS_DOMAIN_ID``, see ``--domain-id``) with localhost-only discovery, on simulated time
   (``use_sim_time:=true``; the simulator publishes ``/clock`` at ``--real-time-factor``).
3. Waits until every node is connected, sends the goal (latched ``helix_msgs/Goal``: by
   default Fig. 6, position [-10, -15, 20] mm, approach [4, 7, -4]/9, from the origin with
   body +X = [1, 0, 0]) and shows the live progress: stage, distance, heading error, sim and
   wall time (one updating line on a terminal, one line per second otherwise).
4. When the controller reports HOLD, prints the summary -- time per stage, total time, final
   position and approach errors, control effort -- beside the headless experiment of the same
   case (``experiment fig6 --json``: same plant and controller core, no ROS), and writes
   ``summary.json`` beside the recording.
5. Stops every process it started (SIGINT, then SIGTERM, then SIGKILL after timeouts); the
   bridge closes the recording on SIGINT: ``out/main_job/helix_fig6.rrd`` (``rerun <file>``).

Exit status: 0 on HOLD; 1 on FAULT, timeout or a process that died (the reason is printed
with the tail of that process's log); 2 on bad options or a missing set-up; 130 on Ctrl-C /
SIGTERM (everything is stopped first).

The summary's keys are those of ``experiment fig6 --json`` where they apply; its times are
simulated seconds from the controller's stamps (the first ALIGN after the goal is time 0),
the final errors use the true pose (``pose_truth`` when the sensor is noisy, else ``pose``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "ros2_ws" / "install"
NAMESPACE = "/helix"
FIG6_POSITION_M = (-0.010, -0.015, 0.020)
FIG6_APPROACH = (4.0 / 9.0, 7.0 / 9.0, -4.0 / 9.0)
DEFAULT_REAL_TIME_FACTOR = 1.0
DEFAULT_TIMEOUT_S = 120.0
STARTUP_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 10.0
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
RUNNING_STAGES = ("ALIGN", "SWIM", "ORIENT")


class UsageError(Exception):
    """Bad options or a missing set-up: one line, exit status 2."""


class JobFailed(Exception):
    """The mission did not reach HOLD: the reason, exit status 1."""


class Interrupted(Exception):
    """Ctrl-C or SIGTERM."""


# -- options -------------------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="main_job",
        description="Fly the Fig. 6 mission (or another goal) through the simulator, "
        "controller and Rerun bridge nodes; print a summary; write a recording.",
        epilog="Plant, disturbance, sensor and mission parameter names: "
        "`experiment --help` (same --param NAME=VALUE).",
    )
    parser.add_argument(
        "--position",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        default=None,
        help="goal position [m] (default Fig. 6: -0.010 -0.015 0.020)",
    )
    parser.add_argument(
        "--approach",
        nargs=3,
        type=float,
        metavar=("x", "y", "z"),
        default=None,
        help="goal approach vector (default Fig. 6: 4/9 7/9 -4/9; any non-zero length)",
    )
    parser.add_argument(
        "--law",
        choices=("p", "pi", "fuzzy_pi", "proposed"),
        default="proposed",
        help="orientation law (default proposed)",
    )
    parser.add_argument(
        "--mode", choices=("paper", "steer"), default="steer", help="mission mode (default steer)"
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="plant/disturbance/sensor parameter (to the simulator) or mission "
        "parameter (to the controller), as `experiment`; repeatable; "
        "vectors as X,Y,Z",
    )
    parser.add_argument(
        "--real-time-factor",
        type=float,
        default=DEFAULT_REAL_TIME_FACTOR,
        metavar="F",
        help="sim seconds per wall second (default "
        f"{DEFAULT_REAL_TIME_FACTOR:g}; an upper bound on a loaded machine)",
    )
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="simulator waits for the rates answering each pose (no transport "
        "delay in sim time; lets a high --real-time-factor match headless)",
    )
    parser.add_argument(
        "--serve",
        action="store_true",
        help="also serve the web viewer (live; the .rrd is still written)",
    )
    parser.add_argument("--web-port", type=int, default=9090, help="--serve: HTTP port")
    parser.add_argument("--grpc-port", type=int, default=9876, help="--serve: gRPC port")
    parser.add_argument(
        "--linger",
        type=float,
        default=None,
        metavar="S",
        help="keep the graph running S wall seconds after HOLD (default 0; "
        "with --serve: until Ctrl-C)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall seconds for the mission (default {DEFAULT_TIMEOUT_S:g})",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "out" / "main_job",
        metavar="DIR",
        help="where the recording, summary.json and logs go (default out/main_job)",
    )
    parser.add_argument(
        "--domain-id",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID (default: a private one derived from the pid)",
    )
    parser.add_argument(
        "--no-headless", action="store_true", help="skip the headless reference run in the summary"
    )
    return parser


def parse_overrides(items) -> dict[str, str]:
    overrides = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"--param expects NAME=VALUE, got {item!r}")
        overrides[name.strip()] = value.strip()
    return overrides


def ros_literal(value) -> str:
    """A typed value as a ``-p name:=VALUE`` literal (floats keep their dot)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (tuple, list)):
        return "[" + ",".join(repr(float(v)) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass
class Plan:
    """Everything resolved from the options before a process starts."""

    goal_position_m: tuple
    goal_approach: tuple
    law: str
    mode: str
    sim_args: list
    controller_args: list
    overrides: dict
    setup: object  # helix_experiments.experiments.Setup of the headless reference
    recording: Path
    is_fig6: bool


def make_plan(args) -> Plan:
    from helix_experiments.experiments import resolve, split_overrides
    from helix_sim.params import config_to_flat

    overrides = parse_overrides(args.param)
    for name in ("law", "mode"):
        if name in overrides:
            raise UsageError(f"use --{name}, not --param {name}=...")
    if not (math.isfinite(args.real_time_factor) and args.real_time_factor > 0):
        raise UsageError("--real-time-factor must be > 0")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError("--timeout must be > 0")
    position = tuple(args.position) if args.position else FIG6_POSITION_M
    approach = tuple(args.approach) if args.approach else FIG6_APPROACH
    if not all(math.isfinite(v) for v in position + approach):
        raise UsageError("--position and --approach must be finite")
    if math.sqrt(sum(v * v for v in approach)) < 1e-12:
        raise UsageError("--approach must be non-zero")
    try:
        setup = resolve("fig6", args.law, args.mode, overrides)  # validates every override
    except ValueError as error:
        raise UsageError(str(error)) from None
    sim_names, mission_names = split_overrides(overrides)
    flat = config_to_flat(setup.sim)
    sim_args = [f"{name}:={ros_literal(flat[name])}" for name in sim_names]
    controller_args = [f"law:={setup.params.law}", f"mode:={setup.params.mode}"]
    controller_args += [
        f"{name}:={ros_literal(getattr(setup.params, name))}" for name in mission_names
    ]
    is_fig6 = args.position is None and args.approach is None
    name = "helix_fig6.rrd" if is_fig6 else "helix_goal.rrd"
    return Plan(
        position,
        approach,
        setup.params.law,
        setup.params.mode,
        sim_args,
        controller_args,
        overrides,
        setup,
        args.out / name,
        is_fig6,
    )


# -- environment and processes -------------------------------------------------------------


def executable(package: str, name: str) -> Path:
    return INSTALL / package / "lib" / package / name


def check_environment() -> None:
    missing = [
        str(executable(p, n))
        for p, n in (
            ("helix_sim", "simulator"),
            ("helix_control", "controller"),
            ("helix_rerun", "rerun_bridge"),
        )
        if not executable(p, n).exists()
    ]
    if missing:
        raise UsageError(
            f"not built: {', '.join(missing)}; run `make demo` (it sets up the "
            "venv and builds the workspace first)"
        )
    try:
        import rclpy  # noqa: F401
        import rerun  # noqa: F401

        import helix_msgs.msg  # noqa: F401
    except ImportError as error:
        raise UsageError(
            f"{error}: run through `make demo` or `tools/in_env.sh python "
            "tools/main_job.py` (the environment is not sourced)"
        ) from None


def private_domain_id() -> int:
    """A domain id away from the default 0 and from the test suite's 1..100."""
    return 101 + os.getpid() % 100


class Child:
    """A node process in its own process group (so the terminal's Ctrl-C reaches us first)."""

    def __init__(self, name: str, argv: list, env: dict, log_path: Path):
        self.name = name
        self.argv = argv
        self.log_path = log_path
        self._log = open(log_path, "w", encoding="utf-8")
        self.process = subprocess.Popen(
            argv,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def signal(self, sig) -> None:
        try:
            os.killpg(self.process.pid, sig)
        except ProcessLookupError:
            pass

    def log_text(self) -> str:
        self._log.flush()
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""

    def tail(self, lines: int = 15) -> str:
        return "\n".join("    " + line for line in self.log_text().splitlines()[-lines:])

    def close_log(self) -> None:
        self._log.close()


def stop_children(children: list, timeout_s: float = STOP_TIMEOUT_S) -> dict:
    """SIGINT every child, then SIGTERM, then SIGKILL after timeouts; returns exit codes."""
    for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        running = [c for c in children if c.alive()]
        if not running:
            break
        for child in running:
            child.signal(sig)
        deadline = time.monotonic() + wait_s
        for child in running:
            try:
                child.process.wait(max(0.05, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for child in children:
        child.signal(signal.SIGKILL)  # anything a child left behind in its group
        child.close_log()
    return {c.name: c.process.returncode for c in children}


# -- the monitor node ----------------------------------------------------------------------


@dataclass
class StateSample:
    stamp_s: float
    stage: str
    law: str
    heading_error_rad: float
    distance_m: float
    rates_hz: tuple
    fault_reason: str


@dataclass
class Progress:
    """What the monitor has seen of the current mission."""

    goal_stamp_s: float | None = None
    started: bool = False
    states: list = field(default_factory=list)  # StateSample of this mission only
    last_state: StateSample | None = None
    hold: StateSample | None = None
    fault: StateSample | None = None
    pose: tuple | None = None  # (stamp_s, position, orientation) measured
    truth: tuple | None = None  # the same, true (only with a noisy sensor)
    rejected: str = ""


def make_monitor(goal_position_m, goal_approach):
    """The main job's own node: sends the goal, follows the state and the poses."""
    import numpy as np
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from helix_control.conversions import goal_to_msg
    from helix_control.mission import Goal
    from helix_msgs.msg import ControllerState
    from helix_msgs.msg import Goal as GoalMsg
    from helix_ros.messages import pose_from_msg, stamp_to_s
    from helix_ros.qos import GOAL_QOS, POSE_QOS, STATE_QOS

    class MainJobMonitor(Node):
        def __init__(self):
            super().__init__(
                "main_job",
                namespace=NAMESPACE,
                parameter_overrides=[Parameter("use_sim_time", value=True)],
            )
            self.goal = Goal(np.array(goal_position_m, float), np.array(goal_approach, float))
            self.progress = Progress()
            self.goal_publisher = self.create_publisher(GoalMsg, "goal", GOAL_QOS)
            self.create_subscription(
                ControllerState, "controller_state", self.state_callback, STATE_QOS
            )
            self.create_subscription(PoseStamped, "pose", self.pose_callback, POSE_QOS)
            self.create_subscription(PoseStamped, "pose_truth", self.truth_callback, POSE_QOS)

        def now_s(self) -> float:
            return self.get_clock().now().nanoseconds * 1e-9

        def send_goal(self) -> None:
            stamp = self.get_clock().now().to_msg()
            self.progress.goal_stamp_s = stamp_to_s(stamp)
            self.goal_publisher.publish(goal_to_msg(self.goal, "world", stamp))

        def state_callback(self, msg) -> None:
            p = self.progress
            sample = StateSample(
                stamp_to_s(msg.header.stamp),
                msg.stage_name,
                msg.law,
                msg.heading_error_rad,
                msg.distance_m,
                tuple(float(v) for v in msg.rates_hz),
                msg.fault_reason,
            )
            p.last_state = sample
            if p.goal_stamp_s is None or p.hold is not None or p.fault is not None:
                return
            if sample.stage == "FAULT" and sample.fault_reason.startswith("goal rejected"):
                p.rejected = sample.fault_reason
                return
            if not p.started:
                # states of before the goal (IDLE, a stale-pose FAULT at start-up) don't count
                if sample.stage != "ALIGN" or sample.stamp_s < p.goal_stamp_s:
                    return
                p.started = True
            p.states.append(sample)
            if sample.stage == "HOLD":
                p.hold = sample
            elif sample.stage == "FAULT":
                p.fault = sample

        def pose_callback(self, msg) -> None:
            try:
                position, orientation = pose_from_msg(msg)
            except ValueError:
                return
            self.progress.pose = (stamp_to_s(msg.header.stamp), position, orientation)

        def truth_callback(self, msg) -> None:
            try:
                position, orientation = pose_from_msg(msg)
            except ValueError:
                return
            self.progress.truth = (stamp_to_s(msg.header.stamp), position, orientation)

    return MainJobMonitor()


# -- summary -------------------------------------------------------------------------------


def summarize(states: list, goal_position_m, goal_approach, final_pose) -> dict:
    """The metrics of one mission from its controller states (``experiment`` keys).

    ``states`` run from the first ALIGN after the goal to the first HOLD; each state's rates
    are held until the next state's stamp (as the headless runner holds them one period).
    ``final_pose`` is ``(position_m, orientation_xyzw)``, the true pose at HOLD if known.
    """
    import numpy as np

    from helix_control.geometry import heading_error_rad
    from helix_core.rotations import quat_to_matrix

    stage_times: dict[str, float] = {}
    effort = 0.0
    for current, following in zip(states, states[1:]):
        dt = max(0.0, following.stamp_s - current.stamp_s)
        stage_times[current.stage] = stage_times.get(current.stage, 0.0) + dt
        effort += sum(abs(w) for w in current.rates_hz) * dt
    reached = bool(states) and states[-1].stage == "HOLD"
    total = states[-1].stamp_s - states[0].stamp_s if reached else None
    position, orientation = final_pose
    approach = np.asarray(goal_approach, float)
    final_heading = heading_error_rad(quat_to_matrix(orientation), approach)
    return {
        "stage_times_s": {k: round(v, 6) for k, v in stage_times.items()},
        "total_time_s": None if total is None else round(total, 6),
        "final_position_error_m": float(
            np.linalg.norm(np.asarray(position) - np.asarray(goal_position_m))
        ),
        "final_heading_error_deg": math.degrees(final_heading),
        "effort": round(effort, 3),
        "converged": reached,
    }


def headless_reference(plan: Plan) -> dict:
    """The headless experiment of the same case (``experiment fig6`` when it is Fig. 6)."""
    import numpy as np

    from helix_control.mission import Goal
    from helix_experiments.experiments import (
        _start_quaternion,
        run_mission,
        run_setup,
        trace_metrics,
    )

    if plan.is_fig6:
        _, metrics = run_setup(plan.setup)
        return metrics
    setup = plan.setup
    goal = Goal(np.array(plan.goal_position_m), np.array(plan.goal_approach))
    trace = run_mission(
        setup.params,
        setup.sim,
        _start_quaternion((1.0, 0.0, 0.0)),
        goal,
        setup.case.duration_s,
        setup.dt_s,
    )
    return trace_metrics(
        trace, plan.goal_approach, plan.goal_position_m, setup.params.angle_tolerance_rad
    )


def format_summary(summary: dict, headless: dict | None) -> str:
    def fmt(value, unit="", scale=1.0, digits=4):
        return "-" if value is None else f"{value * scale:.{digits}g}{unit}"

    rows = [("", "graph", "headless")]
    stages = list(
        dict.fromkeys(
            list(summary["stage_times_s"]) + list((headless or {}).get("stage_times_s", {}))
        )
    )
    for stage in stages:
        rows.append(
            (
                f"time in {stage}",
                fmt(summary["stage_times_s"].get(stage), " s"),
                fmt((headless or {}).get("stage_times_s", {}).get(stage), " s"),
            )
        )
    h = headless or {}
    rows += [
        (
            "total time to HOLD",
            fmt(summary["total_time_s"], " s"),
            fmt(h.get("total_time_s"), " s"),
        ),
        (
            "final position error",
            fmt(summary["final_position_error_m"], " um", 1e6),
            fmt(h.get("final_position_error_m"), " um", 1e6),
        ),
        (
            "final approach error",
            fmt(summary["final_heading_error_deg"], " deg"),
            fmt(h.get("final_heading_error_deg"), " deg"),
        ),
        (
            "control effort",
            fmt(summary["effort"], " rev", digits=6),
            fmt(h.get("effort"), " rev", digits=6),
        ),
    ]
    width = max(len(r[0]) for r in rows)
    cols = max(len(r[1]) for r in rows)
    lines = [f"  {a:<{width}}  {b:>{cols}}  {c}" for a, b, c in rows]
    return "\n".join(lines)


# -- the job -------------------------------------------------------------------------------


class ProgressPrinter:
    """One updating line on a terminal; one line per second otherwise (CI has no TTY)."""

    def __init__(self, stream=sys.stdout):
        self.stream = stream
        self.tty = stream.isatty()
        self._last = -math.inf
        self._width = 0

    def show(self, text: str, force: bool = False) -> None:
        now = time.monotonic()
        if self.tty:
            if force or now - self._last >= 0.1:
                self.stream.write("\r" + text.ljust(self._width))
                self.stream.flush()
                self._width = len(text)
                self._last = now
        elif force or now - self._last >= 1.0:
            self.stream.write(text + "\n")
            self.stream.flush()
            self._last = now

    def done(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


def progress_line(p: Progress, wall_s: float, sim_start_s: float | None, now_s: float) -> str:
    s = p.last_state if p.started else None
    sim = now_s - sim_start_s if sim_start_s is not None else 0.0
    if s is None:
        stage = "waiting for the controller" if p.goal_stamp_s is not None else "starting"
        return f"[{wall_s:6.1f} s wall] {stage}"
    return (
        f"[{wall_s:6.1f} s wall | {sim:6.2f} s sim] {s.stage:<6} distance "
        f"{s.distance_m * 1e3:8.4f} mm  heading error {math.degrees(s.heading_error_rad):7.3f} "
        f"deg"
    )


def run(args) -> int:
    check_environment()
    plan = make_plan(args)
    domain_id = args.domain_id if args.domain_id is not None else private_domain_id()
    if not 0 <= domain_id <= 232:
        raise UsageError("--domain-id must be in 0..232")
    out = args.out
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    if plan.recording.exists():
        plan.recording.unlink()
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
        RCUTILS_COLORIZED_OUTPUT="0",
    )
    # our own rclpy in the same domain, discovery local too
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    common = ["--ros-args", "-r", f"__ns:={NAMESPACE}", "-p", "use_sim_time:=true"]
    rtf = f"real_time_factor:={float(args.real_time_factor)!r}"
    commands = {
        "simulator": [
            str(executable("helix_sim", "simulator")),
            "--ros-args",
            "-r",
            f"__ns:={NAMESPACE}",
            "-p",
            rtf,
            *(["-p", "lockstep:=true"] if args.lockstep else []),
            *[a for kv in plan.sim_args for a in ("-p", kv)],
        ],
        "controller": [
            str(executable("helix_control", "controller")),
            *common,
            *[a for kv in plan.controller_args for a in ("-p", kv)],
        ],
        "rerun_bridge": [
            str(executable("helix_rerun", "rerun_bridge")),
            *common,
            "-p",
            f"sink:={'serve' if args.serve else 'save'}",
            "-p",
            f"recording_path:={plan.recording}",
            "-p",
            f"web_port:={args.web_port}",
            "-p",
            f"grpc_port:={args.grpc_port}",
        ],
    }
    goal_mm = ", ".join(f"{v * 1e3:g}" for v in plan.goal_position_m)
    approach = ", ".join(f"{v:.4g}" for v in plan.goal_approach)
    print(
        f"helix main job: {'Fig. 6 mission' if plan.is_fig6 else 'mission'} to "
        f"[{goal_mm}] mm, approach [{approach}]; law {plan.law}, mode {plan.mode}, "
        f"real-time factor {args.real_time_factor:g}, ROS_DOMAIN_ID {domain_id}"
        + (f", params {' '.join(args.param)}" if args.param else ""),
        flush=True,
    )

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    children: list[Child] = []
    printer = ProgressPrinter()
    started_wall = time.monotonic()
    summary = None
    status = EXIT_FAILED
    reason = ""
    rclpy.init(args=[], domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    monitor = None
    executor = None
    try:
        for name, argv in commands.items():
            children.append(Child(name, argv, env, logs / f"{name}.log"))
        print(
            "processes: " + ", ".join(f"{c.name} {c.pid}" for c in children) + f"; logs in {logs}",
            flush=True,
        )
        monitor = make_monitor(plan.goal_position_m, plan.goal_approach)
        executor = SingleThreadedExecutor()
        executor.add_node(monitor)

        def check_children():
            for child in children:
                if not child.alive():
                    raise JobFailed(
                        f"{child.name} exited with status "
                        f"{child.process.returncode}:\n{child.tail()}"
                    )

        def spin_until(predicate, timeout_s, what):
            deadline = time.monotonic() + timeout_s
            while not predicate():
                check_children()
                if time.monotonic() > deadline:
                    raise JobFailed(f"timed out after {timeout_s:g} s waiting for {what}")
                executor.spin_once(timeout_sec=0.05)
                printer.show(
                    progress_line(
                        monitor.progress,
                        time.monotonic() - started_wall,
                        monitor.progress.goal_stamp_s,
                        monitor.now_s(),
                    )
                )

        # Every node up and connected: simulator publishing, controller and bridge listening.
        graph_ready = lambda: (  # noqa: E731
            monitor.count_subscribers(f"{NAMESPACE}/goal") >= 2
            and monitor.count_subscribers(f"{NAMESPACE}/pose") >= 3
            and monitor.count_subscribers(f"{NAMESPACE}/controller_state") >= 2
            and monitor.count_publishers(f"{NAMESPACE}/controller_state") >= 1
            and monitor.progress.pose is not None
            and monitor.now_s() > 0.0
        )
        spin_until(graph_ready, STARTUP_TIMEOUT_S, "the simulator, controller and bridge")
        bridge = next(c for c in children if c.name == "rerun_bridge")
        spin_until(
            lambda: "rerun bridge: sink" in bridge.log_text(),
            STARTUP_TIMEOUT_S,
            "the bridge's sink",
        )
        if args.serve:
            printer.done()
            print(
                f"web viewer: http://127.0.0.1:{args.web_port}/?url=rerun+http://127.0.0.1:"
                f"{args.grpc_port}/proxy  (native: rerun --connect "
                f"rerun+http://127.0.0.1:{args.grpc_port}/proxy)",
                flush=True,
            )

        monitor.send_goal()
        p = monitor.progress
        mission_started_wall = time.monotonic()

        def settled():
            if p.rejected:
                raise JobFailed(f"the controller rejected the goal: {p.rejected}")
            if p.fault is not None:
                raise JobFailed(
                    f"FAULT at {p.fault.stamp_s - p.states[0].stamp_s:.3f} s "
                    f"sim ({p.states[-2].stage if len(p.states) > 1 else '-'} "
                    f"stage): {p.fault.fault_reason}"
                )
            return p.hold is not None

        spin_until(settled, args.timeout, "HOLD (the mission did not finish; --timeout)")
        printer.show(
            progress_line(p, time.monotonic() - started_wall, p.goal_stamp_s, monitor.now_s()),
            force=True,
        )
        printer.done()
        mission_wall = time.monotonic() - mission_started_wall
        final = p.truth if p.truth is not None and p.truth[0] >= p.hold.stamp_s - 0.05 else p.pose
        summary = summarize(
            p.states, plan.goal_position_m, plan.goal_approach, (final[1], final[2])
        )
        # the bridge says each stage once it is in the recording: wait for HOLD there
        spin_until(
            lambda: "stage at" in bridge.log_text() and "HOLD (" in bridge.log_text(),
            30.0,
            "the bridge to record HOLD",
        )
        linger = args.linger if args.linger is not None else (math.inf if args.serve else 0.0)
        if linger > 0:
            print(
                "HOLD reached; the graph keeps running "
                + ("until Ctrl-C" if math.isinf(linger) else f"for {linger:g} s"),
                flush=True,
            )
            end = time.monotonic() + linger
            while time.monotonic() < end:
                check_children()
                executor.spin_once(timeout_sec=0.1)
        status = EXIT_OK
        summary.update(
            {
                "case": "fig6" if plan.is_fig6 else "goal",
                "law": plan.law,
                "mode": plan.mode,
                "goal_position_m": list(plan.goal_position_m),
                "goal_approach": list(plan.goal_approach),
                "real_time_factor": args.real_time_factor,
                "mission_wall_time_s": round(mission_wall, 3),
                "params": plan.overrides,
            }
        )
    except (Interrupted, KeyboardInterrupt):
        printer.done()
        reason = "interrupted"
        status = EXIT_INTERRUPTED
    except JobFailed as error:
        printer.done()
        reason = str(error)
        status = EXIT_FAILED
    finally:
        if executor is not None:
            executor.shutdown()
        if monitor is not None:
            monitor.destroy_node()
        rclpy.try_shutdown()
        codes = stop_children(children)
    left = [c.name for c in children if c.alive()]
    wall = time.monotonic() - started_wall
    if status == EXIT_INTERRUPTED:
        print(f"main job: interrupted; stopped {', '.join(codes) or 'nothing'}", file=sys.stderr)
        return status
    if status != EXIT_OK:
        print(f"main job FAILED: {reason}", file=sys.stderr)
        print(f"logs: {logs}", file=sys.stderr)
        return status
    if left or codes.get("rerun_bridge") != 0:
        print(f"main job FAILED: processes did not stop cleanly: {codes}", file=sys.stderr)
        return EXIT_FAILED
    if not plan.recording.exists():
        print(f"main job FAILED: no recording at {plan.recording}", file=sys.stderr)
        return EXIT_FAILED
    headless = None if args.no_headless else headless_reference(plan)
    summary["wall_time_s"] = round(wall, 3)
    summary["recording"] = str(plan.recording)
    summary["process_ids"] = {c.name: c.pid for c in children}
    summary["exit_codes"] = codes
    summary["headless"] = headless
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    print("summary (sim time; 'headless' = the same case without ROS, `experiment fig6`):")
    print(format_summary(summary, headless))
    print(f"recording: {plan.recording}   (open it with: rerun {plan.recording})")
    print(f"summary:   {out / 'summary.json'}   wall time {wall:.1f} s")
    return EXIT_OK


def main(argv=None) -> int:
    def on_sigterm(_signum, _frame):
        raise Interrupted()

    signal.signal(signal.SIGTERM, on_sigterm)
    try:
        args = build_parser().parse_args(argv)
        try:
            return run(args)
        except KeyboardInterrupt:  # Ctrl-C outside the guarded part (children stopped)
            print("main job: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
    except UsageError as error:
        print(f"main job: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
