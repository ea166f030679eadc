"""Validated input adapters (msg_adapters.validate) on real rclpy messages."""
from __future__ import annotations

import dataclasses
import math
import random

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

import msg_adapters as ma
from msg_adapters.validate import DROP_REASONS, INPUT_TYPES
from rudder_fd.fins import FINS
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
)
from rudder_fd.chain.synchronizer import INPUTS

ORIGIN = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00Z (ns), a whole second
RECEIVE = ORIGIN + 2_500_000_000     # the node's clock at arrival in most tests (ns)


# --- helpers -------------------------------------------------------------------------------

def to_rclpy(src, cls):
    """rclpy message of class ``cls`` with the field values of a rosbags message ``src``."""
    dst = cls()
    for name in cls.get_fields_and_field_types():
        value = getattr(src, name)
        current = getattr(dst, name)
        if hasattr(current, 'get_fields_and_field_types'):
            value = to_rclpy(value, type(current))
        elif isinstance(value, np.ndarray):
            value = [float(v) for v in value]
        setattr(dst, name, value)
    return dst


def stamp(msg, ns: int):
    msg.header.stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    return msg


def joint_state(names, ns: int = ORIGIN, position=(), velocity=(), effort=()) -> JointState:
    msg = stamp(JointState(), ns)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def array(values) -> Float64MultiArray:
    msg = Float64MultiArray()
    msg.data = [float(v) for v in values]
    return msg


def imu(ns: int = ORIGIN, frame_id: str = 'base_link', q=(0.0, 0.0, 0.0, 1.0), rates=(0.0, 0.0, 0.0),
        acc=(0.0, 0.0, 9.81)) -> Imu:
    msg = stamp(Imu(), ns)
    msg.header.frame_id = frame_id
    o = msg.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    w, a = msg.angular_velocity, msg.linear_acceleration
    w.x, w.y, w.z = (float(v) for v in rates)
    a.x, a.y, a.z = (float(v) for v in acc)
    return msg


def adapter(kind: str, msg_type: str, time_base: ma.TimeBase | None = None, **options) -> ma.InputAdapter:
    base = ma.TimeBase(ORIGIN) if time_base is None else time_base
    return ma.InputAdapter(kind, msg_type, base, ma.AdapterOptions(**options))


def assert_invariant(a: ma.InputAdapter) -> None:
    c = a.counters
    assert c.received == c.accepted + sum(c.dropped.values())
    assert set(c.dropped) <= set(DROP_REASONS)


def assert_dropped(a: ma.InputAdapter, msg, reason: str, receive_ns: int = RECEIVE, match: str = '') -> None:
    before = a.counters.dropped[reason]
    assert a.convert(msg, receive_ns) is None
    assert a.counters.dropped[reason] == before + 1, (a.counters, a.last_error)
    assert a.last_error is not None and a.last_error.startswith(f'{a.kind}: ')
    assert '\n' not in a.last_error
    assert match in a.last_error
    assert_invariant(a)


# --- the table of inputs -------------------------------------------------------------------

def test_input_kinds_are_the_synchronizer_inputs() -> None:
    assert tuple(INPUT_TYPES) == INPUTS
    assert INPUT_TYPES['ahrs'] == ('sensor_msgs/msg/Imu',)
    assert INPUT_TYPES['dvl'] == ('geometry_msgs/msg/TwistWithCovarianceStamped',
                                  'geometry_msgs/msg/TwistStamped', 'nav_msgs/msg/Odometry')
    for kind in ('propeller', 'command', 'current'):
        assert INPUT_TYPES[kind] == ('sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray')
    assert DROP_REASONS == ('nonfinite', 'length', 'unknown_joint', 'missing_joint', 'no_orientation',
                            'stamp_backwards', 'stamp_jump', 'stamp_future', 'malformed')


# --- each type converts to the right sample --------------------------------------------------

AHRS = [AhrsSample(0.25, 0.1, -0.2, 2.5, 0.01, -0.02, 0.03, 0.5, -0.1, -9.7),
        AhrsSample(7.0, -1.2, 1.3, -3.0, -0.3, 0.2, -0.1, -0.2, 0.3, -9.9),
        AhrsSample(0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0, -9.81)]


@pytest.mark.parametrize('sample', AHRS)
def test_imu_round_trip(sample: AhrsSample) -> None:
    a = adapter('ahrs', ma.IMU)
    got = a.convert(to_rclpy(ma.ahrs_to_imu(sample, ORIGIN), Imu), RECEIVE)
    assert got is not None
    assert got.t == sample.t
    np.testing.assert_allclose([getattr(got, f) for f in AhrsSample.__slots__],
                               [getattr(sample, f) for f in AhrsSample.__slots__], rtol=0, atol=1e-12)
    assert a.counters.accepted == 1 and a.last_error is None


