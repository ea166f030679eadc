"""6-DOF AUV plant with four independent fins, servos, propeller and servo currents.

Equations (Fossen 2011; the paper's Eq. 2-4), origin at the centre of buoyancy, SNAME axes::

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta)
        = tau_fins + tau_prop + tau_FK

* ``nu_r = nu - nu_c`` is the velocity relative to the water (ocean current plus wave orbital
  velocity at the vehicle), ``nu_c_dot = R^T a_c - omega x nu_c``; ``tau_FK`` is the
  Froude-Krylov force of the accelerating water on the displaced volume.
* ``C(nu)`` from the Lagrangian form of Fossen (6.43) for both M_RB and M_A, which gives the
  Munk moment; quadratic and linear damping and body lift as in Prestero (2001).
* Each fin makes lift ``1/2 rho S U^2 C_L(alpha)`` along ``-t`` (see :mod:`rudder_fd.fins`),
  with ``alpha = delta + atan2(v_t, u_f)`` from the local flow at its centre of pressure, so a
  single fin gives a roll moment as well as a pitch or yaw moment.
* Servos: first-order lag with a slew-rate limit and the angle limit of Eq. 8.
* Propeller: ``T = rho D^4 K_T n|n|``, ``Q = rho D^5 K_Q n|n|`` (Eq. 6), ``K = K0 - K_J J``;
  the shaft torque reacts on the hull as roll moment ``-Q``.

The integrator is classical RK4 at a fixed step, compiled with numba. State vector ``x`` (17):
``x, y, z`` (NED, m), ``phi, theta, psi`` (rad), ``u, v, w, p, q, r`` (body), four servo
angles (rad, FINS order), propeller speed ``n`` (rev/s).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from rudder_fd.sim.vehicle import G, Vehicle

N_STATE = 17
IX_SERVO = 12
IX_N = 16

# Indices into the scalar parameter vector (see :func:`pack_parameters`).
P_W, P_B, P_XG, P_YG, P_ZG, P_DIAM, P_MDISP = 0, 1, 2, 3, 4, 5, 6
(P_XUU, P_YVV, P_ZWW, P_KPP, P_MQQ, P_NRR, P_YRR, P_ZQQ, P_MWW, P_NVV,
 P_YUV, P_ZUW, P_MUW, P_NUV, P_XU, P_YV, P_ZW, P_KP, P_MQ, P_NR) = range(7, 27)
P_FINQ, P_CLA, P_ASAT, P_CD0, P_CDK, P_HARM, P_DMAX, P_TSERVO, P_RATE = range(27, 36)
P_RHO, P_DP, P_KT0, P_KTJ, P_KQ0, P_KQJ, P_WAKE, P_TPROP, P_NMAX = range(36, 45)
P_IIDLE, P_ILOAD, P_ISPEED, P_ISTART, P_TSTART, P_ISTALL, P_ESTALL, P_DEADBAND = range(45, 53)
N_PARAMS = 53

# Columns of the per-step output rows written by :func:`advance`.
C_T = 0
C_X = 1                 # 17 state columns
C_NUDOT = C_X + N_STATE  # 6 body accelerations
C_CURRENT = C_NUDOT + 6  # 4 servo currents (A), noise-free
C_HINGE = C_CURRENT + 4  # 4 hinge moments (N m)
C_BLADE = C_HINGE + 4    # 4 blade angles (rad): servo angle + fault offset
C_TARGET = C_BLADE + 4   # 4 saturated fin commands (rad)
N_COLS = C_TARGET + 4


def pack_parameters(vehicle: Vehicle) -> np.ndarray:
    """Flatten the vehicle's scalar parameters into the kernel's parameter vector."""
    h, d, f, pr, sc = vehicle.hull, vehicle.damping, vehicle.fins, vehicle.propeller, vehicle.servo
    p = np.zeros(N_PARAMS)
    p[P_W], p[P_B] = h.weight_n, h.buoyancy_n
    p[P_XG], p[P_YG], p[P_ZG] = h.cg_m
    p[P_DIAM] = h.diameter_m
    p[P_MDISP] = h.buoyancy_n / G
    for idx, name in zip(range(P_XUU, P_NR + 1),
                         ('X_uu', 'Y_vv', 'Z_ww', 'K_pp', 'M_qq', 'N_rr', 'Y_rr', 'Z_qq', 'M_ww', 'N_vv',
                          'Y_uv', 'Z_uw', 'M_uw', 'N_uv', 'X_u', 'Y_v', 'Z_w', 'K_p', 'M_q', 'N_r')):
        p[idx] = getattr(d, name)
    p[P_FINQ] = 0.5 * h.rho_kgm3 * f.area_m2
    p[P_CLA] = f.lift_slope_per_rad
    p[P_ASAT] = math.radians(f.stall_deg)
    p[P_CD0], p[P_CDK], p[P_HARM] = f.drag_cd0, f.drag_k, f.hinge_arm_m
    p[P_DMAX] = math.radians(f.max_deg)
    p[P_TSERVO] = f.servo_time_constant_s
    p[P_RATE] = math.radians(f.servo_rate_deg_s)
    p[P_RHO] = h.rho_kgm3
    p[P_DP], p[P_KT0], p[P_KTJ], p[P_KQ0], p[P_KQJ] = pr.diameter_m, pr.kt0, pr.kt_j, pr.kq0, pr.kq_j
    p[P_WAKE], p[P_TPROP], p[P_NMAX] = pr.wake_fraction, pr.time_constant_s, pr.n_max_rps
    p[P_IIDLE], p[P_ILOAD], p[P_ISPEED] = sc.idle_a, sc.load_a_per_nm, sc.speed_a_per_rad_s
    p[P_ISTART], p[P_TSTART], p[P_ISTALL] = sc.start_a, sc.start_time_constant_s, sc.stall_current_a
    p[P_ESTALL], p[P_DEADBAND] = math.radians(sc.stall_error_deg), math.radians(sc.deadband_deg)
    return p


class Plant:
    """The vehicle's constant arrays, ready for the compiled kernel."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self.m_rb, self.m_a = vehicle.mass_matrices()
        self.m_inv = np.linalg.inv(self.m_rb + self.m_a)
        self.params = pack_parameters(vehicle)
        self.fin_r, self.fin_t = vehicle.fins.geometry()


