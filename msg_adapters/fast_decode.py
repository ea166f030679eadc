"""Decode raw CDR bytes of the monitor's input messages straight into samples.

The reference path -- ``TYPESTORE.deserialize_cdr`` (generated rosbags code, a message
object per nested type) followed by a :mod:`msg_adapters.convert` reader -- costs tens of
microseconds per message. The decoders here give the same samples (floats bit-equal, same
frame rules, same :class:`~msg_adapters.convert.AdapterError` s) from one ``struct``
unpack per message.

How: a message's *layout* (where its doubles lie) depends only on its strings (frame id,
joint names) and sequence lengths, which are the same in every message of a topic. The
first message of each layout goes through the reference path; from the deserialized
message the decoder learns the layout: the bytes from the frame id length up to the end of
the last string (the *prefix*), a :class:`struct.Struct` for the numbers after it, and the
frame convention / joint order the reference reader chose. A later message whose prefix
bytes are identical, whose sequence counts are the same and whose total length fits is
unpacked with that struct; anything else (another layout, big-endian CDR, truncated or
garbage bytes) goes through the reference path again. A decoded sample is therefore
always one the reference path gives too, and every error is the reference path's.

CDR (XCDR1, little endian, see :mod:`msg_adapters.cdr`): 4-byte encapsulation header;
primitives aligned to their size counted from the byte after it; strings are a uint32
length (with the NUL) and the bytes; sequences a uint32 count then the elements (a
float64 sequence is 8-aligned only when not empty). rosbags accepts up to 3 bytes of
trailing padding after the message and so do the decoders.
"""
from __future__ import annotations

import math
import struct
from collections.abc import Callable
from operator import itemgetter
from typing import Any, Final

from msg_adapters import convert
from msg_adapters.convert import (
    FIN_JOINTS,
    IMU,
    JOINT_STATE,
    ODOMETRY,
    PROPELLER_JOINT,
    TWIST_COV_STAMPED,
    TYPESTORE,
    AdapterError,
)
from msg_adapters.validate import HUGE_QUATERNION, check_imu
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    Sample,
)

TWIST_STAMPED: Final[str] = 'geometry_msgs/msg/TwistStamped'

Decoder = Callable[[bytes | memoryview], Sample]

_HEAD: Final = struct.Struct('<2s2xiI')
"""Encapsulation kind, header.stamp.sec, header.stamp.nanosec."""
_LITTLE_ENDIAN: Final[bytes] = b'\x00\x01'
_PREFIX_START: Final[int] = 12
"""Offset of the frame id length (4 header bytes + sec + nanosec)."""
_MAX_LAYOUTS: Final[int] = 8
"""Layouts remembered per decoder (a topic normally has one)."""
_NS_PER_S: Final[int] = 1_000_000_000
_TWO_PI: Final[float] = 2.0 * math.pi
_SEQ_FIELDS: Final[tuple[str, ...]] = ('position', 'velocity', 'effort')

_euler_from_quat = convert.euler_from_quat
_enu_flu_to_ned_frd = convert.enu_flu_to_ned_frd


class _Cursor:
    """CDR position bookkeeping (offsets relative to the byte after the encapsulation)."""

    def __init__(self, pos: int) -> None:
        self.pos = pos
        self.parts: list[str] = ['<']

    def align(self, size: int, emit: bool = False) -> None:
        gap = -self.pos % size
        if gap and emit:
            self.parts.append(f'{gap}x')
        self.pos += gap

    def string(self, text: str) -> None:
        self.align(4)
        self.pos += 4 + len(text.encode()) + 1

    def uint32(self) -> None:
        self.align(4, emit=True)
        self.parts.append('I')
        self.pos += 4

    def doubles(self, count: int, keep: bool = True) -> None:
        if count:
            self.align(8, emit=True)
            self.parts.append(f'{count}d' if keep else f'{8 * count}x')
            self.pos += 8 * count

    def struct(self) -> struct.Struct:
        return struct.Struct(''.join(self.parts))


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split())


