"""Which kind of fault an isolated fin has, when its motion alone cannot yet tell.

The isolator (:mod:`rudder_fd.chain.isolation`) finds a fin whose blade is not where its
command puts it: an apparent offset ``o`` (deg). Three faults look like that:

* a **deflection**: the blade sits a constant ``o`` from its command;
* a **lost blade**: the fin makes no lift at all, as if its angle of attack were zero: the
  apparent offset is ``o ~= -(command + inflow)`` (the inflow angle at the fin from the
  vehicle file's geometry, :attr:`~rudder_fd.chain.features.TickFeatures.flow`), up to the
  error of the nominal lift slope and inflow (:attr:`ResolutionConfig.lost_blade_ratio`);
* a **jam**: the blade stays where it stuck while the command moves on: ``o`` is the
  command's travel since the jam, so a jam can only look like an offset once the command
  has moved at least that far.

The recovery actions differ (Table 1), so where the evidence allows more than one of them
the verdict is *unresolved*: the fin is named, the type is open, and the level and action
are the most severe candidate's (:meth:`~rudder_fd.chain.diagnosis.FaultEvent.unresolved`).
Evidence that settles it, as it arrives:

* fin currents: the blade clearly loaded rules out a lost blade, either by the load its
  pair partner's load per radian predicts (:class:`BladeLoadEvidence`) or by the servo drawing
  well above an unloaded one's current (:class:`UnloadedLevelEvidence`); the current rules
  themselves report a jam or a lost blade directly, and a jam draws stall current as soon as
  its command moves away, so with current sensors a jam is left to them;
* motion: once the fin's command has moved by :attr:`ResolutionConfig.move_deg` since the
  decision and held there, or keeps swinging (waves, the pitch loop at work) so that the
  offset estimate can be regressed on it, a deflection keeps its apparent offset while a
  jam's follows the command and a lost blade's the fin's angle of attack (command plus
  inflow: in a turn the inflow can take back much of the command's travel); this needs an
  offset estimate that follows the motion (roll free of the autopilot and fin lift known).
  The estimate is a mean roll balance and lags the blade, so nothing is judged while the
  command jumps; the inflow it is compared with takes sway and heave by their slow part
  (:data:`~rudder_fd.chain.features.FLOW_TIME_S`).
* the roll residual, whether or not the autopilot holds roll: the predictor, trained on
  healthy flight, credits every fin with the lift its command gives it. A stuck offset then
  leaves a residual that stays while the fin's angle swings (waves, the autopilot's hunting),
  a lost blade one that follows the angle, as the lift it is missing does
  (:class:`ResidualEvidence`): the residual is regressed on the fin's angle of attack (command plus
  inflow), both high-passed to keep the predictor's slow drift out, and the slope compared
  with the one a lost blade would give, ``mean residual / mean angle``.

A large offset far from the zero-lift one on a fin whose command has not travelled that
far is a deflection at once (a 15 deg stuck offset in straight flight). Where the offset is
the size of the autopilot's compensation (roll held, or fin lift unknown), a lost blade
reads as an offset of ``-a / (1 - h)``: ``a`` the fin's angle of attack before the alarm,
``h`` its leverage in the fitted allocation (the autopilot drives the dead fin's command on
with the others until they carry its lift); an offset far from that is a deflection at once.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from rudder_fd.faults import FaultType
from rudder_fd.fins import FINS


@dataclass(frozen=True)
class ResolutionConfig:
    """Constants of :class:`TypeResolver`.

    tolerance_deg, tolerance_share : an apparent offset within ``max(tolerance_deg,
        tolerance_share * |o|)`` of a hypothesis' prediction is consistent with it (the offset
        estimate's error: a few tenths of a degree of roll residual are one to two degrees of
        offset on the shipped vehicles; the inflow estimate adds about one more)
    travel_span_s : how far back the command's range is looked at for the jam hypothesis (s)
    move_deg : command travel after the decision that lets motion settle the type (deg); for
        the lost-blade hypothesis the angle of attack must have travelled as far too
    settle_s : the command must have stayed at least ``move_deg`` beyond where it was at the
        decision (on one side) this long before the travel is judged, its mean over that time
        taken as the travel (s): the offset estimate is a mean roll balance, which lags the blade
    confirm_s : a hypothesis the offset estimate contradicts this long on end is dropped (s)
    follow_s, sweep_deg, follow_sigmas : a command that keeps moving (waves, a pitch loop at
        work) settles the type too: over the ticks since the decision where the command held
        still (the last ``travel_span_s`` worth of them, at least ``follow_s``), the offset
        estimate is regressed on the fin's angle, its command (the mean over ``settle_s``, the
        estimate's lag) plus the inflow. A deflection keeps its offset (slope 0), a lost
        blade's or a jam's follows the angle (slope -1, scaled by the nominal lift slope's
        error). Once the angle's standard deviation is at least ``sweep_deg`` and the slope
        lies ``follow_sigmas`` standard errors beyond -1/2 (the midpoint), the side it lies on
        decides; the standard error counts one independent sample per ``settle_s``. Where the
        inflow swings against the command the angle hardly moves, and the verdict stays open
    residual_highpass_s, residual_span_s, stay_sigmas, min_attack_deg : the roll-residual test
        (:class:`ResidualEvidence`). Over the last ``residual_span_s`` of ticks
        since the decision where the fin's command held still, the roll residual and the
        fin's angle, each less its mean over the ``residual_highpass_s`` before, are regressed
        through the origin; the slope over ``mean residual / mean angle`` (the lost blade's,
        whose residual is the lift of the whole angle) is near 1 for a lost blade and near 0 for
        a stuck offset (the blade answers its command as the predictor expects). Judged once a
        second after ``follow_s`` of high-passed ticks, with one independent sample per
        ``settle_s``: a lost blade once the ratio lies ``follow_sigmas`` standard errors above
        1/2, a stuck offset once it lies ``stay_sigmas`` below (a lost blade called a stuck
        offset gets the milder action, so that side needs more); only where the mean angle is
        at least ``min_attack_deg`` (a lost blade near zero angle lacks no lift to follow) and
        never while a jam is a candidate (its residual follows the command, not the angle)
    lost_blade_ratio, small_offset_deg : where the offset estimate follows the blade (roll
        free), an apparent offset smaller than ``small_offset_deg`` (deg; the sailfish210 lost
        blades of the development set showed 4-10 deg, its 15 deg deflections 11-19 deg) may be
        a lost blade's although it is up to ``lost_blade_ratio`` times larger or smaller than
        the zero-lift offset ``-(command + inflow)``: the offset is scaled by the vehicle file's
        nominal lift slope, the inflow comes from nominal geometry and is a slow mean in a turn,
        and a real fin's lift at a trim angle of a few degrees (the hull's and the other fins'
        downwash) is not known better than that. Larger offsets must match the zero-lift one
        within the tolerance, so a 15 deg stuck offset is a deflection at once. 3: at the
        isolator's first decision the development set's sailfish210 lost blades showed 0.6 to
        3.1 times their zero-lift offset (remus100's were found by their currents first); at
        1.5, two of its twelve were named Small deflections at once (the wrong action), at 3
        none, and the 5 and 10 deg deflections a wider bound leaves open were still named
        right, up to 2 s later
    compensation_ratio : where the offset is the size of the autopilot's compensation (roll
        held, or fin lift unknown), how many times the angle the autopilot drives a dead fin to
        (``a / (1 - h)``, :meth:`TypeResolver.beyond_lost_blade`) its apparent offset may be.
        Kept at 1.5: on the development set 3 named no roll-held lost blade more right and
        delayed sailfish210_roll's 15 deg deflections by 0.4 s (median)

    settle_s, follow_s, sweep_deg and follow_sigmas were chosen before measuring (settle_s from
    the isolator's 1.5 s mean window plus the roll's response); the development set then ran
    with them. The residual test's four were set on the development set's Sailfish-210 lost
    blades and open deflections (per-tick dumps, a tool outside the repository): a 5 s
    high-pass keeps the wave and hunting band (periods of 5-10 s) and drops the predictor's
    drift over manoeuvres; at 3 standard errors no stuck offset of those runs read as a lost
    blade nor the reverse.
    """

    tolerance_deg: float = 2.5
    tolerance_share: float = 0.1
    travel_span_s: float = 20.0
    move_deg: float = 4.0
    settle_s: float = 2.0
    confirm_s: float = 1.0
    follow_s: float = 10.0
    sweep_deg: float = 1.0
    follow_sigmas: float = 2.0
    lost_blade_ratio: float = 3.0
    compensation_ratio: float = 1.5
    small_offset_deg: float = 10.0
    residual_highpass_s: float = 5.0
    residual_span_s: float = 30.0
    stay_sigmas: float = 3.0
    min_attack_deg: float = 1.0

    def __post_init__(self) -> None:
        for name in ('tolerance_deg', 'travel_span_s', 'move_deg', 'settle_s', 'follow_s', 'sweep_deg',
                     'follow_sigmas', 'confirm_s', 'small_offset_deg', 'residual_highpass_s', 'residual_span_s',
                     'stay_sigmas', 'min_attack_deg'):
            if not getattr(self, name) > 0:
                raise ValueError(f'ResolutionConfig.{name} must be > 0, got {getattr(self, name)}')
        if not 0 <= self.tolerance_share < 1:
            raise ValueError(f'ResolutionConfig.tolerance_share must be in [0, 1), got {self.tolerance_share}')
        for name in ('lost_blade_ratio', 'compensation_ratio'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 1):
                raise ValueError(f'ResolutionConfig.{name} must be >= 1, got {getattr(self, name)}')


@dataclass
class _Open:
    """The decision being resolved."""

    fin: str
    sign: int
    t0: float
    offset0: float | None      # deg
    command0: float            # deg
    flow0: float               # the fin's inflow angle at the decision (deg)
    candidates: set[FaultType]
    stuck_deg: float | None = None   # where a jam would hold the blade (deg)
    against: dict[FaultType, int] | None = None   # ticks on end the estimate contradicted each
    ticks: int = 0                   # decide() calls since the decision
    track: deque = field(default_factory=deque)   # (command mean + inflow, offset) pairs since the decision (deg)
    residual: ResidualEvidence | None = None      # the roll-residual test since the decision


class ResidualEvidence:
    """Whether the roll residual follows a fin's angle of attack as a lost blade's does, or stays
    while the angle swings (a stuck offset): the roll-residual test of
    :attr:`ResolutionConfig.residual_highpass_s`.

    The predictor, trained on healthy flight, credits the fin with the lift its command gives.
    A lost blade lacks the lift of its whole angle ``a``: its residual is ``k a``, so over a swing
    the slope of residual on angle is ``k = mean residual / mean angle``. A stuck offset's blade
    answers its command as the predictor expects: the residual stays (slope 0). Feed it the
    ticks where the fin's command held still (:meth:`TypeResolver.held_still`).
    """

    def __init__(self, rate_hz: float, config: ResolutionConfig | None = None) -> None:
        self.config = cfg = config if config is not None else ResolutionConfig()
        self._rate = float(rate_hz)
        self._settle = max(1, round(cfg.settle_s * rate_hz))
        self._every = max(1, round(rate_hz))
        self._raw: deque[tuple[float, float]] = deque(maxlen=max(2, round(cfg.residual_highpass_s * rate_hz)))
        self._passed: deque[tuple[float, float, float, float]] = deque(
            maxlen=max(3, round(cfg.residual_span_s * rate_hz)))
        self._calls = 0

    def update(self, angle_deg: float, roll_residual: float) -> None:
        """One held-still tick: the fin's angle of attack (deg, command plus inflow) and the roll
        residual (any unit; the predictor's, less its healthy mean)."""
        if not (math.isfinite(angle_deg) and math.isfinite(roll_residual)):
            return
        raw = self._raw
        raw.append((angle_deg, roll_residual))
        if len(raw) == raw.maxlen:
            ma = sum(a for a, _ in raw) / len(raw)
            my = sum(y for _, y in raw) / len(raw)
            self._passed.append((angle_deg, roll_residual, angle_deg - ma, roll_residual - my))

    def follows(self) -> bool | None:
        """True: the residual follows the angle (a lost blade); False: it stays (a stuck offset);
        None: not known yet. Judged once a second (every ``rate_hz``-th call)."""
        self._calls += 1
        if self._calls % self._every:
            return None
        cfg = self.config
        passed = self._passed
        n = len(passed)
        if n < max(3, round(cfg.follow_s * self._rate)):
            return None
        mean_a = sum(p[0] for p in passed) / n
        mean_y = sum(p[1] for p in passed) / n
        sxx = sum(p[2] ** 2 for p in passed)
        if abs(mean_a) < cfg.min_attack_deg or sxx <= 0.0 or mean_y == 0.0:
            return None
        slope = sum(p[2] * p[3] for p in passed) / sxx
        resid = sum((p[3] - slope * p[2]) ** 2 for p in passed) / (n - 1)
        independent = max(3.0, n / self._settle)
        se = math.sqrt(resid / (sxx / n) / (independent - 2))
        lost = mean_y / mean_a              # the slope of a blade that makes no lift at any angle
        ratio, ratio_se = slope / lost, se / abs(lost)
        if ratio - cfg.follow_sigmas * ratio_se > 0.5:
            return True
        if ratio + cfg.stay_sigmas * ratio_se < 0.5:
            return False
        return None


class TypeResolver:
    """Keeps the candidate types of the isolated fin and narrows them as evidence arrives.

    Parameters
    ----------
    rate_hz : monitor rate
    has_current : the vehicle has fin current sensors (the current rules catch jams and lost
        blades themselves; their absence of evidence rules those out)
    offset_follows_motion : the isolator's offset estimate follows the blade from tick to tick
        (roll not held by the autopilot and fin lift known), so motion can settle the type
    leverage : (4,) where the offset estimate is the size of the autopilot's compensation, the
        share ``h_i`` of a change of fin ``i``'s own command that the autopilot's allocation
        answers on that fin (:meth:`~rudder_fd.chain.allocation.Allocation.leverage`); None: 0
    """

    def __init__(self, rate_hz: float, *, has_current: bool, offset_follows_motion: bool,
                 config: ResolutionConfig | None = None, leverage=None) -> None:
        self.config = cfg = config if config is not None else ResolutionConfig()
        self.has_current = has_current
        self.offset_follows_motion = offset_follows_motion
        self.leverage = tuple(0.0 for _ in FINS) if leverage is None else tuple(float(h) for h in leverage)
        if len(self.leverage) != len(FINS) or not all(0.0 <= h < 1.0 for h in self.leverage):
            raise ValueError(f'TypeResolver: leverage needs {len(FINS)} values in [0, 1), got {leverage}')
        self._commands: deque[tuple[float, ...]] = deque(maxlen=max(2, round(cfg.travel_span_s * rate_hz)))
        self._confirm = max(1, round(cfg.confirm_s * rate_hz))
        self._settle = max(1, round(cfg.settle_s * rate_hz))
        self._rate = float(rate_hz)
        self._open: _Open | None = None
        self._flow: list[float] | None = None
        self._roll_residual: float | None = None

    def reset(self) -> None:
        self._commands.clear()
        self._open = None
        self._flow = None
        self._roll_residual = None

    def observe(self, commands_deg: tuple[float, ...], flow_deg: tuple[float, ...] | None = None,
                roll_residual: float | None = None) -> None:
        """Every warm tick: the fin commands and inflow angles (deg, FINS order; inflow None: 0)
        and the roll residual (the predictor's, less its healthy mean; None: no residual test)."""
        self._commands.append(commands_deg)
        if flow_deg is not None:
            self._flow = [float(f) for f in flow_deg]
        self._roll_residual = (None if roll_residual is None or not math.isfinite(roll_residual)
                               else float(roll_residual))

    def steady_flow(self, fin: str) -> float:
        """The inflow angle at ``fin`` last observed (deg; 0 before any): the front end's, sway
        and heave by their slow part (:data:`~rudder_fd.chain.features.FLOW_TIME_S`)."""
        return 0.0 if self._flow is None else self._flow[FINS.index(fin)]

    def tolerance(self, offset_deg: float) -> float:
        """How far (deg) an apparent offset may lie from a hypothesis' prediction and still fit it."""
        return max(self.config.tolerance_deg, self.config.tolerance_share * abs(offset_deg))

    def fits_lost_blade(self, offset_deg: float, command_deg: float, flow_deg: float) -> bool:
        """True if a lost blade explains the apparent offset (deg) of a fin at this command and
        inflow (deg): the offset is the zero-lift one ``-(command + inflow)`` within the
        tolerance, or (a small offset) of its sign and within
        :attr:`ResolutionConfig.lost_blade_ratio` of it."""
        zero_lift = -(command_deg + flow_deg)
        tol = self.tolerance(offset_deg)
        if abs(offset_deg - zero_lift) <= tol:
            return True
        if abs(offset_deg) >= self.config.small_offset_deg:
            return False
        return (self._at_most(offset_deg, zero_lift)
                and abs(offset_deg) >= abs(zero_lift) / self.config.lost_blade_ratio - tol)

    def beyond_lost_blade(self, fin: str, offset_deg: float | None, attack_range_deg: tuple[float, float]) -> bool:
        """True if no lost blade can show this apparent offset (deg) on ``fin`` at any angle of
        attack in ``attack_range_deg`` (lowest, highest; deg, signed). Where the estimate
        follows the blade (roll free), a lost blade's offset is the zero-lift one ``-(angle)``
        of some angle of the range (the estimate lags a moving blade) within the tolerance, or
        a small one of that sign within :meth:`_at_most` (:meth:`fits_lost_blade`): an offset of
        the sign no angle gives is beyond it however small the angles. Where the offset is the
        size of the autopilot's compensation (roll held), its sign comes from matching a
        pattern, not from a measured moment, so the bound is unsigned: ``compensation_ratio``
        times the widest angle driven on to ``a / (1 - h)`` (:meth:`_initial`) plus the
        tolerance. False without an offset."""
        if offset_deg is None:
            return False
        lo, hi = -attack_range_deg[1], -attack_range_deg[0]      # the zero-lift offsets
        tol = self.tolerance(offset_deg)
        if not self.offset_follows_motion:
            widest = max(abs(lo), abs(hi)) / (1.0 - self.leverage[FINS.index(fin)])
            return abs(offset_deg) > self.config.compensation_ratio * widest + tol
        if lo - tol <= offset_deg <= hi + tol:
            return False
        return not (abs(offset_deg) < self.config.small_offset_deg
                    and self._at_most(offset_deg, hi if offset_deg > 0 else lo))   # the widest on its side

    def _at_most(self, offset_deg: float, zero_lift: float, ratio: float | None = None) -> bool:
        """Of the zero-lift offset's sign and at most ``ratio`` times it (plus the tolerance);
        ``ratio`` None: :attr:`ResolutionConfig.lost_blade_ratio`."""
        ratio = self.config.lost_blade_ratio if ratio is None else ratio
        return (offset_deg * zero_lift > 0
                and abs(offset_deg) <= ratio * abs(zero_lift) + self.tolerance(offset_deg))

    @property
    def decided_at(self) -> float | None:
        """Time of the decision being resolved (s), or None."""
        return None if self._open is None else self._open.t0

    def decide(self, t: float, fin: str, sign: int, offset_deg: float | None, command_deg: float,
               flow_deg: float, blade_loaded: bool, attack_before_deg: float | None = None) -> tuple[FaultType, ...]:
        """The candidate types of the isolator's verdict this tick (one type: resolved).

        Parameters
        ----------
        t : tick time (s)
        fin, sign, offset_deg : the isolator's verdict and its current offset estimate (deg or None)
        command_deg, flow_deg : the fin's command and inflow angle now (deg)
        blade_loaded : the current rules saw the blade carry its load since the decision
        attack_before_deg : the fin's angle of attack before the alarm (deg, command plus inflow;
            the isolator's baseline), or None
        """
        op = self._open
        if op is None or (op.fin, op.sign) != (fin, sign):
            op = self._open = _Open(fin, sign, t, offset_deg, command_deg, flow_deg,
                                    self._initial(fin, offset_deg, command_deg, flow_deg, attack_before_deg),
                                    None if offset_deg is None else command_deg + offset_deg, {},
                                    track=deque(maxlen=self._commands.maxlen),
                                    residual=ResidualEvidence(self._rate, self.config))
        op.ticks += 1
        i = FINS.index(fin)
        still = self.held_still(i)     # not while the command jumps: the estimate lags it
        if offset_deg is not None and len(self._commands) >= self._settle and still:
            recent = [self._commands[-k][i] for k in range(1, self._settle + 1)]
            op.track.append((sum(recent) / len(recent) + self.steady_flow(fin), offset_deg))
        cands = op.candidates
        if still and self._roll_residual is not None:
            op.residual.update(command_deg + flow_deg, self._roll_residual)
        if len(cands) > 1:
            if self.has_current and blade_loaded:
                cands.discard(FaultType.BLADE_OFF)
            if FaultType.JAM not in cands and FaultType.BLADE_OFF in cands:
                follows = op.residual.follows()
                if follows is not None:
                    self._settle_on(cands, stays=not follows)
            if self.offset_follows_motion and offset_deg is not None:
                # the estimate follows the blade: drop what it keeps contradicting
                # (judged only where the command has held still: the estimate lags a moving blade)
                tol = self.tolerance(offset_deg)
                if still:
                    self._contradict(op, FaultType.BLADE_OFF,
                                     not self.fits_lost_blade(offset_deg, command_deg, flow_deg))
                    if op.stuck_deg is not None:
                        self._contradict(op, FaultType.JAM, abs(command_deg + offset_deg - op.stuck_deg) > tol)
                travels = self._travels(i, op, cands)
                if travels and op.offset0 is not None:
                    if abs(offset_deg - op.offset0) < min(abs(m) for m in travels) / 2:
                        self._settle_on(cands, stays=True)                 # the offset stayed: a stuck offset
                    elif any(abs(offset_deg - (op.offset0 - m)) < abs(m) / 2 for m in travels):
                        self._settle_on(cands, stays=False)                # it followed the blade's angle
                follows = self._follows(op)
                if follows is not None:
                    self._settle_on(cands, stays=not follows)
        order = (FaultType.JAM, FaultType.BLADE_OFF, FaultType.DEFLECTION)
        return tuple(c for c in order if c in cands) or (FaultType.DEFLECTION,)

    @staticmethod
    def _settle_on(cands: set[FaultType], *, stays: bool) -> None:
        """Motion evidence on a verdict still open: the offset stayed (a stuck offset) or followed
        the command (not one). It only narrows: once the verdict is down to one type, or where
        the evidence points at a type no longer a candidate, nothing changes."""
        if len(cands) < 2 or FaultType.DEFLECTION not in cands:
            return
        if stays:
            cands.intersection_update({FaultType.DEFLECTION})
        else:
            cands.discard(FaultType.DEFLECTION)

    def _follows(self, op: _Open) -> bool | None:
        """True: the offset estimate follows the fin's angle (command plus inflow; slope near
        -1); False: it stays (slope near 0); None: not known yet (see
        :attr:`ResolutionConfig.follow_s`)."""
        cfg = self.config
        track = op.track
        n = len(track)
        if n < max(3, round(cfg.follow_s * self._rate)):
            return None
        xs = [c for c, _ in track]
        ys = [o for _, o in track]
        mx, my = sum(xs) / n, sum(ys) / n
        sxx = sum((x - mx) ** 2 for x in xs)
        if sxx / n < cfg.sweep_deg ** 2:
            return None
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
        resid = sum((y - my - slope * (x - mx)) ** 2 for x, y in zip(xs, ys)) / max(1, n - 2)
        independent = max(3.0, n / self._settle)
        se = math.sqrt(resid / (sxx / n) / (independent - 2))
        if slope + cfg.follow_sigmas * se < -0.5:
            return True
        if slope - cfg.follow_sigmas * se > -0.5:
            return False
        return None

    def held_still(self, i: int) -> bool:
        """Fin ``i``'s command spanned at most ``move_deg`` over the last :attr:`ResolutionConfig.settle_s`."""
        n = min(self._settle, len(self._commands))
        recent = [self._commands[-k][i] for k in range(1, n + 1)]
        return bool(recent) and max(recent) - min(recent) <= self.config.move_deg

    def _travels(self, i: int, op: _Open, cands: set[FaultType]) -> list[float]:
        """How far (deg) the apparent offset of each candidate other than a deflection has moved
        since the decision, where fin ``i``'s command has held its travel
        (:meth:`_held_travel`): a jam's follows the command, a lost blade's its angle of attack
        (command plus inflow: a turn can swing the inflow against the command). Only travels of at
        least ``move_deg`` count: where the two angles moved less, the types look alike."""
        moved = self._held_travel(i, op)
        if moved is None:
            return []
        out = []
        if FaultType.JAM in cands:
            out.append(moved)
        if FaultType.BLADE_OFF in cands:
            out.append(moved + self.steady_flow(op.fin) - op.flow0)
        return [m for m in out if abs(m) >= self.config.move_deg]

    def _held_travel(self, i: int, op: _Open) -> float | None:
        """Fin ``i``'s command travel since the decision (deg): its mean over the last
        :attr:`ResolutionConfig.settle_s`, if it stayed at least ``move_deg`` beyond the
        decision's command on one side all that time (and the decision is that old); else None."""
        n = self._settle
        if op.ticks < n or len(self._commands) < n:
            return None
        travel = [self._commands[-k][i] - op.command0 for k in range(1, n + 1)]
        move = self.config.move_deg
        if not (all(d >= move for d in travel) or all(d <= -move for d in travel)):
            return None
        return sum(travel) / n

    def _contradict(self, op: _Open, kind: FaultType, contradicted: bool) -> None:
        if kind not in op.candidates:
            return
        n = op.against.get(kind, 0) + 1 if contradicted else 0
        op.against[kind] = n
        if n >= self._confirm and len(op.candidates) > 1:
            op.candidates.discard(kind)

    def _initial(self, fin: str, offset: float | None, command: float, flow: float,
                 attack_before: float | None) -> set[FaultType]:
        cands = {FaultType.DEFLECTION}
        if offset is None:
            # no size to compare with: a lost blade cannot be ruled out by motion
            cands.add(FaultType.BLADE_OFF)
            return cands
        tol = self.tolerance(offset)
        if not self.offset_follows_motion:
            # the offset is the size of the autopilot's compensation, which moved this fin's own
            # command by about as much: "offset + command" then says nothing of the blade. The lift
            # the fin made before the alarm does: where the autopilot integrates on every axis it
            # holds, it makes up a lost blade's lift by moving every fin, the dead one too, until
            # the others carry it: the dead fin's angle of attack settles at a / (1 - h) for an
            # angle a before and leverage h, and the compensation looks like an offset of
            # -a / (1 - h). That is an upper bound: an axis held without integral action (a PD
            # roll loop) or by the hull's restoring moment answers less, and the integrators
            # take time. Where the offset has that sign and is no larger (within compensation_ratio),
            # the blade may be gone; the current rules cannot see a blade near zero angle of
            # attack, so it stays open until the blade is seen carrying a load. Without current
            # sensors a lost blade stays possible
            i = FINS.index(fin)
            settled = None if attack_before is None else -attack_before / (1.0 - self.leverage[i])
            if (not self.has_current or settled is None
                    or self._at_most(offset, settled, self.config.compensation_ratio)):
                cands.add(FaultType.BLADE_OFF)
        elif self.fits_lost_blade(offset, command, flow):    # as if the fin made no lift
            cands.add(FaultType.BLADE_OFF)
        # a jam holds the blade where it stuck, so its angle (command + offset now) must be one
        # the fin was commanded to lately
        i = FINS.index(fin)
        if not self.has_current and self._commands:
            stuck = command + offset
            seen = [c[i] for c in self._commands]
            if min(seen) - tol <= stuck <= max(seen) + tol:
                cands.add(FaultType.JAM)
        return cands

    def release(self) -> None:
        """The deflection alarm dropped; a new one starts a new decision."""
        self._open = None


class BladeLoadEvidence:
    """Whether an isolated fin's current shows its blade carrying the load its apparent offset
    implies (so the blade is there: not lost), summed over the judged ticks since the decision.

    A tick is judged where the pair partner gives the load per radian and the predicted load
    ``per_rad * |command + inflow + offset|`` is measurable (at least the current rules' floor).
    The blade is present once, over at least ``min_s`` worth of judged ticks, the measured
    load sums to ``present_ratio`` of the predicted (a lost blade carries none; a deflected
    blade near zero angle of attack carries little, measurably) and lies ``sigmas`` standard
    errors above zero. Summing, not ticks on end, lets a small load show
    through the sensor's noise.

    Parameters
    ----------
    rate_hz : monitor rate (Hz)
    min_s : judged ticks needed (s at ``rate_hz``)
    present_ratio : measured / predicted load that shows the blade (a lost blade reads about 0;
        the current rules call a blade unloaded below 0.15)
    sigmas : how far above zero the summed load must lie, in standard errors of the sum
    """

    def __init__(self, rate_hz: float, *, min_s: float = 1.0, present_ratio: float = 0.3,
                 sigmas: float = 4.0) -> None:
        if not (rate_hz > 0 and min_s > 0 and 0 < present_ratio < 1 and sigmas > 0):
            raise ValueError('BladeLoadEvidence: rate_hz, min_s, sigmas must be > 0 and present_ratio in (0, 1)')
        self.min_ticks = max(1, round(min_s * rate_hz))
        self.present_ratio = float(present_ratio)
        self.sigmas = float(sigmas)
        self.reset()

    def reset(self) -> None:
        self._fin: str | None = None
        self._n = 0
        self._measured = self._predicted = 0.0
        self._noise = 0.0
        self.present = False

    def update(self, fin: str, measured_a: float, predicted_a: float, floor_a: float, noise_a: float) -> bool:
        """One judged tick of ``fin``: measured and predicted load (A), the measurability floor
        (A; ticks below it do not count) and the current sensor's noise (A, one sigma, fitted in
        the model). Returns :attr:`present`."""
        if fin != self._fin:
            self.reset()
            self._fin = fin
        if self.present or not predicted_a >= floor_a or not math.isfinite(measured_a):
            return self.present
        self._n += 1
        self._measured += measured_a
        self._predicted += predicted_a
        self._noise += noise_a * noise_a
        if (self._n >= self.min_ticks and self._measured >= self.present_ratio * self._predicted
                and self._measured >= self.sigmas * math.sqrt(self._noise)):
            self.present = True
        return self.present


class UnloadedLevelEvidence:
    """Whether an isolated fin's servo draws clearly more than an unloaded one: its blade carries
    a load, so it is there.

    A servo whose blade is gone draws its idle current whatever its command. The load model fits
    an idle level per fin, but a fin that never flies near zero angle of attack in healthy
    missions (an elevator holding trim) has its steady load folded into it; the lowest fitted
    idle of the vehicle's fins is taken as the unloaded level (the fins' servos alike, as on
    the shipped vehicles). This settles what the load per radian cannot: a deflected fin held
    at its trim angle by an autopilot that holds every axis carries its trim load, a lost
    blade none, at the same command pattern. The test is a sliding median over the last
    ``window_s`` of the ticks fed since the decision, and of those since the change its alarm
    dates (:meth:`start`), repeated each tick until it passes (then it stays passed until
    :meth:`reset`); start transients are not masked, the median keeps their spikes out.

    Parameters
    ----------
    rate_hz : monitor rate (Hz)
    unloaded_a : the unloaded servo current (A)
    noise_a : (4,) the current sensor's tick noise per fin, one sigma (A)
    window_s : length of the sliding median (s at ``rate_hz``); 2 s, the isolator's decision
        window, so the median sees the settled compensation (set before measuring)
    sigmas : how far above the unloaded level the median must stand, in tick noise sigmas (the
        level itself is fitted, so the mean's smaller error is not counted on); 4, as
        :class:`BladeLoadEvidence` (set before measuring; on the development set a 15 deg
        deflected sailfish210_roll elevator stood about 5.7 above, its lost ones at the level)
    """

    def __init__(self, rate_hz: float, unloaded_a: float, noise_a, *, window_s: float = 2.0,
                 sigmas: float = 4.0) -> None:
        if not (rate_hz > 0 and window_s > 0 and sigmas > 0 and math.isfinite(unloaded_a)):
            raise ValueError('UnloadedLevelEvidence: rate_hz, window_s, sigmas must be > 0 and unloaded_a finite')
        self.ticks = max(1, round(window_s * rate_hz))
        self.unloaded_a = float(unloaded_a)
        self.noise_a = tuple(float(v) for v in noise_a)
        self.sigmas = float(sigmas)
        self.reset()

    def reset(self) -> None:
        self._fin: str | None = None
        self._values: deque[float] = deque(maxlen=self.ticks)
        self.present = False

    @property
    def fin(self) -> str | None:
        """The fin being judged, None since :meth:`reset` (nothing fed)."""
        return self._fin

    def start(self, fin: str, since_change_a) -> None:
        """A new decision on ``fin``: the test starts from its currents since the change its alarm
        dates (A, oldest first, this tick's excluded; the last ``window_s`` of them are kept). The
        fault is in them as in the ticks after the decision, so a blade that carried its load
        from the fault on is seen at the decision instead of ``window_s`` after it."""
        self.reset()
        self._fin = fin
        self._values.extend(v for v in since_change_a if math.isfinite(v))

    def update(self, fin: str, current_a: float) -> bool:
        """One tick of ``fin``'s current (A; NaN: no reading). Returns :attr:`present`."""
        if fin != self._fin:
            self.reset()
            self._fin = fin
        if self.present or not math.isfinite(current_a):
            return self.present
        self._values.append(current_a)
        if len(self._values) == self.ticks:
            level = sorted(self._values)[self.ticks // 2]
            noise = max(self.noise_a[FINS.index(fin)], 1e-3)
            self.present = level >= self.unloaded_a + self.sigmas * noise
        return self.present


def degrees4(values) -> tuple[float, float, float, float]:
    """(4,) radians -> tuple of degrees."""
    return tuple(math.degrees(float(v)) for v in values)  # type: ignore[return-value]
