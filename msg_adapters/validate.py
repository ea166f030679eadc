"""Validated input adapters for the live node: ROS message -> sample, or a counted drop.

The node makes one :class:`InputAdapter` per input (kinds of
:data:`rudder_fd.chain.synchronizer.INPUTS`), all five sharing one :class:`TimeBase`, and calls
``adapter.convert(msg, receive_ns)`` in each subscription callback. ``convert`` never raises:
it returns the sample (SNAME / FRD, SI units, :mod:`rudder_fd.samples`) or ``None``, and
counts every message in :class:`AdapterCounters` (received = accepted + dropped).

Rules of :meth:`InputAdapter.convert`, in order:

1. Stamp: ``header.stamp`` in ns since the epoch. A zero stamp (sec == 0 and nanosec == 0,
   an unstamped message) or a type without a header (``std_msgs/msg/Float64MultiArray``)
   takes ``receive_ns``, the node's clock at arrival. A nanosec outside [0, 1e9), or an
   unstamped message with ``receive_ns <= 0`` (a sim-time clock not started yet), is
   ``'malformed'``.
2. Content: the :mod:`msg_adapters.convert` readers do the frame conversion (REP-103 or
   NED / FRD, :data:`~msg_adapters.convert.FRAMES`) and raise for a zero quaternion
   (``'no_orientation'``, also an Imu whose ``orientation_covariance[0]`` is -1, REP-145's
   "no orientation estimate"), a length mismatch (``'length'``), a joint not expected
   (``'unknown_joint'``) or missing (``'missing_joint'``). A used joint named twice is
   ``'malformed'`` (which value would be meant?). A NaN / inf in a value that is used
   (Imu orientation, rates, accelerations; DVL linear velocity; the joint values or array
   elements read) is ``'nonfinite'``. Finite values of any magnitude are accepted; an Imu
   quaternion too large to square is scaled by a power of two first, which is exact.
   Float64MultiArray: 1 value (propeller, rad/s) or 4 (fins, element i is fin
   ``fin_order[i]``), else ``'length'``. ``fin_signs`` multiply command angles only.
3. Order: a stamp older than this adapter's previous accepted one by at most
   ``jump_back_s`` is ``'stamp_backwards'``. Equal stamps are accepted.
4. Jumps: each input's offset ``stamp - receive`` (the stamp against the node's clock, or a
   bag's log time) is tracked as the largest offset of its accepted messages (the smallest
   latency). A stamp more than ``jump_back_s`` further back than the previous one, or more
   than ``jump_back_s`` ahead of that offset and of the newest stamp of every other input,
   is a jump. It is a clock jump (a looped bag, a
   restarted simulator), accepted and counted in ``time_jumps``, when the receive clock
   jumped with it (the offset holds: a bag replayed on sim time), when another input of the
   same :class:`TimeBase` jumped by the same shift (every input jumps back together), or when
   it is confirmed by this input's own later messages: a run of them, each consistent with
   the one before, spanning ``jump_confirm_s`` of their stamps with no message of the old
   time base between (one input staying behind for a while). Until then each is dropped as
   ``'stamp_jump'`` (backwards) or ``'stamp_future'`` (ahead): one rogue stamp, or a flood of
   them beside valid messages, never restarts the monitor's windows.
5. Any other exception inside is ``'malformed'``.

Sample time ``t = (stamp_ns - origin_ns) / 1e9`` with the origin of the shared
:class:`TimeBase`, fixed by the first accepted message of any adapter and floored to a whole
second, so a rudder_fd bag (t = 0 at a whole second) gives the same t as offline analysis.
"""
from __future__ import annotations

import math
import struct
import threading
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Final

from msg_adapters import convert
from msg_adapters.convert import (
    FIN_JOINTS,
    FLOAT64_ARRAY,
    FRAMES,
    IMU,
    JOINT_STATE,
    ODOMETRY,
    PROPELLER_JOINT,
    TWIST_COV_STAMPED,
    TWIST_STAMPED,
    AdapterError,
    NoOrientationError,
)
from rudder_fd.fins import FINS
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    Sample,
)