def _reference(msgtype: str, adapt: Callable[[Any], Sample]) -> Callable[[bytes | memoryview], tuple[Any, Sample]]:
    """Reference decode: rosbags deserialization + adapter; any failure -> AdapterError."""

    def decode(raw: bytes | memoryview) -> tuple[Any, Sample]:
        try:
            msg = TYPESTORE.deserialize_cdr(raw, msgtype)
        except Exception as exc:  # noqa: BLE001 -- SerdeError and whatever garbage provokes
            raise AdapterError(f'cannot decode {msgtype}: {_one_line(exc)}') from None
        try:
            return msg, adapt(msg)
        except AdapterError:
            raise
        except Exception as exc:  # noqa: BLE001 -- a well-formed message should never get here
            raise AdapterError(f'cannot convert {msgtype}: {_one_line(exc)}') from None

    return decode


def _prefix_cursor(*strings: str) -> _Cursor:
    """Cursor after the header stamp and ``strings`` (the header frame id first)."""
    cur = _Cursor(8)
    for text in strings:
        cur.string(text)
    return cur


def _finish(decode: Callable[[bytes | memoryview], Sample | None],
            learn: Callable[[bytes | memoryview, Any], None],
            reference: Callable[[bytes | memoryview], tuple[Any, Sample]]) -> Decoder:
    """Decoder: the fast ``decode`` when it knows the layout, else the reference path."""

    def decoder(raw: bytes | memoryview) -> Sample:
        sample = decode(raw)
        if sample is not None:
            return sample
        msg, sample = reference(raw)
        if bytes(raw[:2]) == _LITTLE_ENDIAN:
            learn(raw, msg)
        return sample

    decoder.fast = decode  # type: ignore[attr-defined]  # tests: the struct path only
    return decoder


def _imu_decoder(origin: int, frame: str, reference: Callable[[Any], Sample] | None,
                 reject_no_orientation: bool) -> Decoder:
    layouts: list[tuple[bytes, int, int, int, Callable[..., tuple[float, ...]], bool, float]] = []
    head = _HEAD.unpack_from

    def decode(raw: bytes | memoryview) -> AhrsSample | None:
        n = len(raw)
        for prefix, stop, lo, hi, unpack, ned, sign in layouts:
            if lo <= n <= hi and raw[_PREFIX_START:stop] == prefix:
                kind, sec, nanosec = head(raw)
                if kind != _LITTLE_ENDIAN:
                    return None
                ox, oy, oz, ow, cov0, wx, wy, wz, ax, ay, az = unpack(raw, stop)
                if reject_no_orientation:       # the validating adapter's rules
                    check_imu((ox, oy, oz, ow, wx, wy, wz, ax, ay, az), cov0)
                    if not abs(ox) + abs(oy) + abs(oz) + abs(ow) < HUGE_QUATERNION:
                        return None             # the reference reader scales it down before squaring
                q = (ow, ox, oy, oz)
                # a zero quaternion raises NoOrientationError there, as on the reference path
                roll, pitch, yaw = _euler_from_quat(q if ned else _enu_flu_to_ned_frd(q))
                return AhrsSample((sec * _NS_PER_S + nanosec - origin) / 1e9, roll, pitch, yaw,
                                  wx, sign * wy, sign * wz, ax, sign * ay, sign * az)
        return None

    def learn(raw: bytes | memoryview, msg: Any) -> None:
        frame_id = msg.header.frame_id
        cur = _prefix_cursor(frame_id)
        stop = cur.pos + 4
        cur.doubles(4)                  # orientation x, y, z, w
        cur.doubles(1)                  # orientation_covariance[0] (-1: no orientation, REP-145)
        cur.doubles(8, keep=False)      # the rest of it
        cur.doubles(3)                  # angular_velocity
        cur.doubles(9, keep=False)
        cur.doubles(3)                  # linear_acceleration
        cur.doubles(9, keep=False)
        ned = convert._is_ned(frame, frame_id)
        _remember(layouts, raw, stop, cur, (ned, 1.0 if ned else -1.0))

    return _finish(decode, learn, _reference(IMU, reference or (
        lambda m: convert.imu_to_ahrs(m, frame=frame, time_origin_ns=origin))))


