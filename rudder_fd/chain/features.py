"""Features: the regressors of the roll, pitch and yaw moment equations (the paper's Eq. 5, 9).

Per monitor tick, from the held sensor values of a :class:`~rudder_fd.chain.synchronizer.Frame`:

1. the raw channels (DVL u, v, w; AHRS p, q, r, roll, pitch, specific force; shaft speed n)
   are denoised by the causal Hankel SVD of :mod:`rudder_fd.chain.denoise` (section 3.3) when the
   method asks for it;
2. accelerations are derived: linear ones from the accelerometer,
   ``nu1_dot = f + R^T (0, 0, g) - omega x nu1``, angular ones by backward difference of
   the (denoised) rates;
3. the regressors below are formed. Targets are the measured pitch and roll angles and yaw
   acceleration, the left-hand sides of Eq. 5 (Fig. 7).

Left out on purpose: the gravity terms ``cos(theta) sin(phi)`` and ``sin(theta)`` of the
yaw equation. They are the pitch and roll the model predicts; given them the network learns
the identity and a fin fault no longer shows in the residual.

Each feature also carries its sensor-accuracy bound kappa (Eq. 14-16), propagated from the
datasheet accuracies of the vehicle file to first order: ``kappa(xy) = |x| kappa_y + |y|
kappa_x``, ``kappa(x|x|) = 2 |x| kappa_x``. A constant accuracy error of a gyro cancels in a
difference, so the angular accelerations get kappa 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from rudder_fd.chain.denoise import CausalDenoiser
from rudder_fd.fins import FINS
from rudder_fd.vehicle import G, SensorAccuracy
from rudder_fd.chain.synchronizer import Frame

CURRENT_TIME_S: Final[float] = 60.0
"""Ocean currents change over minutes or longer (s); see :meth:`FeatureFrontEnd._flow`."""

FLOW_TIME_S: Final[float] = 5.0
"""Time constant of the exponential mean of sway and heave in the inflow angles (s); see
:meth:`FeatureFrontEnd._flow`. Set on the development set: with the tick-by-tick inflow the
sailfish210_roll elevators' fitted load per radian came out a seventh of the rudders' and their
lost blades read as deflections; 5 s is within the wave periods of the benchmark's seas (5-10 s),
so a swing passes at a third or less."""

RAW_CHANNELS: Final[tuple[str, ...]] = (
    'u', 'v', 'w', 'p', 'q', 'r', 'roll', 'pitch', 'fx', 'fy', 'fz', 'n')
"""Sensor channels that are denoised, in this order."""

FEATURES: Final[tuple[tuple[str, str], ...]] = (
    ('pdot', 'roll acceleration p_dot (Eq. 5 a3)'),
    ('qdot', 'pitch acceleration q_dot (b3)'),
    ('udot', 'surge acceleration u_dot (b4, beta2)'),
    ('vdot', 'sway acceleration v_dot (a5, beta1)'),
    ('wdot', 'heave acceleration w_dot (a4, b5)'),
    ('qr', 'q r (a6)'),
    ('rp', 'r p (b6)'),
    ('pq', 'p q (beta7)'),
    ('uq', 'u q (a7, b9)'),
    ('vp', 'v p (a8, b10)'),
    ('wp', 'w p (a9, beta6)'),
    ('ur', 'u r (a10, beta5)'),
    ('wv', 'w v (a11)'),
    ('wr', 'w r (a13)'),
    ('vr', 'v r (b7, beta10)'),
    ('wq', 'w q (b8, beta11)'),
    ('uw', 'u w (b11)'),
    ('uv', 'u v (beta4)'),
    ('p_abs_p', 'p |p| (a12)'),
    ('v_abs_v', 'v |v| (beta8)'),
    ('r_abs_r', 'r |r| (beta9)'),
    ('r', 'yaw rate r (beta3)'),
    ('n_abs_n', 'propeller n |n|: K_prop = K_Q rho D^5 n|n| (Eq. 6, 9)'),
    ('V2_delta_top', 'V^2 delta of the top fin: K_rud, N_rud (Eq. 7, 9)'),
    ('V2_delta_bottom', 'V^2 delta of the bottom fin: K_rud, N_rud'),
    ('V2_delta_port', 'V^2 delta of the port fin: K_rud, M_rud'),
    ('V2_delta_starboard', 'V^2 delta of the starboard fin: K_rud, M_rud'),
)
FEATURE_NAMES: Final[tuple[str, ...]] = tuple(name for name, _ in FEATURES)
TARGETS: Final[tuple[str, ...]] = ('pitch', 'roll', 'yaw_acc')
"""Model outputs (Fig. 7): pitch and roll angle (rad), yaw acceleration (rad/s^2)."""


@dataclass(frozen=True, slots=True)
class TickFeatures:
    """One tick's regressors and measured targets.

    x : (F,) features in FEATURE_NAMES order (SI units)
    kappa : (F,) their sensor-accuracy bounds (same units)
    y : (3,) measured pitch (rad), roll (rad), yaw acceleration (rad/s^2)
    r : measured yaw rate (rad/s), for the yaw-rate channel (Eq. 21)
    speed : V = |(u, v, w)| (m/s)
    commands : (4,) fin commands (rad, FINS order)
    currents : (4,) fin currents (A) or NaN when none received
    flow : (4,) local inflow angle at each fin (rad, in the fin's sign convention; sway and
        heave by their slow part, :data:`FLOW_TIME_S`): the blade's angle of attack is about
        command + offset + flow (zero without fin geometry)
    """

    t: float
    x: np.ndarray
    kappa: np.ndarray
    y: np.ndarray
    r: float
    speed: float
    commands: np.ndarray
    currents: np.ndarray
    flow: np.ndarray


class FeatureFrontEnd:
    """Frames in, features out: denoising, derivatives and regressors, one tick at a time.

    Parameters
    ----------
    rate_hz : monitor rate (ticks per second)
    sensors : the detection vehicle file's sensor accuracies (kappa)
    denoise : run the causal Hankel SVD on the raw channels (the SVD of SVD-LSTM)
    window, rank, span : Hankel window L, kept rank R and buffer length of the denoiser
    fin_geometry : (positions (4, 3), + trailing-edge directions (4, 3)) of the fins, for the
        local inflow angle at each fin; None: flow angles are zero
    command_transform : (4, 4) applied to the fin commands before they enter the V^2 delta
        features (:func:`rudder_fd.chain.allocation.command_transform`, stored in the model);
        None: the commands as they are. ``TickFeatures.commands`` stay untransformed
    """

    def __init__(self, rate_hz: float, sensors: SensorAccuracy, *, denoise: bool = True,
                 window: int = 12, rank: int = 6, span: int = 36,
                 fin_geometry: tuple[np.ndarray, np.ndarray] | None = None,
                 command_transform: np.ndarray | None = None) -> None:
        self._transform = None if command_transform is None else np.asarray(command_transform, dtype=float)
        self._fins = (None if fin_geometry is None else
                      [tuple(map(float, (*pos, *t))) for pos, t in zip(*fin_geometry)])
        self.rate_hz = rate_hz
        self.dt = 1.0 / rate_hz
        self.denoise = denoise
        self._denoiser = CausalDenoiser(len(RAW_CHANNELS), window, rank, span) if denoise else None
        s = sensors
        self._k_att = math.radians(s.accuracy_attitude_deg)
        self._k_gyro = math.radians(s.accuracy_gyro_deg_s)
        self._k_acc = s.accuracy_accel_mps2
        self._k_dvl = s.accuracy_dvl_fraction
        self._k_prop = s.accuracy_propeller_fraction
        self.warmup_ticks = (span if denoise else 0) + 2
        self.reset()

    def reset(self) -> None:
        """Forget the past (after a reset of the synchronizer or a stale input)."""
        if self._denoiser is not None:
            self._denoiser.reset()
        self._prev_rates: tuple[float, float, float] | None = None
        self._v_mean: float | None = None
        self._vw_mean: tuple[float, float] | None = None
        self.ticks = 0

    @property
    def kappa_out(self) -> np.ndarray:
        """(4,) accuracy of the measured pitch, roll, yaw acceleration and yaw rate."""
        return np.array([self._k_att, self._k_att, 0.0, self._k_gyro])

    @property
    def warm(self) -> bool:
        """True once the denoiser window is full and derivatives exist."""
        return self.ticks >= self.warmup_ticks

    def push(self, frame: Frame) -> TickFeatures | None:
        """Features of one tick; None while an input has never been received."""
        a, d, pr, cmd = frame.ahrs, frame.dvl, frame.propeller, frame.command
        if a is None or d is None or pr is None or cmd is None:
            return None
        raw = np.array([d.u, d.v, d.w, a.p, a.q, a.r, a.roll, a.pitch, a.ax, a.ay, a.az, pr.n])
        c = self._denoiser.push(raw) if self._denoiser is not None else raw
        u, v, w, p, q, r, roll, pitch, fx, fy, fz, n = c.tolist()
        prev = self._prev_rates
        self._prev_rates = (p, q, r)
        self.ticks += 1
        if prev is None:
            return None
        rate = self.rate_hz
        pdot, qdot, rdot = (p - prev[0]) * rate, (q - prev[1]) * rate, (r - prev[2]) * rate
        ct, st, cf, sf = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
        # nu1_dot = f + R^T (0, 0, g) - omega x nu1
        udot = fx - G * st - (q * w - r * v)
        vdot = fy + G * ct * sf - (r * u - p * w)
        wdot = fz + G * ct * cf - (p * v - q * u)
        v2 = u * u + v * v + w * w
        speed = math.sqrt(v2)
        deltas = cmd.angles if self._transform is None else tuple((self._transform @ np.asarray(cmd.angles)).tolist())
        x = np.array([
            pdot, qdot, udot, vdot, wdot,
            q * r, r * p, p * q, u * q, v * p, w * p, u * r, w * v, w * r, v * r, w * q, u * w, u * v,
            p * abs(p), v * abs(v), r * abs(r), r, n * abs(n),
            v2 * deltas[0], v2 * deltas[1], v2 * deltas[2], v2 * deltas[3]])
        kv = self._k_dvl * speed                      # DVL accuracy, each axis (m/s)
        kg, ka = self._k_gyro, self._k_acc
        au, av, aw, ap, aq, ar = abs(u), abs(v), abs(w), abs(p), abs(q), abs(r)
        k_v2 = 2.0 * speed * kv
        kappa = np.array([
            0.0, 0.0, ka + ar * kv + aw * kg, ka + ar * kv + au * kg, ka + aq * kv + av * kg,
            aq * kg + ar * kg, ar * kg + ap * kg, ap * kg + aq * kg,
            au * kg + aq * kv, av * kg + ap * kv, aw * kg + ap * kv, au * kg + ar * kv,
            aw * kv + av * kv, aw * kg + ar * kv, av * kg + ar * kv, aw * kg + aq * kv,
            au * kv + aw * kv, au * kv + av * kv,
            2 * ap * kg, 2 * av * kv, 2 * ar * kg, kg, 2 * n * n * self._k_prop,
            k_v2 * abs(deltas[0]), k_v2 * abs(deltas[1]), k_v2 * abs(deltas[2]), k_v2 * abs(deltas[3])])
        currents = (np.array(frame.current.currents) if frame.current is not None
                    else np.full(len(FINS), np.nan))
        return TickFeatures(frame.t, x, kappa, np.array([pitch, roll, rdot]), r, speed,
                            np.array(cmd.angles), currents, self._flow(u, v, w, p, q, r))

    def _flow(self, u: float, v: float, w: float, p: float, q: float, r: float) -> np.ndarray:
        """Inflow angle at each fin, atan(v_t / u_f) with v_f = nu1 + omega x r_fin (rad).

        The DVL measures velocity over ground, and the fins feel velocity through the water. A
        vehicle holding its heading in a cross current crabs: over ground it moves sideways,
        through the water hardly at all. So the sway velocity enters without its slow part
        (an exponential mean over :data:`CURRENT_TIME_S`, a current's time scale), and heave
        with it: the hull's steady angle of attack (trim against buoyancy) is real inflow and
        vertical currents are weak.

        Sway and heave then enter as their exponential mean over :data:`FLOW_TIME_S`: in waves
        the vehicle rides the orbital motion of the water, so the fast part of its velocity
        over ground is not flow through the water (a wave's orbital velocity at the fins is not
        measured); a manoeuvre's sideslip, which builds over a turn, passes with that lag. The
        rotation's part (``omega x r_fin``, from the gyros) is flow through the water as it is,
        and stays whole: a turn's yaw rate loads the rudders at once.
        """
        if self._fins is None:
            return np.zeros(len(FINS))
        a = self.dt / CURRENT_TIME_S
        self._v_mean = v if self._v_mean is None else self._v_mean + a * (v - self._v_mean)
        v = v - self._v_mean
        g = min(1.0, self.dt / FLOW_TIME_S)
        if self._vw_mean is None:
            self._vw_mean = (v, w)
        else:
            mv, mw = self._vw_mean
            self._vw_mean = (mv + g * (v - mv), mw + g * (w - mw))
        v, w = self._vw_mean
        out = []
        for rx, ry, rz, tx, ty, tz in self._fins:
            vx = u + q * rz - r * ry
            vt = vx * tx + (v + r * rx - p * rz) * ty + (w + p * ry - q * rx) * tz
            out.append(math.atan2(vt, abs(vx) + 1e-9))
        return np.array(out)
