"""Fault events and the diagnosis latch; types, levels and actions come from :mod:`rudder_fd.faults`.

Table 1 of the paper:

============  ===============================================  ==========================================
Fault state   Fault types                                      Recovery operation
============  ===============================================  ==========================================
Normal        rudder healthy                                   continue to work
Small         blade deflection failure or surface damage       continue to work and wait for the
                                                               emergent cooperation
Middle        the rudder blade falls off                       continue to work and let the AUV surface
                                                               using the thrusters
Large         rudder jam                                       turn off the power supply and let the AUV
                                                               surface using its own buoyancy
============  ===============================================  ==========================================

Loss of effectiveness (blade damage) is reported as a deflection, as the paper does ("no
distinction will be made").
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

    Use :meth:`make` to fill ``level`` and ``action`` from Table 1.
    """

    type: FaultType
    fin: str
    direction: Direction | None
    level: FaultLevel
    action: str
    t_detect_s: float
    offset_deg_est: float | None

    def __post_init__(self) -> None:
        object.__setattr__(self, 'type', FaultType(self.type))
        object.__setattr__(self, 'level', FaultLevel(self.level))
        check_fin(self.fin)
        if self.direction is not None:
            object.__setattr__(self, 'direction', Direction(self.direction))
            sign_of(self.fin, self.direction)
        if self.level is not LEVEL_OF[self.type]:
            raise ValueError(f'FaultEvent: a {self.type.value} fault is level '
                             f'{LEVEL_OF[self.type].value}, not {self.level.value}')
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

    @property
    def severity(self) -> int:
        """:data:`SEVERITY` of the level (larger is worse)."""
        return SEVERITY[self.level]

    def same_fault(self, other: FaultEvent) -> bool:
        """True if ``other`` names the same fin, type and direction (times and estimates aside)."""
        return (self.type, self.fin, self.direction) == (other.type, other.fin, other.direction)

    def to_dict(self) -> dict[str, Any]:
        """Report format: type, fin, direction (value or None), level, action, t_detect_s, offset_deg_est."""
        return {
            'type': self.type.value,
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
            return cls(FaultType(data['type']), str(data['fin']),
                       None if data['direction'] is None else Direction(data['direction']),
                       FaultLevel(data['level']), str(data['action']), float(data['t_detect_s']),
                       None if data['offset_deg_est'] is None else float(data['offset_deg_est']))
        except KeyError as exc:
            raise ValueError(f'fault event: missing key {exc.args[0]!r}') from None


class DiagnosisLatch:
    """Holds the current diagnosis from per-tick evidence.

    Rules, evaluated on every :meth:`update`:

    * the first report latches a fault;
    * a report of a more severe level replaces the latched fault (jam > blade off > deflection);
    * a report of the same fault (fin, type, direction) refreshes it: the detection time stays
      the first one, the offset estimate is the latest one that is not None;
    * a report of an equal or less severe, different fault does not replace the latched one
      (the first report wins, so the latch does not flip between isolation candidates), but it
      counts as evidence of a fault;
    * the latch clears once ``clear_s`` seconds have passed without any evidence.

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
        self._last_evidence_t = -math.inf
        self._last_t = -math.inf

    @property
    def latched(self) -> FaultEvent | None:
        """The currently latched fault, or None."""
        return self._latched

    def reset(self) -> None:
        """Forget the latched fault, the event history and the clock."""
        self.events.clear()
        self._latched = None
        self._last_evidence_t = -math.inf
        self._last_t = -math.inf

    def restart(self) -> None:
        """A new time base (the clock jumped back): forget the latched fault and the clock, keep the events."""
        self._latched = None
        self._last_evidence_t = -math.inf
        self._last_t = -math.inf

    def update(self, t: float, evidence: FaultEvent | None) -> FaultEvent | None:
        """Feed one tick.

        Parameters
        ----------
        t : time of the tick (s); must not go backwards
        evidence : the fault this tick's detectors report, or None

        Returns
        -------
        The latched fault after this tick, or None.
        """
        if t < self._last_t:
            raise ValueError(f'DiagnosisLatch: time went backwards ({t} < {self._last_t})')
        self._last_t = t
        latched = self._latched
        if evidence is None:
            if latched is not None and t - self._last_evidence_t >= self.clear_s:
                self._latched = None
            return self._latched
        self._last_evidence_t = t
        if latched is None or evidence.severity > latched.severity:
            self._latched = evidence
            self.events.append(evidence)
        elif (latched.same_fault(evidence) and evidence.offset_deg_est is not None
              and evidence.offset_deg_est != latched.offset_deg_est):
            self._latched = replace(latched, offset_deg_est=evidence.offset_deg_est)
            self.events[-1] = self._latched
        return self._latched
