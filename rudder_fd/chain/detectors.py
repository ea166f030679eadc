"""Per-tick fault detectors: persistence windows, CUSUM, and the rudder-current rules.

* :class:`PersistenceDetector` -- the paper's rule (section 4.2-4.3): a channel is faulty when
  its residual stays outside the adaptive threshold for most of a 5 s window;
* :class:`CusumDetector` -- a two-sided CUSUM on threshold-normalized residuals, our faster
  alternative to the 5 s window;
* :class:`CurrentFaultDetector` -- rudder jam (stall current held > 2 s, section 3.5.1 and
  4.3.1) and blade off (the load current vanishes, sections 3.5.2 and 4.3.2), per fin, with
  the healthy load predicted by a :class:`CurrentLoadModel` fitted by
  :func:`fit_current_model`.

All detectors run at the monitor rate for hours: state is a few Python floats per channel,
updates are O(1) per tick and allocate nothing large. Time comes in as arguments.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rudder_fd.faults import FaultType
from rudder_fd.errors import ModelError
from rudder_fd.fins import FINS

_EPS_S = 1e-6  # tolerance on durations computed from injected tick times (s)


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f'{name} must be a finite number > 0, got {value}')
    return float(value)


class PersistenceDetector:
    """The paper's persistence rule: at least ``fraction`` of the last window outside the band.

    With ``n = round(window_s * rate_hz)`` ticks in the window, channel ``c`` alarms on a tick
    when at least ``need = ceil(fraction * n)`` of the last ``n`` ticks (this one included)
    were outside its threshold. Ticks before the first update count as inside, so a step that
    stays outside alarms on its ``need``-th tick: 40 ticks (4 s) with the defaults at 10 Hz.

    Parameters
    ----------
    rate_hz : monitor rate (Hz)
    window_s : window length (s); the paper uses 5 s
    fraction : share of the window that must be outside, in (0, 1]
    channels : number of residual channels
    """

    def __init__(self, rate_hz: float, window_s: float = 5.0, fraction: float = 0.8,
                 channels: int = 4) -> None:
        _positive('PersistenceDetector: rate_hz', rate_hz)
        _positive('PersistenceDetector: window_s', window_s)
        if not 0 < fraction <= 1:
            raise ValueError(f'PersistenceDetector: fraction must be in (0, 1], got {fraction}')
        if channels < 1:
            raise ValueError(f'PersistenceDetector: channels must be >= 1, got {channels}')
        self.window_ticks = max(1, round(window_s * rate_hz))
        self.need = max(1, math.ceil(fraction * self.window_ticks - 1e-9))
        self.channels = int(channels)
        self.reset()

    def reset(self) -> None:
        """Empty the window (every past tick counts as inside)."""
        self._ring: list[tuple[bool, ...]] = [(False,) * self.channels] * self.window_ticks
        self._head = 0
        self._counts = [0] * self.channels

    @property
    def counts(self) -> tuple[int, ...]:
        """Ticks outside the band within the current window, per channel."""
        return tuple(self._counts)

    def update(self, outside: Sequence[bool]) -> tuple[bool, ...]:
        """Push one tick.

        Parameters
        ----------
        outside : (channels,) True where the residual is outside its threshold on this tick

        Returns
        -------
        (channels,) tuple, True where the channel is in alarm
        """
        new = tuple(bool(v) for v in outside)
        if len(new) != self.channels:
            raise ValueError(f'PersistenceDetector.update: expected {self.channels} flags, got {len(new)}')
        old = self._ring[self._head]
        self._ring[self._head] = new
        self._head = (self._head + 1) % self.window_ticks
        counts = self._counts
        for c in range(self.channels):
            counts[c] += new[c] - old[c]
        return tuple(n >= self.need for n in counts)


class CusumOutput(NamedTuple):
    """One channel's CUSUM verdict: alarm, and the sign of the shift (+1, -1; 0 without alarm)."""

    alarm: bool
    sign: int