@njit(cache=True)
def fluid_velocity(px, py, pz, t, current, wa, wo, wk, wd, wp):
    """Water velocity and acceleration (NED, m/s and m/s^2) at a point: current + Airy waves.

    Deep-water linear waves, each with amplitude ``wa`` (m), angular frequency ``wo``
    (rad/s), wavenumber ``wk`` (rad/m), direction of travel ``wd`` (rad from north) and
    phase ``wp``; orbital velocities decay as exp(-k depth).
    """
    vx, vy, vz = current[0], current[1], current[2]
    ax = ay = az = 0.0
    depth = pz if pz > 0.0 else 0.0
    for i in range(wa.shape[0]):
        e = wa[i] * wo[i] * math.exp(-wk[i] * depth)
        cd = math.cos(wd[i])
        sd = math.sin(wd[i])
        th = wk[i] * (px * cd + py * sd) - wo[i] * t + wp[i]
        c = math.cos(th)
        s = math.sin(th)
        vx += e * c * cd
        vy += e * c * sd
        vz -= e * s                    # upward orbital velocity e*sin(th); NED z is down
        ax += e * wo[i] * s * cd
        ay += e * wo[i] * s * sd
        az += e * wo[i] * c
    return vx, vy, vz, ax, ay, az


@njit(cache=True)
def _coriolis_add(m, nu, sign, tau):
    """tau += sign * C(nu) nu with C from the Lagrangian form of Fossen (6.43)."""
    a = np.zeros(3)
    b = np.zeros(3)
    for i in range(3):
        for j in range(6):
            a[i] += m[i, j] * nu[j]
            b[i] += m[3 + i, j] * nu[j]
    # C nu = [nu2 x a ; nu1 x a + nu2 x b]
    tau[0] += sign * (nu[4] * a[2] - nu[5] * a[1])
    tau[1] += sign * (nu[5] * a[0] - nu[3] * a[2])
    tau[2] += sign * (nu[3] * a[1] - nu[4] * a[0])
    tau[3] += sign * (nu[1] * a[2] - nu[2] * a[1] + nu[4] * b[2] - nu[5] * b[1])
    tau[4] += sign * (nu[2] * a[0] - nu[0] * a[2] + nu[5] * b[0] - nu[3] * b[2])
    tau[5] += sign * (nu[0] * a[1] - nu[1] * a[0] + nu[3] * b[1] - nu[4] * b[0])


