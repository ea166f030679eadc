"""Offline analysis results: tick records -> ``report.json`` and figures like the paper's.

``report.json`` (format version 1, stable; other tools read it)::

    {
      "format": 1,
      "bag": "...", "model": "...", "method": "svd-lstm", "detector": "cusum",
      "duration_s": 600.0, "ticks": 6000, "rate_hz": 10.0,
      "channels": {                      # residual = measured - predicted, on ticks with a prediction
        "pitch":    {"unit": "deg",     "mae": .., "rmse": .., "outside_share": ..,
                     "outside_share_after_onset": .. or null},
        "roll":     {"unit": "deg", ...},
        "yaw_acc":  {"unit": "deg/s^2", ...},
        "yaw_rate": {"unit": "deg/s", ...}},
      "events": [{"type": "deflection" | "blade_off" | "jam",
                  "fin": "top" | "bottom" | "port" | "starboard",
                  "direction": "port" | "starboard" | "up" | "down" | null,
                  "level": "Small" | "Middle" | "Large", "action": "...",
                  "t_detect_s": 312.4, "offset_deg_est": -14.1 or null}],
      "final": {"status": "WARN", "level": "Small", "action": "...", "fault": {event} or null},
      "stale_ticks": 0, "warmup_ticks": 40, "dropped_messages": {"ahrs": 0, ...},
      "rejected_nonfinite": {...}, "truth": [faults of truth.json] or null
    }

``outside_share`` is the share of ticks whose residual lies outside the adaptive threshold;
``outside_share_after_onset`` the same after the first true fault onset (the paper's
"diagnosis accuracy" of Tables 6-7, a per-sample figure, not a detection metric). Times are
seconds from the bag start.

Figures: ``prediction.png`` (measured vs predicted pitch, roll, yaw acceleration, as Fig. 10),
``residuals.png`` (residuals inside the +-threshold band, as Figs. 14 and 16) and
``timeline.png`` (fault level over time with the detected events and the true onsets).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rudder_fd.chain.monitor import CHANNELS, Status, TickRecord

REPORT_FORMAT = 1
UNITS = {'pitch': 'deg', 'roll': 'deg', 'yaw_acc': 'deg/s^2', 'yaw_rate': 'deg/s'}
LEVEL_Y = {'Normal': 0, 'Small': 1, 'Middle': 2, 'Large': 3}


@dataclass
class TickLog:
    """Collects :class:`TickRecord` rows into arrays (pass ``append`` as the monitor's on_tick)."""

    t: list[float] = field(default_factory=list)
    measured: list[np.ndarray] = field(default_factory=list)
    predicted: list[np.ndarray] = field(default_factory=list)
    residual: list[np.ndarray] = field(default_factory=list)
    threshold: list[np.ndarray] = field(default_factory=list)
    status: list[str] = field(default_factory=list)
    level: list[str] = field(default_factory=list)

    def append(self, rec: TickRecord) -> None:
        self.t.append(rec.t)
        self.measured.append(rec.measured)
        self.predicted.append(rec.predicted)
        self.residual.append(rec.residual)
        self.threshold.append(rec.threshold)
        self.status.append(rec.diagnosis.status.value)
        self.level.append(rec.diagnosis.level.value)

    def arrays(self) -> dict[str, np.ndarray]:
        """t (N,), measured / predicted / residual / threshold (N, 4), status and level (N,)."""
        empty = np.zeros((0, 4))
        return {
            't': np.array(self.t),
            'measured': np.array(self.measured) if self.measured else empty,
            'predicted': np.array(self.predicted) if self.predicted else empty,
            'residual': np.array(self.residual) if self.residual else empty,
            'threshold': np.array(self.threshold) if self.threshold else empty,
            'status': np.array(self.status), 'level': np.array(self.level)}


def channel_stats(a: dict[str, np.ndarray], onset_s: float | None) -> dict[str, dict[str, Any]]:
    """MAE, RMSE (in degrees) and the share outside the threshold per channel, on judged ticks
    (neither warming up nor stale)."""
    out: dict[str, dict[str, Any]] = {}
    no_verdict = (Status.WARMUP.value, Status.STALE.value)
    warm = ~np.isin(a['status'], no_verdict) if a['status'].size else np.zeros(0, bool)
    res, thr, t = a['residual'], a['threshold'], a['t']
    for i, name in enumerate(CHANNELS):
        if res.shape[0] == 0 or not (warm & np.isfinite(res[:, i])).any():
            out[name] = {'unit': UNITS[name], 'mae': None, 'rmse': None, 'outside_share': None,
                         'outside_share_after_onset': None}
            continue
        judged = warm & np.isfinite(res[:, i])       # ticks without residuals (a restart) left out
        r = np.degrees(res[judged, i])
        outside = np.abs(res[judged, i]) > thr[judged, i]
        after = None
        if onset_s is not None:
            sel = t[judged] >= onset_s
            after = float(outside[sel].mean()) if sel.any() else None
        out[name] = {'unit': UNITS[name], 'mae': float(np.mean(np.abs(r))),
                     'rmse': float(np.sqrt(np.mean(r * r))), 'outside_share': float(outside.mean()),
                     'outside_share_after_onset': after}
    return out


def write_report(path: Path, report: dict[str, Any]) -> None:
    """Write ``report.json`` (indent 2); NaN becomes null."""
    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    path.write_text(json.dumps(clean(report), indent=2, allow_nan=False) + '\n', encoding='utf-8')


def write_figures(out_dir: Path, a: dict[str, np.ndarray], events: list[dict[str, Any]],
                  onsets: list[float], title: str) -> list[Path]:
    """Draw prediction.png, residuals.png and timeline.png into ``out_dir``; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = a['t']
    if t.size == 0:
        return []
    paths = []
    deg = np.degrees
    labels = {'pitch': 'pitch (deg)', 'roll': 'roll (deg)', 'yaw_acc': 'yaw acc. (deg/s$^2$)',
              'yaw_rate': 'yaw rate (deg/s)'}

    def mark(ax):
        for onset in onsets:
            ax.axvline(onset, color='tab:red', lw=1.0, ls='--')
        for ev in events:
            ax.axvline(ev['t_detect_s'], color='tab:purple', lw=1.0, ls=':')

    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for ax, i, name in zip(axes, range(3), CHANNELS[:3]):
        ax.plot(t, deg(a['measured'][:, i]), lw=0.7, label='measured (denoised)')
        ax.plot(t, deg(a['predicted'][:, i]), lw=0.7, label='predicted')
        ax.set_ylabel(labels[name])
        mark(ax)
    axes[0].legend(loc='upper right', fontsize=8)
    axes[0].set_title(f'{title}: prediction vs measurement (cf. the paper\'s Fig. 10)')
    axes[-1].set_xlabel('time from bag start (s)')
    fig.tight_layout()
    paths.append(out_dir / 'prediction.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for ax, i, name in zip(axes, range(4), CHANNELS):
        thr = deg(a['threshold'][:, i])
        ax.fill_between(t, -thr, thr, color='tab:green', alpha=0.2, lw=0, label='+-adaptive threshold')
        ax.plot(t, deg(a['residual'][:, i]), lw=0.7, color='tab:blue', label='residual')
        ax.set_ylabel(labels[name])
        lim = np.nanpercentile(np.abs(deg(a['residual'][:, i])), 99.5) if t.size else 1.0
        ax.set_ylim(-1.5 * max(lim, np.nanmedian(thr)), 1.5 * max(lim, np.nanmedian(thr)))
        mark(ax)
    axes[0].legend(loc='upper right', fontsize=8)
    axes[0].set_title(f'{title}: residuals and adaptive threshold (cf. Figs. 14, 16); '
                      'red: true onset, purple: detection')
    axes[-1].set_xlabel('time from bag start (s)')
    fig.tight_layout()
    paths.append(out_dir / 'residuals.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(1, 1, figsize=(10, 2.8))
    ax.step(t, [LEVEL_Y.get(v, 0) for v in a['level']], where='post', color='tab:orange')
    stale = a['status'] == Status.STALE.value
    if stale.any():
        ax.fill_between(t, 0, 3, where=stale, color='grey', alpha=0.3, step='post', label='STALE')
        ax.legend(loc='upper left', fontsize=8)
    ax.set_yticks(range(4), list(LEVEL_Y))
    ax.set_ylim(-0.3, 3.3)
    for ev in events:
        ax.annotate(f"{ev['fin']} {ev['type']}" + (f" {ev['direction']}" if ev['direction'] else ''),
                    (ev['t_detect_s'], LEVEL_Y[ev['level']]), textcoords='offset points', xytext=(4, 4),
                    fontsize=8)
    mark(ax)
    ax.set_xlabel('time from bag start (s)')
    ax.set_title(f'{title}: fault level (Table 1)')
    fig.tight_layout()
    paths.append(out_dir / 'timeline.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
