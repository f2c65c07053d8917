"""The ``camera_standin`` node: a pose source that behaves like a camera localizer.

It watches the true pose and republishes it the way a camera pipeline would, so the
controller can be tried against camera-like input before a real localizer exists
(``docs/localizer.md``). The sampling logic is :mod:`helix_sim.camera_model`; this node only
moves messages in and out of it.

Topics (relative; the node runs in ``/helix`` unless remapped with ``-r __ns:=/other``):

- subscribes ``pose_truth`` (geometry_msgs/PoseStamped): the true pose. The simulator
  publishes ``pose_truth`` when its own sensor model is on; with it off its ``pose`` is the
  truth, so run ``-r pose_truth:=pose``.
- publishes ``camera/pose`` (geometry_msgs/PoseStamped, the input's frame_id) at
  ``pose_rate_hz``, with noise, each frame ``latency_s`` +- ``latency_jitter_s`` after the
  time its pose was true and stamped with that time, frames lost with
  ``frame_drop_probability`` and all of them during an outage. Point the controller at it
  with ``-r pose:=camera/pose``.

Parameters: :data:`helix_sim.camera_model.CAMERA_PARAMETERS`, the sensor parameters of the
simulator, ``experiment`` and ``open_loop`` (same names and ranges) with a camera's defaults,
and ``seed``. All can be changed at run time (validated first; an invalid change is refused
with the reason), e.g. an outage from now on for 2 s: ``outage_start_s`` = the node clock's
now, ``outage_duration_s`` = 2.0. A new outage loses the frames of its window still in
flight; one that would start at or before the stamp of a frame already published is refused
(that frame is out: pick a later start). ``seed`` is read-only (start-up only).

Times are the node clock's: run it with ``use_sim_time:=true`` next to the simulator, so the
latency is in simulated time like everything else.
"""

from __future__ import annotations

import dataclasses
import sys

from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from helix_core.parameters import by_name
from helix_ros.messages import pose_from_msg, pose_to_msg, s_to_stamp, stamp_to_s
from helix_ros.node_main import run_node
from helix_ros.parameters import checked_changes, declare
from helix_ros.qos import POSE_QOS
from helix_sim.camera_model import CAMERA_PARAMETERS, CameraModel, CameraParams

_MIN_WAIT_S = 1e-4
_LOG_PERIOD_S = 1.0


class CameraStandinNode(Node):
    """``pose_truth`` -> :class:`~helix_sim.camera_model.CameraModel` -> ``camera/pose``."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", "helix")
        super().__init__("camera_standin", **kwargs)
        self._specs = by_name(CAMERA_PARAMETERS)
        params = CameraParams(**declare(self, CAMERA_PARAMETERS))
        self._model = CameraModel(params)
        self._frame_id = ""
        self._in_outage = False

        self._pose_pub = self.create_publisher(PoseStamped, "camera/pose", POSE_QOS)
        self._truth_sub = self.create_subscription(
            PoseStamped, "pose_truth", self.truth_callback, POSE_QOS
        )
        # One timer, re-armed for the next frame's release time (node clock).
        self._release_timer = self.create_timer(1.0, self.release_callback)
        self._release_timer.cancel()
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(
            f"camera at {params.pose_rate_hz:g} Hz, latency {params.latency_s * 1e3:g} +- "
            f"{params.latency_jitter_s * 1e3:g} ms, noise {params.position_noise_m:g} m / "
            f"{params.angle_noise_rad:g} rad, frame drop probability "
            f"{params.frame_drop_probability:g}"
        )

    @property
    def model(self) -> CameraModel:
        """The camera core (for tests and tools; the node owns it)."""
        return self._model

    def parameters_callback(self, parameters) -> SetParametersResult:
        """Validate a change as a whole by building :class:`CameraParams`."""
        try:
            changes = checked_changes(self._specs, parameters, {})
            params = dataclasses.replace(self._model.params, **changes)
            self._model.set_params(params)
        except (ValueError, TypeError) as error:
            self.get_logger().warn(
                f"parameter change refused: {error}", throttle_duration_sec=_LOG_PERIOD_S
            )
            return SetParametersResult(successful=False, reason=str(error))
        if "outage_start_s" in changes or "outage_duration_s" in changes:
            self.get_logger().info(
                f"outage set: from {params.outage_start_s:.3f} s for {params.outage_duration_s:g} s"
            )
        return SetParametersResult(successful=True)

    def truth_callback(self, msg: PoseStamped) -> None:
        try:
            position, orientation = pose_from_msg(msg.pose)
            stamp_s = stamp_to_s(msg.header.stamp)
            frame = self._model.offer(stamp_s, position, orientation)
        except ValueError as error:
            self.get_logger().warn(
                f"bad true pose ignored: {error}", throttle_duration_sec=_LOG_PERIOD_S
            )
            return
        self._frame_id = msg.header.frame_id
        self._log_outage(stamp_s)
        if frame is not None and self._release_timer.is_canceled():
            self._arm(frame.release_s)

    def release_callback(self) -> None:
        for frame in self._model.pop_due(self._now_s()):
            msg = PoseStamped()
            msg.header.frame_id = self._frame_id
            msg.header.stamp = s_to_stamp(frame.stamp_s)
            msg.pose = pose_to_msg(frame.position_m, frame.orientation_xyzw)
            self._pose_pub.publish(msg)
        next_release = self._model.next_release_s
        if next_release is None:
            self._release_timer.cancel()
        else:
            self._arm(next_release)

    def _arm(self, release_s: float) -> None:
        wait_s = max(release_s - self._now_s(), _MIN_WAIT_S)
        self._release_timer.timer_period_ns = int(wait_s * 1e9)
        self._release_timer.reset()

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _log_outage(self, stamp_s: float) -> None:
        in_outage = self._model.params.in_outage(stamp_s)
        if in_outage != self._in_outage:
            self._in_outage = in_outage
            counts = self._model.counts
            self.get_logger().info(
                f"camera outage {'begins' if in_outage else 'ends'} at {stamp_s:.3f} s "
                f"({counts.taken} frames taken, {counts.dropped} dropped, "
                f"{counts.outage} lost to outages)"
            )


def main(args=None) -> int:
    return run_node(CameraStandinNode, "camera_standin", args)


if __name__ == "__main__":
    sys.exit(main())
