"""Rudder jam and blade off from the fin servo currents (the paper's sections 3.5.1-3.5.2, 4.3.1-4.3.2)."""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rudder_fd.faults import FaultType
from rudder_fd.fins import FINS

from rudder_fd.chain.current_model import _EPS_S, CurrentLoadModel, _positive

PARTNER_PEAK_MARGIN = 1.5
"""A partner drawing more than this many times the largest healthy current may be stalled
(jammed): its load says nothing of a blade."""

PARTNER_LOAD_MARGIN = 4.0
"""A partner carrying more than this many times the load its own command and inflow give it
(the fitted load model, plus the measurability floor) may be deflected itself: a blade
compared with it would read unloaded though it is sound. Chosen on the development set: 2
refused most sound partners of lost blades (the inflow the sensors cannot see moves a healthy
fin's load well off the model), 4 kept the remus100 blade-off runs as they were."""

JUDGED_SHARE = 0.8
"""A blade is judged over ``JUDGED_SHARE * blade_off_hold_s`` worth of judged ticks (loads
measurable, no start transient): averaging over them keeps the current sensor's noise out of
the verdict."""

SPAN_SHARE = 0.5
"""A lost blade must read unloaded while both its command and its load angle
(:meth:`CurrentFaultDetector.load_angle`: the command plus the fitted share of the inflow,
which the expected load follows) span this share of their largest value (or
``blade_span_deg`` if more; the command is known exactly, the inflow only estimated, and a
turn's inflow can take back the command's travel or add to it): a blade stuck where it has no lift
at load angle ``a0`` reads a tick load below ``r = blade_off_ratio`` times the expected only for
angles between ``a0 / (1 + r)`` and ``a0 / (1 - r)``, a span of ``2 r / (1 + r)`` (0.26 for
r = 0.15) of the largest of them; about twice that, since the inflow the sensors cannot see and the
current's noise widen it (a deflected fin held near zero angle of attack by the autopilot's
compensation read unloaded over 0.4 of its command on the development set)."""

JUDGED_AGE_HOLDS = 4.0
"""The judged ticks of one verdict lie within this many ``blade_off_hold_s`` of each other: in
a fast manoeuvre (a yaw oscillation after a lost rudder blade) most ticks are transients or
beyond the pair test's angles, and the few judged ones between them still add up."""

#: Where the pair test does not apply, the load model takes the fin's inflow estimate as it is
#: once it has held within this many degrees (peak to peak) for this many seconds: the estimate's
#: sway and heave are 5 s means (``FLOW_TIME_S``), so after a hard manoeuvre it lags the water by
#: several degrees; while it swings, any inflow within its range widened by that range is
#: possible (``CurrentFaultDetector._inflow_readings``). Chosen, not tuned: the time is the
#: inflow's time constant (s), the spread (deg) under the 3 deg a blade judged alone must be
#: loaded by.
MODEL_STEADY_S = 5.0
MODEL_STEADY_DEG = 2.0
#: A gap of this many seconds between ticks (stale inputs; ten ticks at the 10 Hz monitor rate)
#: starts the inflow's steadiness afresh. Chosen, not tuned.
MODEL_GAP_S = 1.0


@dataclass(frozen=True, slots=True)
class CurrentEvidence:
    """A current-based finding on one fin.

    Attributes
    ----------
    fin : fin name
    type : FaultType.JAM or FaultType.BLADE_OFF
    onset_s : time of the first tick of the evidence (s)
    detect_s : time the evidence had been held long enough (s)
    resolved : False for a blade unloaded at one command only (held ``blade_long_s`` without the
        command moving enough): lost, or stuck near zero angle of attack, the current cannot say
    """

    fin: str
    type: FaultType
    onset_s: float
    detect_s: float
    resolved: bool = True