@njit(cache=True)
def derivative(x, t, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
               f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, dx, hinge):
    """State derivative ``dx`` (17,) and the four hinge moments ``hinge`` (N m), in place."""
    phi, theta, psi = x[3], x[4], x[5]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    r00, r01, r02 = cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st
    r10, r11, r12 = sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf
    r20, r21, r22 = -st, ct * sf, ct * cf
    nu = x[6:12]
    u, v, w, pr, qr, rr = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]

    cx, cy, cz, cax, cay, caz = fluid_velocity(x[0], x[1], x[2], t, current, wa, wo, wk, wd, wp)
    vcb0 = r00 * cx + r10 * cy + r20 * cz       # R^T v_c
    vcb1 = r01 * cx + r11 * cy + r21 * cz
    vcb2 = r02 * cx + r12 * cy + r22 * cz
    acb0 = r00 * cax + r10 * cay + r20 * caz
    acb1 = r01 * cax + r11 * cay + r21 * caz
    acb2 = r02 * cax + r12 * cay + r22 * caz
    nur = np.empty(6)
    nur[0], nur[1], nur[2] = u - vcb0, v - vcb1, w - vcb2
    nur[3], nur[4], nur[5] = pr, qr, rr
    ur, vr, wr = nur[0], nur[1], nur[2]

    tau = np.zeros(6)
    _coriolis_add(m_rb, nu, -1.0, tau)
    _coriolis_add(m_a, nur, -1.0, tau)
    # added-mass and Froude-Krylov forcing of the accelerating water
    ncd0 = acb0 - (qr * vcb2 - rr * vcb1)
    ncd1 = acb1 - (rr * vcb0 - pr * vcb2)
    ncd2 = acb2 - (pr * vcb1 - qr * vcb0)
    for i in range(6):
        tau[i] += m_a[i, 0] * ncd0 + m_a[i, 1] * ncd1 + m_a[i, 2] * ncd2
    tau[0] += p[P_MDISP] * acb0
    tau[1] += p[P_MDISP] * acb1
    tau[2] += p[P_MDISP] * acb2

    # damping and body lift (Prestero 2001)
    tau[0] += p[P_XUU] * ur * abs(ur) + p[P_XU] * ur
    tau[1] += p[P_YVV] * vr * abs(vr) + p[P_YRR] * rr * abs(rr) + p[P_YUV] * ur * vr + p[P_YV] * vr
    tau[2] += p[P_ZWW] * wr * abs(wr) + p[P_ZQQ] * qr * abs(qr) + p[P_ZUW] * ur * wr + p[P_ZW] * wr
    tau[3] += p[P_KPP] * pr * abs(pr) + p[P_KP] * pr
    tau[4] += p[P_MWW] * wr * abs(wr) + p[P_MQQ] * qr * abs(qr) + p[P_MUW] * ur * wr + p[P_MQ] * qr
    tau[5] += p[P_NVV] * vr * abs(vr) + p[P_NRR] * rr * abs(rr) + p[P_NUV] * ur * vr + p[P_NR] * rr

    # hydrostatics g(eta), Fossen (4.6), CB at the origin; buoyancy fades out above the surface
    sub = 0.5 + x[2] / p[P_DIAM]
    sub = 0.0 if sub < 0.0 else (1.0 if sub > 1.0 else sub)
    wgt = p[P_W]
    bw = wgt - p[P_B] * sub
    xg, yg, zg = p[P_XG], p[P_YG], p[P_ZG]
    tau[0] -= bw * st
    tau[1] += bw * ct * sf
    tau[2] += bw * ct * cf
    tau[3] -= -yg * wgt * ct * cf + zg * wgt * ct * sf
    tau[4] -= zg * wgt * st + xg * wgt * ct * cf
    tau[5] -= -xg * wgt * ct * sf - yg * wgt * st

    # fins
    for i in range(4):
        rx, ry, rz = fin_r[i, 0], fin_r[i, 1], fin_r[i, 2]
        tx, ty, tz = fin_t[i, 0], fin_t[i, 1], fin_t[i, 2]
        vfx = ur + qr * rz - rr * ry
        vfy = vr + rr * rx - pr * rz
        vfz = wr + pr * ry - qr * rx
        vt = vfx * tx + vfy * ty + vfz * tz
        u2 = vfx * vfx + vt * vt
        alpha = x[12 + i] + f_offset[i] + math.atan2(vt, abs(vfx) + 1e-9)
        cl = p[P_CLA] * p[P_ASAT] * math.tanh(alpha / p[P_ASAT])
        lift = f_lift[i] * p[P_FINQ] * u2 * cl
        drag = f_drag[i] * p[P_FINQ] * u2 * (p[P_CD0] + p[P_CDK] * cl * cl)
        fx = -drag if vfx >= 0.0 else drag
        fy = -lift * ty
        fz = -lift * tz
        fx -= lift * tx
        tau[0] += fx
        tau[1] += fy
        tau[2] += fz
        tau[3] += ry * fz - rz * fy
        tau[4] += rz * fx - rx * fz
        tau[5] += rx * fy - ry * fx
        hinge[i] = lift * p[P_HARM]

    # propeller, Eq. 6 with K = K0 - K_J J, J = u_a / (|n| D)
    n = x[IX_N]
    ua = (1.0 - p[P_WAKE]) * ur
    dp = p[P_DP]
    rho = p[P_RHO]
    thrust = rho * dp ** 4 * p[P_KT0] * n * abs(n) - rho * dp ** 3 * p[P_KTJ] * ua * n
    torque = rho * dp ** 5 * p[P_KQ0] * n * abs(n) - rho * dp ** 4 * p[P_KQJ] * ua * n
    tau[0] += thrust
    tau[3] -= torque

    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += m_inv[i, j] * tau[j]
        dx[6 + i] = acc
    dx[0] = r00 * u + r01 * v + r02 * w
    dx[1] = r10 * u + r11 * v + r12 * w
    dx[2] = r20 * u + r21 * v + r22 * w
    dx[3] = pr + (qr * sf + rr * cf) * st / ct
    dx[4] = qr * cf - rr * sf
    dx[5] = (qr * sf + rr * cf) / ct

    dmax = p[P_DMAX]
    for i in range(4):
        target = min(max(cmd[i], -dmax), dmax)
        if f_jam[i] > 0.0:
            dx[12 + i] = 0.0
        else:
            rate = (target - x[12 + i]) / p[P_TSERVO]
            dx[12 + i] = min(max(rate, -p[P_RATE]), p[P_RATE])
    nc = min(max(n_cmd, -p[P_NMAX]), p[P_NMAX])
    dx[IX_N] = (nc - n) / p[P_TPROP]