def test_imu_frames() -> None:
    # Identity quaternion in NED/FRD is heading north; in REP-103 (ENU/FLU) it is heading east.
    ned = adapter('ahrs', ma.IMU).convert(imu(frame_id='imu_ned', rates=(0.1, 0.2, 0.3),
                                              acc=(0.0, 0.0, -9.81)), RECEIVE)
    assert ned == AhrsSample(0.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, -9.81)
    flu = adapter('ahrs', ma.IMU).convert(imu(frame_id='base_link', rates=(0.1, 0.2, 0.3)), RECEIVE)
    assert flu is not None
    assert (flu.roll, flu.pitch) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert flu.yaw == pytest.approx(math.pi / 2)
    assert (flu.p, flu.q, flu.r, flu.az) == (0.1, -0.2, -0.3, -9.81)
    forced = adapter('ahrs', ma.IMU, frame='ned').convert(imu(frame_id='base_link'), RECEIVE)
    assert forced is not None and forced.yaw == 0.0
    forced = adapter('ahrs', ma.IMU, frame='rep103').convert(imu(frame_id='base_link_frd'), RECEIVE)
    assert forced is not None and forced.yaw == pytest.approx(math.pi / 2)


def test_dvl_round_trip_and_types() -> None:
    sample = DvlSample(1.5, 1.2, -0.1, 0.05)
    msg = to_rclpy(ma.dvl_to_twist(sample, ORIGIN), TwistWithCovarianceStamped)
    assert adapter('dvl', ma.TWIST_COV_STAMPED).convert(msg, RECEIVE) == sample

    stamped = stamp(TwistStamped(), ORIGIN + 2_000_000_000)
    stamped.twist.linear.x, stamped.twist.linear.y, stamped.twist.linear.z = 1.0, 0.5, 0.25
    assert adapter('dvl', ma.TWIST_STAMPED).convert(stamped, RECEIVE) == DvlSample(2.0, 1.0, -0.5, -0.25)
    stamped.header.frame_id = 'dvl_ned'
    assert adapter('dvl', ma.TWIST_STAMPED).convert(stamped, RECEIVE) == DvlSample(2.0, 1.0, 0.5, 0.25)

    odom = stamp(Odometry(), ORIGIN + 3_000_000_000)
    odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link_frd'   # NED by the child frame
    odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.linear.z = 1.5, 0.1, 0.2
    assert adapter('dvl', ma.ODOMETRY).convert(odom, RECEIVE) == DvlSample(3.0, 1.5, 0.1, 0.2)
    odom.child_frame_id = 'base_link'
    assert adapter('dvl', ma.ODOMETRY).convert(odom, RECEIVE) == DvlSample(3.0, 1.5, -0.1, -0.2)


def test_propeller_joint_state_and_array() -> None:
    sample = PropellerSample(0.5, 12.5)
    msg = to_rclpy(ma.propeller_to_joint_state(sample, ORIGIN), JointState)
    got = adapter('propeller', ma.JOINT_STATE).convert(msg, RECEIVE)
    assert got is not None and got.t == 0.5 and got.n == pytest.approx(12.5, rel=1e-15)
    # Other joints are ignored, by name, even with a NaN of their own.
    other = joint_state(['rudder', 'shaft'], velocity=[math.nan, 2 * math.pi])
    assert adapter('propeller', ma.JOINT_STATE, propeller_joint='shaft').convert(other, RECEIVE) == \
        PropellerSample(0.0, 1.0)
    got = adapter('propeller', ma.FLOAT64_ARRAY).convert(array([-4 * math.pi]), RECEIVE)
    assert got == PropellerSample(2.5, -2.0)


def test_command_and_current_joint_state_round_trip() -> None:
    cmd = FinCommandSample(1.25, (0.1, -0.2, 0.3, -0.4))
    msg = to_rclpy(ma.fin_command_to_joint_state(cmd, ORIGIN), JointState)
    assert adapter('command', ma.JOINT_STATE).convert(msg, RECEIVE) == cmd
    cur = FinCurrentSample(1.5, (0.5, 0.6, 0.7, 0.8))
    names = ('up', 'down', 'left', 'right')
    msg = to_rclpy(ma.fin_current_to_joint_state(cur, ORIGIN, names), JointState)
    msg.name, msg.effort = list(reversed(msg.name)), list(reversed(msg.effort))   # any joint order
    assert adapter('current', ma.JOINT_STATE, fin_joints=names).convert(msg, RECEIVE) == cur