def _remember(layouts: list[Any], raw: bytes | memoryview, stop: int, cur: _Cursor,
              extra: tuple[Any, ...]) -> None:
    """Add the layout of ``raw`` (prefix up to ``stop``, numbers per ``cur``) to ``layouts``."""
    fmt = cur.struct()
    start = cur.pos + 4 - fmt.size      # absolute offset where the struct starts
    if start != stop:                   # defensive: the cursor and the prefix disagree
        return
    end = cur.pos + 4
    # only called when no remembered layout matched, so this one is new
    layouts.insert(0, (bytes(raw[_PREFIX_START:stop]), stop, end, end + 3, fmt.unpack_from, *extra))
    del layouts[_MAX_LAYOUTS:]


def _twist_decoder(msgtype: str, origin: int, frame: str, reference: Callable[[Any], Sample] | None) -> Decoder:
    layouts: list[tuple[bytes, int, int, int, Callable[..., tuple[float, ...]], float]] = []
    head = _HEAD.unpack_from

    def decode(raw: bytes | memoryview) -> DvlSample | None:
        n = len(raw)
        for prefix, stop, lo, hi, unpack, sign in layouts:
            if lo <= n <= hi and raw[_PREFIX_START:stop] == prefix:
                kind, sec, nanosec = head(raw)
                if kind != _LITTLE_ENDIAN:
                    return None
                vx, vy, vz = unpack(raw, stop)
                return DvlSample((sec * _NS_PER_S + nanosec - origin) / 1e9, vx, sign * vy, sign * vz)
        return None

    def learn(raw: bytes | memoryview, msg: Any) -> None:
        frame_ids = (msg.header.frame_id, getattr(msg, 'child_frame_id', ''))
        if msgtype == ODOMETRY:
            cur = _prefix_cursor(*frame_ids)
            stop = cur.pos + 4
            cur.doubles(7 + 36, keep=False)     # pose.pose, pose.covariance
        else:
            cur = _prefix_cursor(frame_ids[0])
            stop = cur.pos + 4
        cur.doubles(3)                          # twist(.twist).linear
        cur.doubles(3, keep=False)              # angular
        if msgtype != TWIST_STAMPED:
            cur.doubles(36, keep=False)         # covariance
        _remember(layouts, raw, stop, cur, (1.0 if convert._is_ned(frame, convert.twist_frame_id(msg)) else -1.0,))

    return _finish(decode, learn, _reference(msgtype, reference or (
        lambda m: convert.twist_to_dvl(m, frame=frame, time_origin_ns=origin))))


def _joint_state_decoder(field: str, joints: tuple[str, ...], make: Callable[[float, Any], Sample],
                         adapt: Callable[[Any], Sample], origin: int) -> Decoder:
    """JointState decoder of ``field`` values of ``joints``; ``make(t, picked)`` builds the sample."""
    layouts: list[tuple[bytes, int, int, int, Callable[..., tuple[Any, ...]],
                        Callable[..., tuple[int, ...]], tuple[int, ...], Callable[..., Any]]] = []
    head = _HEAD.unpack_from
    which = _SEQ_FIELDS.index(field)

    def decode(raw: bytes | memoryview) -> Sample | None:
        n = len(raw)
        for prefix, stop, lo, hi, unpack, counts_of, counts, pick in layouts:
            if lo <= n <= hi and raw[_PREFIX_START:stop] == prefix:
                kind, sec, nanosec = head(raw)
                if kind != _LITTLE_ENDIAN:
                    return None
                values = unpack(raw, stop)
                if counts_of(values) != counts:
                    continue
                return make((sec * _NS_PER_S + nanosec - origin) / 1e9, pick(values))
        return None

    def learn(raw: bytes | memoryview, msg: Any) -> None:
        names = list(msg.name)
        cur = _prefix_cursor(msg.header.frame_id)
        cur.align(4)
        cur.pos += 4                            # name count
        for name in names:
            cur.string(name)
        stop = cur.pos + 4
        counts = tuple(len(getattr(msg, f)) for f in _SEQ_FIELDS)
        count_at: list[int] = []
        index = 0
        for count in counts:
            cur.uint32()
            count_at.append(index)
            cur.doubles(count)
            index += 1 + count
        position = {name: i for i, name in enumerate(names)}   # as the adapter: last one wins
        first = count_at[which] + 1
        pick = itemgetter(*(first + position[joint] for joint in joints))
        _remember(layouts, raw, stop, cur, (itemgetter(*count_at), counts, pick))

    return _finish(decode, learn, _reference(JOINT_STATE, adapt))


