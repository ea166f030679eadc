"""Fuzz of every (input kind, message type) adapter with hostile rclpy messages.

Each example is one adapter (random options) fed a short stream of real rclpy messages whose
fields are random and hostile (NaN, +-inf, huge, subnormal, -0.0, random strings, duplicated
joint names, wrong lengths, zero and backwards stamps). Checked after every message: convert
never raises; received == accepted + dropped; a message with a non-finite used value, a wrong
length, no time or a small step back in time is never accepted; an accepted sample is finite,
has the expected t and (joints, arrays, DVL, rates) the expected values.

Examples per adapter: ``RUDDER_FD_FUZZ_EXAMPLES`` (default 200). The full run is
``RUDDER_FD_FUZZ_EXAMPLES=10000 .venv/bin/python -m pytest -q test/test_adapter_fuzz.py``.
Derandomized, so every run (and CI) sees the same examples.
"""
from __future__ import annotations

import dataclasses
import math
import os

import pytest
from geometry_msgs.msg import TwistStamped, TwistWithCovarianceStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

import msg_adapters as ma
from msg_adapters.validate import DROP_REASONS, INPUT_TYPES
from rudder_fd.fins import FINS

EXAMPLES = int(os.environ.get('RUDDER_FD_FUZZ_EXAMPLES', '200'))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

COMBOS = [(kind, msg_type) for kind, types in INPUT_TYPES.items() for msg_type in types]
INT32 = (-2**31, 2**31 - 1)
NS = 1_000_000_000

HOSTILE = [math.nan, -math.nan, math.inf, -math.inf, 1.7976931348623157e308, -1e308, 1e300, -1e155,
           5e-324, -5e-324, 2.2250738585072014e-308, -0.0, 0.0]
moderate = st.floats(-10.0, 10.0)
anything = st.one_of(moderate, st.sampled_from(HOSTILE), st.floats())
frame_ids = st.one_of(st.text(max_size=12),
                      st.sampled_from(['base_link', 'imu_ned', 'dvl_frd', 'map', 'x_ned', '_frd', '']))


# --- options and stamps ----------------------------------------------------------------------

@st.composite
def options(draw) -> ma.AdapterOptions:
    joints = draw(st.one_of(st.just(ma.FIN_JOINTS),
                            st.lists(st.text(min_size=1, max_size=6), min_size=4, max_size=4, unique=True)))
    return ma.AdapterOptions(
        frame=draw(st.sampled_from(ma.FRAMES)),
        fin_joints=tuple(joints),
        fin_order=tuple(draw(st.permutations(FINS))),
        fin_signs=tuple(draw(st.lists(st.sampled_from([1.0, -1.0]), min_size=4, max_size=4))),
        propeller_joint=draw(st.one_of(st.just(ma.PROPELLER_JOINT), st.text(min_size=1, max_size=6))),
        jump_back_s=draw(st.floats(1e-3, 5.0)),
    )


def draw_stamp(data, prev: tuple[int, int]) -> tuple[int, int]:
    """(sec, nanosec): zero, the previous one, near it (also backwards), or anywhere in int32."""
    how = data.draw(st.sampled_from(['zero', 'same', 'near', 'near', 'near', 'random']))
    if how == 'zero':
        return 0, 0
    if how == 'same':
        return prev
    if how == 'near':
        sec = min(max(prev[0] + data.draw(st.integers(-3, 3)), INT32[0]), INT32[1])
        return sec, data.draw(st.integers(0, NS - 1))
    return data.draw(st.integers(*INT32)), data.draw(st.integers(0, NS - 1))


def draw_receive(data, stamp: tuple[int, int]) -> int:
    """The node clock at arrival (ns): near the stamp, anywhere, or 0 (a sim clock not started)."""
    how = data.draw(st.sampled_from(['zero', 'near', 'near', 'near', 'random']))
    if how == 'zero':
        return 0
    if how == 'near':
        return data.draw(st.integers(stamp[0] * NS - 2 * NS, stamp[0] * NS + 2 * NS))
    return data.draw(st.integers(1, 2**63 - 1))


def set_header(msg, sec: int, nanosec: int, frame_id: str) -> None:
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nanosec
    msg.header.frame_id = frame_id


def floats(data, n: int, strategy) -> list[float]:
    return data.draw(st.lists(strategy, min_size=n, max_size=n))


def is_ned(frame: str, *frame_ids: str) -> bool:
    if frame == 'auto':
        return any(f.endswith(('_ned', '_frd')) for f in frame_ids)
    return frame == 'ned'


def finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


# --- messages, each with what a correct adapter must do with it --------------------------------