def test_array_fin_order_reorders_into_fins_order() -> None:
    order = ('starboard', 'port', 'top', 'bottom')
    data = [1.0, 2.0, 3.0, 4.0]      # starboard 1, port 2, top 3, bottom 4
    got = adapter('command', ma.FLOAT64_ARRAY, fin_order=order).convert(array(data), RECEIVE)
    assert got == FinCommandSample(2.5, (3.0, 4.0, 2.0, 1.0))
    got = adapter('current', ma.FLOAT64_ARRAY, fin_order=list(order)).convert(array(data), RECEIVE)
    assert got == FinCurrentSample(2.5, (3.0, 4.0, 2.0, 1.0))
    assert adapter('command', ma.FLOAT64_ARRAY).convert(array(data), RECEIVE).angles == (1.0, 2.0, 3.0, 4.0)
    # The layout is ignored.
    msg = array(data)
    msg.layout.dim = [MultiArrayDimension(label='fins', size=2, stride=2)]
    msg.layout.data_offset = 3
    assert adapter('command', ma.FLOAT64_ARRAY).convert(msg, RECEIVE).angles == (1.0, 2.0, 3.0, 4.0)


def test_fin_signs_multiply_commands_only() -> None:
    signs = (1.0, -1.0, 1, -1)
    msg = joint_state(ma.FIN_JOINTS, position=[0.1, 0.2, 0.3, 0.4], effort=[1, 2, 3, 4])
    assert adapter('command', ma.JOINT_STATE, fin_signs=signs).convert(msg, RECEIVE).angles == \
        (0.1, -0.2, 0.3, -0.4)
    assert adapter('current', ma.JOINT_STATE, fin_signs=signs).convert(msg, RECEIVE).currents == \
        (1.0, 2.0, 3.0, 4.0)
    order = ('port', 'top', 'starboard', 'bottom')
    got = adapter('command', ma.FLOAT64_ARRAY, fin_signs=signs, fin_order=order).convert(
        array([3.0, 1.0, 4.0, 2.0]), RECEIVE)
    assert got.angles == (1.0, -2.0, 3.0, -4.0)       # reordered first, then signed per fin
    assert adapter('current', ma.FLOAT64_ARRAY, fin_signs=signs).convert(
        array([1, 2, 3, 4]), RECEIVE).currents == (1.0, 2.0, 3.0, 4.0)
    assert adapter('propeller', ma.FLOAT64_ARRAY, fin_signs=(-1, -1, -1, -1)).convert(
        array([2 * math.pi]), RECEIVE).n == 1.0


def test_huge_finite_values_are_accepted() -> None:
    big = 1.7e308
    cur = adapter('current', ma.FLOAT64_ARRAY).convert(array([big, big, -big, 5e-324]), RECEIVE)
    assert cur is not None and cur.currents == (big, big, -big, 5e-324)
    msg = imu(q=(0.0, 0.0, 1e300, 1e300), rates=(big, -big, 0.0))  # 90 deg about z, scaled up
    got = adapter('ahrs', ma.IMU).convert(msg, RECEIVE)
    want = adapter('ahrs', ma.IMU).convert(imu(q=(0.0, 0.0, 1.0, 1.0), rates=(big, -big, 0.0)), RECEIVE)
    assert got == want
    assert got is not None and all(math.isfinite(v) for v in (got.roll, got.pitch, got.yaw))
    got = adapter('ahrs', ma.IMU).convert(imu(q=(big, big, big, big)), RECEIVE)
    assert got is not None and all(math.isfinite(v) for v in (got.roll, got.pitch, got.yaw))


# --- time ------------------------------------------------------------------------------------

def test_time_base_floors_the_first_stamp_to_a_second() -> None:
    base = ma.TimeBase()
    assert base.origin_ns is None
    with pytest.raises(ma.AdapterError, match='no origin yet'):
        base.stamp_ns_of(0.0)
    first = 1_767_225_600_730_000_000            # 1767225600.73 s
    assert base.t_of(first) == pytest.approx(0.73, abs=1e-12)
    assert base.origin_ns == 1_767_225_600_000_000_000
    assert base.t_of(first + 10**9) == pytest.approx(1.73, abs=1e-12)
    assert base.t_of(first - 2 * 10**9) == pytest.approx(-1.27, abs=1e-12)   # after a jump back
    for ns in (first, first + 123_456_789_012, first - 5 * 10**9 + 1, base.origin_ns):
        assert base.stamp_ns_of(base.t_of(ns)) == ns
    assert ma.TimeBase().t_of(-500_000_000) == 0.5           # floors toward -inf: origin -1 s
    assert ma.TimeBase(ORIGIN + 123).origin_ns == ORIGIN + 123
    with pytest.raises(ma.AdapterError, match='origin_ns must be an int'):
        ma.TimeBase(1.5e18)


