"""Conversions between ROS 2 messages and the plain samples of :mod:`rudder_fd.samples`.

Samples use the SNAME body frame FRD (x forward, y starboard, z down), the NED world frame,
SI units and radians. ROS messages follow REP-103 (body FLU: x forward, y left, z up; world
ENU: x east, y north, z up) and REP-145 (an IMU reports specific force: level and at rest it
reads +g on z). Between the two: ``v_flu = F v_frd`` with ``F = diag(1, -1, -1)``,
``p_enu = P p_ned`` with ``P = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]`` and
``R_enu_flu = P R_ned_frd F``.

Topics (default names, as written by :class:`rudder_fd.bag.writer.BagWriter`)
---------------------------------------------------------------------------

``/ahrs/imu`` -- ``sensor_msgs/msg/Imu``, frame_id ``base_link`` (FLU)
    orientation: unit quaternion of the FLU body frame in ENU (heading north = ENU yaw
    +90 deg; nose up = negative ENU pitch). angular_velocity: body rates (rad/s, FLU) =
    (p, -q, -r). linear_acceleration: specific force (m/s^2, FLU) = (ax, -ay, -az); level
    at rest (0, 0, +9.81). Covariances: diagonal, sigma^2 of :class:`Sigmas` (rad^2,
    (rad/s)^2, (m/s^2)^2).
``/dvl/twist`` -- ``geometry_msgs/msg/TwistWithCovarianceStamped``, frame_id ``dvl_link`` (FLU)
    twist.linear: velocity over ground (m/s, FLU) = (u, -v, -w); twist.angular: zero and
    unknown (variance 1e6); covariance 6x6 row-major, linear variance sigma^2 ((m/s)^2).
``/thruster/state`` -- ``sensor_msgs/msg/JointState``, name ``['propeller']``
    velocity: shaft speed 2 pi n (rad/s, + drives the vehicle forward); position and effort
    empty.
``/rudder/command`` -- ``sensor_msgs/msg/JointState``, names
    ``['fin_top', 'fin_bottom', 'fin_port', 'fin_starboard']``
    position: commanded fin angles (rad) in the sign convention of :mod:`rudder_fd.fins`
    (vertical fins + = trailing edge to starboard, horizontal fins + = trailing edge up),
    not a URDF joint axis; velocity and effort empty.
``/rudder/current`` -- ``sensor_msgs/msg/JointState``, same names
    effort: servo current (A). A servo's current is its torque proxy, so ``effort`` carries
    amperes, not newton metres. position and velocity empty.
``std_msgs/msg/Float64MultiArray`` (the live node's alternative for the last three)
    no header, layout ignored. Propeller: ``data = [shaft speed (rad/s)]``; fin commands
    (rad) and servo currents (A): ``data`` has 4 values, element i is fin ``fin_order[i]``
    (default :data:`rudder_fd.fins.FINS` order).
``/sim/ground_truth`` -- ``nav_msgs/msg/Odometry``, frame_id ``map`` (ENU), child_frame_id
    ``base_link`` (FLU); simulator truth, not a sensor. pose.position (m, ENU) = (y, x, -z);
    pose.orientation as for the IMU; twist in the child frame: linear (u, -v, -w) m/s,
    angular (p, -q, -r) rad/s. Covariances zero (exact).
``/sim/rudder/angle`` -- ``sensor_msgs/msg/JointState``, fin names as above
    position: actual blade angles (rad, :mod:`rudder_fd.fins` convention), i.e. servo angle
    plus any injected fault offset; velocity and effort empty.

Every header.stamp is ``time_origin_ns + t`` (sample time t in seconds, rounded to the
nanosecond).

Reading (ROS message -> sample)
-------------------------------
The ``*_to_*`` readers only read attributes, so they accept rclpy messages and
rosbags-deserialized messages alike. ``frame='auto'`` (default) takes a message as REP-103
(FLU / ENU) unless its header.frame_id (for Odometry also its child_frame_id) ends in
``_ned`` or ``_frd``, in which case the data are taken as NED / FRD as they are;
``frame='rep103'`` or ``frame='ned'`` forces either. A sample's t is the stamp minus
``time_origin_ns``, in seconds, unless the caller passes ``t`` (an unstamped message, a
time base of its own); yaw comes back wrapped to (-pi, pi]. Joint states are matched by
name, so any joint order works. Float64MultiArray carries no stamp, so its readers take t.

Each :class:`AdapterError` a reader raises has a ``reason`` (``'length'``,
``'unknown_joint'``, ``'missing_joint'``, ``'no_orientation'``, else ``'malformed'``), the
drop reason :mod:`msg_adapters.validate` counts it under.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Final

import numpy as np
from rosbags.typesys import Stores, get_typestore

from rudder_fd.errors import RudderFdError
from rudder_fd.fins import FINS
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    TruthSample,
)

TYPESTORE: Final = get_typestore(Stores.ROS2_JAZZY)
"""rosbags typestore of ROS 2 Jazzy; the message classes below come from it."""

IMU: Final[str] = 'sensor_msgs/msg/Imu'
TWIST_COV_STAMPED: Final[str] = 'geometry_msgs/msg/TwistWithCovarianceStamped'
JOINT_STATE: Final[str] = 'sensor_msgs/msg/JointState'
ODOMETRY: Final[str] = 'nav_msgs/msg/Odometry'
TWIST_STAMPED: Final[str] = 'geometry_msgs/msg/TwistStamped'
FLOAT64_ARRAY: Final[str] = 'std_msgs/msg/Float64MultiArray'

_T = TYPESTORE.types
_Time = _T['builtin_interfaces/msg/Time']
_Header = _T['std_msgs/msg/Header']
_Quaternion = _T['geometry_msgs/msg/Quaternion']
_Vector3 = _T['geometry_msgs/msg/Vector3']
_Point = _T['geometry_msgs/msg/Point']
_Pose = _T['geometry_msgs/msg/Pose']
_PoseCov = _T['geometry_msgs/msg/PoseWithCovariance']
_Twist = _T['geometry_msgs/msg/Twist']
_TwistCov = _T['geometry_msgs/msg/TwistWithCovariance']
_TwistCovStamped = _T[TWIST_COV_STAMPED]
_Imu = _T[IMU]
_JointState = _T[JOINT_STATE]
_Odometry = _T[ODOMETRY]

BODY_FRAME: Final[str] = 'base_link'
DVL_FRAME: Final[str] = 'dvl_link'
WORLD_FRAME: Final[str] = 'map'
FIN_JOINTS: Final[tuple[str, str, str, str]] = ('fin_top', 'fin_bottom', 'fin_port', 'fin_starboard')
"""Joint names of the fins, in :data:`rudder_fd.fins.FINS` order."""
PROPELLER_JOINT: Final[str] = 'propeller'
FRAMES: Final[tuple[str, ...]] = ('auto', 'rep103', 'ned')
"""Choices of the ``frame`` parameter of the readers."""
UNKNOWN_VARIANCE: Final[float] = 1e6
"""Variance marking a field as not measured (its unit squared)."""

_NS_PER_S: Final[int] = 1_000_000_000
_TWO_PI: Final[float] = 2.0 * math.pi
_S = math.sqrt(0.5)
_Q_P: Final = (0.0, _S, _S, 0.0)
"""(w, x, y, z) of P = R_enu_ned: 180 deg about (1, 1, 0) / sqrt 2."""
_Q_F: Final = (0.0, 1.0, 0.0, 0.0)
"""(w, x, y, z) of F = R_frd_flu: 180 deg about x."""


class AdapterError(RudderFdError, ValueError):
    """A message cannot be turned into a sample (wrong array length, unknown joint, bad option)."""

    reason: str = 'malformed'
    """Drop reason of a message that raised this (see :data:`msg_adapters.validate.DROP_REASONS`)."""


class LengthError(AdapterError):
    """An array has the wrong number of values (JointState field vs names, Float64MultiArray)."""

    reason = 'length'


class UnknownJointError(AdapterError):
    """A JointState names a joint that is not one of the expected ones."""

    reason = 'unknown_joint'


class MissingJointError(AdapterError):
    """A JointState lacks an expected joint."""

    reason = 'missing_joint'


class NoOrientationError(AdapterError):
    """A quaternion is zero (or near zero): the message carries no orientation."""

    reason = 'no_orientation'


@dataclass(frozen=True, slots=True)
class Sigmas:
    """Standard deviations written into message covariances (diagonal, isotropic).

    Attributes
    ----------
    orientation : rad, AHRS attitude
    angular_velocity : rad/s, AHRS body rates
    linear_acceleration : m/s^2, AHRS specific force
    dvl_velocity : m/s, DVL velocity per axis
    """

    orientation: float = math.radians(0.5)
    angular_velocity: float = math.radians(0.1)
    linear_acceleration: float = 0.02
    dvl_velocity: float = 0.01


DEFAULT_SIGMAS: Final[Sigmas] = Sigmas()


def _readonly(values: np.ndarray) -> np.ndarray:
    values.flags.writeable = False
    return values


_EMPTY: Final[np.ndarray] = _readonly(np.empty(0, dtype=np.float64))
_ZEROS36: Final[np.ndarray] = _readonly(np.zeros(36))
_FIN_NAMES: Final[list[str]] = list(FIN_JOINTS)
_PROPELLER_NAMES: Final[list[str]] = [PROPELLER_JOINT]


@lru_cache(maxsize=64)
def _cov3(sigma: float) -> np.ndarray:
    """3x3 row-major diagonal covariance sigma^2 I (shared, read-only)."""
    return _readonly(np.diag([sigma * sigma] * 3).ravel())


@lru_cache(maxsize=64)
def _twist_cov(sigma_linear: float) -> np.ndarray:
    """6x6 row-major covariance: linear sigma^2, angular unknown (shared, read-only)."""
    return _readonly(np.diag([sigma_linear * sigma_linear] * 3 + [UNKNOWN_VARIANCE] * 3).ravel())


def stamp_ns(t: float, time_origin_ns: int = 0) -> int:
    """Stamp (ns since the epoch) of sample time ``t`` (s), rounded to the nanosecond."""
    return time_origin_ns + round(t * 1e9)


def _header(t: float, time_origin_ns: int, frame_id: str) -> Any:
    sec, nanosec = divmod(time_origin_ns + round(t * 1e9), _NS_PER_S)
    return _Header(_Time(sec, nanosec), frame_id)


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """Hamilton product a b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def _conj(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    return (q[0], -q[1], -q[2], -q[3])


def quat_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (ZYX Euler angles, rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def euler_from_quat(q: tuple[float, ...]) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) in rad of a (w, x, y, z) quaternion (any norm)."""
    w, x, y, z = q
    n = w * w + x * x + y * y + z * z
    if not n > 1e-12:          # also NaN: no orientation at all
        raise NoOrientationError(f'quaternion {tuple(q)} has no orientation (norm {math.sqrt(n) if n >= 0 else n})')
    roll = math.atan2(2.0 * (w * x + y * z), n - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x) / n)))
    yaw = math.atan2(2.0 * (w * z + x * y), n - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def ned_frd_to_enu_flu(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    """Quaternion of R_enu_flu = P R_ned_frd F from the one of R_ned_frd, (w, x, y, z)."""
    return _qmul(_qmul(_Q_P, q), _Q_F)


def enu_flu_to_ned_frd(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    """Inverse of :func:`ned_frd_to_enu_flu`."""
    return _qmul(_qmul(_conj(_Q_P), q), _conj(_Q_F))


def _orientation(roll: float, pitch: float, yaw: float) -> Any:
    w, x, y, z = ned_frd_to_enu_flu(quat_from_euler(roll, pitch, yaw))
    return _Quaternion(x, y, z, w)


# --- sample -> ROS message -------------------------------------------------------------

def ahrs_to_imu(sample: AhrsSample, time_origin_ns: int = 0, sigmas: Sigmas = DEFAULT_SIGMAS) -> Any:
    """``sensor_msgs/msg/Imu`` (REP-103 / REP-145, frame ``base_link``) of an AHRS sample."""
    s = sample
    return _Imu(
        _header(s.t, time_origin_ns, BODY_FRAME),
        _orientation(s.roll, s.pitch, s.yaw),
        _cov3(sigmas.orientation),
        _Vector3(s.p, -s.q, -s.r),
        _cov3(sigmas.angular_velocity),
        _Vector3(s.ax, -s.ay, -s.az),
        _cov3(sigmas.linear_acceleration),
    )


def dvl_to_twist(sample: DvlSample, time_origin_ns: int = 0, sigmas: Sigmas = DEFAULT_SIGMAS) -> Any:
    """``geometry_msgs/msg/TwistWithCovarianceStamped`` (FLU, frame ``dvl_link``) of a DVL sample."""
    s = sample
    return _TwistCovStamped(
        _header(s.t, time_origin_ns, DVL_FRAME),
        _TwistCov(_Twist(_Vector3(s.u, -s.v, -s.w), _Vector3(0.0, 0.0, 0.0)),
                  _twist_cov(sigmas.dvl_velocity)),
    )


def propeller_to_joint_state(sample: PropellerSample, time_origin_ns: int = 0) -> Any:
    """``sensor_msgs/msg/JointState`` of the propeller: velocity 2 pi n (rad/s)."""
    return _JointState(_header(sample.t, time_origin_ns, ''), _PROPELLER_NAMES, _EMPTY,
                       np.array([2.0 * math.pi * sample.n]), _EMPTY)


def _fin_names(fin_joints: tuple[str, ...]) -> list[str]:
    return _FIN_NAMES if fin_joints == FIN_JOINTS else list(fin_joints)


def fin_command_to_joint_state(sample: FinCommandSample, time_origin_ns: int = 0,
                               fin_joints: tuple[str, ...] = FIN_JOINTS) -> Any:
    """``sensor_msgs/msg/JointState`` of fin commands: position = commanded angles (rad)."""
    return _JointState(_header(sample.t, time_origin_ns, ''), _fin_names(fin_joints),
                       np.array(sample.angles, dtype=np.float64), _EMPTY, _EMPTY)


def fin_current_to_joint_state(sample: FinCurrentSample, time_origin_ns: int = 0,
                               fin_joints: tuple[str, ...] = FIN_JOINTS) -> Any:
    """``sensor_msgs/msg/JointState`` of servo currents: effort = current (A)."""
    return _JointState(_header(sample.t, time_origin_ns, ''), _fin_names(fin_joints),
                       _EMPTY, _EMPTY, np.array(sample.currents, dtype=np.float64))


def truth_to_odometry(sample: TruthSample, time_origin_ns: int = 0) -> Any:
    """``nav_msgs/msg/Odometry`` (``map`` ENU -> ``base_link`` FLU) of the simulator truth."""
    s = sample
    return _Odometry(
        _header(s.t, time_origin_ns, WORLD_FRAME),
        BODY_FRAME,
        _PoseCov(_Pose(_Point(s.y, s.x, -s.z), _orientation(s.roll, s.pitch, s.yaw)), _ZEROS36),
        _TwistCov(_Twist(_Vector3(s.u, -s.v, -s.w), _Vector3(s.p, -s.q, -s.r)), _ZEROS36),
    )


def truth_to_blade_state(sample: TruthSample, time_origin_ns: int = 0,
                         fin_joints: tuple[str, ...] = FIN_JOINTS) -> Any:
    """``sensor_msgs/msg/JointState`` of the actual blade angles: position (rad)."""
    return _JointState(_header(sample.t, time_origin_ns, ''), _fin_names(fin_joints),
                       np.array(sample.fin_angles, dtype=np.float64), _EMPTY, _EMPTY)


# --- ROS message -> sample -------------------------------------------------------------

def _t(header: Any, time_origin_ns: int, t: float | None = None) -> float:
    """Sample time (s): ``t`` if given, else the stamp minus ``time_origin_ns``."""
    if t is not None:
        return t
    return (header.stamp.sec * _NS_PER_S + header.stamp.nanosec - time_origin_ns) / 1e9


def _is_ned(frame: str, *frame_ids: str) -> bool:
    """Whether data in frames ``frame_ids`` are NED / FRD under the ``frame`` option."""
    if frame == 'auto':
        return any(f.endswith(('_ned', '_frd')) for f in frame_ids)
    if frame == 'ned':
        return True
    if frame == 'rep103':
        return False
    raise AdapterError(f'unknown frame option {frame!r}; choices are {", ".join(FRAMES)}')


def imu_to_ahrs(msg: Any, *, frame: str = 'auto', time_origin_ns: int = 0,
                t: float | None = None) -> AhrsSample:
    """AHRS sample of a ``sensor_msgs/msg/Imu`` (REP-103 unless NED / FRD, see module doc)."""
    ned = _is_ned(frame, msg.header.frame_id)
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    q = (o.w, o.x, o.y, o.z)
    roll, pitch, yaw = euler_from_quat(q if ned else enu_flu_to_ned_frd(q))
    sign = 1.0 if ned else -1.0
    return AhrsSample(_t(msg.header, time_origin_ns, t), roll, pitch, yaw,
                      w.x, sign * w.y, sign * w.z, a.x, sign * a.y, sign * a.z)


def twist_frame_id(msg: Any) -> str:
    """The frame a DVL message's twist is expressed in: ``child_frame_id`` of an Odometry
    (REP-105: its twist is in the child frame), ``header.frame_id`` of a (covariance) TwistStamped."""
    child = getattr(msg, 'child_frame_id', None)
    return msg.header.frame_id if child is None else child


def twist_to_dvl(msg: Any, *, frame: str = 'auto', time_origin_ns: int = 0,
                 t: float | None = None) -> DvlSample:
    """DVL sample of a TwistWithCovarianceStamped, TwistStamped or Odometry (twist.linear)."""
    ned = _is_ned(frame, twist_frame_id(msg))
    twist = msg.twist
    if hasattr(twist, 'twist'):
        twist = twist.twist
    v = twist.linear
    sign = 1.0 if ned else -1.0
    return DvlSample(_t(msg.header, time_origin_ns, t), v.x, sign * v.y, sign * v.z)


def _joint_values(msg: Any, field: str, joints: tuple[str, ...], *, exclusive: bool) -> tuple[float, ...]:
    """Values of ``msg.<field>`` for ``joints``, matched by ``msg.name``.

    Raises AdapterError if the field's length differs from the names', a joint is missing, or
    (``exclusive``) the message names a joint not in ``joints``.
    """
    names = list(msg.name)
    values = getattr(msg, field)
    if len(values) != len(names):
        raise LengthError(
            f'JointState {field} has {len(values)} values for {len(names)} names {names}')
    index = {name: i for i, name in enumerate(names)}
    if exclusive:
        unknown = [name for name in names if name not in joints]
        if unknown:
            raise UnknownJointError(f'unknown joint name(s) {unknown}; expected {list(joints)}')
    missing = [joint for joint in joints if joint not in index]
    if missing:
        raise MissingJointError(f'JointState lacks joint(s) {missing}; it names {names}')
    return tuple(float(values[index[joint]]) for joint in joints)


def _four(values: tuple[float, ...]) -> tuple[float, float, float, float]:
    if len(values) != 4:
        raise AdapterError(f'need 4 fin joint names, got {len(values)}')
    return values[0], values[1], values[2], values[3]


def joint_state_to_propeller(msg: Any, *, joint: str = PROPELLER_JOINT,
                             time_origin_ns: int = 0, t: float | None = None) -> PropellerSample:
    """Propeller sample (n in rev/s) of a JointState whose ``joint`` velocity is in rad/s."""
    (omega,) = _joint_values(msg, 'velocity', (joint,), exclusive=False)
    return PropellerSample(_t(msg.header, time_origin_ns, t), omega / _TWO_PI)


def joint_state_to_fin_command(msg: Any, *, fin_joints: tuple[str, ...] = FIN_JOINTS,
                               time_origin_ns: int = 0, t: float | None = None) -> FinCommandSample:
    """Fin command sample of a JointState: position (rad) per fin joint, in FINS order."""
    angles = _four(_joint_values(msg, 'position', tuple(fin_joints), exclusive=True))
    return FinCommandSample(_t(msg.header, time_origin_ns, t), angles)


def joint_state_to_fin_current(msg: Any, *, fin_joints: tuple[str, ...] = FIN_JOINTS,
                               time_origin_ns: int = 0, t: float | None = None) -> FinCurrentSample:
    """Fin current sample of a JointState: effort = servo current (A) per fin, FINS order."""
    currents = _four(_joint_values(msg, 'effort', tuple(fin_joints), exclusive=True))
    return FinCurrentSample(_t(msg.header, time_origin_ns, t), currents)


@lru_cache(maxsize=32)
def fin_permutation(fin_order: tuple[str, ...]) -> tuple[int, int, int, int]:
    """Index into an array ordered by ``fin_order`` of each fin of FINS.

    ``fin_order[i]`` names the fin of array element i; the result ``perm`` gives the
    FINS-ordered values as ``data[perm[0]], ..., data[perm[3]]``. Raises AdapterError unless
    ``fin_order`` is a permutation of FINS.
    """
    if len(fin_order) != len(FINS) or set(fin_order) != set(FINS):
        raise AdapterError(f'fin_order {tuple(fin_order)} is not an order of the fins {", ".join(FINS)}')
    a, b, c, d = (fin_order.index(fin) for fin in FINS)
    return a, b, c, d


def _array_fins(msg: Any, fin_order: tuple[str, ...], what: str) -> tuple[float, float, float, float]:
    data = msg.data
    if len(data) != 4:
        raise LengthError(f'Float64MultiArray data has {len(data)} values; need 4 {what} '
                          f'in order {list(fin_order)}')
    a, b, c, d = fin_permutation(tuple(fin_order))
    return float(data[a]), float(data[b]), float(data[c]), float(data[d])


def array_to_propeller(msg: Any, t: float) -> PropellerSample:
    """Propeller sample (n, rev/s) of a ``std_msgs/msg/Float64MultiArray`` ``[omega (rad/s)]``.

    Parameters
    ----------
    msg : Float64MultiArray with exactly 1 value, the shaft speed (rad/s); layout ignored
    t : sample time (s); the message has no stamp
    """
    data = msg.data
    if len(data) != 1:
        raise LengthError(f'Float64MultiArray data has {len(data)} values; need 1 (shaft speed, rad/s)')
    return PropellerSample(t, float(data[0]) / _TWO_PI)


def array_to_fin_command(msg: Any, t: float, fin_order: tuple[str, ...] = FINS) -> FinCommandSample:
    """Fin command sample of a Float64MultiArray of 4 commanded angles (rad).

    Parameters
    ----------
    msg : Float64MultiArray, data (4,) in rad, element i is fin ``fin_order[i]``; layout ignored
    t : sample time (s); the message has no stamp
    fin_order : fin names of the array elements, a permutation of FINS
    """
    return FinCommandSample(t, _array_fins(msg, fin_order, 'fin angles (rad)'))


def array_to_fin_current(msg: Any, t: float, fin_order: tuple[str, ...] = FINS) -> FinCurrentSample:
    """Fin current sample of a Float64MultiArray of 4 servo currents (A), as :func:`array_to_fin_command`."""
    return FinCurrentSample(t, _array_fins(msg, fin_order, 'servo currents (A)'))


def joint_state_to_fin_angles(msg: Any, *,
                              fin_joints: tuple[str, ...] = FIN_JOINTS) -> tuple[float, float, float, float]:
    """Blade angles (rad, FINS order) of the truth JointState: position per fin joint."""
    return _four(_joint_values(msg, 'position', tuple(fin_joints), exclusive=True))


def odometry_to_truth(odom: Any, blades: Any | None = None, *, fin_joints: tuple[str, ...] = FIN_JOINTS,
                      frame: str = 'auto', time_origin_ns: int = 0) -> TruthSample:
    """Truth sample of an Odometry (pose in world, twist in child frame) and blade angles.

    Parameters
    ----------
    odom : nav_msgs/msg/Odometry; t is taken from its stamp
    blades : JointState of the blade angles (position, rad), or None -> fin_angles are NaN
    fin_joints : joint names of the fins in FINS order
    frame : 'auto' | 'rep103' | 'ned', see the module docstring
    time_origin_ns : ns since the epoch subtracted from the stamp
    """
    ned = _is_ned(frame, odom.header.frame_id, odom.child_frame_id)
    pose, twist = odom.pose.pose, odom.twist.twist
    p, o, v, w = pose.position, pose.orientation, twist.linear, twist.angular
    q = (o.w, o.x, o.y, o.z)
    if ned:
        x, y, z = p.x, p.y, p.z
        roll, pitch, yaw = euler_from_quat(q)
        sign = 1.0
    else:
        x, y, z = p.y, p.x, -p.z
        roll, pitch, yaw = euler_from_quat(enu_flu_to_ned_frd(q))
        sign = -1.0
    fins = (math.nan,) * 4 if blades is None else joint_state_to_fin_angles(blades, fin_joints=fin_joints)
    return TruthSample(_t(odom.header, time_origin_ns), x, y, z, roll, pitch, yaw,
                       v.x, sign * v.y, sign * v.z, w.x, sign * w.y, sign * w.z, _four(fins))
