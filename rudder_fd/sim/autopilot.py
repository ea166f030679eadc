"""Closed-loop autopilot: depth -> pitch -> pitch moment, heading -> yaw moment, speed -> shaft speed.

As on a real AUV control stack it sees only measured values (the AHRS, a depth sensor and
the DVL) and turns commanded depth, heading and speed into four fin commands and a
propeller speed. Desired roll / pitch / yaw moments are expressed as "virtual deflections"
(rad) and allocated to the four fins with the pseudo-inverse of the fin-effect matrix
derived from the fin geometry, so the same code serves cross and X layouts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rudder_fd.sim.vehicle import Vehicle


@dataclass(frozen=True, slots=True)
class Reference:
    """What guidance asks for: depth (m, down), heading (rad from north), speed (m/s)."""

    depth_m: float
    heading_rad: float
    speed_mps: float


@dataclass(frozen=True, slots=True)
class Measurement:
    """What the autopilot sees: attitude (rad), rates (rad/s), depth (m), forward speed (m/s)."""

    roll: float
    pitch: float
    yaw: float
    p: float
    q: float
    r: float
    depth: float
    u: float


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def fin_effect_matrix(vehicle: Vehicle) -> np.ndarray:
    """Roll, pitch, yaw moment direction of a + deflection of each fin, rows normalized (3, 4).

    Row j, column i: component j of ``r_i x (-t_i)`` (the moment of fin i's lift for a +
    deflection), each row divided by the sum of its absolute values, so a unit virtual
    deflection moves each contributing fin by one radian.
    """
    r, t = vehicle.fins.geometry()
    b = np.cross(r, -t).T
    b[np.abs(b) < 1e-12] = 0.0
    return b / np.abs(b).sum(axis=1, keepdims=True)


def cruise_shaft_speed(vehicle: Vehicle, speed_mps: float) -> float:
    """Shaft speed n (rev/s) whose thrust balances the hull drag at ``speed_mps`` (feed-forward)."""
    h, d, pr = vehicle.hull, vehicle.damping, vehicle.propeller
    drag = -(d.X_uu * speed_mps * abs(speed_mps) + d.X_u * speed_mps)
    a = h.rho_kgm3 * pr.diameter_m ** 4 * pr.kt0
    b = h.rho_kgm3 * pr.diameter_m ** 3 * pr.kt_j * (1.0 - pr.wake_fraction) * speed_mps
    return (b + math.sqrt(b * b + 4.0 * a * max(drag, 0.0))) / (2.0 * a)


class Autopilot:
    """PID loops with anti-windup; ``step`` is called at the rudder-command rate."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.gains = vehicle.autopilot
        self.allocation = np.linalg.pinv(fin_effect_matrix(vehicle))
        self.fin_max = math.radians(vehicle.fins.max_deg)
        self.pitch_max = math.radians(self.gains.pitch_max_deg)
        self.n_max = vehicle.propeller.n_max_rps
        self.reset()

    def reset(self) -> None:
        """Clear the integrators."""
        self._i_depth = 0.0
        self._i_heading = 0.0
        self._i_speed = 0.0

    def step(self, m: Measurement, sp: Reference, dt: float,
             yaw_command: float | None = None) -> tuple[np.ndarray, float]:
        """One control step; ``yaw_command`` (rad of virtual deflection) opens the heading loop.

        Returns
        -------
        fins : (4,) array, fin commands (rad, FINS order), saturated at the fin limit
        n : propeller shaft speed command (rev/s)
        """
        g = self.gains
        e_z = m.depth - sp.depth_m                    # > 0: too deep -> nose up
        if g.depth_ki_rad_per_ms > 0:
            lim = 0.5 * self.pitch_max / g.depth_ki_rad_per_ms
            self._i_depth = min(max(self._i_depth + e_z * dt, -lim), lim)
        theta_d = g.depth_kp_rad_per_m * e_z + g.depth_ki_rad_per_ms * self._i_depth
        theta_d = min(max(theta_d, -self.pitch_max), self.pitch_max)
        c_m = g.pitch_kp * (theta_d - m.pitch) - g.pitch_kd_s * m.q

        e_psi = wrap_angle(sp.heading_rad - m.yaw)
        if g.heading_ki_per_s > 0:
            lim = 0.1 / g.heading_ki_per_s
            self._i_heading = min(max(self._i_heading + e_psi * dt, -lim), lim)
        c_n = g.heading_kp * e_psi + g.heading_ki_per_s * self._i_heading - g.heading_kd_s * m.r
        if yaw_command is not None:
            c_n = yaw_command
        c_k = -g.roll_kp * m.roll - g.roll_kd_s * m.p if g.controls_roll else 0.0

        fins = self.allocation @ np.array([c_k, c_m, c_n])
        np.clip(fins, -self.fin_max, self.fin_max, out=fins)

        e_u = sp.speed_mps - m.u
        if g.speed_ki_rps_per_m > 0:
            lim = 0.2 * self.n_max / g.speed_ki_rps_per_m
            self._i_speed = min(max(self._i_speed + e_u * dt, -lim), lim)
        n = (cruise_shaft_speed(self.vehicle, sp.speed_mps) + g.speed_kp_rps_per_mps * e_u
             + g.speed_ki_rps_per_m * self._i_speed)
        return fins, min(max(n, -self.n_max), self.n_max)