def test_origin_is_fixed_by_the_first_accepted_message_of_any_adapter() -> None:
    base = ma.TimeBase()
    ahrs = ma.InputAdapter('ahrs', ma.IMU, base)
    cmd = ma.InputAdapter('command', ma.JOINT_STATE, base)
    assert ahrs.convert(imu(ns=ORIGIN + 9_200_000_000, q=(0.0, 0.0, 0.0, math.nan)), RECEIVE) is None
    assert base.origin_ns is None                   # a dropped message does not fix it
    got = cmd.convert(joint_state(ma.FIN_JOINTS, ORIGIN + 730_000_000, position=[0, 0, 0, 0]), RECEIVE)
    assert base.origin_ns == ORIGIN
    assert got is not None and got.t == 0.73
    got = ahrs.convert(imu(ns=ORIGIN + 9_200_000_000), RECEIVE)
    assert got is not None and got.t == 9.2
    assert base.stamp_ns_of(got.t) == ORIGIN + 9_200_000_000


def test_unstamped_messages_take_the_receive_time() -> None:
    a = adapter('command', ma.JOINT_STATE)
    got = a.convert(joint_state(ma.FIN_JOINTS, 0, position=[1, 2, 3, 4]), ORIGIN + 4_000_000_001)
    assert got is not None and got.t == 4.000000001
    msg = imu(ns=0)
    assert adapter('ahrs', ma.IMU).convert(msg, ORIGIN + 1_000_000_000).t == 1.0
    msg.header.stamp.nanosec = 1                   # not zero: the stamp counts
    assert adapter('ahrs', ma.IMU).convert(msg, ORIGIN + 1_000_000_000).t == (0 - ORIGIN + 1) / 1e9
    assert adapter('current', ma.FLOAT64_ARRAY).convert(array([1, 2, 3, 4]), ORIGIN + 5 * 10**8).t == 0.5
    # With no stamp and no clock yet (sim time before /clock), there is no time at all.
    assert_dropped(a, joint_state(ma.FIN_JOINTS, 0, position=[1, 2, 3, 4]), 'malformed', receive_ns=0,
                   match='clock has not started')
    assert_dropped(adapter('propeller', ma.FLOAT64_ARRAY), array([1.0]), 'malformed', receive_ns=0)


def _twist(ns: int) -> TwistStamped:
    msg = stamp(TwistStamped(), ns)
    msg.twist.linear.x = 1.0
    return msg


S = 1_000_000_000


def test_stamp_backwards_is_dropped_and_a_clock_jump_accepted() -> None:
    a = adapter('dvl', ma.TWIST_STAMPED, jump_back_s=1.0)
    twist = _twist
    assert a.convert(twist(ORIGIN + 10 * S), ORIGIN + 10 * S).t == 10.0
    assert a.convert(twist(ORIGIN + 10 * S), ORIGIN + 10 * S).t == 10.0        # equal: accepted
    assert_dropped(a, twist(ORIGIN + 9_500_000_000), 'stamp_backwards', receive_ns=ORIGIN + 10 * S,
                   match='older than the previous')
    assert_dropped(a, twist(ORIGIN + 9 * S), 'stamp_backwards', receive_ns=ORIGIN + 10 * S)   # exactly jump_back_s
    assert a.counters.time_jumps == 0
    # 7 s back with the receive clock (a looped bag on sim time): a new time base at once
    got = a.convert(twist(ORIGIN + 3 * S), ORIGIN + 3 * S)
    assert got is not None and got.t == 3.0
    assert a.counters.time_jumps == 1
    assert a.convert(twist(ORIGIN + 3_100_000_000), ORIGIN + 3_100_000_000).t == pytest.approx(3.1)
    assert_dropped(a, twist(ORIGIN + 2_500_000_000), 'stamp_backwards', receive_ns=ORIGIN + 3_200_000_000)
    assert a.counters.time_jumps == 1
    assert a.counters.accepted == 4 and a.counters.received == 7
    assert_invariant(a)
    # Per adapter: another input is not affected by this one's history.
    assert adapter('dvl', ma.TWIST_STAMPED).convert(twist(ORIGIN + 2_500_000_000), RECEIVE) is not None


def _cmd(ns: int):
    return joint_state(ma.FIN_JOINTS, ns, position=[0, 0, 0, 0])


