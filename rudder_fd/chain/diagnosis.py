"""Fault events and the diagnosis latch; types, levels and actions come from :mod:`rudder_fd.faults`.

Table 1 of the paper (fault types, levels and recovery actions) is written down once, in
:mod:`rudder_fd.faults`; this module holds what the monitor makes of it over time.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from rudder_fd.faults import ACTION, LEVEL_OF, SEVERITY, FaultLevel, FaultType
from rudder_fd.fins import Direction, check_fin, sign_of


@dataclass(frozen=True, slots=True)
class FaultEvent:
    """One diagnosed fin fault.

    Attributes
    ----------
    type : fault type
    fin : fin name, one of :data:`rudder_fd.fins.FINS`
    direction : direction of a deflection (where the trailing edge went), None if unknown or
        not applicable (jam, blade off)
    level : Table 1 level, ``LEVEL_OF[type]``
    action : Table 1 recovery operation, ``ACTION[level]``
    t_detect_s : time of the detection (s, the monitor's clock)
    offset_deg_est : estimated deflection offset (deg, signed in the fin's convention), or None
    candidates : the types still open. A resolved event has its one type here; an
        *unresolved* one (``type`` None: the fin is known, the evidence cannot yet tell e.g. a
        stuck offset from a lost blade) has two or more, and takes the most severe
        candidate's level and action, so the vehicle never does less than it might have to.

    Use :meth:`make` to fill ``level`` and ``action`` from Table 1.
    """

    type: FaultType | None
    fin: str
    direction: Direction | None
    level: FaultLevel
    action: str
    t_detect_s: float
    offset_deg_est: float | None
    candidates: tuple[FaultType, ...] = ()

    def __post_init__(self) -> None:
        if self.type is None:
            cands = tuple(dict.fromkeys(FaultType(c) for c in self.candidates))
            if len(cands) < 2:
                raise ValueError('FaultEvent: an unresolved event needs two or more candidate types')
        else:
            object.__setattr__(self, 'type', FaultType(self.type))
            cands = (self.type,)
            if self.candidates and tuple(FaultType(c) for c in self.candidates) != cands:
                raise ValueError(f'FaultEvent: a resolved {self.type.value} event has no other candidates')
        object.__setattr__(self, 'candidates', cands)
        object.__setattr__(self, 'level', FaultLevel(self.level))
        check_fin(self.fin)
        if self.direction is not None:
            object.__setattr__(self, 'direction', Direction(self.direction))
            sign_of(self.fin, self.direction)
        want = max((LEVEL_OF[c] for c in cands), key=SEVERITY.__getitem__)
        if self.level is not want:
            raise ValueError(f'FaultEvent: a {self.type_name} fault is level {want.value}, not {self.level.value}')
        if self.action != ACTION[self.level]:
            raise ValueError(f'FaultEvent: the action of level {self.level.value} is '
                             f'{ACTION[self.level]!r}, not {self.action!r}')
        if not math.isfinite(self.t_detect_s):
            raise ValueError(f'FaultEvent: t_detect_s must be finite, got {self.t_detect_s}')

    @classmethod
    def make(cls, type: FaultType | str, fin: str, t_detect_s: float,
             direction: Direction | str | None = None,
             offset_deg_est: float | None = None) -> FaultEvent:
        """An event with its Table 1 level and action filled in."""
        kind = FaultType(type)
        level = LEVEL_OF[kind]
        return cls(kind, fin, None if direction is None else Direction(direction), level,
                   ACTION[level], float(t_detect_s),
                   None if offset_deg_est is None else float(offset_deg_est))

    @classmethod
    def unresolved(cls, candidates: tuple[FaultType, ...], fin: str, t_detect_s: float,
                   direction: Direction | str | None = None, offset_deg_est: float | None = None) -> FaultEvent:
        """Fin known, type open among ``candidates``: the most severe candidate's level and action."""
        cands = tuple(dict.fromkeys(FaultType(c) for c in candidates))
        level = max((LEVEL_OF[c] for c in cands), key=SEVERITY.__getitem__)
        return cls(None, fin, None if direction is None else Direction(direction), level, ACTION[level],
                   float(t_detect_s), None if offset_deg_est is None else float(offset_deg_est), cands)

    @property
    def resolved(self) -> bool:
        return self.type is not None

    @property
    def type_name(self) -> str:
        """``deflection`` ..., or ``deflection or blade_off`` while unresolved."""
        return self.type.value if self.type is not None else ' or '.join(c.value for c in self.candidates)

    @property
    def severity(self) -> int:
        """:data:`SEVERITY` of the level (larger is worse)."""
        return SEVERITY[self.level]

    def same_fault(self, other: FaultEvent) -> bool:
        """True if ``other`` names the same fin, type (or open candidates) and direction."""
        return ((self.type, self.candidates, self.fin, self.direction)
                == (other.type, other.candidates, other.fin, other.direction))

    def resolves(self, other: FaultEvent) -> bool:
        """True if this resolved event settles the unresolved ``other``: same fin, one of its candidates."""
        return (self.resolved and not other.resolved and self.fin == other.fin
                and self.type in other.candidates)

    def to_dict(self) -> dict[str, Any]:
        """Report format: type ('unresolved' while open), candidates, fin, direction, level, action,
        t_detect_s, offset_deg_est."""
        return {
            'type': self.type.value if self.type is not None else 'unresolved',
            'candidates': [c.value for c in self.candidates],
            'fin': self.fin,
            'direction': None if self.direction is None else self.direction.value,
            'level': self.level.value,
            'action': self.action,
            't_detect_s': self.t_detect_s,
            'offset_deg_est': self.offset_deg_est,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FaultEvent:
        """Inverse of :meth:`to_dict` (level and action are checked against Table 1)."""
        try:
            kind = None if data['type'] == 'unresolved' else FaultType(data['type'])
            return cls(kind, str(data['fin']),
                       None if data['direction'] is None else Direction(data['direction']),
                       FaultLevel(data['level']), str(data['action']), float(data['t_detect_s']),
                       None if data['offset_deg_est'] is None else float(data['offset_deg_est']),
                       tuple(FaultType(c) for c in data.get('candidates', ()) if kind is None))
        except KeyError as exc:
            raise ValueError(f'fault event: missing key {exc.args[0]!r}') from None


class DiagnosisLatch:
    """Holds the current diagnosis from per-tick evidence.

    Rules, evaluated on every :meth:`update`:

    * the first report latches a fault;
    * a report of a more severe level replaces the latched fault (jam > blade off > deflection);
    * a resolved report that settles a latched *unresolved* fault (same fin, one of its
      candidate types) replaces it, whatever its level: the type is now known;
    * a report of the same fault (fin, type, direction) refreshes it: the detection time stays
      the first one, the offset estimate is the latest one that is not None;
    * a report of an equal or less severe, different fault does not replace the latched one
      (the first report wins, so the latch does not flip between isolation candidates), but it
      counts as evidence of a fault;
    * the latch clears once ``clear_s`` seconds of judged ticks have passed without any
      evidence; ticks on which the chain cannot judge (stale inputs, windows still filling:
      ``judged=False``) neither clear nor count: a fault is never cleared for want of data;
    * :meth:`restart` (the clock jumped: a new time base) keeps the latched fault, marked
      :attr:`rechecking` until fresh evidence confirms it or ``clear_s`` of judged ticks
      without evidence clear it.

    Parameters
    ----------
    clear_s : seconds without evidence before the latch clears (> 0)

    Attributes
    ----------
    events : every distinct latched event in order: a new one when the latched fin, type or
        direction changes, or when a fault is latched again after a clear. The last entry is
        the latched fault while one is latched (with its latest offset estimate).
    """

    def __init__(self, clear_s: float = 30.0) -> None:
        if not (math.isfinite(clear_s) and clear_s > 0):
            raise ValueError(f'DiagnosisLatch: clear_s must be > 0, got {clear_s}')
        self.clear_s = float(clear_s)
        self.events: list[FaultEvent] = []
        self._latched: FaultEvent | None = None
        self._quiet_s = 0.0          # judged time without evidence since the latest evidence
        self._last_t = -math.inf
        self.rechecking = False
        """True while a fault latched before a restart of time awaits fresh evidence."""

    @property
    def latched(self) -> FaultEvent | None:
        """The currently latched fault, or None."""
        return self._latched

    def reset(self) -> None:
        """Forget the latched fault, the event history and the clock."""
        self.events.clear()
        self._latched = None
        self._quiet_s = 0.0
        self._last_t = -math.inf
        self.rechecking = False

    def restart(self) -> None:
        """A new time base (the clock jumped back): forget the clock, keep the latched fault (re-checking)
        and the events."""
        self._quiet_s = 0.0
        self._last_t = -math.inf
        self.rechecking = self._latched is not None

    def update(self, t: float, evidence: FaultEvent | None, judged: bool = True) -> FaultEvent | None:
        """Feed one tick.

        Parameters
        ----------
        t : time of the tick (s); must not go backwards
        evidence : the fault this tick's detectors report, or None
        judged : False when the chain could not judge this tick (stale inputs, warm-up): its
            time does not count toward clearing

        Returns
        -------
        The latched fault after this tick, or None.
        """
        if t < self._last_t:
            raise ValueError(f'DiagnosisLatch: time went backwards ({t} < {self._last_t})')
        dt = t - self._last_t if math.isfinite(self._last_t) else 0.0
        self._last_t = t
        latched = self._latched
        if evidence is None:
            if latched is not None and judged:
                self._quiet_s += dt
                if self._quiet_s >= self.clear_s:
                    self._latched = None
                    self.rechecking = False
            return self._latched
        self._quiet_s = 0.0
        if latched is None or evidence.severity > latched.severity or evidence.resolves(latched):
            self.rechecking = False              # a new verdict, from fresh evidence
        elif latched.same_fault(evidence):
            self.rechecking = False              # confirmed
        if latched is None or evidence.severity > latched.severity or evidence.resolves(latched):
            self._latched = evidence
            self.events.append(evidence)
        elif (latched.same_fault(evidence) and evidence.offset_deg_est is not None
              and evidence.offset_deg_est != latched.offset_deg_est):
            self._latched = replace(latched, offset_deg_est=evidence.offset_deg_est)
            self.events[-1] = self._latched
        return self._latched
