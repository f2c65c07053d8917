"""The ``simulator`` node: the plant in a ROS graph, and the graph's clock.

Topics (relative; the node runs in ``/helix`` unless remapped with ``-r __ns:=/other``):

- subscribes ``flagella_rates`` (std_msgs/Float64MultiArray): helix 1, 2, 3 [Hz], held
  (zero-order hold) until the next message; after ``rates_timeout_s`` of sim time without a
  message the helices stop. A bad message (wrong length, NaN/inf) stops them too.
- publishes ``pose`` (geometry_msgs/PoseStamped, frame ``world_frame``) as the sensor model
  (:mod:`helix_sim.camera_model`, the one the headless runner uses) delivers frames: captured
  every ``1 / pose_rate_hz`` of sim time, with noise and drops, published at its release time
  (capture + latency and jitter, to the integration step), stamped with the time the pose was
  true (so the latency shows as old stamps; a stamp is never repeated).
- publishes ``pose_truth`` (same type, stamp = now) when the sensor has noise or latency.
- publishes ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock``: sim time, which
  ``use_sim_time:=true`` nodes follow; once before every pose (so no node sees a pose from its
  future) and otherwise at most every 10 ms of wall time. Sim time starts at 0 and never goes
  back (a reset restarts the plant, not the clock).
- service ``reset`` (helix_msgs/srv/ResetPose): to the initial pose or a given one.

Timing: a steady-clock (wall) timer at ``tick_rate_hz`` catches the plant up to
``real_time_factor`` x elapsed wall time, in steps of ``1 / integration_rate_hz`` of sim time;
if it falls more than 0.1 s of wall time behind it drops the backlog (and says so), so the
real-time factor is an upper bound on a loaded machine. With ``lockstep`` the node holds sim
time after each pose until the controller answers it (or ``lockstep_timeout_s`` of wall time
passes), so the controller's compute and transport time costs no sim time: the loop then
behaves like the headless experiment however fast or loaded the machine is. Without it, a
controller latency of L wall seconds is a delay of ``real_time_factor`` x L in sim time.

The answer to a pose: while a ``controller_state`` publisher is matched, the
``controller_state`` (helix_msgs/ControllerState) stamped with that pose's stamp; in lockstep
the rates then come from ``controller_state.rates_hz`` (the values the controller publishes
on ``flagella_rates``), all from one topic in the order sent, and ``flagella_rates`` is not
read. A late answer (to an older pose, after the timeout) acts when it comes but releases no
hold, so it cannot shift the loop by a period. Without a ``controller_state`` publisher (a
controller of your own), any ``flagella_rates`` message answers the last pose.

Parameters: every plant, disturbance and sensor parameter of :mod:`helix_sim.params` (same
names; 3-vectors are double arrays) plus :data:`NODE_PARAMETERS`. All can be set at run time
and are validated first (an invalid set is refused with the reason). Changing a plant,
disturbance or sensor parameter restarts the plant from its current true pose (helices at
rest, random streams reseeded). ``config/simulator.yaml`` holds all of them.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray

from helix_core.parameters import ParamSpec, by_name
from helix_msgs.msg import ControllerState
from helix_msgs.srv import ResetPose
from helix_ros.messages import (
    finite_values,
    pose_from_msg,
    pose_to_msg,
    rates_from_msg,
    s_to_stamp,
)
from helix_ros.node_main import run_node
from helix_ros.parameters import checked_changes, declare
from helix_ros.qos import CLOCK_QOS, POSE_QOS, RATES_QOS, STATE_QOS
from helix_sim.camera_model import Frame
from helix_sim.pacing import TIME_EPS_S, Lockstep, Pacing
from helix_sim.params import PARAMETERS, SimConfig, config_from_overrides
from helix_sim.plant import Plant

#: The node's own parameters (the plant's are :data:`helix_sim.params.PARAMETERS`).
NODE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("world_frame", "str", "world", "frame_id of pose and pose_truth"),
    ParamSpec(
        "integration_rate_hz",
        "float",
        1000.0,
        "plant integration rate, sim time (step = 1 / this)",
        "Hz",
        low=1.0,
        high=100000.0,
    ),
    ParamSpec(
        "real_time_factor",
        "float",
        1.0,
        "sim seconds per wall second (> 1: faster than real time)",
        low=0.01,
        high=100.0,
    ),
    ParamSpec(
        "tick_rate_hz",
        "float",
        250.0,
        "wall-clock rate of the stepping timer (each tick catches up); rates are "
        "applied at the next tick",
        "Hz",
        low=1.0,
        high=1000.0,
    ),
    ParamSpec(
        "rates_timeout_s",
        "float",
        0.5,
        "sim time without flagella_rates after which the helices stop (0 = never)",
        "s",
        low=0.0,
        high=60.0,
    ),
    ParamSpec("publish_clock", "bool", True, "publish sim time on /clock"),
    ParamSpec(
        "lockstep",
        "bool",
        False,
        "after each pose, hold sim time until the controller answers it (controller_state "
        "stamped with that pose, else any flagella_rates): no transport delay in sim time; "
        "real_time_factor becomes an upper bound",
    ),
    ParamSpec(
        "lockstep_timeout_s",
        "float",
        0.1,
        "lockstep: wall time to wait for the answer before going on without it",
        "s",
        low=0.0,
        high=10.0,
        low_exclusive=True,
    ),
    ParamSpec(
        "initial_position_m",
        "float[3]",
        (0.0, 0.0, 0.0),
        "start pose position, world frame (also the reset default)",
        "m",
        low=-1.0,
        high=1.0,
    ),
    ParamSpec(
        "initial_orientation_xyzw",
        "float[4]",
        (0.0, 0.0, 0.0, 1.0),
        "start orientation, world-from-body quaternion x, y, z, w",
        low=-1.0,
        high=1.0,
    ),
    ParamSpec(
        "reset_position_limit_m",
        "float",
        0.1,
        "reset and initial positions must lie within +-this on every axis, world frame",
        "m",
        low=0.0,
        high=1.0,
        low_exclusive=True,
    ),
)

_MAX_BACKLOG_WALL_S = 0.1
_CLOCK_PERIOD_WALL_S = 0.01  # /clock between poses: at most this often (each costs every
# use_sim_time node a callback)
_LOG_PERIOD_S = 1.0
_RESET_REFUSED = "reset refused: "


def _check_node_parameters(values: dict) -> None:
    """What the specs' ranges cannot say (``ValueError`` with the reason)."""
    if not values["world_frame"].strip():
        raise ValueError("world_frame must not be empty")
    if values["pose_rate_hz"] > values["integration_rate_hz"]:
        raise ValueError("pose_rate_hz must not exceed integration_rate_hz")
    check_pose_limits(
        values["initial_position_m"],
        values["initial_orientation_xyzw"],
        values["reset_position_limit_m"],
        "initial_position_m",
        "initial_orientation_xyzw",
    )


