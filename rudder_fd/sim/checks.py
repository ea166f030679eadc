"""Characteristics of a vehicle model that a user (and the tests) check against physics.

* :func:`fault_moment_table`: the additive roll / pitch / yaw moment of a fin offset in
  straight, level cruise -- our version of the paper's Table 4, derived from the plant;
* :func:`turning_circle`: steady turning diameter with both vertical fins held at an angle;
* :func:`straight_run`: the speed a straight run settles at.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rudder_fd.fins import FINS, Direction, direction_of
from rudder_fd.sim import dynamics as dyn
from rudder_fd.sim.autopilot import Autopilot, Measurement, Reference, cruise_shaft_speed
from rudder_fd.sim.vehicle import Vehicle

CRUISE_SPEED_MPS = {'sailfish210': 2.0, 'remus100': 1.5}


def cruise_speed(vehicle: Vehicle) -> float:
    """The vehicle's usual survey speed (m/s): 2.0 for Sailfish-210, 1.5 for REMUS 100."""
    return CRUISE_SPEED_MPS.get(vehicle.name, 1.5)


@dataclass(frozen=True)
class FaultMoment:
    """Additive moment of one fin offset (N m, SNAME body axes: K roll, M pitch, N yaw)."""

    fin: str
    direction: Direction
    offset_deg: float
    K: float
    M: float
    N: float

    def signs(self, rel_tol: float = 0.05) -> tuple[str, str, str]:
        """'+', '-' or '~0' for each of K, M, N; '~0' below ``rel_tol`` of the largest."""
        big = max(abs(self.K), abs(self.M), abs(self.N))
        return tuple('~0' if abs(v) < rel_tol * big else ('+' if v > 0 else '-')
                     for v in (self.K, self.M, self.N))


def _calm():
    e = np.zeros(0)
    return np.zeros(3), e, e, e, e, e


def fault_moment_table(vehicle: Vehicle, speed_mps: float | None = None,
                       offset_deg: float = 15.0) -> list[FaultMoment]:
    """Moment added by a +-``offset_deg`` offset on each fin in straight, level cruise.

    Evaluated on the plant itself: ``Delta tau = (M_RB + M_A) (nu_dot(offset) - nu_dot(0))``
    at ``u = speed``, all other velocities zero, fins at zero, propeller at cruise.
    """
    plant = dyn.Plant(vehicle)
    u = cruise_speed(vehicle) if speed_mps is None else speed_mps
    x = np.zeros(dyn.N_STATE)
    x[2] = 20.0
    x[6] = u
    x[dyn.IX_N] = cruise_shaft_speed(vehicle, u)
    cur, wa, wo, wk, wd, wp = _calm()
    zeros, ones = np.zeros(4), np.ones(4)
    mass = plant.m_rb + plant.m_a

    def nudot(offset: np.ndarray) -> np.ndarray:
        dx, hinge = np.zeros(dyn.N_STATE), np.zeros(4)
        dyn.derivative(x, 0.0, zeros, x[dyn.IX_N], plant.m_inv, plant.m_rb, plant.m_a, plant.params,
                       plant.fin_r, plant.fin_t, offset, ones, ones, zeros, cur, wa, wo, wk, wd, wp,
                       dx, hinge)
        return dx[6:12]

    base = nudot(zeros)
    rows = []
    for i, fin in enumerate(FINS):
        for sign in (1.0, -1.0):
            off = np.zeros(4)
            off[i] = math.radians(sign * offset_deg)
            tau = mass @ (nudot(off) - base)
            rows.append(FaultMoment(fin, direction_of(fin, sign), sign * offset_deg,
                                    float(tau[3]), float(tau[4]), float(tau[5])))
    return rows


