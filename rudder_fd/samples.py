"""Plain typed samples: what every stage after the message adapters sees.

SI units, SNAME body frame (x forward, y starboard, z down), NED world frame,
angles in radians, fin 4-vectors in :data:`rudder_fd.fins.FINS` order
(top, bottom, port, starboard), time ``t`` in seconds (a ROS stamp as float).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class AhrsSample:
    """Attitude, body rates and specific force from the AHRS.

    roll, pitch, yaw : rad, Euler angles ZYX of the body FRD frame in NED
    p, q, r : rad/s, body angular rates (FRD)
    ax, ay, az : m/s^2, specific force in the body frame (FRD); at rest, level: (0, 0, -g)
    """

    t: float
    roll: float
    pitch: float
    yaw: float
    p: float
    q: float
    r: float
    ax: float
    ay: float
    az: float


@dataclass(frozen=True, slots=True)
class DvlSample:
    """Body velocity over ground from the DVL (m/s, FRD)."""

    t: float
    u: float
    v: float
    w: float


@dataclass(frozen=True, slots=True)
class PropellerSample:
    """Propeller shaft speed n (rev/s, + drives the vehicle forward)."""

    t: float
    n: float


@dataclass(frozen=True, slots=True)
class FinCommandSample:
    """Commanded fin angles (rad) in FINS order, signs as in :mod:`rudder_fd.fins`."""

    t: float
    angles: tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class FinCurrentSample:
    """Measured fin servo currents (A) in FINS order."""

    t: float
    currents: tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class TruthSample:
    """Simulator ground truth (not a sensor): pose in NED, body velocity, blade angles.

    x, y, z : m, NED position (z = depth)
    roll, pitch, yaw : rad
    u, v, w : m/s, body velocity over ground; p, q, r : rad/s
    fin_angles : rad, actual blade angles in FINS order (servo angle plus any fault offset)
    """

    t: float
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float
    fin_angles: tuple[float, float, float, float]


Sample = AhrsSample | DvlSample | PropellerSample | FinCommandSample | FinCurrentSample | TruthSample