INPUT_TYPES: Final[dict[str, tuple[str, ...]]] = {
    'ahrs': (IMU,),
    'dvl': (TWIST_COV_STAMPED, TWIST_STAMPED, ODOMETRY),
    'propeller': (JOINT_STATE, FLOAT64_ARRAY),   # array: [shaft speed (rad/s)]
    'command': (JOINT_STATE, FLOAT64_ARRAY),     # array: 4 fin angles (rad), fin_order
    'current': (JOINT_STATE, FLOAT64_ARRAY),     # array: 4 servo currents (A), fin_order
}
"""Input kind (:data:`rudder_fd.chain.synchronizer.INPUTS`) -> accepted ROS type names."""

DROP_REASONS: Final[tuple[str, ...]] = (
    'nonfinite', 'length', 'unknown_joint', 'missing_joint', 'no_orientation',
    'stamp_backwards', 'stamp_jump', 'stamp_future', 'malformed')
"""Keys of :attr:`AdapterCounters.dropped`."""

_NS_PER_S: Final[int] = 1_000_000_000
SHIFT_MEMORY_NS: Final[int] = 10 * _NS_PER_S
"""How long (receive time, ns) one input's jump confirms the same jump of another input."""
HUGE_QUATERNION: Final[float] = 2.0 ** 500
"""Sum of |quaternion components| above which it is scaled down before squaring (~3e150)."""
_MAX_ERROR_CHARS: Final[int] = 300
_isfinite: Final = math.isfinite
_HEAD: Final = struct.Struct('<2s2xiI')
"""CDR encapsulation kind, header.stamp.sec, header.stamp.nanosec."""
_LITTLE_ENDIAN: Final[bytes] = b'\x00\x01'


def _sample_finite(sample: Sample) -> bool:
    """True if every number of ``sample`` is finite (a finite sum settles it; else field by field)."""
    values = [v for f in sample.__slots__ for v in (getattr(sample, f) if isinstance(getattr(sample, f), tuple)
                                                    else (getattr(sample, f),))]
    return _isfinite(sum(values)) or all(_isfinite(v) for v in values)


def _floor_second(stamp_ns: int) -> int:
    """``stamp_ns`` floored to a whole second (ns); floors toward -inf for negative stamps."""
    return stamp_ns // _NS_PER_S * _NS_PER_S


class TimeBase:
    """Stamp (ns since the epoch) <-> sample time t (s), shared by the adapters of one node.

    Parameters
    ----------
    origin_ns : ns since the epoch of t = 0, or None (default): fixed by the first stamp
        :meth:`t_of` sees or the first message an :class:`InputAdapter` accepts, floored to
        a whole second

    Notes
    -----
    ``t = (stamp_ns - origin_ns) / 1e9``; t is negative for a stamp before the origin (after
    a clock jump back). The origin never moves once fixed.
    """

    __slots__ = ('_lock', '_newest', '_origin_ns', '_shifts')

    def __init__(self, origin_ns: int | None = None) -> None:
        if origin_ns is not None and (isinstance(origin_ns, bool) or not isinstance(origin_ns, int)):
            raise AdapterError(f'TimeBase origin_ns must be an int (ns) or None, got {origin_ns!r}')
        self._origin_ns = origin_ns
        self._lock = threading.Lock()
        self._shifts: dict[str, tuple[int, int]] = {}
        self._newest: dict[str, int] = {}

    def note_accepted(self, kind: str, stamp_ns: int) -> None:
        """Input ``kind`` accepted a message stamped ``stamp_ns`` (its newest, for :meth:`ahead_of_others`)."""
        self._newest[kind] = stamp_ns

    def ahead_of_others(self, kind: str, stamp_ns: int, tolerance_ns: int) -> bool:
        """True if ``stamp_ns`` is more than ``tolerance_ns`` past the newest accepted stamp of every
        other input (False while no other input has one)."""
        others = [v for k, v in self._newest.items() if k != kind]
        return bool(others) and stamp_ns > max(others) + tolerance_ns

    def shift_agrees(self, kind: str, shift_ns: int, receive_ns: int, tolerance_ns: int) -> bool:
        """Note that input ``kind`` sees its stamps jump by ``shift_ns`` against the receive clock;
        True if another input saw the same shift (within ``tolerance_ns``) within
        :data:`SHIFT_MEMORY_NS` of receive time: every input jumped together."""
        with self._lock:
            self._shifts[kind] = (shift_ns, receive_ns)
            return any(abs(shift_ns - s) <= tolerance_ns and abs(receive_ns - r) <= SHIFT_MEMORY_NS
                       for k, (s, r) in self._shifts.items() if k != kind)

    @property
    def origin_ns(self) -> int | None:
        """ns since the epoch of t = 0 (a whole second unless given), None before the first stamp."""
        return self._origin_ns

    def _fix(self, origin_ns: int) -> int:
        """Fix the origin to ``origin_ns`` unless it is set already; return the origin in force."""
        with self._lock:
            if self._origin_ns is None:
                self._origin_ns = origin_ns
            return self._origin_ns

    def t_of(self, stamp_ns: int) -> float:
        """Sample time (s) of a stamp (ns since the epoch); the first call fixes the origin."""
        origin = self._origin_ns
        if origin is None:
            origin = self._fix(_floor_second(stamp_ns))
        return (stamp_ns - origin) / 1e9

    def stamp_ns_of(self, t: float) -> int:
        """Stamp (ns since the epoch) of sample time ``t`` (s), rounded: the inverse of :meth:`t_of`."""
        if self._origin_ns is None:
            raise AdapterError('TimeBase has no origin yet: no message has been accepted')
        return self._origin_ns + round(t * 1e9)