class CurrentFaultDetector:
    """Rudder jam and blade off from the servo currents, per fin (sections 3.5.1-3.5.2, 4.3.1-4.3.2).

    * Jam: the current stays at or above the jam level for ``jam_hold_s`` (the paper: 2 s):
      ``stall_fraction`` of the servo's stall current where the vehicle file gives it, else
      ``jam_over_peak`` times the largest current a healthy servo drew (fitted, in the model).
      Start transients (about 1 A on the Sailfish-210) stay far below either.
    * Blade off: over the last ``JUDGED_SHARE * blade_off_hold_s`` worth of judged ticks (all
      within ``JUDGED_AGE_HOLDS * blade_off_hold_s``) the measured *load* current ``I - c0``
      sums to less than ``blade_off_ratio`` times the load the fin should carry (a blade
      deflected to near zero angle of attack still carries a little; a lost one none), and
      keeps doing so while its command and load angle span ``blade_span_deg`` (or
      :data:`SPAN_SHARE` of them; only ticks past a transient whose expected load stands clear
      of the fit's residual spread widen the span); held ``blade_long_s`` without the span, the
      finding is unresolved. What the fin should carry comes
      from its pair partner (the fin the autopilot moves with it): that fin's load scaled by
      the two blades' angles of attack, since both see the same water and flow the sensors
      cannot see (currents, waves) moves both alike. Both blades must be clearly loaded
      (``min_angle_deg``) and comparable: commanded alike with alike inflow estimates (both
      meet the same water and stall alike, up to the fin limit; such a pair is compared in its
      servos' start transients too, whose currents add to both alike), or with angles of attack of one sign within a factor
      of ``max_angle_ratio`` and clear of stall (at most ``max_angle_share`` of the fin limit;
      the partner's load is then scaled by their ratio, as a lift load is linear in it); and
      the partner must not be
      stalled itself (its current within the healthy peak) nor carry far more than its own
      angle gives it (:data:`PARTNER_LOAD_MARGIN`: a deflected partner). Without partners the
      load model's ``c1 V^2 |alpha|`` is used. With partners, where the pair cannot be compared
      (a roll loop commands it apart, or the partner cannot say), the load model judges the
      blade alone, but only where it is loaded by ``model_min_angle_deg`` or more under every
      reading of its angle (its command, with and without a known offset, with and without all
      its inflow; the smallest sets the expected load); while the inflow estimate swings
      (:data:`MODEL_STEADY_S`), under every inflow within its recent range widened by that range,
      so only a blade commanded well beyond the manoeuvre's inflow is judged. A tick only counts
      when the expected load is clearly measurable: ``min_expected_sigmas`` times the current
      sensor's fitted noise. The unresolved finding (unloaded at one command) needs more where
      the load model alone set the expected load (no comparable partner): that many times the
      fit's residual spread too (``residual_std_a``: near a fin's trim angle the fit is only
      that good). Ticks within ``transient_s`` of a command change larger than
      ``transient_deg`` are skipped (the start spike is there even without a blade, and the
      servo has not reached the command yet). Once detected, the finding stands until the
      judged ticks contradict it.

    Parameters
    ----------
    rate_hz : monitor rate (Hz), for the record; durations are measured on the injected tick
        times, so irregular ticks (bag replay) are timed right
    load_model : healthy current model (fitted), or None to run the jam rule only
    stall_a : locked-rotor current (A) from the vehicle file, or None
    fin_max_deg : the fin limit (deg, vehicle file)
    stall_fraction, jam_over_peak : the jam level (see above)
    jam_hold_s : how long the stall current must last (s)
    blade_off_hold_s : how long the missing load must last (s)
    blade_off_ratio : measured / expected load below which the blade is taken as gone
    min_expected_sigmas : the measurability of the expected load (in sensor noise sigmas)
    transient_deg : command change per tick that starts a transient (deg)
    transient_s : length of the skipped transient (s)
    partners : per fin, its pair partner (from the fitted allocation), or None
    min_angle_deg, max_angle_share, partner_deg, partner_share, max_angle_ratio : where the pair
        test applies
    model_min_angle_deg : with partners, where the pair cannot be compared, the load model judges
        a blade at this load angle or more (deg); None: there only the pair test judges
    blade_span_deg, blade_long_s : the missing load must hold while the fin's command and load
        angle span this much (deg; or :data:`SPAN_SHARE` of their largest value if more): a blade stuck near
        zero angle of attack looks unloaded too, but only near that angle. Held this long (s)
        without the span, the finding is unresolved (``resolved=False``)
    """

    def __init__(self, rate_hz: float, *, load_model: CurrentLoadModel | None,
                 stall_a: float | None = None, fin_max_deg: float = 40.0, stall_fraction: float = 0.9,
                 jam_over_peak: float = 2.0, jam_hold_s: float = 2.0,
                 blade_off_hold_s: float = 1.5, blade_off_ratio: float = 0.15,
                 min_expected_sigmas: float = 3.0,
                 transient_deg: float = 1.0, transient_s: float = 0.5,
                 partners: Sequence[int] | None = None, min_angle_deg: float = 3.0,
                 max_angle_share: float = 0.5, partner_deg: float = 1.0, partner_share: float = 0.2,
                 blade_span_deg: float = 3.0, blade_long_s: float = 8.0,
                 max_angle_ratio: float = 1.5, model_min_angle_deg: float | None = 3.0) -> None:
        self.rate_hz = _positive('CurrentFaultDetector: rate_hz', rate_hz)
        self.partners = None if partners is None else [int(j) for j in partners]
        self.partner_min_angle_rad = math.radians(_positive('CurrentFaultDetector: min_angle_deg', min_angle_deg))
        self.partner_max_angle_rad = math.radians(max_angle_share * _positive('fin_max_deg', fin_max_deg))
        self.partner_rad = math.radians(_positive('CurrentFaultDetector: partner_deg', partner_deg))
        self.blade_span_rad = math.radians(_positive('CurrentFaultDetector: blade_span_deg', blade_span_deg))
        self.blade_long_s = _positive('CurrentFaultDetector: blade_long_s', blade_long_s)
        self.partner_share = float(partner_share)
        if not max_angle_ratio >= 1:
            raise ValueError(f'CurrentFaultDetector: max_angle_ratio must be >= 1, got {max_angle_ratio}')
        self.max_angle_ratio = float(max_angle_ratio)
        self.model_min_angle_rad = (None if model_min_angle_deg is None else
                                    math.radians(_positive('CurrentFaultDetector: model_min_angle_deg',
                                                           model_min_angle_deg)))
        # a judged tick with at least this share of the expected load shows the blade is there
        self.blade_present_ratio = 0.6
        if not 0 < stall_fraction <= 1:
            raise ValueError(f'CurrentFaultDetector: stall_fraction must be in (0, 1], got {stall_fraction}')
        if not 0 < blade_off_ratio < 1:
            raise ValueError(f'CurrentFaultDetector: blade_off_ratio must be in (0, 1), got {blade_off_ratio}')
        self.stall_a = None if stall_a is None else _positive('CurrentFaultDetector: stall_a', stall_a)
        self.stall_fraction = float(stall_fraction)
        self.jam_hold_s = _positive('CurrentFaultDetector: jam_hold_s', jam_hold_s)
        self.blade_off_hold_s = _positive('CurrentFaultDetector: blade_off_hold_s', blade_off_hold_s)
        self.blade_off_ratio = float(blade_off_ratio)
        if not (math.isfinite(min_expected_sigmas) and min_expected_sigmas >= 0):
            raise ValueError(f'CurrentFaultDetector: min_expected_sigmas must be >= 0, got {min_expected_sigmas}')
        self.transient_rad = math.radians(_positive('CurrentFaultDetector: transient_deg', transient_deg))
        self.transient_s = _positive('CurrentFaultDetector: transient_s', transient_s)
        self.load_model = load_model
        self._needed = max(2, round(JUDGED_SHARE * self.blade_off_hold_s * self.rate_hz))
        self._max_age_s = JUDGED_AGE_HOLDS * self.blade_off_hold_s
        if stall_a is not None:
            self._jam_level = [self.stall_fraction * stall_a] * len(FINS)
        elif load_model is not None and all(math.isfinite(p) for p in load_model.peak_current_a):
            self._jam_level = [jam_over_peak * p for p in load_model.peak_current_a]
        else:
            self._jam_level = [math.inf] * len(FINS)       # no stall current known, none fitted: no jam rule
        if load_model is not None:
            self._idle = list(load_model.idle_a)
            self._gain = list(load_model.gain)
            self._peak = list(load_model.peak_current_a)
            self._noise = list(load_model.noise_a)
            self._floor = [max(min_expected_sigmas * s, 1e-3) for s in load_model.noise_a]
            # unloaded at one command only, the load model alone is trusted where its expected
            # load stands as clear of the fit's own residual as of the sensor's noise: a fin that
            # holds a trim angle in every healthy flight folds part of its trim load into the
            # fitted idle, and the fit overstates its load near that angle (sailfish210_roll dev:
            # a sound starboard elevator at its 3 deg trim read 0.06 of the load the model gave
            # it, 8 s on end). Unloaded over a span of commands, that local error cannot explain it
            self._model_floor = [max(f, min_expected_sigmas * s) for f, s in zip(self._floor, load_model.residual_std_a)]
            self._flow_weight = list(load_model.flow_weight)
        self.reset()

    def reset(self) -> None:
        """Forget every run, transient and finding."""
        n = len(FINS)
        self._prev_cmd: list[float | None] = [None] * n
        self._quiet_from = [-math.inf] * n      # first time past the last transient (s)
        self._jam_onset: list[float | None] = [None] * n
        # [since (s), command min, max, load angle min, max (rad)]
        self._unloaded: list[list[float] | None] = [None] * n
        # the judged ticks: (measured load (A), expected load (A), t (s), clear of the model's fit error)
        self._window: list[deque[tuple[float, float, float, bool]]] = [
            deque(maxlen=self._needed) for _ in range(n)]
        self._state: list[CurrentEvidence | None] = [None] * n
        self._loaded_t = [-math.inf] * n         # last judged tick with the blade clearly loaded (s)
        self._pair: list[tuple[float, float] | None] = [None] * n   # (measured load, partner load per rad)
        self._last_t = -math.inf
        self._flows: list[deque[tuple[float, float]]] = [deque() for _ in range(n)]   # (t, inflow (rad))

    @property
    def state(self) -> tuple[CurrentEvidence | None, ...]:
        """Current finding per fin (FINS order)."""
        return tuple(self._state)

    def update(self, t: float, currents: Sequence[float] | np.ndarray,
               commands: Sequence[float] | np.ndarray, speed_mps: float,
               flow: Sequence[float] | None = None,
               known_offsets: Sequence[float] | None = None,
               model_alone: bool = True) -> tuple[CurrentEvidence | None, ...]:
        """Push one tick.

        Parameters
        ----------
        t : tick time (s), non-decreasing
        currents : (4,) servo currents (A), FINS order; NaN where unknown
        commands : (4,) fin commands (rad)
        speed_mps : speed through the water (m/s); NaN where unknown
        flow : (4,) inflow angle at each fin (rad), from the vehicle file's geometry; None: 0. It
            enters a blade's load angle with the load model's fitted ``flow_weight``
        known_offsets : (4,) blade offsets (rad) of already diagnosed deflections: the blade then
            sits at command + offset, and a blade near zero lift is not a lost blade
        model_alone : False: this tick only the pair test judges (the load model alone needs the
            known offsets to be confirmed: not so for a fault latched before a restart of time)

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
            track = self._flows[i]
            if track and t - track[-1][0] > MODEL_GAP_S:
                track.clear()                         # ticks missing (stale inputs): start afresh
            track.append((t, 0.0 if flow is None else float(flow[i])))
            while track[0][0] < t - MODEL_STEADY_S - _EPS_S:
                track.popleft()
            state = self._state[i]
            self._pair[i] = None
            # jam: stall current held
            if math.isfinite(amps) and amps >= self._jam_level[i]:
                onset = self._jam_onset[i]
                if onset is None:
                    onset = self._jam_onset[i] = t
                if state is None or state.type is not FaultType.JAM:
                    if t - onset >= self.jam_hold_s - _EPS_S:
                        self._state[i] = CurrentEvidence(fin, FaultType.JAM, onset, t)
                        self._window[i].clear()
                continue
            self._jam_onset[i] = None
            if state is not None and state.type is FaultType.JAM:
                self._state[i] = state = None
            if self.load_model is None:
                continue
            # blade off: load current far below what the pair partner says this blade should carry
            known = 0.0 if known_offsets is None else float(known_offsets[i])
            blade = self.load_angle(i, cmd, flow) + known
            expected = self._gain[i] * v2 * abs(blade)
            quiet = math.isfinite(amps) and t >= self._quiet_from[i] - _EPS_S
            judged = quiet and math.isfinite(expected) and expected >= self._floor[i]
            compared = False                          # the pair test compared this blade
            if self.partners is not None:
                judged = False
                j = self.partners[i]
                other, other_cmd = float(currents[j]), float(commands[j])
                partner_blade = self.load_angle(j, other_cmd, flow)
                b = abs(other_cmd)
                partner_ok = b >= self.partner_min_angle_rad and self._partner_sound(j, other, partner_blade, v2)
                both_quiet = quiet and t >= self._quiet_from[j] - _EPS_S
                # commanded alike and meeting alike water: the inflow estimates too (a roll rate or
                # a turn gives the two fins of a pair different inflows, and so different loads at
                # one command; physical: no development run was traced to it)
                tol = max(self.partner_rad, self.partner_share * b)
                close = (abs(other_cmd - cmd) <= tol
                         and abs(partner_blade - self.load_angle(i, cmd, flow)) <= tol)
                # commanded alike (no offset known), the two servos move alike: a transient's start
                # and rate currents add to both alike, and can only make a lost blade look loaded,
                # so such a tick compares as well as a quiet one (a yaw oscillation after a lost
                # rudder blade leaves few quiet ticks: remus100 dev, a lost port blade never judged)
                together = close and known == 0.0 and math.isfinite(amps)
                if partner_ok and (both_quiet or together):
                    load_j = other - self._idle[j]
                    if both_quiet:
                        self._pair[i] = (amps - self._idle[i], load_j / max(abs(partner_blade), 1e-3))
                    # both fins see the same water: commanded alike, they carry alike whatever the
                    # inflow the sensors cannot see; a known offset scales by the angles of attack
                    lo, hi = sorted((abs(blade), abs(partner_blade)))
                    # scaling by the angles needs both clear of stall and of transients; commanded
                    # alike, both blades meet the same water and stall alike, up to the fin limit
                    alike = (both_quiet and blade * partner_blade > 0 and hi <= self.max_angle_ratio * lo
                             and b <= self.partner_max_angle_rad)
                    own = (load_j if known == 0.0 and close
                           else load_j * abs(blade) / max(abs(partner_blade), 1e-3))
                    compared = close or alike
                    if compared and own >= self._floor[i]:
                        expected = own
                        judged = True
                if not compared and model_alone and self.model_min_angle_rad is not None and quiet:
                    # no comparable partner (a roll loop commands the pair apart, or the partner
                    # cannot say): the load model judges a blade clearly loaded whatever share of
                    # the inflow its load follows (the fitted share is a compromise over flights)
                    inflows = self._inflow_readings(i, 0.0 if flow is None else float(flow[i]))
                    angles = [a + f for a in {cmd, cmd + known} for f in inflows]
                    least = min(abs(a) for a in angles) if angles else 0.0
                    if (least >= self.model_min_angle_rad
                            and (all(a > 0 for a in angles) or all(a < 0 for a in angles))):
                        expected = self._gain[i] * v2 * least
                        judged = math.isfinite(expected) and expected >= self._floor[i]
            if not quiet and self._unloaded[i] is not None:
                self._span_in_transient(i, amps, cmd, blade, currents, commands, flow, v2)
            window = self._window[i]
            if not judged:
                continue
            # the flag: judged by the pair, or by the model alone clear of its fit error (_model_floor)
            window.append((amps - self._idle[i], expected, t, compared or expected >= self._model_floor[i]))
            if len(window) < self._needed or t - window[0][2] > self._max_age_s:
                continue                              # too few judged ticks lately: no verdict either way
            ratio = sum(w[0] for w in window) / sum(w[1] for w in window)
            if ratio < self.blade_off_ratio:
                run = self._unloaded[i]
                if run is None:
                    run = self._unloaded[i] = [window[0][2], cmd, cmd, blade, blade]
                if (quiet and amps - self._idle[i] < self.blade_off_ratio * expected
                        and expected >= self._model_floor[i]):
                    # the commands and load angles at which the blade itself read unloaded (the
                    # window's mean still remembers the ticks before a command step): past a
                    # transient only (a tick compared in one has its servo, and its blade, still
                    # on the way to the command; transients widen it in _span_in_transient), and
                    # where the expected load stands clear of the fit's residual spread (a fin's
                    # fitted idle can hold part of its trim load, and near so small a load a
                    # weakened blade reads unloaded too: sailfish210_roll dev, a half blade)
                    self._widen(run, cmd, blade)
                # a lost blade carries nothing at any command; a blade stuck near zero angle of
                # attack carries load again once its command moves: the verdict needs the span,
                # and held this long at one command it stays open between the two
                spanned = self._spanned(run[1], run[2]) and self._spanned(run[3], run[4])
                if state is None or (spanned and not state.resolved):
                    if spanned:
                        self._state[i] = CurrentEvidence(fin, FaultType.BLADE_OFF, run[0], t)
                    elif t - run[0] >= self.blade_long_s and all(w[3] for w in window):
                        self._state[i] = CurrentEvidence(fin, FaultType.BLADE_OFF, run[0], t, resolved=False)
            else:
                if ratio >= 2 * self.blade_off_ratio:
                    self._unloaded[i] = None
                if ratio >= self.blade_present_ratio:
                    self._state[i] = None
                    self._loaded_t[i] = t
                elif state is not None and state.type is FaultType.BLADE_OFF and ratio >= 2 * self.blade_off_ratio:
                    self._state[i] = None
        return tuple(self._state)

    def _span_in_transient(self, i: int, amps: float, cmd: float, blade: float,
                           currents: Sequence[float] | np.ndarray, commands: Sequence[float] | np.ndarray,
                           flow: Sequence[float] | None, v2: float) -> None:
        """Widen fin ``i``'s unloaded run by this transient tick's load angle if the blade reads
        unloaded against a clearly loaded pair partner moving with it (a zigzag at the fin limit
        rests only at the limit: the judged ticks alone never see the span). It only widens a
        run the judged ticks started, so it can resolve a finding, never start one. The partner
        must qualify as in the pair test (not stalled, jammed or deflected, clear of stall), and
        the blade must carry less than the current's measurability floor too: a blade stuck at
        zero lift carries load as soon as its servo moves it on."""
        if self.partners is None or not math.isfinite(amps):
            return
        j = self.partners[i]
        other = float(currents[j])
        partner_blade = self.load_angle(j, float(commands[j]), flow)
        if not (blade * partner_blade > 0 and min(abs(blade), abs(partner_blade)) >= self.partner_min_angle_rad
                and abs(float(commands[j])) <= self.partner_max_angle_rad
                and self._partner_sound(j, other, partner_blade, v2)):
            return
        own = (other - self._idle[j]) * abs(blade) / abs(partner_blade)
        load = amps - self._idle[i]
        if own >= self._model_floor[i] and load < self.blade_off_ratio * own and load < self._floor[i]:
            self._widen(self._unloaded[i], cmd, blade)

    @staticmethod
    def _widen(run: list[float], cmd: float, blade: float) -> None:
        """Widen an unloaded run ``[since, command min, max, load angle min, max]`` (rad) by a tick."""
        run[1], run[2] = min(run[1], cmd), max(run[2], cmd)
        run[3], run[4] = min(run[3], blade), max(run[4], blade)

    def _spanned(self, lo: float, hi: float) -> bool:
        """The range ``lo..hi`` (rad) spans ``blade_span_rad`` and :data:`SPAN_SHARE` of its largest value."""
        return hi - lo >= max(self.blade_span_rad, SPAN_SHARE * max(abs(lo), abs(hi)))

    def _partner_sound(self, j: int, amps: float, blade: float, v2: float) -> bool:
        """Partner ``j`` (drawing ``amps`` at load angle ``blade``, rad) can be a blade's
        reference: its current known, not stalled (within the healthy peak), not jammed, and
        not carrying far more than its own angle gives it (a deflected partner)."""
        return (math.isfinite(amps) and amps <= PARTNER_PEAK_MARGIN * self._peak[j]
                and amps - self._idle[j] <= (PARTNER_LOAD_MARGIN * self._gain[j] * v2 * abs(blade)
                                             + self._floor[j])
                and (self._state[j] is None or self._state[j].type is not FaultType.JAM))

    def _inflow_readings(self, i: int, inflow: float) -> tuple[float, ...]:
        """The inflow angles (rad) fin ``i``'s blade may meet, for the load model judging it
        alone: none at all, or the estimate's, once it has held steady (:meth:`_flow_steady`);
        while it swings, anything within the estimate's range over the last
        :data:`MODEL_STEADY_S` widened by that range on either side (the estimate lags the water
        by about as much as it moved over its own time constant), so only a blade commanded well
        beyond any inflow of the manoeuvre is judged (a lost rudder blade driven to the fin limit
        in a zigzag). Empty: not known long enough."""
        if self._flow_steady(i):
            return (0.0, inflow)
        track = self._flows[i]
        flows = [f for _, f in track]
        if (track[-1][0] - track[0][0] < MODEL_STEADY_S - 1.5 / self.rate_hz
                or not all(math.isfinite(f) for f in flows)):
            return ()
        lo, hi = min(flows), max(flows)
        return (0.0, 2 * lo - hi, 2 * hi - lo)

    def _flow_steady(self, i: int) -> bool:
        """Fin ``i``'s inflow estimate has held within :data:`MODEL_STEADY_DEG` for
        :data:`MODEL_STEADY_S`: after a hard manoeuvre the estimate (its sway and heave are slow
        means) lags the water, and the load model alone cannot judge the blade."""
        track = self._flows[i]
        flows = [f for _, f in track]
        # the track holds the ticks of the last MODEL_STEADY_S: its span is one tick short of it
        return (track[-1][0] - track[0][0] >= MODEL_STEADY_S - 1.5 / self.rate_hz
                and all(math.isfinite(f) for f in flows)
                and max(flows) - min(flows) <= math.radians(MODEL_STEADY_DEG))

    def load_angle(self, i: int, command: float, flow: Sequence[float] | None) -> float:
        """The angle fin ``i``'s load follows (rad): its command plus the load model's fitted
        ``flow_weight`` times its inflow angle (``flow``: (4,) rad, or None: 0)."""
        return float(command) + (0.0 if flow is None else self._flow_weight[i] * float(flow[i]))

    def pair_evidence(self, fin: str) -> tuple[float, float, float, float] | None:
        """This tick's load evidence of ``fin`` from its pair partner: (measured load (A), the
        partner's load per radian of angle of attack (A/rad), the measurability floor (A), the
        current sensor's fitted noise (A)), or None when the partner cannot say (no partner,
        transient, stalled, deflected or unloaded partner)."""
        i = FINS.index(fin)
        pair = self._pair[i]
        return None if pair is None else (pair[0], pair[1], self._floor[i], self._noise[i])

    def blade_loaded_since(self, fin: str, t0: float) -> bool:
        """True if a judged tick at or after ``t0`` showed ``fin``'s blade carrying its load
        (at least ``blade_present_ratio`` of the expected): the blade is there."""
        return self._loaded_t[FINS.index(fin)] >= t0