def test_one_rogue_stamp_far_back_or_ahead_is_dropped_not_a_new_time_base() -> None:
    base = ma.TimeBase(ORIGIN)
    a = adapter('dvl', ma.TWIST_STAMPED, time_base=base)
    cmd = adapter('command', ma.JOINT_STATE, time_base=base)
    for k in range(5):                                   # 10 Hz, stamps 50 ms behind the receive clock
        t = ORIGIN + 100 * S + k * S // 10
        assert a.convert(_twist(t), t + S // 20) and cmd.convert(_cmd(t), t + S // 20)
    rx = ORIGIN + 100 * S + 5 * S // 10
    assert_dropped(a, _twist(ORIGIN), 'stamp_jump', receive_ns=rx, match='100.400 s older')
    assert_dropped(a, _twist(ORIGIN + 200 * S), 'stamp_future', receive_ns=rx, match='ahead of its receive time')
    got = a.convert(_twist(ORIGIN + 100_500_000_000), rx)          # the series goes on as before
    assert got is not None and got.t == 100.5
    assert a.counters.time_jumps == 0
    # A gap (the sensor silent for 30 s) with the receive clock is no jump.
    assert a.convert(_twist(ORIGIN + 130 * S), ORIGIN + 130 * S) is not None
    assert a.counters.time_jumps == 0 and sum(a.counters.dropped.values()) == 2
    assert_invariant(a)


def test_a_bag_replayed_fast_on_the_wall_clock_loses_nothing_across_a_gap() -> None:
    """Stamps advancing 20x faster than the receive clock: a 3 s DVL gap (0.15 s of wall time)
    is no jump ahead, because the other inputs went on too; a 1 s DVL period neither."""
    base = ma.TimeBase(ORIGIN)
    dvl = adapter('dvl', ma.TWIST_STAMPED, time_base=base)
    cmd = adapter('command', ma.JOINT_STATE, time_base=base)
    wall0 = ORIGIN + 5000 * S
    accepted = 0
    for k in range(400):                                  # 40 s of bag at 10 Hz, 2 s of wall
        t = ORIGIN + k * S // 10
        rx = wall0 + k * S // 200
        assert cmd.convert(_cmd(t), rx) is not None
        if k % 10 == 0 and not 100 <= k < 130:            # 1 Hz DVL, silent from 10 to 13 s
            assert dvl.convert(_twist(t), rx) is not None, (k, dvl.last_error)
            accepted += 1
    assert dvl.counters.accepted == accepted and not dvl.counters.dropped and dvl.counters.time_jumps == 0


def test_a_message_before_the_receive_clock_starts_does_not_blind_the_checks() -> None:
    """Sim time before the first /clock: receive 0. It must not seed the offset (a rogue far
    ahead would then pass, and every later valid message look like a jump)."""
    base = ma.TimeBase(ORIGIN)
    a = adapter('dvl', ma.TWIST_STAMPED, time_base=base)
    cmd = adapter('command', ma.JOINT_STATE, time_base=base)
    assert a.convert(_twist(ORIGIN + 10 * S), 0) is not None
    assert cmd.convert(_cmd(ORIGIN + 10 * S), 0) is not None
    for k in range(1, 6):
        t = ORIGIN + 10 * S + k * S // 10
        assert a.convert(_twist(t), t) is not None and cmd.convert(_cmd(t), t) is not None
    t = ORIGIN + 10 * S + 6 * S // 10
    assert_dropped(a, _twist(t + 100 * S), 'stamp_future', receive_ns=t)
    assert a.convert(_twist(t), t) is not None and a.counters.time_jumps == 0


def test_a_flood_of_old_stamps_beside_valid_messages_never_confirms_a_jump() -> None:
    a = adapter('ahrs', ma.IMU)
    rng = random.Random(4)
    for k in range(400):                                   # 20 s of 20 Hz valid, 40 rogues between each
        t = ORIGIN + 50 * S + k * S // 20
        assert a.convert(imu(ns=t), t) is not None
        for _ in range(40):
            a.convert(imu(ns=t - rng.choice((100 * S, 3 * S, 7 * S + rng.randrange(S)))), t)
    assert a.counters.time_jumps == 0 and a.counters.accepted == 400
    assert a.counters.dropped['stamp_jump'] == 400 * 40
    # Also an orderly rogue series (stamps 100 s behind, advancing) is broken up by the valid ones.
    for k in range(400):
        t = ORIGIN + 70 * S + k * S // 20
        assert a.convert(imu(ns=t), t) is not None
        assert a.convert(imu(ns=t - 100 * S), t) is None
    assert a.counters.time_jumps == 0


def test_a_jump_of_one_input_alone_is_accepted_after_jump_confirm_s() -> None:
    a = adapter('dvl', ma.TWIST_STAMPED, jump_confirm_s=2.0)
    t0 = ORIGIN + 100 * S
    assert a.convert(_twist(t0), t0) is not None
    rx = t0 + S // 10                                      # its clock restarts 90 s back; receive goes on
    got = None
    for k in range(30):
        got = a.convert(_twist(ORIGIN + 10 * S + k * S // 10), rx + k * S // 10)
        if got is not None:
            break
    assert k == 20 and got.t == 12.0                       # 2 s of its own stamps, then a new time base
    assert a.counters.time_jumps == 1 and a.counters.dropped['stamp_jump'] == 20
    assert a.convert(_twist(ORIGIN + 12_100_000_000), rx + 21 * S // 10) is not None


def test_every_input_jumping_together_is_a_clock_jump_at_once() -> None:
    base = ma.TimeBase(ORIGIN)
    dvl = adapter('dvl', ma.TWIST_STAMPED, time_base=base)
    cmd = adapter('command', ma.JOINT_STATE, time_base=base)
    t0 = ORIGIN + 100 * S                                   # a looped bag on the wall clock
    assert dvl.convert(_twist(t0), t0) is not None
    assert cmd.convert(joint_state(ma.FIN_JOINTS, t0, position=[0, 0, 0, 0]), t0) is not None
    rx = t0 + S // 10
    assert_dropped(dvl, _twist(ORIGIN + 1 * S), 'stamp_jump', receive_ns=rx)    # the first one alone: held off
    got = cmd.convert(joint_state(ma.FIN_JOINTS, ORIGIN + S, position=[0, 0, 0, 0]), rx)
    assert got is not None and got.t == 1.0 and cmd.counters.time_jumps == 1     # the second agrees
    assert dvl.convert(_twist(ORIGIN + 1_100_000_000), rx + S // 10) is not None
    assert dvl.counters.time_jumps == 1


# --- drops: every reason ---------------------------------------------------------------------

def test_nonfinite_used_values_are_dropped() -> None:
    a = adapter('ahrs', ma.IMU)
    assert_dropped(a, imu(q=(0.0, 0.0, 0.0, math.nan)), 'nonfinite', match='non-finite')   # not no_orientation
    assert_dropped(a, imu(rates=(0.0, math.inf, 0.0)), 'nonfinite')
    assert_dropped(a, imu(acc=(0.0, 0.0, -math.inf)), 'nonfinite')
    msg = imu()
    msg.orientation_covariance = [math.nan] * 9                   # not a used value
    assert a.convert(msg, RECEIVE) is not None
    d = adapter('dvl', ma.TWIST_COV_STAMPED)
    msg = stamp(TwistWithCovarianceStamped(), ORIGIN)
    msg.twist.twist.linear.y = math.nan
    assert_dropped(d, msg, 'nonfinite', match='linear velocity')
    msg.twist.twist.linear.y = 0.0
    msg.twist.twist.angular.z = math.nan                             # angular is not used
    assert d.convert(msg, RECEIVE) is not None
    c = adapter('command', ma.JOINT_STATE)
    assert_dropped(c, joint_state(ma.FIN_JOINTS, position=[0, 0, math.inf, 0]), 'nonfinite')
    assert c.convert(joint_state(ma.FIN_JOINTS, position=[0, 0, 0, 0], effort=[math.nan] * 4), RECEIVE)
    assert_dropped(adapter('current', ma.FLOAT64_ARRAY), array([0, -math.inf, 0, 0]), 'nonfinite')
    assert_dropped(adapter('propeller', ma.FLOAT64_ARRAY), array([math.nan]), 'nonfinite')
    assert_dropped(adapter('propeller', ma.JOINT_STATE), joint_state(['propeller'], velocity=[math.inf]),
                   'nonfinite')


def test_length_unknown_and_missing_joints_are_dropped() -> None:
    c = adapter('command', ma.JOINT_STATE)
    assert_dropped(c, joint_state(ma.FIN_JOINTS, position=[0.1, 0.2, 0.3]), 'length',
                   match="command: JointState position has 3 values for 4 names ['fin_top', ")
    assert_dropped(c, joint_state([*ma.FIN_JOINTS, 'fin_extra'], position=[0] * 5), 'unknown_joint',
                   match="'fin_extra'")
    assert_dropped(c, joint_state(ma.FIN_JOINTS[:3], position=[0] * 3), 'missing_joint',
                   match="'fin_starboard'")
    p = adapter('propeller', ma.JOINT_STATE)
    assert_dropped(p, joint_state(['propeller']), 'length')
    assert_dropped(p, joint_state(['shaft'], velocity=[1.0]), 'missing_joint', match="'propeller'")
    for kind, n in (('command', 3), ('command', 5), ('current', 0), ('propeller', 0), ('propeller', 2)):
        assert_dropped(adapter(kind, ma.FLOAT64_ARRAY), array([0.5] * n), 'length',
                       match=f'data has {n} values')


def test_no_orientation_is_dropped() -> None:
    a = adapter('ahrs', ma.IMU)
    assert_dropped(a, imu(q=(0.0, 0.0, 0.0, 0.0)), 'no_orientation', match='no orientation')
    assert_dropped(a, imu(q=(5e-324, 0.0, 0.0, 5e-324)), 'no_orientation')      # subnormal
    msg = imu()
    msg.orientation_covariance = [-1.0] + [0.0] * 8                              # REP-145: no estimate
    assert_dropped(a, msg, 'no_orientation', match='orientation_covariance')


def test_malformed_messages_are_dropped_never_raised() -> None:
    c = adapter('command', ma.JOINT_STATE)
    assert_dropped(c, joint_state(['fin_top', 'fin_top', 'fin_bottom', 'fin_port', 'fin_starboard'],
                                  position=[0] * 5), 'malformed', match='more than once')
    p = adapter('propeller', ma.JOINT_STATE)
    assert_dropped(p, joint_state(['propeller', 'propeller'], velocity=[1, 2]), 'malformed')
    assert p.convert(joint_state(['x', 'x', 'propeller'], velocity=[1, 2, 3]), RECEIVE) is not None
    msg = joint_state(ma.FIN_JOINTS, position=[0] * 4)
    msg.header.stamp.nanosec = 1_500_000_000                     # uint32 allows it, ROS time does not
    assert_dropped(c, msg, 'malformed', match='nanosec')
    assert_dropped(c, imu(), 'malformed', match='AttributeError')  # a wrong type
    assert_dropped(c, None, 'malformed')
    assert c.counters.received == 4 and c.counters.accepted == 0


def test_counters_after_a_mixed_stream() -> None:
    c = adapter('current', ma.JOINT_STATE)
    stream = [
        joint_state(ma.FIN_JOINTS, ORIGIN + 1_000_000_000, effort=[1, 2, 3, 4]),
        joint_state(ma.FIN_JOINTS, ORIGIN + 1_100_000_000, effort=[1, 2, 3]),
        joint_state(ma.FIN_JOINTS, ORIGIN + 1_200_000_000, effort=[1, math.nan, 3, 4]),
        joint_state(ma.FIN_JOINTS, ORIGIN + 900_000_000, effort=[1, 2, 3, 4]),
        joint_state(['a', 'b', 'c', 'd'], ORIGIN + 1_300_000_000, effort=[1, 2, 3, 4]),
        joint_state(ma.FIN_JOINTS, ORIGIN + 1_400_000_000, effort=[5, 6, 7, 8]),
    ]
    got = [c.convert(m, RECEIVE) for m in stream]
    assert [g is not None for g in got] == [True, False, False, False, False, True]
    assert c.counters == ma.AdapterCounters(
        received=6, accepted=2, time_jumps=0,
        dropped={'length': 1, 'nonfinite': 1, 'stamp_backwards': 1, 'unknown_joint': 1})
    assert c.last_error is not None and c.last_error.startswith('current: unknown joint name(s)')


# --- construction errors ---------------------------------------------------------------------

@pytest.mark.parametrize(('options', 'match'), [
    ({'frame': 'enu'}, r'frame must be one of auto, rep103, ned'),
    ({'fin_joints': ('a', 'b', 'c')}, r'fin_joints must be 4 distinct'),
    ({'fin_joints': ('a', 'b', 'c', 'a')}, r'fin_joints must be 4 distinct'),
    ({'fin_joints': 'fin_'}, r'fin_joints must be a sequence'),
    ({'fin_order': ('top', 'bottom', 'port', 'port')}, r'fin_order must be an order of the fins'),
    ({'fin_order': ('top', 'bottom', 'port')}, r'fin_order must be an order'),
    ({'fin_signs': (1.0, 0.5, 1.0, 1.0)}, r'fin_signs must be 4 values each \+1 or -1'),
    ({'fin_signs': (1.0, -1.0, 1.0)}, r'fin_signs must be 4 values'),
    ({'fin_signs': (1.0, math.nan, 1.0, 1.0)}, r'fin_signs'),
    ({'propeller_joint': ''}, r'propeller_joint must be a non-empty'),
    ({'jump_back_s': 0.0}, r'jump_back_s must be a finite number of seconds > 0'),
    ({'jump_back_s': -1.0}, r'jump_back_s'),
    ({'jump_back_s': math.inf}, r'jump_back_s'),
    ({'jump_back_s': 'soon'}, r'jump_back_s'),
])
def test_adapter_options_are_validated(options, match) -> None:
    with pytest.raises(ma.AdapterError, match=match) as info:
        ma.AdapterOptions(**options)
    assert '\n' not in str(info.value)
    assert str(info.value).startswith('AdapterOptions.')


def test_adapter_options_store_tuples() -> None:
    opts = ma.AdapterOptions(fin_joints=['a', 'b', 'c', 'd'], fin_order=list(reversed(FINS)),
                             fin_signs=[1, -1, 1, -1], jump_back_s=2)
    assert opts.fin_joints == ('a', 'b', 'c', 'd')
    assert opts.fin_order == ('starboard', 'port', 'bottom', 'top')
    assert opts.fin_signs == (1.0, -1.0, 1.0, -1.0)
    assert opts.jump_back_s == 2.0
    assert hash(opts) == hash(ma.AdapterOptions(fin_joints=('a', 'b', 'c', 'd'), fin_order=tuple(reversed(FINS)),
                                                fin_signs=(1.0, -1.0, 1.0, -1.0), jump_back_s=2.0))


def test_input_adapter_construction_errors() -> None:
    base = ma.TimeBase()
    with pytest.raises(ma.AdapterError, match=r"unknown input kind 'gps'; choices are ahrs, dvl, propeller, "
                                              r'command, current'):
        ma.InputAdapter('gps', ma.IMU, base)
    with pytest.raises(ma.AdapterError, match=r"input 'ahrs' does not accept type 'sensor_msgs/msg/JointState'; "
                                              r'choices are sensor_msgs/msg/Imu'):
        ma.InputAdapter('ahrs', ma.JOINT_STATE, base)
    with pytest.raises(ma.AdapterError, match=r'choices are sensor_msgs/msg/JointState, std_msgs/msg/Float64'):
        ma.InputAdapter('command', ma.IMU, base)
    with pytest.raises(ma.AdapterError, match='time_base must be a TimeBase'):
        ma.InputAdapter('ahrs', ma.IMU, None)
    a = ma.InputAdapter('dvl', ma.ODOMETRY, base)
    assert (a.kind, a.msg_type, a.counters, a.last_error) == ('dvl', ma.ODOMETRY, ma.AdapterCounters(), None)


def test_reader_errors_carry_their_drop_reason() -> None:
    assert ma.AdapterError('x').reason == 'malformed'
    assert issubclass(ma.LengthError, ma.AdapterError) and ma.LengthError.reason == 'length'
    assert ma.UnknownJointError.reason == 'unknown_joint'
    assert ma.MissingJointError.reason == 'missing_joint'
    assert ma.NoOrientationError.reason == 'no_orientation'
    with pytest.raises(ma.LengthError, match='data has 3 values; need 4 fin angles'):
        ma.array_to_fin_command(array([1, 2, 3]), 0.0)
    with pytest.raises(ma.AdapterError, match='is not an order of the fins'):
        ma.array_to_fin_current(array([1, 2, 3, 4]), 0.0, ('top', 'top', 'port', 'starboard'))
    assert ma.fin_permutation(('starboard', 'top', 'port', 'bottom')) == (1, 3, 2, 0)


def test_raw_path_counts_a_nan_orientation_as_nonfinite_as_the_message_path() -> None:
    """A bag's records go through the fast decoder: the same reason and counts as a message."""
    from rclpy.serialization import serialize_message as raw

    a = adapter('ahrs', ma.IMU)
    assert a.convert_raw(raw(imu()), RECEIVE) is not None             # learns the layout
    assert a.convert_raw(raw(imu(ns=ORIGIN + 10**8)), RECEIVE) is not None
    assert a._fast is not None
    assert a.convert_raw(raw(imu(ns=ORIGIN + 2 * 10**8, q=(0.0, 0.0, 0.0, math.nan))), RECEIVE) is None
    assert a.counters.dropped['nonfinite'] == 1 and a.counters.dropped['no_orientation'] == 0, a.counters
    assert 'non-finite' in a.last_error
    bad_rate = imu(ns=ORIGIN + 3 * 10**8, rates=(0.0, math.inf, 0.0))
    bad_rate.orientation_covariance[0] = -1.0
    assert a.convert_raw(raw(bad_rate), RECEIVE) is None              # the message path's order
    assert a.counters.dropped['nonfinite'] == 2, a.counters
    huge = imu(ns=ORIGIN + 4 * 10**8, q=(0.0, 0.0, 0.0, 1e300))         # finite: scaled, as a message
    want = adapter('ahrs', ma.IMU).convert(imu(ns=ORIGIN + 4 * 10**8, q=(0.0, 0.0, 0.0, 1e300)), RECEIVE)
    got = a.convert_raw(raw(huge), RECEIVE)
    assert want is not None and got == dataclasses.replace(want, t=got.t), a.last_error
    assert_invariant(a)