def format_fault_moment_table(rows: list[FaultMoment]) -> str:
    """The table as text: fin, offset, K / M / N in N m with their signs."""
    lines = [f'{"fin":<10} {"offset (deg)":<15}{"fK (roll)":>14} {"fM (pitch)":>14} {"fN (yaw)":>14}']
    for r in rows:
        s = r.signs()
        lines.append(f'{r.fin:<10} {r.offset_deg:+4.0f} {r.direction.value:<10}'
                     f'{r.K:+9.2f} {s[0]:>4} {r.M:+9.2f} {s[1]:>4} {r.N:+9.2f} {s[2]:>4}')
    return '\n'.join(lines)


@dataclass(frozen=True)
class TurningCircle:
    """Steady turn with the vertical fins held: diameter (m), yaw rate (deg/s), speed (m/s), roll (deg)."""

    rudder_deg: float
    diameter_m: float
    yaw_rate_deg_s: float
    speed_mps: float
    roll_deg: float


def _closed_loop(vehicle: Vehicle, speed: float, duration_s: float,
                 yaw_command: float | None) -> np.ndarray:
    """Noise-free closed-loop run at 20 m depth (true state fed back); rows every 0.1 s."""
    plant = dyn.Plant(vehicle)
    ap = Autopilot(vehicle)
    x = np.zeros(dyn.N_STATE)
    x[2] = 20.0
    x[6] = speed
    x[dyn.IX_N] = cruise_shaft_speed(vehicle, speed)
    cur, wa, wo, wk, wd, wp = _calm()
    zeros, ones, spike = np.zeros(4), np.ones(4), np.zeros(4)
    n_sub = 10
    out = np.empty((n_sub, dyn.N_COLS))
    ref = Reference(20.0, 0.0, speed)
    rows = []
    for k in range(round(duration_s * 10)):
        m = Measurement(x[3], x[4], x[5], x[9], x[10], x[11], x[2], x[6])
        cmd, n_cmd = ap.step(m, ref, 0.1, yaw_command=yaw_command)
        dyn.advance(x, spike, k * 0.1, 0.01, n_sub, cmd, n_cmd, plant.m_inv, plant.m_rb, plant.m_a,
                    plant.params, plant.fin_r, plant.fin_t, zeros, ones, ones, zeros, cur,
                    wa, wo, wk, wd, wp, out)
        rows.append(out[-1].copy())
    return np.array(rows)


def turning_circle(vehicle: Vehicle, rudder_deg: float = 15.0, speed_mps: float | None = None,
                   duration_s: float = 240.0) -> TurningCircle:
    """Hold both vertical fins at ``rudder_deg`` (depth and speed loops closed) and fit the circle.

    The circle is a least-squares (Kasa) fit to the track of the last half of the run.
    """
    speed = cruise_speed(vehicle) if speed_mps is None else speed_mps
    rows = _closed_loop(vehicle, speed, duration_s, math.radians(rudder_deg))
    tail = rows[len(rows) // 2:]
    north, east = tail[:, dyn.C_X], tail[:, dyn.C_X + 1]
    a = np.column_stack([north, east, np.ones_like(north)])
    sol = np.linalg.lstsq(a, north ** 2 + east ** 2, rcond=None)[0]
    radius = math.sqrt(sol[2] + (sol[0] / 2) ** 2 + (sol[1] / 2) ** 2)
    return TurningCircle(rudder_deg, 2.0 * radius,
                         math.degrees(float(np.mean(tail[:, dyn.C_X + 11]))),
                         float(np.mean(np.hypot(tail[:, dyn.C_X + 6], tail[:, dyn.C_X + 7]))),
                         math.degrees(float(np.mean(tail[:, dyn.C_X + 3]))))


def straight_run(vehicle: Vehicle, speed_mps: float | None = None, duration_s: float = 120.0) -> np.ndarray:
    """Forward speed u (m/s) every 0.1 s of a straight closed-loop run at constant heading."""
    speed = cruise_speed(vehicle) if speed_mps is None else speed_mps
    return _closed_loop(vehicle, speed, duration_s, None)[:, dyn.C_X + 6]
