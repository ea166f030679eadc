"""Sample <-> ROS message conversions: round trips, REP-103 / REP-145 frames, errors."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import msg_adapters as ma
from msg_adapters import cdr
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    TruthSample,
)

ORIGIN = 1_767_225_600_000_000_000  # 2026-01-01T00:00:00Z (ns)
G = 9.81

finite = st.floats(-50.0, 50.0, allow_nan=False)
times = st.floats(0.0, 1e5, allow_nan=False)
rolls = st.floats(-math.pi + 1e-6, math.pi - 1e-6)
pitches = st.floats(math.radians(-85.0), math.radians(85.0))
yaws = st.floats(-math.pi + 1e-6, math.pi - 1e-6)
four = st.tuples(finite, finite, finite, finite)


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def quat_matrix(q) -> np.ndarray:
    """Rotation matrix of a geometry_msgs Quaternion (x, y, z, w attributes)."""
    w, x, y, z = q.w, q.x, q.y, q.z
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


P = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
F = np.diag([1, -1, -1])


def assert_sample_close(a, b, tol: float = 1e-9) -> None:
    assert type(a) is type(b)
    for name in a.__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, tuple):
            np.testing.assert_allclose(x, y, rtol=0, atol=tol, err_msg=name)
        elif name == 'yaw':
            assert abs(math.remainder(x - y, 2 * math.pi)) <= tol, name
        else:
            assert abs(x - y) <= tol, (name, x, y)


# --- round trips -----------------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(times, rolls, pitches, yaws, finite, finite, finite, finite, finite, finite)
def test_ahrs_round_trip(t, roll, pitch, yaw, p, q, r, ax, ay, az) -> None:
    s = AhrsSample(t, roll, pitch, yaw, p, q, r, ax, ay, az)
    msg = ma.ahrs_to_imu(s, ORIGIN)
    assert msg.header.frame_id == 'base_link'
    assert_sample_close(ma.imu_to_ahrs(msg, time_origin_ns=ORIGIN), s)


@settings(max_examples=300, deadline=None)
@given(times, rolls, pitches, yaws)
def test_imu_orientation_is_p_r_f(t, roll, pitch, yaw) -> None:
    """The quaternion encodes R_enu_flu = P R_ned_frd F, R_ned_frd = Rz Ry Rx."""
    s = AhrsSample(t, roll, pitch, yaw, 0.0, 0.0, 0.0, 0.0, 0.0, -G)
    r_ned_frd = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)
    np.testing.assert_allclose(quat_matrix(ma.ahrs_to_imu(s).orientation), P @ r_ned_frd @ F, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(times, finite, finite, finite)
def test_dvl_round_trip(t, u, v, w) -> None:
    s = DvlSample(t, u, v, w)
    msg = ma.dvl_to_twist(s, ORIGIN)
    assert msg.header.frame_id == 'dvl_link'
    assert (msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z) == (u, -v, -w)
    cov = msg.twist.covariance.reshape(6, 6)
    np.testing.assert_allclose(np.diag(cov)[3:], 1e6)
    np.testing.assert_allclose(np.diag(cov)[:3], ma.DEFAULT_SIGMAS.dvl_velocity ** 2)
    assert_sample_close(ma.twist_to_dvl(msg, time_origin_ns=ORIGIN), s)


@settings(max_examples=200, deadline=None)
@given(times, finite)
def test_propeller_round_trip(t, n) -> None:
    s = PropellerSample(t, n)
    msg = ma.propeller_to_joint_state(s, ORIGIN)
    assert list(msg.name) == ['propeller']
    assert msg.velocity[0] == pytest.approx(2 * math.pi * n)
    assert len(msg.position) == 0 and len(msg.effort) == 0
    assert_sample_close(ma.joint_state_to_propeller(msg, time_origin_ns=ORIGIN), s)


@settings(max_examples=200, deadline=None)
@given(times, four, four)
def test_fin_round_trips(t, angles, currents) -> None:
    cmd = FinCommandSample(t, angles)
    msg = ma.fin_command_to_joint_state(cmd, ORIGIN)
    assert list(msg.name) == list(ma.FIN_JOINTS)
    assert len(msg.velocity) == 0 and len(msg.effort) == 0
    assert_sample_close(ma.joint_state_to_fin_command(msg, time_origin_ns=ORIGIN), cmd)
    cur = FinCurrentSample(t, currents)
    msg = ma.fin_current_to_joint_state(cur, ORIGIN)
    assert list(msg.effort) == list(currents)
    assert len(msg.position) == 0 and len(msg.velocity) == 0
    assert_sample_close(ma.joint_state_to_fin_current(msg, time_origin_ns=ORIGIN), cur)


@settings(max_examples=300, deadline=None)
@given(times, finite, finite, finite, rolls, pitches, yaws, finite, finite, finite, finite, finite,
       finite, four)
def test_truth_round_trip(t, x, y, z, roll, pitch, yaw, u, v, w, p, q, r, fins) -> None:
    s = TruthSample(t, x, y, z, roll, pitch, yaw, u, v, w, p, q, r, fins)
    odom = ma.truth_to_odometry(s, ORIGIN)
    blades = ma.truth_to_blade_state(s, ORIGIN)
    assert (odom.header.frame_id, odom.child_frame_id) == ('map', 'base_link')
    pos = odom.pose.pose.position
    assert (pos.x, pos.y, pos.z) == (y, x, -z)
    assert_sample_close(ma.odometry_to_truth(odom, blades, time_origin_ns=ORIGIN), s)


def test_truth_without_blades_has_nan_fins() -> None:
    s = TruthSample(1.0, 1, 2, 3, 0, 0, 0, 1, 0, 0, 0, 0, 0, (0.0,) * 4)
    got = ma.odometry_to_truth(ma.truth_to_odometry(s))
    assert all(math.isnan(a) for a in got.fin_angles)
    assert got.z == 3


def test_stamp_is_origin_plus_t() -> None:
    msg = ma.dvl_to_twist(DvlSample(12.345678901, 1, 0, 0), ORIGIN)
    assert msg.header.stamp.sec == ORIGIN // 10**9 + 12
    assert msg.header.stamp.nanosec == 345678901
    assert ma.twist_to_dvl(msg).t == pytest.approx((ORIGIN + 12_345_678_901) / 1e9)


# --- frames ----------------------------------------------------------------------------

def test_level_at_rest_reads_plus_g_up() -> None:
    msg = ma.ahrs_to_imu(AhrsSample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -G))
    a = msg.linear_acceleration
    assert (a.x, a.y, a.z) == (0.0, 0.0, pytest.approx(G))


def test_rates_to_flu() -> None:
    w = ma.ahrs_to_imu(AhrsSample(0.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, -G)).angular_velocity
    assert (w.x, w.y, w.z) == (0.1, -0.2, -0.3)


def enu_euler(q) -> tuple[float, float, float]:
    return ma.convert.euler_from_quat((q.w, q.x, q.y, q.z))


def test_heading_north_is_enu_yaw_90() -> None:
    q = ma.ahrs_to_imu(AhrsSample(0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, -G)).orientation
    roll, pitch, yaw = enu_euler(q)
    assert yaw == pytest.approx(math.pi / 2)
    assert roll == pytest.approx(0.0, abs=1e-12) and pitch == pytest.approx(0.0, abs=1e-12)


def test_heading_east_is_enu_yaw_0() -> None:
    q = ma.ahrs_to_imu(AhrsSample(0.0, 0.0, 0.0, math.pi / 2, 0, 0, 0, 0, 0, -G)).orientation
    assert enu_euler(q)[2] == pytest.approx(0.0, abs=1e-12)


def test_nose_up_pitch_is_negative_enu_pitch() -> None:
    """NED pitch +10 deg (nose up) heading north: ENU pitch -10 deg, nose vector points up."""
    q = ma.ahrs_to_imu(AhrsSample(0.0, 0.0, math.radians(10), 0.0, 0, 0, 0, 0, 0, -G)).orientation
    roll, pitch, yaw = enu_euler(q)
    assert pitch == pytest.approx(math.radians(-10))
    assert yaw == pytest.approx(math.pi / 2)
    nose = quat_matrix(q) @ np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(nose, [0.0, math.cos(math.radians(10)), math.sin(math.radians(10))], atol=1e-12)


def test_starboard_roll_is_positive_enu_roll() -> None:
    """Starboard side down (NED roll +) is a right-hand turn about x; in FLU that is roll +, too."""
    q = ma.ahrs_to_imu(AhrsSample(0.0, math.radians(20), 0.0, 0.0, 0, 0, 0, 0, 0, -G)).orientation
    assert enu_euler(q)[0] == pytest.approx(math.radians(20))
    left = quat_matrix(q) @ np.array([0.0, 1.0, 0.0])
    assert left[2] > 0  # port side up


def ros_imu(frame_id: str, q=(1.0, 0.0, 0.0, 0.0)) -> SimpleNamespace:
    """A duck-typed Imu, as rclpy or rosbags would give (only attributes are read)."""
    w, x, y, z = q
    return SimpleNamespace(
        header=SimpleNamespace(stamp=SimpleNamespace(sec=3, nanosec=500_000_000), frame_id=frame_id),
        orientation=SimpleNamespace(x=x, y=y, z=z, w=w),
        angular_velocity=SimpleNamespace(x=0.1, y=0.2, z=0.3),
        linear_acceleration=SimpleNamespace(x=0.0, y=0.0, z=-G))


def test_ned_frame_id_taken_as_is() -> None:
    s = ma.imu_to_ahrs(ros_imu('base_link_frd'))
    assert (s.t, s.roll, s.pitch, s.yaw) == (3.5, 0.0, 0.0, 0.0)
    assert (s.p, s.q, s.r, s.az) == (0.1, 0.2, 0.3, -G)
    s = ma.imu_to_ahrs(ros_imu('imu_ned'))
    assert (s.q, s.az) == (0.2, -G)


def test_rep103_identity_quaternion_faces_east() -> None:
    s = ma.imu_to_ahrs(ros_imu('base_link'))
    assert s.yaw == pytest.approx(math.pi / 2)
    assert (s.q, s.r, s.az) == (-0.2, -0.3, G)


def test_frame_override() -> None:
    assert ma.imu_to_ahrs(ros_imu('base_link'), frame='ned').yaw == 0.0
    assert ma.imu_to_ahrs(ros_imu('base_link_ned'), frame='rep103').yaw == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match="unknown frame option 'enu'; choices are auto, rep103, ned"):
        ma.imu_to_ahrs(ros_imu('base_link'), frame='enu')


def test_twist_stamped_and_odometry_accepted() -> None:
    header = SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=0), frame_id='dvl_link')
    v = SimpleNamespace(x=1.0, y=0.5, z=0.25)
    stamped = SimpleNamespace(header=header, twist=SimpleNamespace(linear=v, angular=v))
    assert ma.twist_to_dvl(stamped) == DvlSample(1.0, 1.0, -0.5, -0.25)
    odom = ma.truth_to_odometry(TruthSample(2.0, 0, 0, 0, 0, 0, 0, 1.5, 0.1, 0.2, 0, 0, 0, (0.0,) * 4))
    assert ma.twist_to_dvl(odom) == DvlSample(2.0, 1.5, 0.1, 0.2)
    # an Odometry's twist is in its child frame (REP-105): the header frame does not decide
    odom.header.frame_id = 'odom_ned'
    assert ma.twist_to_dvl(odom).v == 0.1
    odom.child_frame_id = 'base_link_frd'
    assert ma.twist_to_dvl(odom).v == -0.1


def test_rclpy_messages_if_available() -> None:
    """The readers work on rclpy message objects (duck typing)."""
    sensor_msgs = pytest.importorskip('sensor_msgs.msg')
    msg = sensor_msgs.JointState()
    msg.header.stamp.sec = 5
    msg.name = ['fin_starboard', 'fin_port', 'fin_bottom', 'fin_top']
    msg.effort = [4.0, 3.0, 2.0, 1.0]
    assert ma.joint_state_to_fin_current(msg) == FinCurrentSample(5.0, (1.0, 2.0, 3.0, 4.0))
    imu = sensor_msgs.Imu()
    imu.header.frame_id = 'base_link'
    imu.orientation.w = 1.0
    assert ma.imu_to_ahrs(imu).yaw == pytest.approx(math.pi / 2)


# --- joint states ----------------------------------------------------------------------

def joint_state(names, position=(), velocity=(), effort=()) -> SimpleNamespace:
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=0, nanosec=0), frame_id=''),
                           name=list(names), position=list(position), velocity=list(velocity),
                           effort=list(effort))


def test_fin_joints_any_order_and_custom_names() -> None:
    msg = joint_state(['fin_port', 'fin_top', 'fin_starboard', 'fin_bottom'], position=[3, 1, 4, 2])
    assert ma.joint_state_to_fin_command(msg).angles == (1.0, 2.0, 3.0, 4.0)
    names = ('up', 'down', 'left', 'right')
    msg = joint_state(['right', 'left', 'down', 'up'], effort=[4, 3, 2, 1])
    assert ma.joint_state_to_fin_current(msg, fin_joints=names).currents == (1.0, 2.0, 3.0, 4.0)


def test_wrong_joint_state_length_raises() -> None:
    msg = joint_state(ma.FIN_JOINTS, position=[0.1, 0.2, 0.3])
    with pytest.raises(ma.AdapterError, match='position has 3 values for 4 names'):
        ma.joint_state_to_fin_command(msg)
    with pytest.raises(ma.AdapterError, match='velocity has 0 values for 1 names'):
        ma.joint_state_to_propeller(joint_state(['propeller']))


def test_unknown_or_missing_joint_raises() -> None:
    msg = joint_state([*ma.FIN_JOINTS, 'fin_extra'], effort=[1, 2, 3, 4, 5])
    with pytest.raises(ma.AdapterError, match=r"unknown joint name\(s\) \['fin_extra'\]"):
        ma.joint_state_to_fin_current(msg)
    msg = joint_state(['fin_top', 'fin_bottom', 'fin_port'], position=[1, 2, 3])
    with pytest.raises(ma.AdapterError, match=r"lacks joint\(s\) \['fin_starboard'\]"):
        ma.joint_state_to_fin_command(msg)
    with pytest.raises(ma.AdapterError, match=r"lacks joint\(s\) \['propeller'\]"):
        ma.joint_state_to_propeller(joint_state(['shaft'], velocity=[1.0]))


def test_adapter_error_is_value_error() -> None:
    assert issubclass(ma.AdapterError, ValueError)


# --- serialization ---------------------------------------------------------------------

@settings(max_examples=100, deadline=None)
@given(times, rolls, pitches, yaws, four, four)
def test_fast_cdr_equals_rosbags(t, roll, pitch, yaw, a, b) -> None:
    truth = TruthSample(t, *a[:3], roll, pitch, yaw, *b[:3], *a[1:], b)
    messages = [
        (ma.ahrs_to_imu(AhrsSample(t, roll, pitch, yaw, *a[:3], *b[:3]), ORIGIN), ma.IMU),
        (ma.dvl_to_twist(DvlSample(t, *a[:3]), ORIGIN), ma.TWIST_COV_STAMPED),
        (ma.propeller_to_joint_state(PropellerSample(t, a[0]), ORIGIN), ma.JOINT_STATE),
        (ma.fin_command_to_joint_state(FinCommandSample(t, a), ORIGIN), ma.JOINT_STATE),
        (ma.fin_current_to_joint_state(FinCurrentSample(t, b), ORIGIN, ('a', 'bb', 'ccc', 'dddd')),
         ma.JOINT_STATE),
        (ma.truth_to_odometry(truth, ORIGIN), ma.ODOMETRY),
        (ma.truth_to_blade_state(truth, ORIGIN), ma.JOINT_STATE),
    ]
    for msg, msgtype in messages:
        assert cdr.serialize(msg, msgtype) == bytes(ma.TYPESTORE.serialize_cdr(msg, msgtype)), msgtype


def test_fast_cdr_odd_frame_ids() -> None:
    msg = ma.dvl_to_twist(DvlSample(1.0, 1, 2, 3))
    for frame_id in ('', 'a', 'ab', 'abc', 'abcd', 'sensor_ned_frame'):
        msg.header.frame_id = frame_id
        assert cdr.serialize(msg, ma.TWIST_COV_STAMPED) == bytes(ma.TYPESTORE.serialize_cdr(msg, ma.TWIST_COV_STAMPED))


def test_zero_quaternion_is_an_adapter_error() -> None:
    from msg_adapters.convert import euler_from_quat
    with pytest.raises(ma.AdapterError, match='no orientation'):
        euler_from_quat((0.0, 0.0, 0.0, 0.0))
