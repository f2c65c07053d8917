"""The main job: the paper's Fig. 6 mission through the whole node graph, recorded for Rerun.

    make demo                                    # set up if needed, then run this
    make demo DEMO_ARGS="--serve"                # ... and watch it in the web viewer
    main_job [options]                           # after `source env.sh` (or `helix main_job`)

1. Starts the graph of :mod:`helix_bringup.graph` with the bridge (``simulator``,
   ``controller``, ``rerun_bridge`` in ``/helix``) through the supervisor, in a private DDS
   domain with localhost-only discovery, on simulated time, in lockstep (the simulator holds
   sim time until the controller answers each pose: a loaded machine changes the wall time,
   not the mission; ``--no-lockstep`` flies on the wall clock).
2. Waits on the ROS graph: every node's subscriptions and publishers (read from the graph),
   a pose, the clock, and the bridge's ``~/status`` (its sinks are attached).
3. Sends the goal (latched ``helix_msgs/Goal``; default Fig. 6: [-10, -15, 20] mm, approach
   [4, 7, -4]/9, from the origin facing +X) and shows the progress from ``controller_state``.
4. At HOLD, waits until the bridge's status says HOLD is in the recording, stops the graph
   (SIGINT, SIGTERM, SIGKILL after timeouts), and prints the summary -- the metrics of
   ``experiment`` (``trace_metrics``) from the controller states -- beside the headless run of
   the same case, and writes ``summary.json`` beside the recording.

Exit status: 0 at HOLD; 1 on FAULT, a rejected goal, a timeout or a node that died (the reason
and that node's log tail are printed); 2 on bad options or a missing set-up; 130 when
interrupted by SIGINT or SIGTERM (once or repeated: every node is stopped and the recording
closed first; no summary).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from helix_bringup.graph import (
    GraphOptions,
    graph_nodes,
    node_command,
    ros_log_dir,
)
from helix_bringup.summary import format_summary, graph_metrics
from helix_bringup.supervisor import SignalLatch, StopTimeouts, Supervisor
from helix_core.cli import Parser, UsageError, parse_overrides
from helix_experiments.experiments import Setup
from helix_ros import lifeline

DEFAULT_REAL_TIME_FACTOR = 1.0
DEFAULT_TIMEOUT_S = 120.0
STARTUP_TIMEOUT_S = 60.0
RECORDED_TIMEOUT_S = 30.0
NAMESPACE = "helix"
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
_SPIN_S = 0.05


class JobFailed(Exception):
    """The mission did not reach HOLD: the reason, exit status 1."""


class Interrupted(Exception):
    """SIGINT or SIGTERM."""


def default_out() -> Path:
    """``$HELIX_ROOT/out/main_job`` (env.sh sets HELIX_ROOT), else under the ROS log folder."""
    root = os.environ.get("HELIX_ROOT")
    return Path(root) / "out" / "main_job" if root else ros_log_dir() / "helix" / "main_job"


def build_parser() -> Parser:
    parser = Parser(
        prog="main_job",
        description="Fly the Fig. 6 mission (or another goal) through the simulator, "
        "controller and Rerun bridge nodes; print a summary; write a recording.",
        epilog="Plant, disturbance, sensor and mission parameter names: "
        "`experiment --help` (same --param NAME=VALUE). Exit status: 0 HOLD, 1 failed, "
        "2 bad options, 130 interrupted.",
    )
    add = parser.add_argument
    add(
        "--position",
        nargs=3,
        type=float,
        metavar=("X", "Y", "Z"),
        help="goal position [m] (default Fig. 6: -0.010 -0.015 0.020)",
    )
    add(
        "--approach",
        nargs=3,
        type=float,
        metavar=("x", "y", "z"),
        help="goal approach vector (default Fig. 6: 4/9 7/9 -4/9; any non-zero length)",
    )
    add(
        "--law",
        choices=("p", "pi", "fuzzy_pi", "proposed"),
        default="proposed",
        help="orientation law (default proposed)",
    )
    add("--mode", choices=("paper", "steer"), default="steer", help="mission mode (default steer)")
    add(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="plant/disturbance/sensor parameter (to the simulator) or mission parameter (to "
        "the controller), as `experiment`; repeatable; vectors as X,Y,Z",
    )
    add(
        "--real-time-factor",
        type=float,
        default=DEFAULT_REAL_TIME_FACTOR,
        metavar="F",
        help=f"sim seconds per wall second (default {DEFAULT_REAL_TIME_FACTOR:g}; an upper "
        "bound on a loaded machine)",
    )
    add(
        "--lockstep",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="simulator waits for the rates answering each pose (default; no transport delay "
        "in sim time, so a loaded machine or a high --real-time-factor still matches "
        "headless); --no-lockstep flies on the wall clock, late answers act late",
    )
    add(
        "--serve",
        action="store_true",
        help="also serve the web viewer (live; the .rrd is still written)",
    )
    add("--web-port", type=int, default=9090, help="--serve: HTTP port")
    add("--grpc-port", type=int, default=9876, help="--serve: gRPC port")
    add(
        "--linger",
        type=float,
        default=None,
        metavar="S",
        help="keep the graph running S wall seconds after HOLD (default 0; with --serve: "
        "until Ctrl-C)",
    )
    add(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall seconds for the mission (default {DEFAULT_TIMEOUT_S:g})",
    )
    add(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="where the recording, summary.json and logs go (default out/main_job)",
    )
    add(
        "--domain-id",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID (default: a private one derived from the pid)",
    )
    add("--no-headless", action="store_true", help="skip the headless reference run in the summary")
    return parser


@dataclass(frozen=True)
class Plan:
    """Everything resolved from the options before a process starts."""

    goal_position_m: tuple[float, float, float]
    goal_approach: tuple[float, float, float]
    graph: GraphOptions
    setup: Setup  # the headless reference: the same case, law, mode and parameters
    out: Path
    domain_id: int
    is_fig6: bool

    @property
    def recording(self) -> Path:
        return Path(self.graph.recording_path)


def _check_number(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{name} must be a finite number > 0, got {value!r}")


def private_domain_id() -> int:
    """A domain id away from the default 0 and from the test suite's 1..100."""
    return 101 + os.getpid() % 100


