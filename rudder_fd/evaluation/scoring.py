"""Strict scoring of the benchmark's runs, and the 95 % intervals beside every rate.

A fault run is **correct** when the first diagnosis after the fault that names a type (an
"unresolved" verdict, fin known and type open, does not count either way) comes within
:data:`~rudder_fd.evaluation.suite.WINDOW_S` and has the right type, fin and, for a
deflection, direction: the recovery action depends on all three. Blade damage (loss of
effectiveness) is Table 1's Small fault with deflection; a deflection or damage verdict on
the right fin counts for it (it has no direction).

**Wrong action**: that first named diagnosis recommends another Table 1 action than the
fault's (a lost blade reported as a deflection, a deflection as a jam ...). **Missed**: no
named diagnosis within the window.

Delays run from the onset for deflection and damage; for jam and blade off from when the
fault becomes observable: the fin commanded at least :data:`OBSERVABLE_DEG` away from where
it stuck (jam) or from zero (blade off). A run whose fault never becomes observable is left
out and counted as such.

False alarms: every diagnosis on a healthy mission, per hour of it.
"""
from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Final

import numpy as np

from rudder_fd.faults import ACTION, LEVEL_OF, FaultType

OBSERVABLE_DEG: Final[float] = 3.0
Z95: Final[float] = 1.959963984540054


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n`` (95 % by default); (nan, nan) for n = 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def poisson_rate_interval(k: int, exposure: float) -> tuple[float, float]:
    """Exact (Garwood) 95 % interval of a Poisson rate ``k / exposure`` (false alarms per hour)."""
    from scipy.stats import chi2

    if exposure <= 0:
        return (math.nan, math.nan)
    lo = 0.0 if k == 0 else chi2.ppf(0.025, 2 * k) / 2.0
    hi = chi2.ppf(0.975, 2 * k + 2) / 2.0
    return (float(lo) / exposure, float(hi) / exposure)


def observable_time(truth: Mapping[str, Any], t: np.ndarray, commands: np.ndarray) -> float | None:
    """When a jam or a lost blade first shows: the fin commanded >= 3 deg from where it sticks / from 0.

    Parameters
    ----------
    truth : the fault of truth.json (fin, type, onset_s, jam_angle_deg)
    t : (N,) command times (s); commands : (N, 4) fin commands (rad, FINS order)
    """
    from rudder_fd.fins import FINS

    kind = truth['type']
    onset = float(truth['onset_s'])
    if kind not in ('jam', 'blade_off'):
        return onset
    i = FINS.index(truth['fin'])
    ref = math.radians(float(truth.get('jam_angle_deg') or 0.0)) if kind == 'jam' else 0.0
    after = t >= onset
    hit = np.flatnonzero(after & (np.abs(commands[:, i] - ref) >= math.radians(OBSERVABLE_DEG)))
    return float(t[hit[0]]) if hit.size else None


def _matches(event: Mapping[str, Any], truth: Mapping[str, Any]) -> bool:
    kind = truth['type']
    if event['fin'] != truth['fin']:
        return False
    if kind == FaultType.LOSS_OF_EFFECTIVENESS.value:
        return event['type'] in (FaultType.DEFLECTION.value, FaultType.LOSS_OF_EFFECTIVENESS.value)
    if event['type'] != kind:
        return False
    return kind != FaultType.DEFLECTION.value or event.get('direction') == truth.get('direction')


def score_fault_run(run: Any, truth: Mapping[str, Any], events: Sequence[Mapping[str, Any]],
                    observable_s: float | None, window_s: float) -> dict[str, Any]:
    """One fault run's verdict (see the module docstring)."""
    onset = float(truth['onset_s'])
    out: dict[str, Any] = {'label': run.label, 'family': run.family, 'kind': run.kind, 'degrees': run.degrees,
                           'fin': truth['fin'], 'direction': truth.get('direction'), 'onset_s': onset,
                           'observable_s': observable_s,
                           'alarms_before_onset': sum(1 for e in events if e['t_detect_s'] < onset)}
    if observable_s is None:
        out['outcome'] = 'not_observable'
        return out
    start = observable_s
    named = [e for e in events if e['t_detect_s'] >= onset and e.get('type') not in (None, 'unresolved')]
    first_any = next((e for e in events if e['t_detect_s'] >= onset), None)
    out['first_alarm_delay_s'] = None if first_any is None else first_any['t_detect_s'] - start
    first = named[0] if named else None
    if first is None or first['t_detect_s'] > start + window_s:
        out['outcome'] = 'missed'
        out['first_named'] = None if first is None else _short(first)
        return out
    out['first_named'] = _short(first)
    out['delay_s'] = max(0.0, first['t_detect_s'] - start)
    truth_action = ACTION[LEVEL_OF[FaultType(truth['type'])]]
    if _matches(first, truth):
        out['outcome'] = 'correct'
    elif first['action'] != truth_action:
        out['outcome'] = 'wrong_action'
    else:
        out['outcome'] = 'wrong_fin_or_direction'
    if truth['type'] == FaultType.DEFLECTION.value and out['outcome'] == 'correct' and first.get('offset_deg_est') is not None:
        final = [e for e in named if _matches(e, truth)][-1]
        if final.get('offset_deg_est') is not None:
            out['offset_error_deg'] = abs(final['offset_deg_est'] - truth['offset_deg'])
    return out


def _short(event: Mapping[str, Any]) -> str:
    direction = f' {event["direction"]}' if event.get('direction') else ''
    return f'{event["type"]} {event["fin"]}{direction} @{event["t_detect_s"]:.1f}'


def aggregate(rows: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Counts, rates with Wilson intervals and delays of a group of scored fault runs."""
    rows = list(rows)
    judged = [r for r in rows if r['outcome'] != 'not_observable']
    n = len(judged)
    count = {k: sum(r['outcome'] == k for r in judged)
             for k in ('correct', 'wrong_action', 'wrong_fin_or_direction', 'missed')}
    delays = sorted(r['delay_s'] for r in judged if r['outcome'] == 'correct')
    errors = [r['offset_error_deg'] for r in judged if 'offset_error_deg' in r]
    return {'runs': len(rows), 'judged': n, 'not_observable': len(rows) - n, **count,
            'correct_rate': count['correct'] / n if n else None, 'correct_ci': wilson(count['correct'], n),
            'wrong_action_rate': count['wrong_action'] / n if n else None,
            'wrong_action_ci': wilson(count['wrong_action'], n),
            'median_delay_s': statistics.median(delays) if delays else None,
            'p90_delay_s': float(np.percentile(delays, 90)) if delays else None,
            'max_delay_s': delays[-1] if delays else None,
            'offset_error_median_deg': statistics.median(errors) if errors else None,
            'alarms_before_onset': sum(r['alarms_before_onset'] for r in rows),
            'failures': [f'{r["label"]}: {r["outcome"]} ({r.get("first_named")})' for r in judged
                         if r['outcome'] != 'correct']}


def false_alarms(reports: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """False alarms per hour over healthy missions, with the exact Poisson interval."""
    reports = list(reports)
    hours = sum(r['duration_s'] for r in reports) / 3600.0
    events = [f'{r["label"]}: {_short(e)}' for r in reports for e in r['events']]
    k = len(events)
    return {'events': k, 'hours': hours, 'per_hour': k / hours if hours else None,
            'per_hour_ci': poisson_rate_interval(k, hours), 'list': events}
