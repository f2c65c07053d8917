"""The controller's per-pose messages as serialized bytes (CDR), ROS-free.

Why: with a pose every 10 ms the caches are cold on each pose, and then building rclpy message
objects costs more than the control step itself: taking a ``PoseStamped`` as objects costs
~250 us, reading its bytes here ~30 us; publishing a ``Float64MultiArray`` object ~280 us,
its prepared bytes ~190 us (``bench/latency.py`` shows the effect end to end).

Both paths are checked byte for byte against rclpy's serializer in the tests. Anything they
do not recognise raises ``ValueError`` (another encapsulation, a short or malformed buffer),
and the caller then uses rclpy's own (de)serialization.

The format is plain CDR (XCDR1) as Fast DDS writes it for ROS 2 messages: a 4-byte
encapsulation header (``00 00`` big-endian, ``00 01`` little-endian, two option bytes), then
the fields, each aligned to its size counted from the end of the header.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

_HEADER_SIZE = 4
_BYTE_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}


def _byte_order(data: bytes) -> str:
    order = _BYTE_ORDER.get(bytes(data[:2]))
    if order is None:
        raise ValueError(f"not a plain CDR encapsulation: {bytes(data[:4]).hex() or 'empty'}")
    return order


class PoseFields(NamedTuple):
    """A ``geometry_msgs/PoseStamped`` as plain values (metres, quaternion ``[x, y, z, w]``)."""

    sec: int
    nanosec: int
    frame_id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


_STAMP_AND_LENGTH = {order: struct.Struct(order + "iII") for order in "<>"}
_SEVEN_DOUBLES = {order: struct.Struct(order + "7d") for order in "<>"}


def read_pose_stamped(data: bytes) -> PoseFields:
    """The fields of a serialized ``geometry_msgs/PoseStamped``.

    Layout after the header: ``int32 sec``, ``uint32 nanosec``, ``string frame_id`` (uint32
    length including the terminating NUL, the bytes, the NUL), padding to 8, then seven
    float64: position x, y, z, orientation x, y, z, w. Values are returned as they are (not
    checked for finiteness). Raises ``ValueError`` for anything else.
    """
    order = _byte_order(data)
    head = _STAMP_AND_LENGTH[order]
    if len(data) < _HEADER_SIZE + head.size:
        raise ValueError(f"PoseStamped too short: {len(data)} bytes")
    sec, nanosec, length = head.unpack_from(data, _HEADER_SIZE)
    text_start = _HEADER_SIZE + head.size
    text_end = text_start + length
    doubles_start = _HEADER_SIZE + -(-(head.size + length) // 8) * 8
    doubles = _SEVEN_DOUBLES[order]
    if length < 1 or len(data) < doubles_start + doubles.size or data[text_end - 1] != 0:
        raise ValueError(f"malformed PoseStamped: {len(data)} bytes, frame_id length {length}")
    try:
        frame_id = bytes(data[text_start : text_end - 1]).decode("utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(f"PoseStamped frame_id is not UTF-8: {error}") from None
    values = doubles.unpack_from(data, doubles_start)
    return PoseFields(sec, nanosec, frame_id, values[:3], values[3:])


class TrailingDoubles:
    """Serialized bytes of one message whose only changing part is a trailing float64 array.

    Built from ``template``, the serialization of that message with ``sentinel`` as the
    array: everything before the array's values (header, layout, array length) is kept,
    and :meth:`pack` appends new values. Raises ``ValueError`` if ``template`` is not plain
    CDR ending in the packed ``sentinel``.
    """

    def __init__(self, template: bytes, sentinel: tuple[float, ...]):
        values = struct.Struct(_byte_order(template) + f"{len(sentinel)}d")
        tail = values.pack(*sentinel)
        if not template.endswith(tail) or len(template) < _HEADER_SIZE + len(tail):
            raise ValueError("the template does not end in the sentinel values")
        self._values = values
        self._prefix = bytes(template[: -len(tail)])

    def pack(self, values) -> bytes:
        """The message with ``values`` (exactly as many as the sentinel had) as the array."""
        return self._prefix + self._values.pack(*values)