def node_parameters(setup, overrides: dict) -> dict[str, dict[str, object]]:
    """The simulator's and the controller's parameters for ``--law/--mode/--param``."""
    from helix_experiments.experiments import split_overrides
    from helix_sim.params import config_to_flat

    sim_names, mission_names = split_overrides(overrides)
    flat = config_to_flat(setup.sim)
    controller = {"law": setup.params.law, "mode": setup.params.mode}
    controller.update({name: getattr(setup.params, name) for name in mission_names})
    return {"simulator": {name: flat[name] for name in sim_names}, "controller": controller}


def make_plan(args) -> Plan:
    """Check the options and resolve the headless case; ``UsageError`` with the reason."""
    from helix_experiments.experiments import resolve

    overrides = parse_overrides(args.param)
    for name in ("law", "mode"):
        if name in overrides:
            raise UsageError(f"use --{name}, not --param {name}=...")
    _check_number("--real-time-factor", args.real_time_factor)
    _check_number("--timeout", args.timeout)
    domain_id = args.domain_id if args.domain_id is not None else private_domain_id()
    if not 0 <= domain_id <= 232:
        raise UsageError("--domain-id must be in 0..232")
    for name in ("web_port", "grpc_port"):
        if not 0 < getattr(args, name) < 65536:
            raise UsageError(f"--{name.replace('_', '-')} must be a TCP port")
    try:
        setup = resolve("fig6", args.law, args.mode, overrides)  # validates every override
    except ValueError as error:
        raise UsageError(str(error)) from None
    position = tuple(args.position) if args.position else setup.case.goal_position_m
    approach = tuple(args.approach) if args.approach else setup.case.target_approach
    if not all(math.isfinite(v) for v in position + approach):
        raise UsageError("--position and --approach must be finite")
    if math.sqrt(sum(v * v for v in approach)) < 1e-12:
        raise UsageError("--approach must be non-zero")
    is_fig6 = args.position is None and args.approach is None
    out = args.out or default_out()
    extra = node_parameters(setup, overrides)
    extra["rerun_bridge"] = {"web_port": args.web_port, "grpc_port": args.grpc_port}
    try:
        graph = GraphOptions(
            namespace=NAMESPACE,
            real_time_factor=args.real_time_factor,
            lockstep=args.lockstep,
            bridge=True,
            sink="serve" if args.serve else "save",
            recording_path=str(out / ("helix_fig6.rrd" if is_fig6 else "helix_goal.rrd")),
            extra=extra,
        )
    except ValueError as error:
        raise UsageError(str(error)) from None
    return Plan(position, approach, graph, setup, out, domain_id, is_fig6)


