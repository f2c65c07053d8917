"""``rerun_bridge``: stream the helix graph to Rerun (a file, a native viewer, or the web viewer).

Subscribes (relative names; the graph runs in ``/helix``)::

    pose              geometry_msgs/PoseStamped      measured pose       -> world/robot, trail
    pose_truth        geometry_msgs/PoseStamped      true pose (noise on) -> world/truth
    goal              helix_msgs/Goal (latched)      goal                -> world/goal
    active_goal       helix_msgs/Goal (latched)      the goal the controller took (also
                                                     from goal_pose or reach_pose) -> world/goal
    flagella_rates    std_msgs/Float64MultiArray     helix 1..3 [Hz]     -> plots/rates
    controller_state  helix_msgs/ControllerState     stage, errors, gains -> plots/*, log/stage

Every message is logged at its header stamp on the ``ros_time`` timeline (set in each callback;
Rerun's time is per thread). ``flagella_rates`` has no header: it is logged at the node clock's
time of arrival (simulated time with ``use_sim_time``). A zero stamp is replaced the same way.
What is logged where is in :mod:`helix_rerun.rerun_scene`.

Parameters (read-only after start)
----------------------------------
sink : str
    ``auto`` (default: ``spawn`` if a display is set, else ``save``), ``save``, ``spawn``,
    ``connect`` or ``serve``.
recording_path : str
    The ``.rrd`` file. Empty (default): ``helix.rrd`` in the working directory for ``save``,
    no file for the other sinks; non-empty: written with any sink (tee).
connect_url : str
    ``connect``: URL of a running viewer (default ``rerun+http://127.0.0.1:9876/proxy``).
web_port, grpc_port : int
    ``serve``: HTTP port of the web viewer, gRPC port of the data server (``spawn``: the
    viewer's port).
serve_bind_ip : str
    ``serve``: the address the gRPC server and the web viewer listen on; ``spawn``: the
    spawned viewer's gRPC server. Default ``127.0.0.1``: this machine only; ``0.0.0.0``
    opens them to every interface. The start-up log line gives the addresses actually
    listening (read from ``/proc/net/tcp``).
memory_limit : str
    ``serve``/``spawn``: data the server buffers for late viewers (oldest dropped first).
trail_max_points, trail_min_step_m : int, float
    Trail bound and decimation step [m].
time_kind : str
    ``auto`` (``duration`` with ``use_sim_time``, ``timestamp`` otherwise), ``duration``,
    ``timestamp``.

Publishes ``~/status`` (diagnostic_msgs/DiagnosticStatus, latched: reliable, transient local,
depth 1) once the node spins with its sinks attached (so a supervisor that sees it may stop
the node at once) and again after each ``log/stage`` entry is in the recording: values
``sink``, the sinks (``file``, ``grpc``, ...), ``last_stage`` with ``last_stage_stamp_ns`` (its
``ros_time``) and ``logged_<topic>`` counts. A supervisor waits on it instead of reading the
log (the main job: HOLD is recorded before it stops the graph).

On SIGINT/SIGTERM the recording is flushed and its sinks closed (the ``.rrd`` gets its footer)
before the process exits.

Example::

    helix run helix_rerun rerun_bridge --ros-args -r __ns:=/helix -p use_sim_time:=true \\
        -p sink:=save -p recording_path:=out/run.rrd
"""

from __future__ import annotations

import math
import os
import sys

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from helix_control.conversions import goal_from_msg
from helix_control.mission import Stage
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_rerun.rerun_scene import (
    SINKS,
    TIME_KINDS,
    RerunScene,
    SceneConfig,
    attach_sinks,
    new_recording,
)
from helix_rerun.web_viewer import WebViewerServer, listening_addresses
from helix_ros.messages import pose_from_msg, rates_from_msg
from helix_ros.node_main import run_node
from helix_ros.qos import GOAL_QOS, POSE_QOS, POSE_SUBSCRIPTION_QOS, RATES_QOS, STATE_QOS

