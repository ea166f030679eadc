"""Fast CDR (little endian) serialization of the four message types the adapters write.

``rosbags`` serializes any type through generated code, about 4 to 5 us per message here.
For bags of hundreds of thousands of messages these hand-laid-out encoders pack a message in
one ``struct.pack`` call, with the struct built once per shape (frame id length, joint
names, array lengths) and cached. The bytes equal ``TYPESTORE.serialize_cdr(msg, type)``
(the tests check every type); :func:`serialize` falls back to rosbags for other types.

CDR rules used (XCDR1, as rmw_fastrtps): 4-byte encapsulation header ``00 01 00 00``;
every primitive aligned to its size, counted from the end of that header; a string is a
uint32 length (with the NUL) then the bytes and a NUL; a sequence is a uint32 count then the
elements; fixed arrays and nested messages add nothing.
"""
from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any, Final

from msg_adapters.convert import IMU, JOINT_STATE, ODOMETRY, TWIST_COV_STAMPED, TYPESTORE

_ENCAPSULATION: Final[bytes] = b'\x00\x01\x00\x00'
"""CDR, little endian, no options."""


class _Layout:
    """Accumulates a little-endian struct format with CDR alignment."""

    def __init__(self) -> None:
        self.parts: list[str] = ['<4s']
        self.pos = 0

    def _pad(self, size: int) -> None:
        gap = -self.pos % size
        if gap:
            self.parts.append(f'{gap}x')
            self.pos += gap

    def uint32(self, code: str = 'I') -> None:
        self._pad(4)
        self.parts.append(code)
        self.pos += 4

    def string(self, nbytes: int) -> None:
        """A string of ``nbytes`` bytes including its NUL (packed from a bytes value)."""
        self.uint32()
        self.parts.append(f'{nbytes}s')
        self.pos += nbytes

    def doubles(self, count: int) -> None:
        if count:
            self._pad(8)
            self.parts.append(f'{count}d')
            self.pos += 8 * count

    def double_sequence(self, count: int) -> None:
        self.uint32()
        self.doubles(count)

    def build(self) -> struct.Struct:
        return struct.Struct(''.join(self.parts))


_cache: dict[tuple[Any, ...], tuple[struct.Struct, tuple[Any, ...]]] = {}
"""Shape key -> (struct, constant values packed after the stamp: frame ids, joint names)."""


def _shape(key: tuple[Any, ...], strings: tuple[str, ...], names: tuple[str, ...] = (),
           sequences: tuple[int, ...] = (), doubles: int = 0) -> tuple[struct.Struct, tuple[Any, ...]]:
    """Struct and constants of a header + ``strings`` + ``names`` + double sequences/doubles."""
    cached = _cache.get(key)
    if cached is not None:
        return cached
    lay = _Layout()
    lay.uint32('i')
    lay.uint32()
    consts: list[Any] = []
    for text in strings:
        value = text.encode() + b'\x00'
        lay.string(len(value))
        consts += (len(value), value)
    if key[0] == JOINT_STATE:
        lay.uint32()
        consts.append(len(names))
        for text in names:
            value = text.encode() + b'\x00'
            lay.string(len(value))
            consts += (len(value), value)
    for count in sequences:
        lay.double_sequence(count)
    lay.doubles(doubles)
    cached = _cache[key] = (lay.build(), tuple(consts))
    return cached


def pack_imu(msg: Any) -> bytes:
    """CDR of a ``sensor_msgs/msg/Imu``."""
    h, o, w, a = msg.header, msg.orientation, msg.angular_velocity, msg.linear_acceleration
    fmt, consts = _shape((IMU, h.frame_id), (h.frame_id,), doubles=37)
    return fmt.pack(
        _ENCAPSULATION, h.stamp.sec, h.stamp.nanosec, *consts,
        o.x, o.y, o.z, o.w, *msg.orientation_covariance.tolist(),
        w.x, w.y, w.z, *msg.angular_velocity_covariance.tolist(),
        a.x, a.y, a.z, *msg.linear_acceleration_covariance.tolist())


def pack_twist_with_covariance_stamped(msg: Any) -> bytes:
    """CDR of a ``geometry_msgs/msg/TwistWithCovarianceStamped``."""
    h, tw = msg.header, msg.twist
    v, w = tw.twist.linear, tw.twist.angular
    fmt, consts = _shape((TWIST_COV_STAMPED, h.frame_id), (h.frame_id,), doubles=42)
    return fmt.pack(_ENCAPSULATION, h.stamp.sec, h.stamp.nanosec, *consts,
                    v.x, v.y, v.z, w.x, w.y, w.z, *tw.covariance.tolist())


def pack_odometry(msg: Any) -> bytes:
    """CDR of a ``nav_msgs/msg/Odometry``."""
    h, pc, tc = msg.header, msg.pose, msg.twist
    p, o = pc.pose.position, pc.pose.orientation
    v, w = tc.twist.linear, tc.twist.angular
    fmt, consts = _shape((ODOMETRY, h.frame_id, msg.child_frame_id), (h.frame_id, msg.child_frame_id),
                         doubles=85)
    return fmt.pack(_ENCAPSULATION, h.stamp.sec, h.stamp.nanosec, *consts,
                    p.x, p.y, p.z, o.x, o.y, o.z, o.w, *pc.covariance.tolist(),
                    v.x, v.y, v.z, w.x, w.y, w.z, *tc.covariance.tolist())


def pack_joint_state(msg: Any) -> bytes:
    """CDR of a ``sensor_msgs/msg/JointState``."""
    h = msg.header
    names = tuple(msg.name)
    pos, vel, eff = msg.position.tolist(), msg.velocity.tolist(), msg.effort.tolist()
    lengths = (len(pos), len(vel), len(eff))
    fmt, consts = _shape((JOINT_STATE, h.frame_id, names, lengths), (h.frame_id,), names, lengths)
    return fmt.pack(_ENCAPSULATION, h.stamp.sec, h.stamp.nanosec, *consts,
                    len(pos), *pos, len(vel), *vel, len(eff), *eff)


PACKERS: Final[dict[str, Callable[[Any], bytes]]] = {
    IMU: pack_imu,
    TWIST_COV_STAMPED: pack_twist_with_covariance_stamped,
    ODOMETRY: pack_odometry,
    JOINT_STATE: pack_joint_state,
}


def packer_for(msgtype: str) -> Callable[[Any], bytes | memoryview]:
    """Serializer of messages of type ``msgtype``: fast for :data:`PACKERS`, else rosbags'."""
    packer = PACKERS.get(msgtype)
    if packer is not None:
        return packer
    return lambda msg: TYPESTORE.serialize_cdr(msg, msgtype)


def serialize(msg: Any, msgtype: str) -> bytes | memoryview:
    """CDR bytes of ``msg`` (type name ``msgtype``), fast for the types of :data:`PACKERS`."""
    return packer_for(msgtype)(msg)