@dataclass(frozen=True, slots=True)
class AdapterOptions:
    """How the adapters read messages; validated on construction.

    Attributes
    ----------
    frame : 'auto' | 'rep103' | 'ned', frame convention of Imu and DVL messages
        (see :data:`msg_adapters.convert.FRAMES` and the :mod:`msg_adapters.convert` doc)
    fin_joints : (4,) JointState joint names of the fins, in FINS order, distinct
    fin_order : (4,) fin of each Float64MultiArray element, a permutation of FINS
    fin_signs : (4,) +1 or -1 per fin in FINS order, multiplies command angles (a vehicle
        whose joint axes differ from the :mod:`rudder_fd.fins` sign convention)
    propeller_joint : JointState joint name of the propeller shaft
    jump_back_s : s, > 0; a stamp older than the input's previous one by more than this is a
        jump (a new time base once confirmed), by less it is disorder (dropped); also the
        tolerance of the jump rules (module doc, rule 4)
    jump_confirm_s : s, > 0; how much of its own stamps a jumped input must send, each
        consistent with the one before, before its jump is accepted alone

    Lists (as ROS parameters come) are accepted and stored as tuples.
    """

    frame: str = 'auto'
    fin_joints: tuple[str, ...] = FIN_JOINTS
    fin_order: tuple[str, ...] = FINS
    fin_signs: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    propeller_joint: str = PROPELLER_JOINT
    jump_back_s: float = 1.0
    jump_confirm_s: float = 2.0

    def __post_init__(self) -> None:
        if self.frame not in FRAMES:
            raise AdapterError(f'AdapterOptions.frame must be one of {", ".join(FRAMES)}, got {self.frame!r}')
        joints = self._strings('fin_joints', self.fin_joints)
        if len(joints) != 4 or len(set(joints)) != 4 or not all(joints):
            raise AdapterError(f'AdapterOptions.fin_joints must be 4 distinct non-empty joint names '
                               f'(FINS order {", ".join(FINS)}), got {list(joints)}')
        order = self._strings('fin_order', self.fin_order)
        if len(order) != 4 or set(order) != set(FINS):
            raise AdapterError(f'AdapterOptions.fin_order must be an order of the fins {", ".join(FINS)}, '
                               f'got {list(order)}')
        try:
            signs = tuple(float(s) for s in self.fin_signs)
        except (TypeError, ValueError):
            signs = ()
        if len(signs) != 4 or any(s not in (1.0, -1.0) for s in signs):
            raise AdapterError(f'AdapterOptions.fin_signs must be 4 values each +1 or -1 (FINS order), '
                               f'got {self.fin_signs!r}')
        if not isinstance(self.propeller_joint, str) or not self.propeller_joint:
            raise AdapterError(f'AdapterOptions.propeller_joint must be a non-empty joint name, '
                               f'got {self.propeller_joint!r}')
        for name in ('jump_back_s', 'jump_confirm_s'):
            value = getattr(self, name)
            try:
                seconds = float(value)
            except (TypeError, ValueError):
                seconds = math.nan
            if not (_isfinite(seconds) and seconds > 0.0):
                raise AdapterError(f'AdapterOptions.{name} must be a finite number of seconds > 0, got {value!r}')
            object.__setattr__(self, name, seconds)
        object.__setattr__(self, 'fin_joints', joints)
        object.__setattr__(self, 'fin_order', order)
        object.__setattr__(self, 'fin_signs', signs)

    @staticmethod
    def _strings(name: str, value: Any) -> tuple[str, ...]:
        if isinstance(value, str) or not all(isinstance(v, str) for v in value):
            raise AdapterError(f'AdapterOptions.{name} must be a sequence of 4 names, got {value!r}')
        return tuple(value)