class CusumDetector:
    """Two-sided CUSUM on threshold-normalized residuals.

    The caller passes ``z = (r - mean) / threshold`` per channel, so ``|z| <= 1`` is inside the
    adaptive band. With ``k = 1 + drift`` and ``z`` clipped to ``[-z_clip, z_clip]``::

        g+ <- min(cap, max(0, g+ + z - k))
        g- <- min(cap, max(0, g- - z - k))

    Inside the band every tick lowers both statistics by at least ``drift``; only residuals
    beyond ``k`` thresholds accumulate. A channel alarms while ``g+ >= h`` (sign +1) or
    ``g- >= h`` (sign -1).

    * Delay: from rest, a step of constant ``|z| > k`` alarms after
      ``ceil(h / (min(|z|, z_clip) - 1 - drift))`` ticks. With the defaults (drift 0.5, h 8,
      z_clip 4) that is 6 ticks (0.6 s at 10 Hz) for ``|z| = 3``, 16 ticks for ``|z| = 2``
      and 4 ticks (the fastest) for ``|z| >= 4``.
    * Spikes: the clip bounds one tick's contribution to ``z_clip - k`` (2.5), so no single
      tick, however large (a wave slap), can raise an alarm; it takes at least
      ``ceil(h / (z_clip - k))`` consecutive large ticks.
    * Release: the statistics are capped at ``cap`` (default ``2 h``), so once the residual
      returns inside the band the alarm clears within ``ceil((cap - h) / (1 + drift))`` ticks
      (6 with the defaults) however long the fault lasted.
    * Missing data: a non-finite ``z`` leaves that channel's statistics unchanged.

    Parameters
    ----------
    channels : number of channels
    drift : allowance beyond the band (in thresholds), >= 0
    h : decision interval (in thresholds x ticks), > 0
    z_clip : clip of ``|z|`` per tick, > 1 + drift
    cap : ceiling of the statistics, >= h; None means ``2 h``
    """

    def __init__(self, channels: int = 4, drift: float = 0.5, h: float = 8.0,
                 z_clip: float = 4.0, cap: float | None = None) -> None:
        if channels < 1:
            raise ValueError(f'CusumDetector: channels must be >= 1, got {channels}')
        if not (math.isfinite(drift) and drift >= 0):
            raise ValueError(f'CusumDetector: drift must be >= 0, got {drift}')
        _positive('CusumDetector: h', h)
        if not (math.isfinite(z_clip) and z_clip > 1 + drift):
            raise ValueError(f'CusumDetector: z_clip must be > 1 + drift = {1 + drift}, got {z_clip}')
        cap_value = 2.0 * h if cap is None else float(cap)
        if not (math.isfinite(cap_value) and cap_value >= h):
            raise ValueError(f'CusumDetector: cap must be >= h = {h}, got {cap}')
        self.channels = int(channels)
        self.drift = float(drift)
        self.h = float(h)
        self.z_clip = float(z_clip)
        self.cap = cap_value
        self.reset()

    def reset(self) -> None:
        """Zero both statistics of every channel."""
        self._gp = [0.0] * self.channels
        self._gn = [0.0] * self.channels

    @property
    def g_pos(self) -> tuple[float, ...]:
        """Upper statistics g+ per channel (for plotting)."""
        return tuple(self._gp)

    @property
    def g_neg(self) -> tuple[float, ...]:
        """Lower statistics g- per channel (for plotting)."""
        return tuple(self._gn)

    def expected_delay_ticks(self, z: float) -> float:
        """Ticks from rest to alarm for a constant ``z``: ``ceil(h / (min(|z|, z_clip) - 1 - drift))``.

        ``inf`` when ``|z| <= 1 + drift`` (such a residual never alarms).
        """
        step = min(abs(z), self.z_clip) - 1.0 - self.drift
        return math.inf if step <= 0 else float(math.ceil(self.h / step - 1e-9))

    def update(self, z: Sequence[float] | np.ndarray) -> tuple[CusumOutput, ...]:
        """Push one tick of normalized residuals.

        Parameters
        ----------
        z : (channels,) ``(residual - mean) / threshold`` per channel (dimensionless)

        Returns
        -------
        (channels,) tuple of :class:`CusumOutput` ``(alarm, sign)``
        """
        if len(z) != self.channels:
            raise ValueError(f'CusumDetector.update: expected {self.channels} values, got {len(z)}')
        k, clip, cap, h = 1.0 + self.drift, self.z_clip, self.cap, self.h
        gp, gn = self._gp, self._gn
        out = []
        for c in range(self.channels):
            v = float(z[c])
            if math.isfinite(v):
                v = clip if v > clip else (-clip if v < -clip else v)
                gp[c] = min(cap, max(0.0, gp[c] + v - k))
                gn[c] = min(cap, max(0.0, gn[c] - v - k))
            up, down = gp[c] >= h, gn[c] >= h
            if up and (not down or gp[c] >= gn[c]):
                out.append(CusumOutput(True, 1))
            elif down:
                out.append(CusumOutput(True, -1))
            else:
                out.append(CusumOutput(False, 0))
        return tuple(out)