def start_graph(plan: Plan, supervisor: Supervisor) -> list:
    """Start every node of the plan's graph; returns their specs."""
    specs = graph_nodes(plan.graph)
    commands = [(spec.name, node_command(spec)) for spec in specs]  # LookupError: not built
    for name, command in commands:
        supervisor.start(name, command)
    return specs


class ProgressPrinter:
    """One updating line on a terminal; one line per second otherwise (CI has no TTY)."""

    def __init__(self, stream=sys.stdout):
        self.stream = stream
        self.tty = stream.isatty()
        self._last = -math.inf
        self._width = 0

    def show(self, text: str, force: bool = False) -> None:
        now = time.monotonic()
        if self.tty and (force or now - self._last >= 0.1):
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        elif not self.tty and (force or now - self._last >= 1.0):
            self.stream.write(text + "\n")
        else:
            return
        self.stream.flush()
        self._last = now

    def done(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


def progress_line(progress, wall_s: float, now_s: float) -> str:
    """``[wall | sim] STAGE distance .. heading error ..`` of the mission so far."""
    state = progress.last_state if progress.started else None
    if state is None:
        what = "waiting for the controller" if progress.goal_stamp_s is not None else "starting"
        return f"[{wall_s:6.1f} s wall] {what}"
    sim_s = now_s - progress.goal_stamp_s
    return (
        f"[{wall_s:6.1f} s wall | {sim_s:6.2f} s sim] {state.stage_name:<6} distance "
        f"{state.distance_m * 1e3:8.4f} mm  heading error "
        f"{math.degrees(state.heading_error_rad):7.3f} deg"
    )


class Job:
    """One run: the supervisor, the monitor node and the waits between them."""

    def __init__(
        self, supervisor: Supervisor, latch: SignalLatch, monitor, executor, timeout_s: float
    ):
        self.timeout_s = timeout_s
        self.supervisor = supervisor
        self.latch = latch
        self.monitor = monitor
        self.executor = executor
        self.printer = ProgressPrinter()
        self.started_wall = time.monotonic()

    def check(self) -> None:
        """Raise when a signal came or a node died."""
        if self.latch.signum is not None:
            raise Interrupted()
        dead = self.supervisor.first_exited()
        if dead is not None:
            raise JobFailed(f"{dead.name} exited with status {dead.returncode}:\n{dead.tail()}")

    def spin_until(self, predicate, timeout_s: float, what) -> None:
        """Spin until ``predicate()``; ``what`` (a text, or a function giving one) names it
        in the timeout's reason."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            self.check()
            if time.monotonic() > deadline:
                reason = what() if callable(what) else what
                raise JobFailed(f"timed out after {timeout_s:g} s waiting for {reason}")
            self.executor.spin_once(timeout_sec=_SPIN_S)
            self.show()

    def show(self, force: bool = False) -> None:
        wall_s = time.monotonic() - self.started_wall
        self.printer.show(progress_line(self.monitor.progress, wall_s, self.monitor.now_s()), force)

    def wait_for_graph(self, specs) -> None:
        """Every node connected (read from the ROS graph), the clock, the bridge's status, and
        the controller answering poses (an IDLE state: its pose subscription is matched)."""
        from helix_bringup.monitor import missing_connections

        progress = self.monitor.progress

        def missing() -> list[str]:
            found = missing_connections(self.monitor, specs)
            if progress.last_pose is None or self.monitor.now_s() <= 0.0:
                found.append("no pose and clock yet")
            if progress.last_state is None or progress.last_state.stage_name != "IDLE":
                found.append("the controller has not answered a pose (IDLE)")
            if progress.bridge is None:
                found.append("no rerun_bridge/status yet")
            return found

        self.spin_until(lambda: not missing(), STARTUP_TIMEOUT_S, lambda: "; ".join(missing()))

    def fly(self) -> None:
        """Send the goal and wait for HOLD (``JobFailed`` on a rejection, FAULT or timeout)."""
        progress = self.monitor.progress

        def settled() -> bool:
            if progress.rejected:
                raise JobFailed(f"the controller rejected the goal: {progress.rejected}")
            if progress.fault is not None:
                before = progress.states[-2].stage_name if len(progress.states) > 1 else "-"
                elapsed = progress.fault.stamp_s - progress.states[0].stamp_s
                raise JobFailed(
                    f"FAULT at {elapsed:.3f} s sim ({before} stage): {progress.fault.fault_reason}"
                )
            return progress.hold is not None

        self.monitor.send_goal()
        self.printer.done()
        print(f"goal sent to /{NAMESPACE}/goal; flying to HOLD", flush=True)
        self.spin_until(settled, self.timeout_s, "HOLD (the mission did not finish; --timeout)")
        self.show(force=True)
        self.printer.done()
        # The pose HOLD answered may come after the state that says HOLD (other publisher).
        hold_s = progress.hold.stamp_s
        self.spin_until(
            lambda: any(
                p.stamp_s >= hold_s - 1e-9 for p in (progress.truths or progress.poses)[-3:]
            ),
            RECORDED_TIMEOUT_S,
            "the pose that HOLD answered",
        )

    def wait_recorded(self) -> None:
        """Until the bridge says HOLD is in the recording (its ``~/status``)."""
        hold = self.monitor.progress.hold
        self.spin_until(
            lambda: self.monitor.recorded("HOLD", hold.stamp_s),
            RECORDED_TIMEOUT_S,
            "the bridge to record HOLD",
        )

    def linger(self, seconds: float) -> None:
        if seconds <= 0:
            return
        print(
            "HOLD reached; the graph keeps running "
            + ("until Ctrl-C" if math.isinf(seconds) else f"for {seconds:g} s"),
            flush=True,
        )
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.check()
            self.executor.spin_once(timeout_sec=0.1)


def headless_reference(plan: Plan) -> dict:
    """The headless run of the same case (``experiment fig6`` when it is Fig. 6)."""
    import numpy as np

    from helix_control.mission import Goal
    from helix_experiments.experiments import run_mission, run_setup, trace_metrics

    setup = plan.setup
    if plan.is_fig6:
        return run_setup(setup)[1]
    goal = Goal(np.array(plan.goal_position_m), np.array(plan.goal_approach))
    start = (0.0, 0.0, 0.0, 1.0)  # the simulator's initial orientation: body +X = world +X
    trace = run_mission(setup.params, setup.sim, start, goal, setup.case.duration_s)
    return trace_metrics(
        trace, plan.goal_approach, plan.goal_position_m, setup.params.angle_tolerance_rad
    )


def mission_summary(plan: Plan, progress, mission_wall_s: float) -> dict:
    """The graph's metrics (true poses when the sensor had noise or latency) and the run."""
    poses = progress.truths or progress.poses
    summary = graph_metrics(
        progress.states,
        poses,
        plan.goal_position_m,
        plan.goal_approach,
        plan.setup.params.angle_tolerance_rad,
    )
    summary.update(
        {
            "case": "fig6" if plan.is_fig6 else "goal",
            "law": plan.setup.params.law,
            "mode": plan.setup.params.mode,
            "goal_position_m": list(plan.goal_position_m),
            "goal_approach": list(plan.goal_approach),
            "real_time_factor": plan.graph.real_time_factor,
            "lockstep": plan.graph.lockstep,
            "mission_wall_time_s": round(mission_wall_s, 3),
        }
    )
    return summary


def ros_environment(domain_id: int) -> dict[str, str]:
    return dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
        RCUTILS_COLORIZED_OUTPUT="0",
    )