@dataclasses.dataclass
class Case:
    msg: object
    stamped: bool                       # the stamp counts (not zero, a type with a header)
    must_drop: bool = False             # content that must never be accepted
    reason: str | None = None           # the drop reason, where it is unambiguous
    check: object = None                # accepted sample -> None, asserts its values


def imu_case(data, opts: ma.AdapterOptions, stamp: tuple[int, int], values) -> Case:
    msg = Imu()
    frame_id = data.draw(frame_ids)
    set_header(msg, *stamp, frame_id)
    q = floats(data, 4, values)
    w = floats(data, 3, values)
    a = floats(data, 3, values)
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = q
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = w
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = a
    if data.draw(st.booleans()):
        msg.orientation_covariance = [data.draw(st.sampled_from([-1.0, 0.0, 1e-4]))] + floats(data, 8, anything)
    bad = not finite(q + w + a)
    sign = 1.0 if is_ned(opts.frame, frame_id) else -1.0

    def check(s) -> None:
        assert (s.p, s.q, s.r) == (w[0], sign * w[1], sign * w[2])
        assert (s.ax, s.ay, s.az) == (a[0], sign * a[1], sign * a[2])
        assert -math.pi <= s.roll <= math.pi and -math.pi <= s.yaw <= math.pi
        assert -math.pi / 2 <= s.pitch <= math.pi / 2

    return Case(msg, stamp != (0, 0), must_drop=bad, reason='nonfinite' if bad else None, check=check)


def dvl_case(data, opts: ma.AdapterOptions, stamp: tuple[int, int], values, msg_type: str) -> Case:
    cls = {ma.TWIST_COV_STAMPED: TwistWithCovarianceStamped, ma.TWIST_STAMPED: TwistStamped,
           ma.ODOMETRY: Odometry}[msg_type]
    msg = cls()
    frame_id = data.draw(frame_ids)
    set_header(msg, *stamp, frame_id)
    child = ''
    if msg_type == ma.ODOMETRY:
        child = data.draw(frame_ids)
        msg.child_frame_id = child
    twist = msg.twist if msg_type == ma.TWIST_STAMPED else msg.twist.twist
    v = floats(data, 3, values)
    twist.linear.x, twist.linear.y, twist.linear.z = v
    twist.angular.x, twist.angular.y, twist.angular.z = floats(data, 3, anything)   # not used
    bad = not finite(v)
    # an Odometry's twist is in its child frame (REP-105); a TwistStamped's in its header frame
    sign = 1.0 if is_ned(opts.frame, child if msg_type == ma.ODOMETRY else frame_id) else -1.0

    def check(s) -> None:
        assert (s.u, s.v, s.w) == (v[0], sign * v[1], sign * v[2])

    return Case(msg, stamp != (0, 0), must_drop=bad, reason='nonfinite' if bad else None, check=check)


def joint_names(data, joints: tuple[str, ...], kind: str) -> list[str]:
    how = data.draw(st.sampled_from(['exact', 'exact', 'duplicate', 'missing', 'extra', 'random']))
    names = list(data.draw(st.permutations(joints)))
    if kind == 'propeller' and how in ('exact', 'extra'):
        names += data.draw(st.lists(st.text(max_size=6), max_size=3))
        names = data.draw(st.permutations(names))
    if how == 'duplicate':
        names.insert(data.draw(st.integers(0, len(names))), data.draw(st.sampled_from(names)))
    elif how == 'missing':
        names.pop(data.draw(st.integers(0, len(names) - 1)))
    elif how == 'extra':
        names.insert(data.draw(st.integers(0, len(names))), data.draw(st.text(max_size=6)))
    elif how == 'random':
        names = data.draw(st.lists(st.one_of(st.text(max_size=6), st.sampled_from(joints)), max_size=8))
    return list(names)


def joint_case(data, opts: ma.AdapterOptions, stamp: tuple[int, int], values, kind: str) -> Case:
    msg = JointState()
    set_header(msg, *stamp, data.draw(frame_ids))
    joints = (opts.propeller_joint,) if kind == 'propeller' else opts.fin_joints
    names = joint_names(data, joints, kind)
    msg.name = names
    fields = {}
    for name in ('position', 'velocity', 'effort'):
        n = len(names) if data.draw(st.integers(0, 4)) else data.draw(st.integers(0, 8))
        fields[name] = floats(data, n, values)
        setattr(msg, name, fields[name])
    used = {'propeller': 'velocity', 'command': 'position', 'current': 'effort'}[kind]
    got = fields[used]
    must_drop = len(got) != len(names) or not finite(
        got[i] for i, name in enumerate(names) if name in joints)

    def check(s) -> None:
        # Accepted: the used joints are named once each (and, for fins, nothing else).
        for joint in joints:
            assert names.count(joint) == 1
        if kind == 'propeller':
            assert s.n == got[names.index(joints[0])] / (2 * math.pi)
            return
        assert sorted(names) == sorted(joints)
        want = [got[names.index(joint)] for joint in joints]
        if kind == 'command':
            assert s.angles == tuple(v * sign for v, sign in zip(want, opts.fin_signs))
        else:
            assert s.currents == tuple(want)

    return Case(msg, stamp != (0, 0), must_drop=must_drop, check=check)


