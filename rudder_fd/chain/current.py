"""Rudder jam and blade off from the fin servo currents (the paper's sections 3.5.1-3.5.2, 4.3.1-4.3.2)."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rudder_fd.faults import FaultType
from rudder_fd.fins import FINS

from rudder_fd.chain.current_model import _EPS_S, CurrentLoadModel, _positive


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
        # a judged tick with at least this share of the expected load shows the blade is there
        self.blade_present_ratio = 0.6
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
        self._loaded_t = [-math.inf] * n         # last judged tick with the blade clearly loaded (s)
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
                if amps - self._idle[i] >= self.blade_present_ratio * expected:
                    self._loaded_t[i] = t
        return tuple(self._state)

    def blade_loaded_since(self, fin: str, t0: float) -> bool:
        """True if a judged tick at or after ``t0`` showed ``fin``'s blade carrying its load
        (at least ``blade_present_ratio`` of the expected): the blade is there."""
        return self._loaded_t[FINS.index(fin)] >= t0
