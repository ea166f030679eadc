"""Per-tick residual detectors: the paper's persistence window and our CUSUM.

* :class:`PersistenceDetector` -- the paper's rule (section 4.2-4.3): a channel is faulty when
  its residual stays outside the adaptive threshold for most of a 5 s window;
* :class:`CusumDetector` -- a two-sided CUSUM on threshold-normalized residuals, our faster
  alternative to the 5 s window;
* :class:`ShiftDetector` -- the CUSUM's slow companion: the mean normalized residual over a
  long window, for a weak shift that lasts (a small offset an autopilot mostly cancels);
* the rudder-current rules (jam, blade off) are :mod:`rudder_fd.chain.current`, the healthy
  current model they use :mod:`rudder_fd.chain.current_model`.

All detectors run at the monitor rate for hours: state is a few Python floats per channel,
updates are O(1) per tick and allocate nothing large. Time comes in as arguments.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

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


class ShiftDetector:
    """Moving mean of threshold-normalized residuals over ``window`` ticks, per channel.

    The CUSUM lets every tick within ``1 + drift`` thresholds pass and sums only the excess, so
    a residual shifted by less than that never alarms however long it lasts, and one a little
    beyond it takes long against a level calibrated on healthy manoeuvres; a small fin offset
    that an autopilot holding roll mostly cancels leaves just such a shift (about 1.5-2
    thresholds on the roll channel for 5 deg). The mean over a long window sees it: the wave
    band and the manoeuvres' transients average out, a fault's shift does not. A channel
    alarms while the window is full and ``|mean| >= level``; its sign is the mean's.

    * Delay: a step of ``z`` from a zero mean, ``min(|z|, z_clip) >= level``, alarms after
      ``ceil(window * level / min(|z|, z_clip))`` ticks; a smaller one never.
    * Spikes: ``z`` is clipped to ``[-z_clip, z_clip]``, so one tick moves the mean by at most
      ``z_clip / window``.
    * Missing data: a non-finite ``z`` is not counted (the window holds the last ``window``
      finite values).

    Parameters
    ----------
    window : ticks averaged, >= 1
    level : (channels,) alarm level per channel (in thresholds), > 0; ``inf`` turns a channel off
    z_clip : clip of ``|z|`` per tick, > 0
    """

    def __init__(self, window: int, level: Sequence[float], z_clip: float = 8.0) -> None:
        if int(window) < 1:
            raise ValueError(f'ShiftDetector: window must be >= 1 tick, got {window}')
        self.level = tuple(float(v) for v in level)
        if not self.level or not all(v > 0 for v in self.level):
            raise ValueError(f'ShiftDetector: every level must be > 0, got {list(level)}')
        self.window = int(window)
        self.z_clip = _positive('ShiftDetector: z_clip', z_clip)
        self.reset()

    def reset(self) -> None:
        """Empty every window."""
        n = len(self.level)
        self._values: list[list[float]] = [[0.0] * self.window for _ in range(n)]
        self._count = [0] * n
        self._sum = [0.0] * n

    @property
    def mean(self) -> tuple[float, ...]:
        """Mean over each channel's window (NaN until the window is full)."""
        return tuple(s / self.window if c >= self.window else math.nan
                     for s, c in zip(self._sum, self._count))

    def update(self, z: Sequence[float] | np.ndarray) -> tuple[CusumOutput, ...]:
        """Push one tick of ``(residual - mean) / threshold`` (channels,); alarm and sign per channel."""
        if len(z) != len(self.level):
            raise ValueError(f'ShiftDetector.update: expected {len(self.level)} values, got {len(z)}')
        out = []
        clip = self.z_clip
        for c, level in enumerate(self.level):
            v = float(z[c])
            if math.isfinite(v):
                v = clip if v > clip else (-clip if v < -clip else v)
                slot = self._count[c] % self.window
                self._sum[c] += v - self._values[c][slot]
                self._values[c][slot] = v
                self._count[c] += 1
                if self._count[c] % (64 * self.window) == 0:
                    self._sum[c] = math.fsum(self._values[c])      # no drift from long float sums
            mean = self._sum[c] / self.window
            if self._count[c] >= self.window and abs(mean) >= level:
                out.append(CusumOutput(True, 1 if mean > 0 else -1))
            else:
                out.append(CusumOutput(False, 0))
        return tuple(out)