def check_pose_limits(
    position_m, orientation_xyzw, limit_m: float, position_name: str, orientation_name: str
) -> None:
    """Raise ``ValueError`` unless the position lies within +-``limit_m`` on every axis and the
    quaternion's norm is finite and non-zero (computed as the plant computes it, so
    (1e300, 0, 0, 0), whose norm overflows, is refused)."""
    if not math.isfinite(limit_m) or limit_m <= 0.0:
        raise ValueError(f"reset_position_limit_m must be finite and > 0, got {limit_m!r}")
    position = [float(v) for v in position_m]
    if not all(math.isfinite(v) and abs(v) <= limit_m for v in position):
        raise ValueError(
            f"{position_name} {position} m is not within +-{limit_m:g} m on every axis "
            "(reset_position_limit_m)"
        )
    norm = float(np.sqrt(np.sum(np.square(np.asarray(orientation_xyzw, dtype=float)))))
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(
            f"{orientation_name} must have a finite, non-zero norm, got "
            f"{[float(v) for v in orientation_xyzw]}"
        )


class SimulatorNode(Node):
    """The plant of :mod:`helix_sim.plant` behind ``flagella_rates`` -> ``pose``."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", "helix")
        super().__init__("simulator", **kwargs)
        self._specs = by_name(PARAMETERS + NODE_PARAMETERS)
        values = declare(self, self._specs.values())
        config = self._validate(values)  # raises ValueError: a bad params file stops start-up
        self._values = values
        self._config = config
        self._plant = Plant(
            config, values["initial_position_m"], values["initial_orientation_xyzw"]
        )
        self._time_offset_s = 0.0  # sim time = offset + plant time
        self._pacing = Pacing(values["real_time_factor"], _MAX_BACKLOG_WALL_S)
        self._lockstep = Lockstep(values["lockstep_timeout_s"])
        self._last_pose_stamp_s = -math.inf
        self._last_pose_stamp: tuple[int, int] | None = None  # (sec, nanosec) as published
        self._last_clock_s = -math.inf
        self._last_clock_wall_s = -math.inf
        self._rates_hz = np.zeros(3)
        self._rates_time_s: float | None = None  # sim time of the last good rates message
        self._rates_source = "flagella_rates"  # its topic (controller_state in lockstep)
        self._rates_stale = True

        self._pose_pub = self.create_publisher(PoseStamped, "pose", POSE_QOS)
        self._truth_pub = self.create_publisher(PoseStamped, "pose_truth", POSE_QOS)
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        self._rates_sub = self.create_subscription(
            Float64MultiArray, "flagella_rates", self.rates_callback, RATES_QOS
        )
        self._state_sub = None  # controller_state, the stamped answers: only in lockstep
        self._subscribe_answers()
        self._reset_srv = self.create_service(ResetPose, "reset", self.reset_callback)
        self._steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = None
        self._start_timer()
        self.add_on_set_parameters_callback(self.parameters_callback)
        self._publish_clock()
        self.get_logger().info(
            f"simulating at {values['real_time_factor']:g}x real time, pose at "
            f"{values['pose_rate_hz']:g} Hz in frame '{values['world_frame']}'"
        )

    # -- parameters ------------------------------------------------------------------------

    def _validate(self, values: dict) -> SimConfig:
        _check_node_parameters(values)
        return config_from_overrides({spec.name: values[spec.name] for spec in PARAMETERS})

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Validate a parameter change as a whole; apply it only if all of it is valid."""
        try:
            values = checked_changes(self._specs, parameters, self._values)
            config = self._validate(values)
        except ValueError as error:
            self.get_logger().warn(
                f"parameter change refused: {error}", throttle_duration_sec=_LOG_PERIOD_S
            )
            return SetParametersResult(successful=False, reason=str(error))
        old = self._values
        self._values = values
        if config != self._config:
            self._config = config
            self._restart_plant(self._plant.position_m, self._plant.orientation_xyzw)
        self._lockstep.timeout_s = self._values["lockstep_timeout_s"]
        self._subscribe_answers()
        if any(old[name] != values[name] for name in ("real_time_factor", "tick_rate_hz")):
            self._pacing.real_time_factor = self._values["real_time_factor"]
            self._pacing.anchor()
            self._start_timer()
        return SetParametersResult(successful=True)

    # -- time ------------------------------------------------------------------------------

    @property
    def sim_time_s(self) -> float:
        """Sim time [s]: what ``/clock`` says."""
        return self._time_offset_s + self._plant.time_s

    @property
    def plant(self) -> Plant:
        """The plant (for tests and tools; the node owns it)."""
        return self._plant

    def _start_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._timer = self.create_timer(
            1.0 / self._values["tick_rate_hz"], self.tick_callback, clock=self._steady_clock
        )

    def _restart_plant(self, position_m, orientation_xyzw) -> None:
        """A new plant at the given pose; the old one stays unless this one was built."""
        plant = Plant(
            self._config,
            self._values["initial_position_m"],
            self._values["initial_orientation_xyzw"],
        )
        plant.reset(position_m, orientation_xyzw)
        self._time_offset_s, self._plant = self.sim_time_s, plant
        self._pacing.anchor()

    def _subscribe_answers(self) -> None:
        """Subscribe ``controller_state`` (the stamped answers) while in lockstep only."""
        if self._values["lockstep"] and self._state_sub is None:
            self._state_sub = self.create_subscription(
                ControllerState, "controller_state", self.state_callback, STATE_QOS
            )
        elif not self._values["lockstep"] and self._state_sub is not None:
            self.destroy_subscription(self._state_sub)
            self._state_sub = None

    def _stamped_answers(self) -> bool:
        """True when the rates come stamped on ``controller_state`` (lockstep, a publisher)."""
        return self._state_sub is not None and self._state_sub.get_publisher_count() > 0

    # -- callbacks -------------------------------------------------------------------------

    def rates_callback(self, msg: Float64MultiArray) -> None:
        if self._stamped_answers():
            return  # the same rates come stamped, in order, on controller_state
        try:
            rates = rates_from_msg(msg)
        except ValueError as error:
            self._refuse_rates("flagella_rates", error)
            return
        self._take_rates(rates, "flagella_rates", None)

    def state_callback(self, msg: ControllerState) -> None:
        """Lockstep: the controller's answer to the pose stamped ``msg.header.stamp``."""
        try:
            rates = finite_values("rates_hz", msg.rates_hz)
        except ValueError as error:
            self._refuse_rates("controller_state", error)
            return
        stamp = msg.header.stamp
        self._take_rates(rates, "controller_state", (stamp.sec, stamp.nanosec))

    def _refuse_rates(self, source: str, error: ValueError) -> None:
        self._rates_hz = np.zeros(3)
        self.get_logger().warn(
            f"bad rates on {source} ({error}): helices stopped",
            throttle_duration_sec=_LOG_PERIOD_S,
        )

    def _take_rates(self, rates: np.ndarray, source: str, answered_stamp) -> None:
        """Hold ``rates`` [Hz] from now on; release lockstep if they answer the last pose."""
        self._rates_hz = rates
        self._rates_time_s = self.sim_time_s
        self._rates_source = source
        if self._rates_stale:
            self._rates_stale = False
            self.get_logger().info(f"receiving rates on {source}")
        if self._lockstep.answer(answered_stamp):
            self.tick_callback()  # lockstep: go on at once, not at the next tick

    def reset_callback(self, request, response):
        """Validate the whole request first; only a valid one replaces the plant."""
        try:
            if request.use_initial_pose:
                position, orientation = (
                    self._values["initial_position_m"],
                    self._values["initial_orientation_xyzw"],
                )
            else:
                p, q = request.pose.position, request.pose.orientation
                check_pose_limits(
                    (p.x, p.y, p.z),
                    (q.x, q.y, q.z, q.w),
                    self._values["reset_position_limit_m"],
                    "position",
                    "orientation",
                )
                position, orientation = pose_from_msg(request.pose)
            self._restart_plant(position, orientation)
        except ValueError as error:
            response.success = False
            response.message = f"{_RESET_REFUSED}{error}"
            self.get_logger().warn(response.message, throttle_duration_sec=_LOG_PERIOD_S)
            return response
        self._rates_hz = np.zeros(3)
        self._rates_time_s = None
        response.success = True
        response.message = (
            f"reset to position {np.round(self._plant.position_m, 9).tolist()} m "
            f"at sim time {self.sim_time_s:.6f} s"
        )
        self.get_logger().info(response.message)
        return response

    def tick_callback(self) -> None:
        values = self._values
        holding, waited_s = self._lockstep.blocked(time.monotonic())
        if holding:
            return
        if waited_s is not None:
            self.get_logger().warn(
                f"lockstep: no answer {waited_s:.3f} s after the pose; going on",
                throttle_duration_sec=5.0,
            )
        target_s, dropped_wall_s = self._pacing.target_s(time.monotonic(), self.sim_time_s)
        if dropped_wall_s > 0.0 and not values["lockstep"]:
            # in lockstep, waiting for the controller is the point
            self.get_logger().warn(
                f"simulator {dropped_wall_s:.3f} s behind real_time_factor "
                f"{values['real_time_factor']:g}: dropping the backlog (the machine is too "
                "slow for this factor)",
                throttle_duration_sec=5.0,
            )
        dt_s = 1.0 / values["integration_rate_hz"]
        rates = self._held_rates()
        # A frame due now (the first one, at the start or after a reset) goes out before the
        # plant moves; then the frames the sensor delivers by the end of each step.
        awaiting = self._publish_delivered()
        while not awaiting and self.sim_time_s + dt_s <= target_s + TIME_EPS_S:
            self._plant.step(rates, dt_s)
            awaiting = self._publish_delivered()
        if time.monotonic() - self._last_clock_wall_s >= _CLOCK_PERIOD_WALL_S:
            self._publish_clock()

    def _publish_delivered(self) -> bool:
        """Offer the true pose to the sensor and publish every frame it delivers by now, each
        at its release time (to the integration step: the sensor model's own schedule, as
        headless); True when lockstep now awaits the answer to the last one."""
        self._plant.capture()
        published = False
        for frame in self._plant.delivered():
            published = self._publish_frame(frame) or published
        if not (published and self._values["lockstep"]):
            return False
        if self._stamped_answers():
            self._lockstep.wait(time.monotonic(), self._last_pose_stamp)
            return True
        if self._rates_sub.get_publisher_count() > 0:
            self._lockstep.wait(time.monotonic())
            return True
        return False

    # -- helpers ---------------------------------------------------------------------------

    def _held_rates(self) -> np.ndarray:
        timeout = self._values["rates_timeout_s"]
        if self._rates_time_s is None:
            return np.zeros(3)
        if timeout > 0.0 and self.sim_time_s - self._rates_time_s > timeout:
            if not self._rates_stale:
                self._rates_stale = True
                self.get_logger().warn(
                    f"no rates on {self._rates_source} for {timeout:g} s of sim time: "
                    "helices stopped"
                )
            return np.zeros(3)
        return self._rates_hz

    def _publish_clock(self) -> None:
        now = self.sim_time_s
        if self._values["publish_clock"] and now != self._last_clock_s:
            self._clock_pub.publish(ClockMsg(clock=s_to_stamp(now)))
            self._last_clock_s = now
            self._last_clock_wall_s = time.monotonic()

    def _publish_frame(self, frame: Frame) -> bool:
        """Publish ``frame`` as ``pose`` (and the truth now); False if it is not newer than
        the last pose published (a restarted plant's first frames)."""
        stamp_s = self._time_offset_s + frame.stamp_s
        if stamp_s <= self._last_pose_stamp_s:
            return False
        self._publish_clock()  # /clock first, so no subscriber sees a pose from its future
        world_frame = self._values["world_frame"]
        msg = PoseStamped()
        msg.header.frame_id = world_frame
        msg.header.stamp = s_to_stamp(stamp_s)
        msg.pose = pose_to_msg(frame.position_m, frame.orientation_xyzw)
        self._pose_pub.publish(msg)
        self._last_pose_stamp_s = stamp_s
        self._last_pose_stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        sensor = self._config.sensor
        if sensor.position_noise_m > 0.0 or sensor.angle_noise_rad > 0.0 or sensor.latency_s > 0.0:
            truth = PoseStamped()
            truth.header.frame_id = world_frame
            truth.header.stamp = s_to_stamp(self.sim_time_s)
            truth.pose = pose_to_msg(self._plant.position_m, self._plant.orientation_xyzw)
            self._truth_pub.publish(truth)
        return True


def main(args=None) -> int:
    return run_node(SimulatorNode, "simulator", args)


if __name__ == "__main__":
    sys.exit(main())