@dataclass
class AdapterCounters:
    """What one adapter did with its messages. Invariant: received == accepted + sum(dropped).

    Attributes
    ----------
    received : messages passed to :meth:`InputAdapter.convert`
    accepted : samples returned
    dropped : drops by reason (keys from :data:`DROP_REASONS`)
    time_jumps : accepted jumps of the stamps (a new time base; module doc, rule 4)
    """

    received: int = 0
    accepted: int = 0
    dropped: Counter[str] = field(default_factory=Counter)
    time_jumps: int = 0


class _Drop(AdapterError):
    """Internal: a message dropped for ``reason``."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


def _one_line(exc: BaseException) -> str:
    try:
        text = ' '.join(str(exc).split())
    except Exception:  # noqa: BLE001 -- a broken __str__ must not break the callback
        text = ''
    if not isinstance(exc, AdapterError):
        text = f'{type(exc).__name__}: {text}' if text else type(exc).__name__
    if len(text) > _MAX_ERROR_CHARS:
        text = text[:_MAX_ERROR_CHARS - 3] + '...'
    return text


def _nonfinite(values: tuple[float, ...], what: str) -> _Drop:
    bad = [v for v in values if not _isfinite(v)]
    return _Drop('nonfinite', f'{what} has non-finite value(s) {bad[:4]}')


def _check_finite(values: tuple[float, ...], what: str) -> None:
    """Raise a 'nonfinite' drop unless every value is finite (a sum overflow is re-checked)."""
    if not _isfinite(sum(values)) and not all(_isfinite(v) for v in values):
        raise _nonfinite(values, what)


def check_imu(values: tuple[float, ...], covariance0: float) -> None:
    """The validating adapter's Imu rules, in order, for the message and the raw (bag) path:
    ``values`` (orientation x, y, z, w, rates, accelerations) must be finite ('nonfinite'), then
    ``orientation_covariance[0] == -1`` is REP-145's "no orientation estimate" ('no_orientation')."""
    _check_finite(values, 'Imu orientation / angular_velocity / linear_acceleration')
    if covariance0 == -1.0:
        raise NoOrientationError('Imu orientation_covariance[0] is -1: no orientation estimate (REP-145)')


def _scaled_quaternion(o: Any) -> SimpleNamespace:
    """``o`` (x, y, z, w) divided by a power of two (exact) so that its norm can be squared."""
    _, exponent = math.frexp(max(abs(o.x), abs(o.y), abs(o.z), abs(o.w)))
    return SimpleNamespace(x=math.ldexp(o.x, -exponent), y=math.ldexp(o.y, -exponent),
                           z=math.ldexp(o.z, -exponent), w=math.ldexp(o.w, -exponent))


_Reader = Callable[[Any, float], Sample]


@dataclass(slots=True)
class _PendingJump:
    """Messages of one input off its time base, consistent with each other so far."""

    first_ns: int      # stamp of the first
    last_ns: int       # stamp of the latest
    offset_ns: int | None    # stamp - receive of the latest (None: no receive clock yet)