@njit(cache=True)
def advance(x, spike, t0, dt, n_steps, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
            f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, out):
    """Integrate ``n_steps`` RK4 steps of ``dt`` from ``t0`` with constant commands.

    ``x`` (17,) and the start-transient currents ``spike`` (4,) are updated in place; row
    ``k`` of ``out`` (n_steps, N_COLS) receives the time, state, body accelerations,
    servo currents, hinge moments, blade angles and saturated commands after step ``k``.
    """
    k1 = np.empty(N_STATE)
    k2 = np.empty(N_STATE)
    k3 = np.empty(N_STATE)
    k4 = np.empty(N_STATE)
    xt = np.empty(N_STATE)
    hinge = np.empty(4)
    decay = math.exp(-dt / p[P_TSTART])
    dmax = p[P_DMAX]
    for k in range(n_steps):
        t = t0 + k * dt
        rate_old = np.empty(4)
        derivative(x, t, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
                   f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, k1, hinge)
        for i in range(4):
            rate_old[i] = k1[12 + i]
        for j in range(N_STATE):
            xt[j] = x[j] + 0.5 * dt * k1[j]
        derivative(xt, t + 0.5 * dt, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
                   f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, k2, hinge)
        for j in range(N_STATE):
            xt[j] = x[j] + 0.5 * dt * k2[j]
        derivative(xt, t + 0.5 * dt, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
                   f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, k3, hinge)
        for j in range(N_STATE):
            xt[j] = x[j] + dt * k3[j]
        derivative(xt, t + dt, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
                   f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, k4, hinge)
        for j in range(N_STATE):
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        # derivative at the new state: accelerations, hinge moments and servo rates for outputs
        derivative(x, t + dt, cmd, n_cmd, m_inv, m_rb, m_a, p, fin_r, fin_t,
                   f_offset, f_lift, f_drag, f_jam, current, wa, wo, wk, wd, wp, k1, hinge)
        row = out[k]
        row[C_T] = t + dt
        for j in range(N_STATE):
            row[C_X + j] = x[j]
        for j in range(6):
            row[C_NUDOT + j] = k1[6 + j]
        for i in range(4):
            rate = k1[12 + i]
            rise = abs(rate) - abs(rate_old[i])
            spike[i] = spike[i] * decay + (p[P_ISTART] * rise / p[P_RATE] if rise > 0.0 else 0.0)
            if spike[i] > p[P_ISTART]:
                spike[i] = p[P_ISTART]
            target = min(max(cmd[i], -dmax), dmax)
            amps = p[P_IIDLE] + p[P_ILOAD] * abs(hinge[i]) + p[P_ISPEED] * abs(rate) + spike[i]
            if f_jam[i] > 0.0:
                err = abs(target - x[12 + i]) - p[P_DEADBAND]
                frac = err / p[P_ESTALL]
                frac = 0.0 if frac < 0.0 else (1.0 if frac > 1.0 else frac)
                stall = p[P_IIDLE] + (p[P_ISTALL] - p[P_IIDLE]) * frac
                amps = stall if stall > amps else amps
            row[C_CURRENT + i] = amps
            row[C_HINGE + i] = hinge[i]
            row[C_BLADE + i] = x[12 + i] + f_offset[i]
            row[C_TARGET + i] = target