# -- rudder current --------------------------------------------------------------------------

@dataclass(frozen=True)
class CurrentLoadModel:
    """Healthy servo current per fin: ``I ~= c0 + c1 * V^2 * |delta|``.

    The hinge moment of a fin is its lift times the hinge arm, and the lift is about
    ``1/2 rho S C_La V^2 delta``, so the load current grows with ``V^2 |delta|``. The local flow
    also loads a fin at zero command, which this model lumps into ``c0`` and the residual
    spread, hence :class:`CurrentFaultDetector` only judges a blade when the expected load is
    well above ``residual_std_a``.

    Attributes
    ----------
    fins : fin names, :data:`rudder_fd.fins.FINS` order
    idle_a : (4,) ``c0`` per fin (A): electronics and unloaded servo
    gain : (4,) ``c1`` per fin (A per (m/s)^2 per rad), > 0
    residual_std_a : (4,) standard deviation of the fit residual per fin (A)
    n_samples : (4,) samples the fit used per fin
    """

    fins: tuple[str, ...]
    idle_a: tuple[float, ...]
    gain: tuple[float, ...]
    residual_std_a: tuple[float, ...]
    n_samples: tuple[int, ...]

    def __post_init__(self) -> None:
        if tuple(self.fins) != FINS:
            raise ValueError(f'CurrentLoadModel: fins must be {FINS}, got {self.fins}')
        for name in ('idle_a', 'gain', 'residual_std_a', 'n_samples'):
            if len(getattr(self, name)) != len(FINS):
                raise ValueError(f'CurrentLoadModel: {name} needs {len(FINS)} values')
        if any(not (math.isfinite(g) and g >= 0) for g in self.gain):
            raise ValueError(f'CurrentLoadModel: gains must be >= 0 (0: no load test), got {self.gain}')
        if any(not (math.isfinite(s) and s >= 0) for s in self.residual_std_a):
            raise ValueError(f'CurrentLoadModel: residual_std_a must be >= 0, got {self.residual_std_a}')

    def expected_load(self, commands: Sequence[float] | np.ndarray, speed_mps: float) -> np.ndarray:
        """(4,) healthy load current ``c1 V^2 |delta|`` (A) for commands (rad) at ``speed_mps``."""
        return np.asarray(self.gain) * speed_mps ** 2 * np.abs(np.asarray(commands, dtype=float))

    def expected_current(self, commands: Sequence[float] | np.ndarray, speed_mps: float) -> np.ndarray:
        """(4,) healthy servo current ``c0 + c1 V^2 |delta|`` (A)."""
        return np.asarray(self.idle_a) + self.expected_load(commands, speed_mps)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping for a model's metadata."""
        return {'fins': list(self.fins), 'idle_a': [float(v) for v in self.idle_a],
                'gain': [float(v) for v in self.gain],
                'residual_std_a': [float(v) for v in self.residual_std_a],
                'n_samples': [int(v) for v in self.n_samples]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> CurrentLoadModel:
        """Inverse of :meth:`to_dict`; raises ModelError on a missing key or bad value."""
        try:
            return cls(fins=tuple(str(f) for f in data['fins']),
                       idle_a=tuple(float(v) for v in data['idle_a']),
                       gain=tuple(float(v) for v in data['gain']),
                       residual_std_a=tuple(float(v) for v in data['residual_std_a']),
                       n_samples=tuple(int(v) for v in data['n_samples']))
        except KeyError as exc:
            raise ModelError(f'current load model: missing key {exc.args[0]!r}') from None
        except (TypeError, ValueError) as exc:
            raise ModelError(f'current load model: {exc}') from None


def transient_mask(commands: np.ndarray, rate_hz: float, transient_deg: float = 1.0,
                   transient_s: float = 0.5) -> np.ndarray:
    """Ticks inside a servo start transient, the same rule as :class:`CurrentFaultDetector`.

    A tick is in a transient when, within the last ``transient_s`` seconds (this tick
    included), a fin's command changed by more than ``transient_deg`` from one tick to the
    next. The first tick counts as a change (the servo's past is unknown).

    Parameters
    ----------
    commands : (N, F) fin commands (rad), one row per tick
    rate_hz : tick rate (Hz)

    Returns
    -------
    (N, F) bool, True inside a transient
    """
    cmd = np.asarray(commands, dtype=float)
    if cmd.ndim != 2:
        raise ValueError(f'transient_mask: commands must be (N, F), got shape {cmd.shape}')
    n, f = cmd.shape
    if n == 0:
        return np.zeros((0, f), dtype=bool)
    change = np.ones((n, f), dtype=bool)
    change[1:] = np.abs(np.diff(cmd, axis=0)) > math.radians(transient_deg)
    idx = np.arange(n)[:, None]
    last = np.maximum.accumulate(np.where(change, idx, -n - 1), axis=0)
    return (idx - last) * (1.0 / rate_hz) < transient_s - _EPS_S


def fit_current_model(currents: np.ndarray, commands: np.ndarray, speed: np.ndarray, *,
                      rate_hz: float = 10.0, transient_deg: float = 1.0,
                      transient_s: float = 0.5) -> CurrentLoadModel:
    """Least-squares fit of ``I = c0 + c1 V^2 |delta|`` per fin on healthy data.

    Ticks inside start transients (:func:`transient_mask`) and rows with non-finite values
    are excluded.

    Parameters
    ----------
    currents : (N, 4) servo currents (A), FINS order
    commands : (N, 4) fin commands (rad)
    speed : (N,) vehicle speed through the water (m/s)
    rate_hz : tick rate of the rows (Hz), for the transient rule

    Raises
    ------
    ValueError
        shapes disagree, or a fin has fewer than 10 usable ticks.

    A fin whose ``V^2 |delta|`` never varies or whose fitted gain is not positive (its
    commands stayed too small to show a load) gets gain 0 and idle = its mean current: the
    blade-off test then never judges that fin, which is the honest answer for that data.
    """
    cur = np.asarray(currents, dtype=float)
    cmd = np.asarray(commands, dtype=float)
    spd = np.asarray(speed, dtype=float)
    if cur.ndim != 2 or cur.shape[1] != len(FINS) or cmd.shape != cur.shape or spd.shape != (cur.shape[0],):
        raise ValueError(f'fit_current_model: need currents and commands (N, {len(FINS)}) and speed (N,), '
                         f'got {cur.shape}, {cmd.shape}, {spd.shape}')
    _positive('fit_current_model: rate_hz', rate_hz)
    skip = transient_mask(np.nan_to_num(cmd), rate_hz, transient_deg, transient_s)
    ok = np.isfinite(cur) & np.isfinite(cmd) & np.isfinite(spd)[:, None] & ~skip
    idle, gain, std, count = [], [], [], []
    for i, fin in enumerate(FINS):
        m = ok[:, i]
        x = spd[m] ** 2 * np.abs(cmd[m, i])
        y = cur[m, i]
        if x.size < 10:
            raise ValueError(f'fit_current_model: fin {fin}: only {x.size} usable ticks (need 10)')
        c0, c1 = float(np.mean(y)), 0.0
        if np.ptp(x) > 0:
            a = np.column_stack([np.ones_like(x), x])
            (f0, f1), *_ = np.linalg.lstsq(a, y, rcond=None)
            if f1 > 0:
                c0, c1 = float(f0), float(f1)
        res = y - (c0 + c1 * x)
        idle.append(float(c0))
        gain.append(float(c1))
        std.append(float(np.sqrt(np.sum(res ** 2) / max(1, x.size - 2))))
        count.append(int(x.size))
    return CurrentLoadModel(FINS, tuple(idle), tuple(gain), tuple(std), tuple(count))


@dataclass(frozen=True, slots=True)
class CurrentEvidence:
    """A current-based finding on one fin.

    Attributes
    ----------
    fin : fin name
    type : FaultType.JAM or FaultType.BLADE_OFF
    onset_s : time of the first tick of the evidence (s)
    detect_s : time the evidence had been held long enough (s)
    """

    fin: str
    type: FaultType
    onset_s: float
    detect_s: float


class CurrentFaultDetector:
    """Rudder jam and blade off from the servo currents, per fin (sections 3.5.1-3.5.2, 4.3.1-4.3.2).

    * Jam: the current stays at or above ``stall_fraction * stall_a`` (locked-rotor current)
      for ``jam_hold_s`` (the paper: 2 s). Start transients (about 1 A) stay far below.
    * Blade off: the measured *load* current ``I - c0`` stays below ``blade_off_ratio`` times
      the load a healthy fin would draw at this command and speed (``c1 V^2 |delta|``, from
      ``load_model``) for ``blade_off_hold_s``. A tick only counts when that expected load is
      clearly measurable: at least ``min_expected_load_a`` and ``min_expected_sigmas`` times
      the load model's residual std. Ticks within ``transient_s`` of a command change larger
      than ``transient_deg`` are skipped (the start spike is there even without a blade, and the
      servo has not reached the command yet). A tick that cannot be judged (transient, small
      expected load, non-finite input) interrupts a run that has not yet been held long enough;
      once detected, the finding stands until a judged tick contradicts it.

    Parameters
    ----------
    rate_hz : monitor rate (Hz), for the record; durations are measured on the injected tick
        times, so irregular ticks (bag replay) are timed right
    load_model : healthy current model, or None to run the jam rule only
    stall_a : locked-rotor current (A); the Sailfish-210 manual: 2.5 A
    stall_fraction : share of ``stall_a`` that counts as stalled
    jam_hold_s : how long the stall current must last (s)
    blade_off_hold_s : how long the missing load must last (s)
    blade_off_ratio : measured / expected load below which the blade is taken as gone
    min_expected_load_a : smallest expected load current judged (A)
    min_expected_sigmas : expected load must also exceed this many load-model residual stds
    transient_deg : command change per tick that starts a transient (deg)
    transient_s : length of the skipped transient (s)
    """

    def __init__(self, rate_hz: float, *, load_model: CurrentLoadModel | None,
                 stall_a: float = 2.5, stall_fraction: float = 0.9, jam_hold_s: float = 2.0,
                 blade_off_hold_s: float = 1.5, blade_off_ratio: float = 0.3,
                 min_expected_load_a: float = 0.05, min_expected_sigmas: float = 5.0,
                 transient_deg: float = 1.0, transient_s: float = 0.5,
                 partners: Sequence[int] | None = None, min_partner_load_a: float = 0.06,
                 partner_deg: float = 2.0) -> None:
        self.rate_hz = _positive('CurrentFaultDetector: rate_hz', rate_hz)
        # pair test: the fin that gets the same command (its pair partner) carries load while
        # this one carries almost none; None: no pair test
        self.partners = None if partners is None else [int(j) for j in partners]
        self.min_partner_load_a = float(min_partner_load_a)
        self.partner_rad = math.radians(partner_deg)
        # a bladeless servo draws its idle current plus friction: never this much load (A)
        self.max_bladeless_load_a = 0.05
        # both blades clearly loaded and clear of stall, where load is about proportional to angle
        self.partner_min_angle_rad = math.radians(3.0)
        self.partner_max_angle_rad = math.radians(20.0)
        self.stall_a = _positive('CurrentFaultDetector: stall_a', stall_a)
        if not 0 < stall_fraction <= 1:
            raise ValueError(f'CurrentFaultDetector: stall_fraction must be in (0, 1], got {stall_fraction}')
        if not 0 < blade_off_ratio < 1:
            raise ValueError(f'CurrentFaultDetector: blade_off_ratio must be in (0, 1), got {blade_off_ratio}')
        self.stall_fraction = float(stall_fraction)
        self.jam_hold_s = _positive('CurrentFaultDetector: jam_hold_s', jam_hold_s)
        self.blade_off_hold_s = _positive('CurrentFaultDetector: blade_off_hold_s', blade_off_hold_s)
        self.blade_off_ratio = float(blade_off_ratio)
        self.min_expected_load_a = _positive('CurrentFaultDetector: min_expected_load_a',
                                             min_expected_load_a)
        if not (math.isfinite(min_expected_sigmas) and min_expected_sigmas >= 0):
            raise ValueError(f'CurrentFaultDetector: min_expected_sigmas must be >= 0, got {min_expected_sigmas}')
        self.min_expected_sigmas = float(min_expected_sigmas)
        self.transient_rad = math.radians(_positive('CurrentFaultDetector: transient_deg', transient_deg))
        self.transient_s = _positive('CurrentFaultDetector: transient_s', transient_s)
        self.load_model = load_model
        self._jam_level = self.stall_fraction * self.stall_a
        if load_model is not None:
            self._idle = list(load_model.idle_a)
            self._gain = list(load_model.gain)
            self._floor = [max(self.min_expected_load_a, self.min_expected_sigmas * s)
                           for s in load_model.residual_std_a]
        self.reset()

    def reset(self) -> None:
        """Forget every run, transient and finding."""
        n = len(FINS)
        self._prev_cmd: list[float | None] = [None] * n
        self._quiet_from = [-math.inf] * n      # first time past the last transient (s)
        self._jam_onset: list[float | None] = [None] * n
        self._blade_onset: list[float | None] = [None] * n
        self._state: list[CurrentEvidence | None] = [None] * n
        self._last_t = -math.inf

    @property
    def state(self) -> tuple[CurrentEvidence | None, ...]:
        """Current finding per fin (FINS order)."""
        return tuple(self._state)

    def update(self, t: float, currents: Sequence[float] | np.ndarray,
               commands: Sequence[float] | np.ndarray, speed_mps: float,
               offsets: Sequence[float] | None = None) -> tuple[CurrentEvidence | None, ...]:
        """Push one tick.

        Parameters
        ----------
        t : tick time (s), non-decreasing
        currents : (4,) servo currents (A), FINS order; NaN where unknown
        commands : (4,) fin commands (rad)
        speed_mps : speed through the water (m/s); NaN where unknown
        offsets : (4,) known blade offsets (rad) of already diagnosed deflections: the blade
            then sits at command + offset, and a blade near zero lift is not a lost blade

        Returns
        -------
        (4,) per fin: None, or the :class:`CurrentEvidence` (jam or blade off) with its onset
        """
        if len(currents) != len(FINS) or len(commands) != len(FINS):
            raise ValueError(f'CurrentFaultDetector.update: need {len(FINS)} currents and commands')
        if t < self._last_t:
            raise ValueError(f'CurrentFaultDetector.update: time went backwards ({t} < {self._last_t})')
        t = float(t)
        self._last_t = t
        v2 = float(speed_mps) ** 2
        for i, fin in enumerate(FINS):
            amps = float(currents[i])
            cmd = float(commands[i])
            prev = self._prev_cmd[i]
            if math.isfinite(cmd):
                if prev is None or abs(cmd - prev) > self.transient_rad:
                    self._quiet_from[i] = t + self.transient_s
                self._prev_cmd[i] = cmd
            state = self._state[i]
            # jam: stall current held
            if math.isfinite(amps) and amps >= self._jam_level:
                onset = self._jam_onset[i]
                if onset is None:
                    onset = self._jam_onset[i] = t
                if state is None or state.type is not FaultType.JAM:
                    if t - onset >= self.jam_hold_s - _EPS_S:
                        self._state[i] = CurrentEvidence(fin, FaultType.JAM, onset, t)
                        self._blade_onset[i] = None
                continue
            self._jam_onset[i] = None
            if state is not None and state.type is FaultType.JAM:
                self._state[i] = state = None
            if self.load_model is None:
                continue
            # blade off: load current far below the healthy load, or far below the load its
            # pair partner carries at the same command
            blade = cmd + (offsets[i] if offsets is not None else 0.0)
            expected = self._gain[i] * v2 * abs(blade)
            quiet = math.isfinite(amps) and t >= self._quiet_from[i] - _EPS_S
            judged = quiet and math.isfinite(expected) and expected >= self._floor[i]
            if self.partners is not None:
                # with a pair partner only the pair decides: both fins see the same water, so
                # flow the sensors cannot see (waves) moves both loads alike
                judged = False
                j = self.partners[i]
                other, other_cmd = float(currents[j]), float(commands[j])
                partner_blade = other_cmd + (offsets[j] if offsets is not None else 0.0)
                own = (other - self._idle[j]) * abs(blade) / max(abs(partner_blade), 1e-3)
                if (quiet and math.isfinite(other) and t >= self._quiet_from[j] - _EPS_S
                        and min(abs(blade), abs(partner_blade)) >= self.partner_min_angle_rad
                        and max(abs(blade), abs(partner_blade)) <= self.partner_max_angle_rad
                        and abs(other_cmd - cmd) <= self.partner_rad and own >= self.min_partner_load_a):
                    expected = own
                    judged = True
            if not judged:
                self._blade_onset[i] = None
                continue
            if (amps - self._idle[i]) < min(self.blade_off_ratio * expected, self.max_bladeless_load_a):
                onset = self._blade_onset[i]
                if onset is None:
                    onset = self._blade_onset[i] = t
                if state is None and t - onset >= self.blade_off_hold_s - _EPS_S:
                    self._state[i] = CurrentEvidence(fin, FaultType.BLADE_OFF, onset, t)
            else:
                self._blade_onset[i] = None
                self._state[i] = None
        return tuple(self._state)
