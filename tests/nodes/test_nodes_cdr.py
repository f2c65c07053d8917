"""The serialized-bytes fast paths of the controller (``helix_ros.cdr``), byte for byte
against rclpy's own serializer, and their refusals and fallbacks."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from helix_ros import messages  # noqa: E402
from helix_ros.cdr import PoseFields, TrailingDoubles, read_pose_stamped  # noqa: E402

FRAMES = ["", "w", "world", "map_1", "camera_optical", "wörld/ünïcode", "x" * 17]


def _pose_msg(rng, frame_id: str) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec = int(rng.integers(-(2**31), 2**31))
    msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = (float(v) for v in rng.normal(scale=1e-2, size=7))
    return msg


def _fields_of(msg: PoseStamped) -> PoseFields:
    p, q = msg.pose.position, msg.pose.orientation
    return PoseFields(
        msg.header.stamp.sec,
        msg.header.stamp.nanosec,
        msg.header.frame_id,
        (p.x, p.y, p.z),
        (q.x, q.y, q.z, q.w),
    )


@pytest.mark.parametrize("frame_id", FRAMES)
def test_pose_bytes_read_as_rclpy_wrote_them(frame_id):
    rng = np.random.default_rng(len(frame_id))
    for _ in range(50):
        msg = _pose_msg(rng, frame_id)
        assert read_pose_stamped(serialize_message(msg)) == _fields_of(msg)


def test_non_finite_values_come_through_unchanged():
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose.position.x, msg.pose.position.y = math.nan, math.inf
    msg.pose.orientation.w = -math.inf
    fields = read_pose_stamped(serialize_message(msg))
    assert math.isnan(fields.position[0]) and fields.position[1] == math.inf
    assert fields.orientation == (0.0, 0.0, 0.0, -math.inf)


def test_big_endian_pose_bytes():
    frame = b"world\x00"
    body = struct.pack(">iII", 7, 9, len(frame)) + frame
    body += b"\x00" * (-len(body) % 8) + struct.pack(">7d", 1, 2, 3, 0.1, 0.2, 0.3, 0.4)
    assert read_pose_stamped(b"\x00\x00\x00\x00" + body) == PoseFields(
        7, 9, "world", (1.0, 2.0, 3.0), (0.1, 0.2, 0.3, 0.4)
    )


def _good_bytes() -> bytes:
    msg = PoseStamped()
    msg.header.frame_id = "world"
    return serialize_message(msg)


@pytest.mark.parametrize(
    "mangle, reason",
    [
        (lambda b: b"", "not a plain CDR"),
        (lambda b: b"\x00\x07" + b[2:], "not a plain CDR"),  # XCDR2: not this reader's
        (lambda b: b[:10], "too short"),
        (lambda b: b[:-8], "malformed"),  # a double missing
        (lambda b: b[:12] + struct.pack("<I", 10**6) + b[16:], "malformed"),  # length overflow
        (lambda b: b[:12] + struct.pack("<I", 0) + b[16:], "malformed"),  # no NUL
        (lambda b: b[:21] + b"!" + b[22:], "malformed"),  # NUL replaced
        (lambda b: b[:16] + b"\xff" + b[17:], "not UTF-8"),
    ],
)
def test_malformed_pose_bytes_are_refused(mangle, reason):
    with pytest.raises(ValueError, match=reason):
        read_pose_stamped(mangle(_good_bytes()))


def test_rates_bytes_equal_rclpy_serialization():
    serializer = messages.rates_serializer()
    assert serializer is not None
    rng = np.random.default_rng(3)
    for rates in [(0.0, 0.0, 0.0), (50.0, -25.0, -25.0), *rng.normal(scale=30, size=(50, 3))]:
        assert serializer.pack(rates) == serialize_message(messages.rates_to_msg(rates))


def test_trailing_doubles_refuses_a_template_without_the_sentinel():
    template = serialize_message(messages.rates_to_msg((1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match="sentinel"):
        TrailingDoubles(template, (1.0, 2.0, 4.0))
    with pytest.raises(ValueError, match="plain CDR"):
        TrailingDoubles(b"\x00\x07" + template[2:], (1.0, 2.0, 3.0))


def test_rates_serializer_is_none_when_serialization_is_not_plain_cdr(monkeypatch):
    monkeypatch.setattr(messages, "serialize_message", lambda msg: b"\x00\x07\x00\x00")
    assert messages.rates_serializer() is None


def test_pose_fields_fall_back_to_rclpy_then_refuse_garbage(monkeypatch):
    msg = _pose_msg(np.random.default_rng(5), "world")
    data = serialize_message(msg)

    def refuse(_data):
        raise ValueError("not for the fast path")

    monkeypatch.setattr(messages, "read_pose_stamped", refuse)
    assert messages.pose_fields_from_bytes(data) == _fields_of(msg)
    with pytest.raises(ValueError, match="cannot deserialize a PoseStamped of 3 bytes"):
        messages.pose_fields_from_bytes(b"\x01\x02\x03")


@pytest.mark.parametrize(
    "position, orientation, reason",
    [
        ((math.nan, 0, 0), (0, 0, 0, 1), "position is not finite"),
        ((0, 0, 0), (0, math.inf, 0, 1), "orientation is not finite"),
        ((0, 0, 0), (0, 0, 0, 1e-12), "zero norm"),
    ],
)
def test_checked_pose_refuses(position, orientation, reason):
    with pytest.raises(ValueError, match=reason):
        messages.checked_pose(position, orientation)


def test_checked_pose_normalises():
    position, orientation = messages.checked_pose((1, 2, 3), (0, 0, 2, 0))
    assert position == (1.0, 2.0, 3.0) and orientation == (0.0, 0.0, 1.0, 0.0)