SINK_CHOICES = ("auto",) + SINKS
TIME_KIND_CHOICES = ("auto",) + TIME_KINDS
DEFAULT_RECORDING_PATH = "helix.rrd"
_WARN_THROTTLE_S = 5.0
_NS_PER_S = 1_000_000_000
#: Reader queue of the bridge's high-rate subscriptions [messages] (see :func:`recorder_qos`).
RECORDER_DEPTH = 1000
#: ``~/status``: latched, so a supervisor that subscribes late still gets the last one.
STATUS_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def recorder_qos(profile, depth: int = RECORDER_DEPTH):
    """``profile`` (one of :mod:`helix_ros.qos`) with a deeper history for a recorder.

    The control loop wants the newest sample (small depth); the bridge wants every sample:
    a deep reader queue lets DDS keep receiving while the Python executor is busy, so a
    loaded machine delays the recording instead of thinning it. Compatibility is unchanged
    (same reliability and durability).
    """
    return QoSProfile(
        history=profile.history,
        depth=max(profile.depth, depth),
        reliability=profile.reliability,
        durability=profile.durability,
    )


def _stamp_ns(stamp) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time`` (exact, unlike float seconds)."""
    return int(stamp.sec) * _NS_PER_S + int(stamp.nanosec)


class RerunBridge(Node):
    """Subscribes to the graph's topics and logs them through a :class:`RerunScene`."""

    def __init__(self, **kwargs):
        super().__init__("rerun_bridge", **kwargs)
        read_only = dict(read_only=True)
        self.declare_parameter(
            "sink",
            "auto",
            ParameterDescriptor(description=f"one of {', '.join(SINK_CHOICES)}", **read_only),
        )
        self.declare_parameter(
            "recording_path",
            "",
            ParameterDescriptor(
                description=".rrd path ('' = helix.rrd for save, none otherwise)", **read_only
            ),
        )
        self.declare_parameter(
            "connect_url", "", ParameterDescriptor(description="connect: viewer URL", **read_only)
        )
        self.declare_parameter(
            "web_port",
            9090,
            ParameterDescriptor(description="serve: web viewer HTTP port", **read_only),
        )
        self.declare_parameter(
            "grpc_port",
            9876,
            ParameterDescriptor(description="serve: gRPC port; spawn: viewer port", **read_only),
        )
        self.declare_parameter(
            "serve_bind_ip",
            "127.0.0.1",
            ParameterDescriptor(
                description="serve: address of the gRPC server and the web viewer; spawn: of "
                "the viewer's gRPC server (127.0.0.1 = this machine only, 0.0.0.0 = every "
                "interface)",
                **read_only,
            ),
        )
        self.declare_parameter(
            "memory_limit",
            "1GiB",
            ParameterDescriptor(
                description="serve/spawn: server buffer for late viewers", **read_only
            ),
        )
        self.declare_parameter(
            "trail_max_points",
            2000,
            ParameterDescriptor(description="trail bound [points]", **read_only),
        )
        self.declare_parameter(
            "trail_min_step_m",
            1.0e-4,
            ParameterDescriptor(description="trail decimation step [m]", **read_only),
        )
        self.declare_parameter(
            "time_kind",
            "auto",
            ParameterDescriptor(
                description=f"ros_time timeline: one of {', '.join(TIME_KIND_CHOICES)}", **read_only
            ),
        )
        self.add_on_set_parameters_callback(self.parameters_callback)

        get = lambda name: self.get_parameter(name).value  # noqa: E731
        sink = get("sink")
        if sink not in SINK_CHOICES:
            raise ValueError(f"sink must be one of {', '.join(SINK_CHOICES)}, got {sink!r}")
        if sink == "auto":
            sink = (
                "spawn"
                if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                else "save"
            )
        time_kind = get("time_kind")
        if time_kind not in TIME_KIND_CHOICES:
            raise ValueError(
                f"time_kind must be one of {', '.join(TIME_KIND_CHOICES)}, got {time_kind!r}"
            )
        if time_kind == "auto":
            time_kind = "duration" if get("use_sim_time") else "timestamp"
        for name in ("web_port", "grpc_port"):
            if not 0 < get(name) < 65536:
                raise ValueError(f"{name} must be a TCP port, got {get(name)!r}")
        config = SceneConfig(
            trail_max_points=get("trail_max_points"),
            trail_min_step_m=float(get("trail_min_step_m")),
            time_kind=time_kind,
        )
        path = get("recording_path") or (DEFAULT_RECORDING_PATH if sink == "save" else "")
        if path:
            directory = os.path.dirname(os.path.abspath(path))
            os.makedirs(directory, exist_ok=True)

        self._recording = new_recording()
        self.sink_info = attach_sinks(
            self._recording,
            sink,
            recording_path=path,
            connect_url=get("connect_url"),
            grpc_port=get("grpc_port"),
            bind_ip=get("serve_bind_ip"),
            memory_limit=get("memory_limit"),
        )
        self._web_viewer = None
        listening = []
        if sink in ("serve", "spawn"):
            listening = [f"{ip}:{get('grpc_port')}" for ip in listening_addresses(get("grpc_port"))]
        if sink == "serve":
            self._web_viewer = WebViewerServer(
                self.sink_info["grpc"], get("web_port"), get("serve_bind_ip")
            )
            self.sink_info["web"] = self._web_viewer.url
            listening += self._web_viewer.bound
        self.scene = RerunScene(self._recording, config)
        self.scene.log_static()
        self._closed = False
        self.skipped_messages = 0
        #: Messages logged so far, per topic (``pose``, ``goal``, ...).
        self.logged = dict.fromkeys(
            ("pose", "pose_truth", "goal", "flagella_rates", "controller_state"), 0
        )

        self.pose_subscription = self.create_subscription(
            PoseStamped, "pose", self.pose_callback, recorder_qos(POSE_SUBSCRIPTION_QOS)
        )
        self.truth_subscription = self.create_subscription(
            PoseStamped, "pose_truth", self.truth_callback, recorder_qos(POSE_QOS)
        )
        self.goal_subscription = self.create_subscription(
            GoalMsg, "goal", self.goal_callback, GOAL_QOS
        )
        # Goals from the reach_pose action or goal_pose never appear on `goal`: the controller
        # republishes every goal it takes on `active_goal` (a topic goal comes twice, same data)
        self.active_goal_subscription = self.create_subscription(
            GoalMsg, "active_goal", self.goal_callback, GOAL_QOS
        )
        self.rates_subscription = self.create_subscription(
            Float64MultiArray, "flagella_rates", self.rates_callback, recorder_qos(RATES_QOS)
        )
        self.state_subscription = self.create_subscription(
            ControllerState, "controller_state", self.state_callback, recorder_qos(STATE_QOS)
        )
        self._sink = sink
        self._last_stage = ("", 0)  # name, stamp [ns] of the last log/stage entry
        self._status_pub = self.create_publisher(DiagnosticStatus, "~/status", STATUS_QOS)
        self._first_status = self.create_timer(
            0.001, self._first_status_callback, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        where = ", ".join(f"{k} {v}" for k, v in self.sink_info.items()) or "nowhere"
        bound = f"; listening on {', '.join(listening)}" if listening else ""
        self.get_logger().info(
            f"rerun bridge: sink {sink} ({where}){bound}; ros_time is a {time_kind}"
        )

    def parameters_callback(self, parameters):
        # Every bridge parameter is read-only (the sink is fixed at start); rclpy rejects
        # changes to them before this runs. Accept use_sim_time and other inherited ones.
        return SetParametersResult(successful=True)

    # -- helpers -------------------------------------------------------------------------

    def _time_ns(self, stamp) -> int:
        ns = _stamp_ns(stamp)
        return ns if ns > 0 else self.get_clock().now().nanoseconds

    def _count(self, topic: str) -> None:
        self.logged[topic] += 1
        if self.logged[topic] == 1:
            self.get_logger().info(f"receiving {topic}")

    def _skip(self, topic: str, reason: str) -> None:
        self.skipped_messages += 1
        self.get_logger().warn(
            f"skipped a bad {topic} message ({self.skipped_messages} so far): {reason}",
            throttle_duration_sec=_WARN_THROTTLE_S,
        )
        if self.skipped_messages <= 10 or self.skipped_messages % 100 == 0:
            self.scene.log_note(
                self.get_clock().now().nanoseconds,
                f"skipped bad {topic} message #{self.skipped_messages}: {reason}",
            )

    # -- callbacks -----------------------------------------------------------------------

    def pose_callback(self, msg: PoseStamped) -> None:
        try:
            position, orientation = pose_from_msg(msg)
        except ValueError as error:
            self._skip("pose", str(error))
            return
        self.scene.log_pose(self._time_ns(msg.header.stamp), position, orientation)
        self._count("pose")

    def truth_callback(self, msg: PoseStamped) -> None:
        try:
            position, orientation = pose_from_msg(msg)
        except ValueError as error:
            self._skip("pose_truth", str(error))
            return
        self.scene.log_truth(self._time_ns(msg.header.stamp), position, orientation)
        self._count("pose_truth")

    def goal_callback(self, msg: GoalMsg) -> None:
        try:
            goal = goal_from_msg(msg)
        except ValueError as error:
            self._skip("goal", str(error))
            return
        self.scene.log_goal(
            self._time_ns(msg.header.stamp),
            goal.position_m,
            goal.approach,
            goal.position_tolerance_m,
        )
        self._count("goal")

    def rates_callback(self, msg: Float64MultiArray) -> None:
        try:
            rates = rates_from_msg(msg)
        except ValueError as error:
            self._skip("flagella_rates", str(error))
            return
        self.scene.log_rates(self.get_clock().now().nanoseconds, rates)
        self._count("flagella_rates")

    def state_callback(self, msg: ControllerState) -> None:
        try:
            stage_name = Stage(msg.stage).name
        except ValueError:
            self._skip("controller_state", f"unknown stage {msg.stage}")
            return
        numbers = (msg.heading_error_rad, msg.distance_m, msg.kp, msg.ki)
        if not all(math.isfinite(v) for v in numbers):
            self._skip(
                "controller_state",
                f"non-finite heading error, distance or gains {[float(v) for v in numbers]}",
            )
            return
        stamp_ns = self._time_ns(msg.header.stamp)
        entry = self.scene.log_state(
            stamp_ns,
            stage_name,
            msg.heading_error_rad,
            msg.distance_m,
            msg.kp,
            msg.ki,
            law=msg.law,
            fault_reason=msg.fault_reason,
        )
        self._count("controller_state")
        if entry is not None:  # logged after the entry is in the recording
            self.get_logger().info(f"stage at {stamp_ns * 1e-9:.3f} s: {entry}")
            self._last_stage = (stage_name, stamp_ns)
            self.publish_status()

    def _first_status_callback(self) -> None:
        self.destroy_timer(self._first_status)
        self.publish_status()

    def publish_status(self) -> None:
        """``~/status``: the sinks, the last recorded stage and the message counts."""
        values = {
            "sink": self._sink,
            **self.sink_info,
            "last_stage": self._last_stage[0],
            "last_stage_stamp_ns": self._last_stage[1],
            **{f"logged_{topic}": count for topic, count in self.logged.items()},
        }
        self._status_pub.publish(
            DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=self.get_fully_qualified_name(),
                message=f"recording (sink {self._sink})",
                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
            )
        )

    # -- shutdown ------------------------------------------------------------------------

    def flush(self, timeout_s: float = 10.0) -> None:
        """Wait until everything logged so far has reached the sinks."""
        self._recording.flush(timeout_sec=timeout_s)

    def close(self, timeout_s: float = 10.0) -> None:
        """Flush everything logged so far and close the sinks (the file gets its footer)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._recording.flush(timeout_sec=timeout_s)
        finally:
            self._recording.disconnect()
            if self._web_viewer is not None:
                self._web_viewer.stop()

    def destroy_node(self) -> None:
        """Close the sinks first, so the recording is complete however the node stops."""
        self.close()
        super().destroy_node()


def main(args=None) -> int:
    """Run the bridge until SIGINT/SIGTERM; the exit status is 2 for an invalid parameter."""
    return run_node(RerunBridge, "rerun_bridge", args)


if __name__ == "__main__":
    sys.exit(main())