def announce(plan: Plan, args) -> None:
    goal_mm = ", ".join(f"{v * 1e3:g}" for v in plan.goal_position_m)
    approach = ", ".join(f"{v:.4g}" for v in plan.goal_approach)
    print(
        f"helix main job: {'Fig. 6 mission' if plan.is_fig6 else 'mission'} to [{goal_mm}] mm, "
        f"approach [{approach}]; law {plan.setup.params.law}, mode {plan.setup.params.mode}, "
        f"real-time factor {plan.graph.real_time_factor:g}"
        + (", lockstep" if plan.graph.lockstep else "")
        + f", ROS_DOMAIN_ID {plan.domain_id}"
        + (f", params {' '.join(args.param)}" if args.param else ""),
        flush=True,
    )


def fly_graph(plan: Plan, args, supervisor: Supervisor, latch: SignalLatch) -> tuple[dict, float]:
    """Start the graph, fly the mission, wait for the recording; the summary and wall time."""
    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from helix_bringup.monitor import MainJobMonitor
    from helix_control.mission import Goal

    specs = start_graph(plan, supervisor)
    print(
        "processes: "
        + ", ".join(f"{c.name} {c.pid}" for c in supervisor.children)
        + f"; logs in {supervisor.log_dir}",
        flush=True,
    )
    context = rclpy.Context()
    rclpy.init(
        context=context, domain_id=plan.domain_id, signal_handler_options=SignalHandlerOptions.NO
    )
    goal = Goal(np.array(plan.goal_position_m, float), np.array(plan.goal_approach, float))
    monitor = MainJobMonitor(NAMESPACE, goal, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(monitor)
    job = Job(supervisor, latch, monitor, executor, args.timeout)
    try:
        job.wait_for_graph(specs)
        if args.serve:
            job.printer.done()
            print(
                f"web viewer: http://127.0.0.1:{args.web_port}/?url=rerun+http://127.0.0.1:"
                f"{args.grpc_port}/proxy  (native: rerun --connect "
                f"rerun+http://127.0.0.1:{args.grpc_port}/proxy)",
                flush=True,
            )
        started = time.monotonic()
        job.fly()
        mission_wall_s = time.monotonic() - started
        summary = mission_summary(plan, monitor.progress, mission_wall_s)
        job.wait_recorded()
        job.linger(args.linger if args.linger is not None else (math.inf if args.serve else 0.0))
        return summary, time.monotonic() - job.started_wall
    finally:
        job.printer.done()
        executor.shutdown()
        monitor.destroy_node()
        rclpy.try_shutdown(context=context)


def finish(
    plan: Plan, summary: dict, codes: dict, supervisor: Supervisor, wall_s: float, headless: bool
) -> int:
    """Check the stop and the recording, write summary.json, print the summary."""
    unclean = {
        c.name: codes[c.name]
        for c in supervisor.children
        if codes[c.name] != 0 or len(c.signals_sent) > 1
    }
    if unclean:
        print(
            f"main job FAILED: nodes did not stop cleanly (exit codes): {unclean}", file=sys.stderr
        )
        return EXIT_FAILED
    if not plan.recording.exists():
        print(f"main job FAILED: no recording at {plan.recording}", file=sys.stderr)
        return EXIT_FAILED
    reference = headless_reference(plan) if headless else None
    summary.update(
        {
            "wall_time_s": round(wall_s, 3),
            "recording": str(plan.recording),
            "process_ids": {c.name: c.pid for c in supervisor.children},
            "exit_codes": codes,
            "headless": reference,
        }
    )
    path = plan.out / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    print("summary (sim time; 'headless' = the same case without ROS, `experiment fig6`):")
    print(format_summary(summary, reference))
    print(f"recording: {plan.recording}   (open it with: rerun {plan.recording})")
    print(f"summary:   {path}   wall time {wall_s:.1f} s")
    return EXIT_OK


def run(args, latch: SignalLatch) -> int:
    plan = make_plan(args)
    announce(plan, args)
    logs = plan.out / "logs"
    plan.recording.unlink(missing_ok=True)
    supervisor = Supervisor(ros_environment(plan.domain_id), logs, StopTimeouts())
    summary, wall_s, status, reason = None, 0.0, EXIT_FAILED, ""
    try:
        summary, wall_s = fly_graph(plan, args, supervisor, latch)
        status = EXIT_OK
    except Interrupted:
        status, reason = EXIT_INTERRUPTED, f"interrupted ({latch.name})"
    except JobFailed as error:
        status, reason = EXIT_FAILED, str(error)
    finally:
        codes = supervisor.stop()
    if status == EXIT_INTERRUPTED:
        print(
            f"main job: {reason}; stopped {', '.join(codes)}; recording {plan.recording}",
            file=sys.stderr,
        )
        return status
    if status != EXIT_OK or summary is None:
        print(f"main job FAILED: {reason}\nlogs: {logs}", file=sys.stderr)
        return status
    return finish(plan, summary, codes, supervisor, wall_s, not args.no_headless)


def main(argv=None) -> int:
    """The ``main_job`` entry point; the exit status of the module docstring."""
    latch = SignalLatch().install()  # first, so no signal finds Python's default handler
    lifeline.watch(lambda text: print(f"main job: {text}", file=sys.stderr, flush=True))
    try:
        args = build_parser().parse_args(argv)
        return run(args, latch)
    except UsageError as error:
        print(f"main job: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except (LookupError, ImportError) as error:  # not built, or the workspace not sourced
        print(
            f"main job: error: {error}; run `make demo` (it sets up and builds first) or "
            "`source env.sh` first",
            file=sys.stderr,
        )
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
