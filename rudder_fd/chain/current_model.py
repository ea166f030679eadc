"""The healthy fin servo current model, fitted on healthy bags and stored in the model.

``I ~= c0 + c1 V^2 |delta|`` per fin (:class:`CurrentLoadModel`, :func:`fit_current_model`);
:mod:`rudder_fd.chain.current` judges a jam and a lost blade against it.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rudder_fd.errors import ModelError
from rudder_fd.fins import FINS

_EPS_S = 1e-6  # tolerance on durations computed from injected tick times (s)


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f'{name} must be a finite number > 0, got {value}')
    return float(value)


@dataclass(frozen=True)
class CurrentLoadModel:
    """Healthy servo current per fin: ``I ~= c0 + c1 * V^2 * |alpha|``, and its fitted levels.

    The hinge moment of a fin is its lift times the hinge arm, and the lift is about
    ``1/2 rho S C_La V^2 alpha`` with ``alpha`` the blade's angle of attack, its command plus
    the local inflow angle (from the vehicle file's fin geometry), so the load current grows
    with ``V^2 |alpha|``. Flow the sensors cannot see (waves) adds to the residual spread,
    hence :class:`~rudder_fd.chain.current.CurrentFaultDetector` only judges a blade when the
    expected load is well above ``residual_std_a``. Every level here is fitted on the healthy
    bags, none is copied from a servo data sheet or a simulator.

    Attributes
    ----------
    fins : fin names, :data:`rudder_fd.fins.FINS` order
    idle_a : (4,) ``c0`` per fin (A): electronics and unloaded servo
    gain : (4,) ``c1`` per fin (A per (m/s)^2 per rad), > 0
    residual_std_a : (4,) standard deviation of the fit residual per fin (A)
    n_samples : (4,) samples the fit used per fin
    noise_a : (4,) the current sensor's tick-to-tick noise, 1 sigma (A): robust spread of the
        differences of consecutive quiet ticks over sqrt 2, so slow load changes do not count.
        A load is measurable when it stands several of these above zero
    peak_current_a : (4,) the largest current a healthy servo drew outside start transients,
        99.9th percentile (A): a jam's stall current stands far above it
    flow_weight : (4,) the share ``k`` of the inflow angle in the load's angle, ``alpha =
        command + k * flow`` (fitted, :data:`FLOW_WEIGHTS`): a hinge moment follows both the
        blade's deflection and its angle of attack, in proportions set by where the hinge
        sits, and the inflow computed from velocity over ground is only partly flow through
        the water. Older models: 1
    """

    fins: tuple[str, ...]
    idle_a: tuple[float, ...]
    gain: tuple[float, ...]
    residual_std_a: tuple[float, ...]
    n_samples: tuple[int, ...]
    noise_a: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    peak_current_a: tuple[float, ...] = (math.inf, math.inf, math.inf, math.inf)
    flow_weight: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if tuple(self.fins) != FINS:
            raise ValueError(f'CurrentLoadModel: fins must be {FINS}, got {self.fins}')
        for name in ('idle_a', 'gain', 'residual_std_a', 'n_samples', 'flow_weight'):
            if len(getattr(self, name)) != len(FINS):
                raise ValueError(f'CurrentLoadModel: {name} needs {len(FINS)} values')
        if any(not (math.isfinite(k) and 0 <= k <= 1) for k in self.flow_weight):
            raise ValueError(f'CurrentLoadModel: flow_weight must be in [0, 1], got {self.flow_weight}')
        if any(not math.isfinite(v) for v in self.idle_a):
            raise ValueError(f'CurrentLoadModel: idle_a must be finite, got {self.idle_a}')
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
                'n_samples': [int(v) for v in self.n_samples],
                'noise_a': [float(v) for v in self.noise_a],
                'peak_current_a': [float(v) for v in self.peak_current_a],
                'flow_weight': [float(v) for v in self.flow_weight]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> CurrentLoadModel:
        """Inverse of :meth:`to_dict`; raises ModelError on a missing key or bad value."""
        try:
            return cls(fins=tuple(str(f) for f in data['fins']),
                       idle_a=tuple(float(v) for v in data['idle_a']),
                       gain=tuple(float(v) for v in data['gain']),
                       residual_std_a=tuple(float(v) for v in data['residual_std_a']),
                       n_samples=tuple(int(v) for v in data['n_samples']),
                       noise_a=tuple(float(v) for v in data['noise_a']),
                       peak_current_a=tuple(float(v) for v in data['peak_current_a']),
                       flow_weight=tuple(float(v) for v in data.get('flow_weight', (1.0,) * len(FINS))))
        except KeyError as exc:
            raise ModelError(f'current load model: missing key {exc.args[0]!r}') from None
        except (TypeError, ValueError) as exc:
            raise ModelError(f'current load model: {exc}') from None


FLOW_WEIGHTS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
"""The inflow weights :func:`fit_current_model` tries per fin; the one with the least residual
is kept (a grid, so the fit stays a linear least squares per weight)."""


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
                      transient_s: float = 0.5, flow: np.ndarray | None = None) -> CurrentLoadModel:
    """Least-squares fit of ``I = c0 + c1 V^2 |command + k flow|`` per fin on healthy data, and its levels.

    The inflow weight ``k`` is the one of :data:`FLOW_WEIGHTS` with the least residual (1
    without ``flow``).

    Ticks inside start transients (:func:`transient_mask`) and rows with non-finite values
    are excluded.

    Parameters
    ----------
    currents : (N, 4) servo currents (A), FINS order
    commands : (N, 4) fin commands (rad)
    speed : (N,) vehicle speed through the water (m/s)
    rate_hz : tick rate of the rows (Hz), for the transient rule
    flow : (N, 4) inflow angle at each fin (rad); ``alpha = command + flow`` (None: zero)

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
    inflow = np.zeros_like(cmd) if flow is None else np.asarray(flow, dtype=float)
    weights = (1.0,) if flow is None else FLOW_WEIGHTS
    ok = np.isfinite(cur) & np.isfinite(cmd + inflow) & np.isfinite(spd)[:, None] & ~skip
    idle, gain, std, count, noise, peak, kept = [], [], [], [], [], [], []
    for i, fin in enumerate(FINS):
        m = ok[:, i]
        y = cur[m, i]
        if y.size < 10:
            raise ValueError(f'fit_current_model: fin {fin}: only {y.size} usable ticks (need 10)')
        best = None
        for k in weights:
            x = spd[m] ** 2 * np.abs(cmd[m, i] + k * inflow[m, i])
            c0, c1 = float(np.mean(y)), 0.0
            if np.ptp(x) > 0:
                a = np.column_stack([np.ones_like(x), x])
                (f0, f1), *_ = np.linalg.lstsq(a, y, rcond=None)
                if f1 > 0:
                    c0, c1 = float(f0), float(f1)
            sd = float(np.sqrt(np.sum((y - (c0 + c1 * x)) ** 2) / max(1, y.size - 2)))
            if best is None or sd < best[0] - 1e-12:
                best = (sd, c0, c1, k)
        sd, c0, c1, k = best
        idle.append(c0)
        gain.append(c1)
        std.append(sd)
        kept.append(float(k))
        count.append(int(y.size))
        both = m[1:] & m[:-1]                      # consecutive quiet ticks
        diffs = np.diff(cur[:, i])[both]
        mad = float(np.median(np.abs(diffs - np.median(diffs)))) if diffs.size else 0.0
        noise.append(1.4826 * mad / math.sqrt(2.0))
        peak.append(float(np.quantile(y, 0.999)))
    return CurrentLoadModel(FINS, tuple(idle), tuple(gain), tuple(std), tuple(count), tuple(noise), tuple(peak),
                            tuple(kept))