class InputAdapter:
    """Turns the messages of one input into samples, validating and counting them.

    Parameters
    ----------
    kind : input kind, a key of :data:`INPUT_TYPES` ('ahrs', 'dvl', 'propeller', 'command',
        'current')
    msg_type : ROS type name, one of ``INPUT_TYPES[kind]``
    time_base : shared by the adapters of one node
    options : frame, joint names, fin order and signs, jump threshold

    Attributes
    ----------
    kind, msg_type, options, time_base : as given
    counters : :class:`AdapterCounters`
    last_error : one line, ``'<kind>: <why>'``, of the latest drop (None before one), for a
        throttled log line

    Raises
    ------
    AdapterError : unknown kind, or a type not accepted for it (the message lists the choices)
    """

    def __init__(self, kind: str, msg_type: str, time_base: TimeBase,
                 options: AdapterOptions = AdapterOptions()) -> None:
        if kind not in INPUT_TYPES:
            raise AdapterError(f'unknown input kind {kind!r}; choices are {", ".join(INPUT_TYPES)}')
        if msg_type not in INPUT_TYPES[kind]:
            raise AdapterError(f'input {kind!r} does not accept type {msg_type!r}; '
                               f'choices are {", ".join(INPUT_TYPES[kind])}')
        if not isinstance(time_base, TimeBase):
            raise AdapterError(f'time_base must be a TimeBase, got {type(time_base).__name__}')
        if not isinstance(options, AdapterOptions):
            raise AdapterError(f'options must be AdapterOptions, got {type(options).__name__}')
        self.kind = kind
        self.msg_type = msg_type
        self.time_base = time_base
        self.options = options
        self.counters = AdapterCounters()
        self.last_error: str | None = None
        self._stamped = msg_type != FLOAT64_ARRAY
        self._jump_ns = round(options.jump_back_s * 1e9)
        self._confirm_ns = round(options.jump_confirm_s * 1e9)
        self._prev_ns: int | None = None
        self._offset_ns: int | None = None           # stamp - receive, the largest of the accepted ones
        self._pending: _PendingJump | None = None
        self._signs = None if options.fin_signs == (1.0, 1.0, 1.0, 1.0) else options.fin_signs
        self._read: _Reader = self._reader(kind, msg_type)
        self._what = msg_type.rsplit('/', 1)[-1]
        self._fast: Callable[[bytes | memoryview], Sample] | None = None

    def __repr__(self) -> str:
        return f'InputAdapter({self.kind!r}, {self.msg_type!r})'

    # --- the hot path ------------------------------------------------------------------

    def convert(self, msg: Any, receive_ns: int) -> Sample | None:
        """Sample of ``msg``, or None if it is dropped; never raises.

        Parameters
        ----------
        msg : a message of type :attr:`msg_type` (rclpy or rosbags; only attributes are read)
        receive_ns : ns since the epoch, the node's clock at arrival; the stamp of an
            unstamped message

        Returns
        -------
        The sample (t in s on the shared :class:`TimeBase`), or None; either way counted in
        :attr:`counters`, and a drop's reason in :attr:`last_error`.
        """
        self.counters.received += 1
        try:
            sample, stamp, jumped = self._convert(msg, receive_ns)
        except Exception as exc:  # noqa: BLE001 -- by contract: count and drop, never raise
            self._count_drop(exc)
            return None
        return self._accept(sample, stamp, jumped)

    def _accept(self, sample: Sample, stamp_ns: int, jumped: bool) -> Sample:
        self._prev_ns = stamp_ns
        self.time_base.note_accepted(self.kind, stamp_ns)
        if jumped:
            self.counters.time_jumps += 1
        self._pending = None
        self.counters.accepted += 1
        return sample

    def _convert(self, msg: Any, receive_ns: int) -> tuple[Sample, int, bool]:
        if self._stamped:
            stamp = msg.header.stamp
            sec, nanosec = stamp.sec, stamp.nanosec
            if not 0 <= nanosec < _NS_PER_S:
                raise _Drop('malformed', f'header.stamp.nanosec {nanosec} is not in [0, 1e9)')
            stamp_ns = sec * _NS_PER_S + nanosec
            if stamp_ns == 0:
                stamp_ns = self._receive_stamp(receive_ns, 'unstamped message (stamp 0)')
        else:
            stamp_ns = self._receive_stamp(receive_ns, f'{self._what} has no header')
        base = self.time_base
        origin = base.origin_ns
        fixed = origin is not None
        if not fixed:
            origin = _floor_second(stamp_ns)
        sample = self._read(msg, (stamp_ns - origin) / 1e9)
        jumped = self._check_order(stamp_ns, receive_ns)
        if not fixed and base._fix(origin) != origin:    # another adapter fixed it meanwhile
            sample = self._read(msg, base.t_of(stamp_ns))
        return self._signed(sample), stamp_ns, jumped

    def _check_order(self, stamp_ns: int, receive_ns: int) -> bool:
        """Raise a drop for a small step back or an unconfirmed jump; True for an accepted jump.

        On return (no drop) the message will be accepted and the tracked offset is updated.
        A receive time <= 0 (a sim-time clock not started yet) gives no offset: it neither
        seeds nor moves the tracked one.
        """
        prev = self._prev_ns
        offset = stamp_ns - receive_ns if receive_ns > 0 else None
        jump = self._jump_ns
        if prev is None:
            self._track(offset)
            return False
        if stamp_ns >= prev:
            ahead = offset is not None and self._offset_ns is not None and offset - self._offset_ns > jump
            if ahead and self.time_base.ahead_of_others(self.kind, stamp_ns, jump):
                return self._jumped(stamp_ns, receive_ns, offset, 'stamp_future',
                                    f'{(offset - self._offset_ns) / 1e9:.3f} s ahead of its receive time '
                                    f'and of the other inputs')
            self._track(offset)
            return False
        if prev - stamp_ns <= jump:
            raise _Drop('stamp_backwards',
                        f'stamp {stamp_ns / 1e9:.9f} s is {(prev - stamp_ns) / 1e9:.9f} s older than '
                        f'the previous {prev / 1e9:.9f} s (jump_back_s {self.options.jump_back_s:g})')
        if offset is not None and self._offset_ns is not None and abs(offset - self._offset_ns) <= jump:
            self._offset_ns = offset                     # the receive clock jumped back with it
            return True
        return self._jumped(stamp_ns, receive_ns, offset, 'stamp_jump',
                            f'{(prev - stamp_ns) / 1e9:.3f} s older than the previous stamp')

    def _track(self, offset: int | None) -> None:
        """Keep the largest offset (stamp - receive: the smallest latency) of the accepted messages."""
        if offset is not None and (self._offset_ns is None or offset > self._offset_ns):
            self._offset_ns = offset

    def _jumped(self, stamp_ns: int, receive_ns: int, offset: int | None, reason: str, how: str) -> bool:
        """A stamp off this input's time base: True once the jump is confirmed, else a drop.

        A run of such messages is consistent while its stamps do not go back and its offset moves
        by no more than ``jump_back_s`` from one to the next.
        """
        jump = self._jump_ns
        p = self._pending
        if (p is None or stamp_ns < p.last_ns or (offset is None) != (p.offset_ns is None)
                or (offset is not None and abs(offset - p.offset_ns) > jump)):
            p = self._pending = _PendingJump(stamp_ns, stamp_ns, offset)
        else:
            p.last_ns, p.offset_ns = stamp_ns, offset
        together = (offset is not None and self._offset_ns is not None
                    and self.time_base.shift_agrees(self.kind, offset - self._offset_ns, receive_ns, jump))
        if together or p.last_ns - p.first_ns >= self._confirm_ns:
            self._offset_ns = offset
            return True
        raise _Drop(reason, f'stamp {stamp_ns / 1e9:.9f} s is {how}: a jump of this input alone, '
                            f'not (yet) confirmed by {self.options.jump_confirm_s:g} s of its own stamps')

    # --- raw CDR (bags): the same checks and counts, with the fast decoders ----------------

    def convert_raw(self, raw: bytes | memoryview, receive_ns: int) -> Sample | None:
        """Sample of a message's CDR bytes (a bag's record), or None if dropped; never raises.

        The same rules, counters and samples as :meth:`convert` of the deserialized message.
        Messages of a layout seen before are unpacked by :mod:`msg_adapters.fast_decode`
        (learnt from a message this adapter accepted), the rest deserialized first.
        """
        fast = self._fast
        if fast is not None:
            try:
                kind, sec, nanosec = _HEAD.unpack_from(raw)
            except struct.error:
                kind = None
            if kind == _LITTLE_ENDIAN and (sec or nanosec) and 0 <= nanosec < _NS_PER_S:
                self.counters.received += 1
                try:
                    sample = fast(raw)
                    if not _sample_finite(sample):
                        raise _Drop('nonfinite', f'{self._what} has non-finite value(s)')
                    stamp_ns = sec * _NS_PER_S + nanosec
                    jumped = self._check_order(stamp_ns, receive_ns)
                except Exception as exc:  # noqa: BLE001 -- by contract: count and drop, never raise
                    self._count_drop(exc)
                    return None
                return self._accept(self._signed(sample), stamp_ns, jumped)
        try:
            msg = convert.TYPESTORE.deserialize_cdr(raw, self.msg_type)
        except Exception as exc:  # noqa: BLE001 -- SerdeError and whatever garbage provokes
            self.counters.received += 1
            self._count_drop(_Drop('malformed', f'cannot decode {self.msg_type}: {_one_line(exc)}'))
            return None
        sample = self.convert(msg, receive_ns)
        if sample is not None and fast is None and self._stamped:
            self._fast = self._make_fast()
        return sample

    def _make_fast(self) -> Callable[[bytes | memoryview], Sample] | None:
        from msg_adapters.fast_decode import decoder_for

        origin = self.time_base.origin_ns
        if origin is None:
            return None
        o = self.options

        def reference(msg: Any) -> Sample:
            stamp = msg.header.stamp
            return self._read(msg, (stamp.sec * _NS_PER_S + stamp.nanosec - origin) / 1e9)

        return decoder_for(self.msg_type, self.kind, origin, o.fin_joints, o.propeller_joint, frame=o.frame,
                           reference=reference, reject_no_orientation=True)

    def _count_drop(self, exc: BaseException) -> None:
        reason = getattr(exc, 'reason', 'malformed') if isinstance(exc, AdapterError) else 'malformed'
        self.counters.dropped[reason if reason in DROP_REASONS else 'malformed'] += 1
        self.last_error = f'{self.kind}: {_one_line(exc)}'

    @staticmethod
    def _receive_stamp(receive_ns: int, why: str) -> int:
        if not receive_ns > 0:
            raise _Drop('malformed', f'{why} and receive time {receive_ns!r} ns: the node clock has not started')
        return receive_ns

    # --- readers, one per (kind, msg_type) ---------------------------------------------

    def _reader(self, kind: str, msg_type: str) -> _Reader:
        if kind == 'ahrs':
            return self._read_imu
        if kind == 'dvl':
            return self._read_dvl
        if msg_type == FLOAT64_ARRAY:
            if kind == 'propeller':
                return self._read_array_propeller
            if kind == 'command':
                return self._read_array_command
            return self._read_array_current
        if kind == 'propeller':
            return self._read_joint_propeller
        if kind == 'command':
            return self._read_joint_command
        return self._read_joint_current

    def _signed(self, sample: Sample) -> Sample:
        signs = self._signs
        if signs is None or not isinstance(sample, FinCommandSample):
            return sample
        a = sample.angles
        return FinCommandSample(sample.t, (a[0] * signs[0], a[1] * signs[1], a[2] * signs[2], a[3] * signs[3]))

    def _read_imu(self, msg: Any, t: float) -> AhrsSample:
        o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        ox, oy, oz, ow = o.x, o.y, o.z, o.w
        check_imu((ox, oy, oz, ow, w.x, w.y, w.z, a.x, a.y, a.z), msg.orientation_covariance[0])
        if not abs(ox) + abs(oy) + abs(oz) + abs(ow) < HUGE_QUATERNION:
            msg = SimpleNamespace(header=msg.header, orientation=_scaled_quaternion(o),
                                  angular_velocity=w, linear_acceleration=a)
        return convert.imu_to_ahrs(msg, frame=self.options.frame, t=t)

    def _read_dvl(self, msg: Any, t: float) -> DvlSample:
        s = convert.twist_to_dvl(msg, frame=self.options.frame, t=t)
        _check_finite((s.u, s.v, s.w), f'{self._what} linear velocity')
        return s

    @staticmethod
    def _unique_names(msg: Any) -> None:
        names = msg.name
        if len(set(names)) != len(names):
            raise _Drop('malformed', f'JointState names a joint more than once: {list(names)}')

    def _read_joint_command(self, msg: Any, t: float) -> FinCommandSample:
        self._unique_names(msg)
        s = convert.joint_state_to_fin_command(msg, fin_joints=self.options.fin_joints, t=t)
        _check_finite(s.angles, 'JointState position')
        return s

    def _read_joint_current(self, msg: Any, t: float) -> FinCurrentSample:
        self._unique_names(msg)
        s = convert.joint_state_to_fin_current(msg, fin_joints=self.options.fin_joints, t=t)
        _check_finite(s.currents, 'JointState effort')
        return s

    def _read_joint_propeller(self, msg: Any, t: float) -> PropellerSample:
        joint = self.options.propeller_joint
        if msg.name.count(joint) > 1:
            raise _Drop('malformed', f'JointState names joint {joint!r} more than once: {list(msg.name)}')
        s = convert.joint_state_to_propeller(msg, joint=joint, t=t)
        if not _isfinite(s.n):
            raise _Drop('nonfinite', f'JointState velocity of {joint!r} is {s.n * 2.0 * math.pi}')
        return s

    def _read_array_propeller(self, msg: Any, t: float) -> PropellerSample:
        s = convert.array_to_propeller(msg, t)
        if not _isfinite(s.n):
            raise _Drop('nonfinite', f'Float64MultiArray shaft speed is {s.n * 2.0 * math.pi}')
        return s

    def _read_array_command(self, msg: Any, t: float) -> FinCommandSample:
        s = convert.array_to_fin_command(msg, t, self.options.fin_order)
        _check_finite(s.angles, 'Float64MultiArray data')
        return s

    def _read_array_current(self, msg: Any, t: float) -> FinCurrentSample:
        s = convert.array_to_fin_current(msg, t, self.options.fin_order)
        _check_finite(s.currents, 'Float64MultiArray data')
        return s