def array_case(data, opts: ma.AdapterOptions, values, kind: str) -> Case:
    msg = Float64MultiArray()
    need = 1 if kind == 'propeller' else 4
    n = need if data.draw(st.integers(0, 3)) else data.draw(st.integers(0, 8))
    values_ = floats(data, n, values)
    msg.data = values_
    if n != need:
        return Case(msg, False, must_drop=True, reason='length')
    if not finite(values_):
        return Case(msg, False, must_drop=True, reason='nonfinite')

    def check(s) -> None:
        if kind == 'propeller':
            assert s.n == values_[0] / (2 * math.pi)
            return
        want = [values_[opts.fin_order.index(fin)] for fin in FINS]
        if kind == 'command':
            assert s.angles == tuple(v * sign for v, sign in zip(want, opts.fin_signs))
        else:
            assert s.currents == tuple(want)

    return Case(msg, False, check=check)


def make_case(data, kind: str, msg_type: str, opts: ma.AdapterOptions, stamp: tuple[int, int]) -> Case:
    values = data.draw(st.sampled_from([moderate, anything]))
    if kind == 'ahrs':
        return imu_case(data, opts, stamp, values)
    if kind == 'dvl':
        return dvl_case(data, opts, stamp, values, msg_type)
    if msg_type == ma.FLOAT64_ARRAY:
        return array_case(data, opts, values, kind)
    return joint_case(data, opts, stamp, values, kind)


# --- the property ----------------------------------------------------------------------------

@pytest.mark.parametrize(('kind', 'msg_type'), COMBOS, ids=[f'{k}-{t.rsplit("/", 1)[-1]}' for k, t in COMBOS])
@FUZZ
@given(data=st.data())
def test_adapter_survives_hostile_messages(kind: str, msg_type: str, data) -> None:
    opts = data.draw(options(), label='options')
    base = ma.TimeBase(data.draw(st.one_of(st.none(), st.integers(-10**18, 4 * 10**18)), label='origin'))
    adapter = ma.InputAdapter(kind, msg_type, base, opts)
    jump_ns = round(opts.jump_back_s * 1e9)
    stamp = (data.draw(st.sampled_from([1_767_225_600, 0, 1, -3, INT32[1] - 2])), 0)
    prev_ns: int | None = None
    for i in range(data.draw(st.integers(1, 4), label='messages')):
        stamp = draw_stamp(data, stamp)
        case = make_case(data, kind, msg_type, opts, stamp)
        receive_ns = draw_receive(data, stamp)
        stamp_ns = stamp[0] * NS + stamp[1] if case.stamped else receive_ns
        before = dataclasses.replace(adapter.counters, dropped=adapter.counters.dropped.copy())

        sample = adapter.convert(case.msg, receive_ns)          # must not raise

        c = adapter.counters
        assert c.received == i + 1
        assert c.received == c.accepted + sum(c.dropped.values())
        assert set(c.dropped) <= set(DROP_REASONS)
        no_time = not case.stamped and receive_ns <= 0
        backwards = prev_ns is not None and prev_ns - jump_ns <= stamp_ns < prev_ns
        if sample is None:
            assert c.accepted == before.accepted
            assert c.time_jumps == before.time_jumps
            grown = [r for r in DROP_REASONS if c.dropped[r] != before.dropped[r]]
            assert len(grown) == 1 and c.dropped[grown[0]] == before.dropped[grown[0]] + 1
            assert adapter.last_error is not None and adapter.last_error.startswith(f'{kind}: ')
            assert '\n' not in adapter.last_error
            if no_time:
                assert grown == ['malformed']
            elif case.reason is not None:
                assert grown == [case.reason], adapter.last_error
            continue
        assert not no_time and not case.must_drop and not backwards
        assert c.accepted == before.accepted + 1
        assert c.time_jumps == before.time_jumps + (prev_ns is not None and stamp_ns < prev_ns)
        values = [v for f in dataclasses.fields(sample) for v in
                  (getattr(sample, f.name) if isinstance(getattr(sample, f.name), tuple)
                   else (getattr(sample, f.name),))]
        assert finite(values), sample
        assert base.origin_ns is not None
        assert sample.t == (stamp_ns - base.origin_ns) / 1e9
        case.check(sample)
        prev_ns = stamp_ns