STREAM_KINDS: Final[dict[str, str]] = {
    'ahrs': 'ahrs', 'dvl': 'dvl', 'thruster': 'propeller', 'rudder_command': 'command', 'rudder_current': 'current'}
"""Older stream names (a rudder_fd bag's ``rudder_fd.topics``) -> input kinds."""


def decoder_for(msgtype: str, kind: str, time_origin_ns: int, fin_joints: tuple[str, ...] = FIN_JOINTS,
                propeller_joint: str = PROPELLER_JOINT, *, frame: str = 'auto',
                reference: Callable[[Any], Sample] | None = None,
                reject_no_orientation: bool = False) -> Decoder | None:
    """Fast raw-CDR -> sample decoder of ``kind`` messages of type ``msgtype``, or None.

    Parameters
    ----------
    msgtype : ROS 2 type name, e.g. ``sensor_msgs/msg/Imu``
    kind : input kind ``ahrs`` | ``dvl`` | ``propeller`` | ``command`` | ``current`` (the
        stream names of :data:`STREAM_KINDS` are accepted too)
    time_origin_ns : stamp of t = 0 (ns since the epoch)
    fin_joints, propeller_joint, frame : as for the :mod:`convert` readers
    reference : the reader of a deserialized message the decoder must agree with (default:
        the :mod:`convert` reader); a layout is learnt only from a message it accepted, so
        :class:`msg_adapters.validate.InputAdapter` passes its own, stricter reader
    reject_no_orientation : apply the validating adapter's Imu rules
        (:func:`msg_adapters.validate.check_imu`: non-finite values, then REP-145's
        ``orientation_covariance[0] == -1``)

    Returns
    -------
    decoder : ``decoder(raw) -> sample`` for CDR bytes (with the encapsulation header),
        giving exactly the sample of ``TYPESTORE.deserialize_cdr`` + ``reference``; raises
        :class:`AdapterError` (one line) on bytes it cannot decode or a message the reader
        rejects. None if there is no fast path for this type and kind.
    """
    kind = STREAM_KINDS.get(kind, kind)
    origin = int(time_origin_ns)
    if kind == 'ahrs' and msgtype == IMU:
        return _imu_decoder(origin, frame, reference, reject_no_orientation)
    if kind == 'dvl' and msgtype in (TWIST_COV_STAMPED, TWIST_STAMPED, ODOMETRY):
        return _twist_decoder(msgtype, origin, frame, reference)
    if msgtype != JOINT_STATE:
        return None
    if kind == 'propeller':
        joint = propeller_joint
        return _joint_state_decoder(
            'velocity', (joint,), lambda t, omega: PropellerSample(t, omega / _TWO_PI),
            reference or (lambda m: convert.joint_state_to_propeller(m, joint=joint, time_origin_ns=origin)), origin)
    fins = tuple(fin_joints)
    if len(fins) != 4 or kind not in ('command', 'current'):
        return None                             # the reader's own errors apply
    if kind == 'command':
        return _joint_state_decoder(
            'position', fins, FinCommandSample,
            reference or (lambda m: convert.joint_state_to_fin_command(m, fin_joints=fins, time_origin_ns=origin)),
            origin)
    return _joint_state_decoder(
        'effort', fins, FinCurrentSample,
        reference or (lambda m: convert.joint_state_to_fin_current(m, fin_joints=fins, time_origin_ns=origin)),
        origin)