INPUT_KINDS: Final[tuple[str, ...]] = tuple(INPUT_TYPES)
"""The five monitor inputs, in :data:`rudder_fd.chain.synchronizer.INPUTS` order."""

OPTIONAL_INPUTS: Final[frozenset[str]] = frozenset({'current'})
"""Inputs a vehicle may lack: an empty topic means it has no such sensors."""


def resolve_topic(name: str, namespace: str = '/', node_name: str = '') -> str:
    """A topic name made absolute as rcl does: ``/x`` stays, ``x`` goes under ``namespace``,
    ``~/x`` under ``namespace/node_name``."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    if name.startswith('/'):
        return name
    if name.startswith('~'):
        rest = name[1:].lstrip('/')
        return f'{ns}/{node_name}' + (f'/{rest}' if rest else '')
    return f'{ns}/{name}'


@dataclass(frozen=True)
class InputOptions:
    """Where the monitor's inputs come from and how they are read: one object for topics and bags.

    The node subscribes with it and ``train`` / ``analyze`` / ``evaluate`` read bags with it
    (both built from the node's parameters, :func:`rudder_fd.params.input_options`), so a bag
    and the same data live give the same samples.

    Attributes
    ----------
    topics : input kind -> topic; relative names resolve in the node's namespace
        (:func:`resolve_topic`); ``''`` for ``current``: the vehicle has no fin current sensors
    types : input kind -> message type, one of :data:`INPUT_TYPES`
    adapter : frame convention, joint names, fin order and signs
    """

    topics: tuple[tuple[str, str], ...]
    types: tuple[tuple[str, str], ...]
    adapter: AdapterOptions = AdapterOptions()

    def __post_init__(self) -> None:
        topics, types = dict(self.topics), dict(self.types)
        for name, mapping in (('topics', topics), ('types', types)):
            unknown = sorted(set(mapping) - set(INPUT_KINDS))
            if unknown:
                raise AdapterError(f'InputOptions.{name}: unknown input(s) {", ".join(unknown)}; '
                                   f'inputs are {", ".join(INPUT_KINDS)}')
        for kind in INPUT_KINDS:
            topic = topics.get(kind, '')
            if not isinstance(topic, str) or (not topic and kind not in OPTIONAL_INPUTS):
                raise AdapterError(f'InputOptions: input {kind!r} needs a topic, got {topic!r}')
            msg_type = types.get(kind, INPUT_TYPES[kind][0])
            if msg_type not in INPUT_TYPES[kind]:
                raise AdapterError(f'InputOptions: input {kind!r} does not accept type {msg_type!r}; '
                                   f'choices are {", ".join(INPUT_TYPES[kind])}')
        object.__setattr__(self, 'topics', tuple((k, topics.get(k, '')) for k in INPUT_KINDS))
        object.__setattr__(self, 'types', tuple((k, types.get(k, INPUT_TYPES[k][0])) for k in INPUT_KINDS))
        if not isinstance(self.adapter, AdapterOptions):
            raise AdapterError(f'InputOptions.adapter must be AdapterOptions, got {type(self.adapter).__name__}')

    @property
    def inputs(self) -> tuple[str, ...]:
        """The inputs this vehicle has (every kind with a topic), in INPUT_KINDS order."""
        return tuple(k for k, topic in self.topics if topic)

    def topic(self, kind: str, namespace: str = '/', node_name: str = '') -> str:
        """The absolute topic of ``kind`` in ``namespace`` ('' if the vehicle lacks that input)."""
        topic = dict(self.topics)[kind]
        return resolve_topic(topic, namespace, node_name) if topic else ''

    def msg_type(self, kind: str) -> str:
        return dict(self.types)[kind]

    def adapters(self, time_base: TimeBase) -> dict[str, InputAdapter]:
        """One validating adapter per input the vehicle has, sharing ``time_base``."""
        return {kind: InputAdapter(kind, self.msg_type(kind), time_base, self.adapter) for kind in self.inputs}
