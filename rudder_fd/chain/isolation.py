"""Fault isolation: which fin, which direction (the paper's section 3.5.3, Table 4, Eq. 17-19).

An offset on one fin adds a roll / pitch / yaw moment ``f = (f_K, f_M, f_N)`` (Eq. 19) whose
signs depend on the fin and the direction (the paper's Table 4). The signs follow from the
fin geometry of the vehicle file instead of a table: a + deflection moves the trailing edge
toward ``t``, the lift on the fin points along ``-t`` and acts at the fin's centre of
pressure ``r``, so the moment per unit lift is ``r x (-t)`` (:func:`polarity_table`). This
works for any cross or X layout; for the cross layout it gives DESIGN.md's table.

Where the evidence lies depends on what the autopilot holds:

* an axis the autopilot does *not* hold (roll on many vehicles) shows the fault's moment in
  the motion: the roll angle settles where the hydrostatic restoring moment ``W GM sin(phi)``
  balances ``f_K``, and the predictor (fed the commands) does not expect it, so the roll
  residual has the sign of ``f_K``;
* an axis the autopilot holds (pitch and yaw always, roll on some vehicles) shows the fault
  in the commands: the autopilot adds the command change that cancels the fault's moment on
  that axis. The fitted allocation (:mod:`rudder_fd.chain.allocation`) says which change
  answers an offset on each fin; the observed change of the commands since before the alarm
  is compared with it. The sign with which a held axis shows in the predictor's residuals
  depends on what the model learned from closed-loop data, so those signs decide nothing in
  :class:`Isolator` (:func:`isolate`, the paper's sign-table rule, is not used by it): an
  alarm with no trim before it to compare the commands with names no fin. Their *size* still
  says on which held axis something went unexpected: a small offset named on one fin pair
  needs its axis not to lie quiet while the other pair's axis stands out
  (:data:`AXIS_EVIDENCE`).

:class:`Isolator` runs this per tick once a deflection alarm is up; its constants are the
named fields of :class:`IsolationConfig`.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np

from rudder_fd.chain.allocation import Allocation
from rudder_fd.fins import FINS, Direction, check_fin, direction_of
from rudder_fd.vehicle import DetectionVehicle

AXES: Final[tuple[str, ...]] = ('roll', 'pitch', 'yaw')
"""Moment axes of the polarity table and of :func:`isolate`'s input: K, M, N."""

PolarityTable = dict[tuple[str, int], tuple[int, int, int]]


def polarity_table(vehicle: DetectionVehicle, rel_tol: float = 0.05) -> PolarityTable:
    """Signs of the moment a fin offset adds (our Table 4), from the fin geometry.

    Parameters
    ----------
    vehicle : the detection vehicle (fin layout and positions are used)
    rel_tol : a component smaller than ``rel_tol`` times the largest one of its row is 0

    Returns
    -------
    mapping ``(fin, sign)`` -> ``(s_K, s_M, s_N)``, each +1, -1 or 0; ``sign`` is +1 or -1 in
    the fin's convention (vertical +: trailing edge to starboard; horizontal +: up).
    """
    if not 0 <= rel_tol < 1:
        raise ValueError(f'polarity_table: rel_tol must be in [0, 1), got {rel_tol}')
    table: PolarityTable = {}
    for fin, row in zip(FINS, vehicle.fins.moment_directions()):
        big = float(np.max(np.abs(row)))
        signs = tuple(0 if abs(v) < rel_tol * big else (1 if v > 0 else -1) for v in row)
        table[(fin, 1)] = signs
        table[(fin, -1)] = tuple(-s for s in signs)
    return table


def moment_per_rad(vehicle: DetectionVehicle, speed_mps: float) -> np.ndarray | None:
    """Moment added per radian of + offset on each fin, ``1/2 rho S C_La V^2 (r x -t)`` (linear lift).

    Returns
    -------
    (4, 3) array, N m / rad, rows in FINS order, columns K, M, N; None when the vehicle file
    has no fin area and lift slope
    """
    if not math.isfinite(speed_mps):
        raise ValueError(f'moment_per_rad: speed must be finite, got {speed_mps}')
    lift = vehicle.fin_lift_coefficient()
    if lift is None:
        return None
    return lift * speed_mps ** 2 * vehicle.fins.moment_directions()


@dataclass(frozen=True)
class Isolation:
    """Best explanation of a residual sign pattern (see :func:`isolate`)."""

    fin: str
    sign: int
    direction: Direction
    score: float
    runner_up: tuple[str, int]
    runner_up_score: float

    @property
    def margin(self) -> float:
        """``score - runner_up_score`` (>= 0); threshold it to refuse ambiguous patterns."""
        return self.score - self.runner_up_score


def _as_axes(z: Mapping[str, float] | np.ndarray) -> tuple[float, float, float]:
    if isinstance(z, Mapping):
        missing = [a for a in AXES if a not in z]
        if missing:
            raise ValueError(f'isolate: z needs keys {", ".join(AXES)}; missing {", ".join(missing)}')
        values = [float(z[a]) for a in AXES]
    else:
        arr = np.asarray(z, dtype=float)
        if arr.shape != (3,):
            raise ValueError(f'isolate: z must be a mapping or a (3,) array (roll, pitch, yaw), got {arr.shape}')
        values = [float(v) for v in arr]
    return tuple(v if math.isfinite(v) else 0.0 for v in values)


def isolate(z: Mapping[str, float] | np.ndarray, table: PolarityTable, *, penalty: float = 1.0,
            significance: float = 1.0) -> Isolation | None:
    """Pick the (fin, direction) whose moment polarity best explains the residual signs.

    Rule: with ``z = (z_roll, z_pitch, z_yaw)`` the signed, threshold-normalized mean residuals
    over the detection window and ``e`` a candidate's expected signs from ``table``::

        score = sum_{c: e_c != 0} e_c z_c  -  penalty * sum_{c: e_c = 0} max(0, |z_c| - 1)

    The candidate with the highest score wins; ties go to the first in ``table``'s order.
    Non-finite entries of ``z`` count as 0 (no evidence).

    Returns
    -------
    The best :class:`Isolation`, or None when no ``|z_c|`` exceeds ``significance`` or no
    candidate scores above 0.
    """
    if len(table) < 2:
        raise ValueError('isolate: the polarity table needs at least two candidates')
    if not penalty >= 0:
        raise ValueError(f'isolate: penalty must be >= 0, got {penalty}')
    zs = _as_axes(z)
    if max(abs(v) for v in zs) <= significance:
        return None
    scored = []
    for key, expected in table.items():
        score = 0.0
        for e, v in zip(expected, zs):
            score += e * v if e != 0 else -penalty * max(0.0, abs(v) - 1.0)
        scored.append((score, key))
    order = sorted(range(len(scored)), key=lambda k: -scored[k][0])
    best_score, (fin, sign) = scored[order[0]]
    second_score, second = scored[order[1]]
    if best_score <= 0:
        return None
    return Isolation(fin, int(sign), direction_of(fin, sign), float(best_score), second,
                     float(second_score))


def estimate_offset_deg(roll_residual_rad: float, speed_mps: float, fin: str, vehicle: DetectionVehicle, *,
                        pitch_rad: float = 0.0) -> float | None:
    """Offset of ``fin`` that explains a steady roll residual (deg, signed in the fin's convention).

    With roll not held by the autopilot the fault's roll moment is balanced in steady state by
    the hydrostatic restoring moment, ``f_K = W GM cos(theta) sin(phi_res)``; dividing by the
    roll moment per radian of that fin at this speed (:func:`moment_per_rad`, linear lift)
    gives the offset, capped at the fin limit. Real fins stall softly, so a large offset
    comes out somewhat low.

    Returns
    -------
    offset (deg), or None when the vehicle file has no fin area and lift slope (unknown)

    Raises
    ------
    ValueError
        the speed is not > 0, or the fin makes no roll moment in this layout.
    """
    check_fin(fin)
    if not (math.isfinite(speed_mps) and speed_mps > 0):
        raise ValueError(f'estimate_offset_deg: speed must be > 0, got {speed_mps}')
    per_rad = moment_per_rad(vehicle, speed_mps)
    if per_rad is None:
        return None
    moment = vehicle.hull.restoring_nm_per_rad * math.cos(pitch_rad) * math.sin(roll_residual_rad)
    k_per_rad = float(per_rad[FINS.index(fin), 0])
    if abs(k_per_rad) < 1e-12:
        raise ValueError(f'estimate_offset_deg: fin {fin} makes no roll moment in this layout')
    limit = vehicle.fins.max_deg
    return max(-limit, min(limit, math.degrees(moment / k_per_rad)))


# -- the per-tick isolator --------------------------------------------------------------------

@dataclass(frozen=True)
class IsolationConfig:
    """Constants of :class:`Isolator` (monitor ticks are converted with the rate).

    window_s : alarm ticks averaged before deciding (s)
    baseline_span_s : command history searched for the pre-alarm baseline (s)
    baseline_window_s : the baseline is the mean command over the latest quasi-steady window
        of this length (no fin spanning more than twice ``steady_deg``) ending at least
        ``baseline_gap_s`` before the alarm: the trim before the fault, not a manoeuvre (s)
    running_window_s : where the command history holds no such quasi-steady window (a vehicle that
        manoeuvres without pause: weaving, setpoints streamed every few seconds), the baseline is
        each fin's median command over this longer window, ending where the quasi-steady one
        would: the trim the autopilot returns to between its manoeuvres (a brief kick leaves the
        median; a swing about the trim averages out over several of its periods). The fins'
        spread there stands in for the manoeuvre's noise; the decision window must then hold
        still as it is (no compensation wind-up is told from a manoeuvre's), and no dated
        window replaces it (no instant of a manoeuvre is a trim) (s)
    baseline_gap_s : the baseline ends this long before the alarm, before the fault acted, or
        where the change the alarm dates began if that is earlier (:meth:`Isolator.isolate`'s
        ``change_s``) (s)
    dated_window_s : where the alarm dates the change it saw, the command baseline is the mean
        over this short window just before that date: the commands the fault found, which a
        manoeuvre under way moves away from a longer window's mean (s)
    dated_margin_s : that window ends this long before the dated change, which a small fault's
        statistic reaches after the autopilot began to answer it (s). Both chosen before
        measuring (1 s: short enough that a manoeuvre's ramp moves the commands little within
        it; 0.5 s: a few ticks of the statistic's lag), then run once on the
        development set only
    decide_within_s : a decision not reached this long after the alarm began starts over with
        a fresh baseline (an alarm that lasts while nothing isolates is not the fault's) (s)
    min_offset_deg : a smaller implied offset is within the model's error, and a smaller
        compensation (the command change along the named fin's pattern) is no evidence of which
        fin it is: the autopilot answers an offset with a change of about its size (development
        set, correct first decisions: 2.8-7.4 deg for 5 deg offsets on the Sailfish-210, 5.3-10.0
        for 10 deg), while a roll residual with no change behind it (a predictor's standing roll
        error, a decision started over inside its alarm) would be named by the noise (deg)
    persistence_share : share of the window's roll residuals with the mean's sign for a step
        (a manoeuvre transient swings; a fault's residual stays)
    fade_ratio : the window's later half must keep at least this share of the earlier half's
        mean roll residual (a transient fades; a fault does not)
    significance : a mean normalized residual beyond this is evidence (thresholds). An
        alarm's first decision also needs the roll residual's mean over the baseline window
        within it: beyond, the predictor was already off before the change (a manoeuvre it
        never learnt), the trim there is no healthy reference, and the change the alarm saw
        is the prediction's error swinging (development set, sailfish210, a healthy helix: a
        roll residual from -2.4 to +3.5 thresholds in 3 s was named a starboard deflection).
        Set to the same 1 threshold before measuring
    saturation_margin_deg : a fin command within this of the fin limit is saturated (deg)
    saturation_settle_s : no decision while a fin is saturated and this long after (s): the
        autopilot is out of its linear range (its allocation no longer predicts its
        compensation) and the predictor extrapolates; a fault's evidence outlasts the manoeuvre
    steady_deg : a decision needs quasi-steady commands: over the decision window no fin's
        command spans more than this (deg). In a manoeuvre's transient the predictor's error
        is largest and the commands say nothing of a compensation; a fault outlasts it.
        Motion along one fin's compensation pattern does not count: it is the autopilot still
        winding up its answer to that fin's offset (see ``ramp_share``)
    ramp_share : where the commands move within the decision window only along one fin's
        compensation pattern, only that fin may be named, and only if its pattern explains at
        least this share of the command change since the baseline (squared norm; stricter than
        :data:`EXPLAINED_SHARE`): a manoeuvre's return along the same pattern leaves a change
        the fault's pattern does not explain. 0.8 was set on remus100's development
        deflections (5 deg: the one run that struck in a depth manoeuvre's return), before the
        whole development set was run. A decision in such a window also needs an offset no
        lost blade could show (:meth:`~rudder_fd.chain.resolution.TypeResolver.beyond_lost_blade`,
        the monitor's check): a zigzag's yaw command lies along a rudder's pattern too
    hold_s, hold_share, hold_below_deg : a stuck offset keeps its apparent offset, a transient's
        fades: a decision whose offset estimate is under ``hold_below_deg`` is named only once
        the estimate has held ``hold_s`` on the same fin and sign, ending at least
        ``hold_share`` of where it began (:class:`OffsetHold`, run by the monitor); one that
        fades sooner is taken back and decided afresh. On the development set's healthy
        Sailfish-210 flights, the small decisions that became false alarms had estimates
        falling by 10-40 % within 1 s, while those of 5 deg deflections held or grew. Such a
        decision must also find its fin's axis not quiet (:data:`AXIS_EVIDENCE`). 6 deg: twice
        ``min_offset_deg``, the estimate's error floor; a larger offset stands by itself
        (s, share, deg)
    """

    window_s: float = 1.5
    baseline_span_s: float = 60.0
    baseline_window_s: float = 4.0
    running_window_s: float = 30.0
    baseline_gap_s: float = 2.0
    dated_window_s: float = 1.0
    dated_margin_s: float = 0.5
    decide_within_s: float = 10.0
    min_offset_deg: float = 3.0
    persistence_share: float = 0.9
    fade_ratio: float = 0.5
    significance: float = 1.0
    saturation_margin_deg: float = 1.0
    saturation_settle_s: float = 3.0
    steady_deg: float = 4.0
    ramp_share: float = 0.8
    hold_s: float = 1.0
    hold_share: float = 0.9
    hold_below_deg: float = 6.0

    def __post_init__(self) -> None:
        for name in ('window_s', 'baseline_span_s', 'baseline_window_s', 'running_window_s', 'baseline_gap_s',
                     'dated_window_s',
                     'decide_within_s',
                     'significance',
                     'saturation_margin_deg', 'saturation_settle_s', 'steady_deg'):
            if not getattr(self, name) > 0:
                raise ValueError(f'IsolationConfig.{name} must be > 0, got {getattr(self, name)}')
        if not self.baseline_span_s > self.baseline_gap_s + max(self.baseline_window_s, self.running_window_s):
            raise ValueError('IsolationConfig: baseline_span_s must exceed baseline_gap_s + baseline_window_s '
                             'and baseline_gap_s + running_window_s')
        if not 0 <= self.dated_margin_s:
            raise ValueError(f'IsolationConfig.dated_margin_s must be >= 0, got {self.dated_margin_s}')
        for name in ('min_offset_deg', 'hold_s', 'hold_below_deg'):
            if not 0 <= getattr(self, name):
                raise ValueError(f'IsolationConfig.{name} must be >= 0, got {getattr(self, name)}')
        for name in ('persistence_share', 'fade_ratio', 'ramp_share', 'hold_share'):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f'IsolationConfig.{name} must be in [0, 1], got {getattr(self, name)}')


IN_PLANE_MIN_DEG: Final[float] = 12.0
"""While the other fin pair steers (a depth change under way, a turn), a fin whose own pair holds
still may be named, but only with an offset estimate of at least this (deg): the other plane's
manoeuvre moves the predictor's error and the residuals on both axes, which a small offset's
evidence does not outweigh (:data:`AXIS_EVIDENCE`), while a large one's compensation is the
change itself. Its pattern must still explain ``EXPLAINED_SHARE`` of the whole command change,
so a depth change that shifts the elevators' mean far holds it up all the same; only a swing
about their trim, or a small shift, lets it through. Twice the default ``hold_below_deg``, set
before measuring; a 10 deg offset waits for the commands to hold still."""


def _other_planes(allocation: Allocation, compensation: np.ndarray, axis_share: np.ndarray,
                  min_share: float = 0.9, max_cos: float = 0.2) -> list[np.ndarray | None]:
    """Per fin, the unit command direction with which the autopilot steers the *other* pair's
    axis (pitch for a rudder, yaw for an elevator: that axis's column of the fitted allocation),
    or None where that does not separate from the fin's own answer: a fin acting on both axes
    alike (under ``min_share`` of its held-axis moment on its own axis: an X layout), an axis
    the autopilot does not actuate, or a direction not near orthogonal to the fin's
    compensation pattern (|cos| above ``max_cos``)."""
    out: list[np.ndarray | None] = []
    for i in range(len(FINS)):
        pitch_share, yaw_share = (float(v) for v in axis_share[i])
        if max(pitch_share, yaw_share) < min_share:
            out.append(None)
            continue
        other = 2 if pitch_share > yaw_share else 1          # allocation columns: roll, pitch, yaw
        if not allocation.active[other]:
            out.append(None)
            continue
        u = np.asarray(allocation.matrix[:, other], dtype=float)
        norm = float(np.linalg.norm(u))
        pattern = compensation[:, i]
        pn = float(np.linalg.norm(pattern))
        if norm <= 0 or pn <= 0 or abs(float(u @ pattern)) > max_cos * norm * pn:
            out.append(None)
            continue
        out.append(u / norm)
    return out


@dataclass(frozen=True, slots=True)
class Candidate:
    """The isolator's verdict: fin, sign (+1 / -1 in the fin's convention), offset estimate (deg or None)."""

    fin: str
    sign: int
    offset_deg: float | None
    attack_range_deg: tuple[float, float] | None = None
    """Set only on a decision made while the commands moved along the fin's compensation pattern
    (:meth:`Isolator._steady`): the lowest and highest angle of attack (deg, signed, command
    plus inflow) the fin had over the baseline and the decision window. A lost blade's apparent
    offset follows an angle of attack the fin had, which a moving command has not let settle;
    see :meth:`Isolator.withdraw`."""

    @property
    def direction(self) -> Direction:
        return direction_of(self.fin, self.sign)


I_PITCH, I_ROLL, I_YAW_ACC, I_YAW_RATE = range(4)
"""Index of each residual channel of :data:`rudder_fd.chain.threshold.CHANNELS` (and of every
residual, threshold and z vector); the monitor takes them from here."""

AXIS_EVIDENCE: Final[float] = 3.0
"""A decision whose offset estimate is under ``hold_below_deg``, or one made while the other pair
steers (:data:`IN_PLANE_MIN_DEG`), is not named on a fin whose own held axis (pitch or yaw, from
the fin geometry) shows a mean normalized residual of at most a third of the other axis's, where
that one is beyond ``significance`` (dimensionless ratio). A fin's offset pushes its own axis,
which the predictor, fed the commands, does not expect; a manoeuvre on the other axis that the
predictor follows less well moves the other pair's commands and that axis's residual. While the
other pair steers, its movement is taken for a manoeuvre the predictor follows; an unexpected
motion on that axis alone says it is the answer to a fault on that pair instead. Only the residuals' magnitudes count: their signs on a held axis follow the closed
loop. Development set, 5-15 deg deflections of the four variants, the first three decisions
after each onset: the ratio held in 9 runs for a decision on the wrong fin pair and in 3 for
one on the right pair (two of those 15 deg, which the size limit spares). 3 chosen before
measuring outcomes (2 caught the right pair in 8 runs). For an X layout every fin acts on both
axes alike and the test never holds a decision."""

COMPENSATION_EXCESS: Final[tuple[float, float]] = (1.5, 2.0)
"""(share, deg): the command change attributed to a stuck offset is at most ``share * |offset|
+ deg`` (the autopilot cancels the offset's moment, no more; the rest is the offset estimate's
error and the command noise)."""


EXPLAINED_SHARE: Final[float] = 0.8
"""A fin is named only if its compensation pattern explains this share of the command change's
squared norm (dimensionless): what it leaves unexplained is at most half the size of what it
explains. A manoeuvre under way moves the other fin pair too, and where it moves it by
more than that, the pair the fault's answer lies on cannot be told from the manoeuvre's yet:
the decision waits for the manoeuvre to pass. First half (the change and the pattern at most
45 deg apart; remus100 wrong fin or direction 12 -> 7 on the development set); 0.8, the
ramp's share, after per-decision dumps of six of the development set's wrong-pair 5 deg
decisions (the pattern they named explained 0.59-0.77 of the change in three, 0.82-0.91 in
the other three)."""


class OffsetHold:
    """The hold of a small decision (:class:`IsolationConfig` ``hold_s``, ``hold_share``,
    ``hold_below_deg``): a stuck offset keeps its apparent offset, a transient's fades.

    :meth:`admit` each decision the isolator returns; a small one is named only once its
    estimate has held ``hold_s`` on the same fin and sign, ending at least ``hold_share`` of
    where it began. One that fades is taken back (``on_fade``, the isolator's
    :meth:`Isolator.withdraw`) and decided afresh. A fin already latched, or held once since
    :meth:`clear`, needs no more.
    """

    def __init__(self, config: IsolationConfig, on_fade: Callable[[], None]) -> None:
        self.config = config
        self._on_fade = on_fade
        self.clear()

    def clear(self) -> None:
        """Forget the hold in progress (the alarm dropped, or a restart of time)."""
        self._key: tuple[str, int] | None = None
        self._since = math.nan      # when the estimate on this fin and sign began (s)
        self._start = math.nan      # its size then (deg)
        self._held = False

    def admit(self, t: float, found: Candidate, latched_fin: str | None) -> bool:
        """Whether ``found`` (decided at time ``t``, s) may be named now; ``latched_fin``: the fin
        of the latched fault, if any."""
        cfg = self.config
        if (found.offset_deg is None or abs(found.offset_deg) >= cfg.hold_below_deg
                or latched_fin == found.fin):
            return True
        key = (found.fin, found.sign)
        if self._key != key:
            self._key, self._since, self._start, self._held = key, t, abs(found.offset_deg), False
            return cfg.hold_s == 0.0
        if self._held:
            return True
        if t - self._since < cfg.hold_s - 1e-9:
            return False
        if abs(found.offset_deg) >= cfg.hold_share * self._start:
            self._held = True
            return True
        self.clear()
        self._on_fade()
        return False


class Isolator:
    """Which fin and direction, from the residuals and the autopilot's compensation, tick by tick.

    Feed every warm tick with :meth:`observe`; while a deflection alarm is up call
    :meth:`isolate`, which returns None until it can decide and the same fin and direction
    from then on (with a refreshed offset estimate). :meth:`release` when the alarm drops.

    Parameters
    ----------
    vehicle : the detection vehicle (polarity, roll restoring, fin lift)
    allocation : the autopilot's fitted allocation (the compensation patterns)
    rate_hz : monitor rate
    config : constants
    """

    def __init__(self, vehicle: DetectionVehicle, allocation: Allocation, rate_hz: float,
                 config: IsolationConfig | None = None) -> None:
        self.config = cfg = config if config is not None else IsolationConfig()
        self.vehicle = vehicle
        self.polarity = polarity_table(vehicle)
        self.compensation = allocation.compensation()        # (4, 4): column i per unit + offset on fin i
        self.roll_held = allocation.active[0]
        n = max(1, round(cfg.window_s * rate_hz))
        self._z: deque[np.ndarray] = deque(maxlen=n)
        self._roll: deque[float] = deque(maxlen=n)
        self._cmd: deque[np.ndarray] = deque(maxlen=max(n + 1, round(cfg.baseline_span_s * rate_hz)))
        self._roll_angle: deque[float] = deque(maxlen=self._cmd.maxlen)
        self._speed_hist: deque[float] = deque(maxlen=self._cmd.maxlen)
        self._z_roll: deque[float] = deque(maxlen=self._cmd.maxlen)    # normalized roll residual
        self._flow: deque[np.ndarray] = deque(maxlen=self._cmd.maxlen)
        self._segment: deque[int] = deque(maxlen=self._cmd.maxlen)   # series number of each tick (suspend)
        self._series = 0
        self._roll_row = allocation.basis[0] / max(float(np.linalg.norm(allocation.basis[0])), 1e-12)
        self._pitch_row = np.asarray(allocation.basis[1], dtype=float)
        # (4, 2): per fin, the share of its held-axis moment on pitch and on yaw (magnitudes)
        axes = np.abs(np.asarray(allocation.basis, dtype=float)[1:3].T)
        self._axis_share = axes / np.maximum(axes.sum(axis=1, keepdims=True), 1e-12)
        self._demand_of = np.linalg.pinv(np.asarray(allocation.basis, dtype=float).T)   # (3, 4): commands -> demand
        self._max_rad = math.radians(vehicle.fins.max_deg)
        self._gap = round(cfg.baseline_gap_s * rate_hz)
        self._rate_hz = float(rate_hz)
        self._base_n = max(1, round(cfg.baseline_window_s * rate_hz))
        self._running_n = max(self._base_n, round(cfg.running_window_s * rate_hz))
        self._dated_n = max(1, round(cfg.dated_window_s * rate_hz))
        self._dated_margin = round(cfg.dated_margin_s * rate_hz)
        self._max_ticks = max(n + 1, round(cfg.decide_within_s * rate_hz))
        self._saturated_rad = math.radians(max(0.0, vehicle.fins.max_deg - cfg.saturation_margin_deg))
        self._settle = max(1, round(cfg.saturation_settle_s * rate_hz))
        self._steady_rad = math.radians(cfg.steady_deg)
        self._other_plane = _other_planes(allocation, self.compensation, self._axis_share)
        self.reset()

    def reset(self) -> None:
        """Forget every window (a series restart)."""
        self._since_saturated = self._settle
        self._cmd.clear()
        self._flow.clear()
        self._roll_angle.clear()
        self._speed_hist.clear()
        self._z_roll.clear()
        self._segment.clear()
        self.suspend()

    def suspend(self) -> None:
        """An input fell silent: the decision in progress ends, the histories stay (the trim
        before a fault is still that trim after a DVL dropout). Windows never span the silence:
        ticks observed after it start a new series."""
        self.release()
        self._z.clear()
        self._roll.clear()
        self._series += 1

    def release(self) -> None:
        """The alarm dropped: the next alarm starts a new decision."""
        self._ticks = 0
        self._gated = 0
        self._choice: tuple[str, int] | None = None
        self._ramping: frozenset[str] | None = None
        self._in_plane: frozenset[str] = frozenset()
        self._base: np.ndarray | None = None
        self._base_attack: np.ndarray | None = None
        self._base_speed = math.nan   # mean speed over the baseline window (m/s)
        self._long_gap = False
        self._running = False     # the baseline is the running median of a manoeuvring vehicle (no steady window)
        self._base_roll = (math.nan, math.nan, math.nan)
        self._base_z_roll = 0.0     # mean normalized roll residual over the baseline window
        self._fresh = False       # a decision started over within one alarm: the change it dated is spent

    @property
    def attack_before(self) -> np.ndarray | None:
        """(4,) each fin's angle of attack (rad; command plus inflow) over the pre-alarm window this
        decision compares with, or None: no baseline yet, or one a slow alarm's window back (the
        fault began somewhere in that window, so the fins' angles there say nothing of the
        angle the fault started from)."""
        if self._base_attack is None or self._long_gap:
            return None
        return self._base_attack.copy()

    def observe(self, z: np.ndarray, roll_residual: float, speed: float, commands: np.ndarray,
                roll: float = math.nan, flow: np.ndarray | None = None) -> None:
        """One warm tick: normalized residuals (4,), roll residual (rad), speed (m/s), commands (4,) (rad),
        measured roll angle (rad), inflow angle at each fin (4,) (rad; None: 0)."""
        self._z.append(z)
        self._z_roll.append(float(z[I_ROLL]))
        self._roll.append(roll_residual)
        self._cmd.append(commands)
        self._roll_angle.append(roll)
        self._speed_hist.append(speed)
        self._flow.append(np.zeros(len(FINS)) if flow is None else flow)
        self._segment.append(self._series)
        if float(np.max(np.abs(commands))) >= self._saturated_rad:
            self._since_saturated = 0
        else:
            self._since_saturated += 1

    def _roll_balance(self, fin: str) -> float | None:
        """:func:`estimate_offset_deg` over the window, or None where it cannot say: lift unknown, or
        the vehicle not moving through the water (a DVL reading 0 m/s: no fin makes lift)."""
        speed = self._window_speed()
        if not (math.isfinite(speed) and speed > 0.0):
            return None
        return estimate_offset_deg(float(np.mean(self._roll)), speed, fin, self.vehicle)

    def _offset(self, fin: str, sign: int, command_amplitude: float | None) -> float | None:
        """Offset estimate (deg): from the roll balance where roll is free and lift is known, else
        from the size of the autopilot's compensation (a lower bound until its integrators settle)."""
        if not self.roll_held:
            est = self._roll_balance(fin)
            if est is not None:
                return est
        if command_amplitude is None:
            return None
        return sign * math.degrees(max(0.0, command_amplitude))

    def isolate(self, gap_s: float | None = None, change_s: float | None = None) -> Candidate | None:
        """Call on every alarm tick (after :meth:`observe`); None until decided.

        ``gap_s``: where only a slow detector alarms, the fault began up to that long ago (s).
        A decision then ends its baseline that long back instead of ``baseline_gap_s``; one
        still open that a prompt alarm started on the short gap starts over so (the prompt
        alarm has dropped: its baseline may lie inside the fault). Where the command history
        holds no quiet-enough trim that far back (or, for a prompt alarm, ``baseline_gap_s``
        back: too soon after a restart of time), nothing is decided: the residual signs alone do
        not say which fin. A stale input does not empty the history (:meth:`suspend`).

        ``change_s``: where a prompt alarm is up, how long ago it dates the change it saw begin
        (:meth:`~rudder_fd.chain.monitor.DeflectionAlarm.change_s`); the baseline then ends
        where that change began if that is earlier than ``baseline_gap_s`` before the alarm (a
        prompt alarm of a large fault comes within that gap, and its baseline stays as it was).
        A small offset's residual can take seconds to build its alarm while the autopilot
        answers it from the start, so a baseline 2 s before the alarm would hold the
        compensation it looks for (remus100_roll, development set: 5 deg deflections alarmed
        4-8 s after the fault and were never named). Capped so the baseline window still fits
        the command history. The command baseline is then the mean over ``dated_window_s``
        ending ``dated_margin_s`` before the date, where the fins held still there: a fault
        that strikes in a manoeuvre finds the fins away from the steady window's mean. Only the
        first decision of an alarm goes back so: one that starts over (``decide_within_s``)
        takes a fresh baseline before the alarm tick it starts on, as without ``change_s``.
        """
        cfg = self.config
        if self._choice is not None:
            fin, sign = self._choice
            return Candidate(fin, sign, self._offset(fin, sign, self._amplitude(fin, sign)))
        if gap_s is not None and self._ticks > 0 and not self._long_gap:
            self.release()        # only the slow alarm holds it up now: start over on the long gap
        if self._ticks == 0 and self._since_saturated < self._settle:
            return None           # a saturated autopilot: wait for it to fly in its linear range again
        if self._ticks == 0:
            self._long_gap = gap_s is not None
            back = 0
            if gap_s is not None:
                gap = round(gap_s * self._rate_hz)
            else:
                # the baseline ends baseline_gap_s before the alarm, or where the change the alarm
                # dates began if that is earlier
                back = 0 if change_s is None or self._fresh else round(change_s * self._rate_hz)
                gap = max(self._gap, min(back, self._cmd.maxlen - self._base_n))
            self._base = self._baseline(gap)
            if back > 0 and self._base is not None and not self._running:
                self._dated_baseline(back + self._dated_margin)
        self._ticks += 1
        if self._ticks - self._gated > self._max_ticks:
            self.release()        # nothing isolated from this alarm: start over with a fresh baseline
            self._fresh = True
            return None
        if self._ticks < self._z.maxlen or self._base is None:
            return None           # no trim before the alarm (too soon after a restart): no fin to name
        if self._since_saturated < self._settle or not self._steady():
            self._gated += 1      # a manoeuvre's tick does not count against the decision's time
            return None           # a manoeuvre: the evidence must outlast it
        found = self._decide()
        if found is None and self._ramping is not None and not self._ramping:
            self._gated += 1      # only the other pair's steering let it try: still a manoeuvre's tick
        return found

    def _decide(self) -> Candidate | None:
        """:meth:`isolate` on a tick whose window is steady enough (:meth:`_steady`): the fin and
        sign the evidence names, or None."""
        cfg = self.config
        if not self._fresh and abs(self._base_z_roll) > cfg.significance:
            return None           # the predictor was off before the change: no healthy reference
        zbar = np.mean(np.array(self._z), axis=0)
        rolls = np.array(self._roll)
        roll_significant = abs(zbar[I_ROLL]) > cfg.significance
        if roll_significant and not self._persistent(rolls):
            return None
        if not roll_significant and not self.roll_held:
            return None           # roll is free: its residual must show which pair side it is
        if self.roll_held:
            # the roll residual's sign says little where roll is held; angle and roll command
            # do. Every single-fin offset rolls the vehicle: without that, it is no fin fault
            roll_sign = self._held_roll_sign()
            if roll_sign == 0:
                return None
        else:
            roll_sign = (1 if zbar[I_ROLL] > 0 else -1) if roll_significant else 0
        best = None
        for (cand, cand_sign), (k, _, _) in self.polarity.items():
            if roll_sign and k != roll_sign:
                continue
            amp = self._amplitude(cand, cand_sign)
            if amp is None:
                continue
            if best is None or amp > best[0]:
                best = (amp, cand, cand_sign)
        if best is None or not self._plausible(best[1], best[0]) or not self._explains(best[1], best[2], best[0]):
            return None           # the best-matching fin cannot have caused this change: a manoeuvre
        amplitude, fin, sign = best
        if math.degrees(amplitude) < cfg.min_offset_deg:
            # the autopilot answers an offset with a command change of about its size; a smaller
            # one is no evidence of which fin (the roll sign alone would pick a side by noise)
            return None
        offset = self._offset(fin, sign, amplitude)
        if offset is None:
            return None           # (only without an amplitude, which is set here)
        if abs(offset) < cfg.min_offset_deg:
            return None
        in_plane = self._in_plane_only(fin)
        if (abs(offset) < cfg.hold_below_deg or in_plane) and self._other_axis(fin, zbar):
            return None           # the change lies on this pair, the unexpected motion on the other
        if in_plane and abs(offset) < IN_PLANE_MIN_DEG:
            return None           # the other pair manoeuvres: only a large offset is named meanwhile
        self._choice = (fin, sign)
        if self._ramping is None or in_plane:
            return Candidate(fin, sign, offset)
        i = FINS.index(fin)
        attack = self._recent()[:, i] + np.array(list(self._flow)[-self._z.maxlen:])[:, i]
        if self._base_attack is not None:
            attack = np.append(attack, self._base_attack[i])
        return Candidate(fin, sign, offset, (math.degrees(float(np.min(attack))), math.degrees(float(np.max(attack)))))

    def withdraw(self) -> None:
        """Take back the decision just returned (the caller found its evidence not yet enough):
        the next alarm tick decides afresh, on the same baseline."""
        self._choice = None

    def _baseline(self, gap: int) -> np.ndarray | None:
        """Mean command of the latest quasi-steady window ending ``gap`` ticks or more ago, or None.

        Also keeps that window's roll angle (mean and spread) and roll-demand spread, the
        reference of :meth:`_held_roll_sign`, the fins' angles of attack (:attr:`attack_before`)
        and the mean normalized roll residual (a first decision needs it within
        ``significance``).
        """
        cmds = np.array(self._cmd)
        segment = np.array(self._segment)
        end = len(cmds) - gap
        limit = 2.0 * self._steady_rad
        while end - self._base_n >= 0:
            window = cmds[end - self._base_n:end]
            if segment[end - self._base_n] == segment[end - 1] and np.all(np.ptp(window, axis=0) <= limit):
                return self._set_baseline(slice(end - self._base_n, end))
            end -= max(1, self._base_n // 4)
        end = len(cmds) - gap
        start = end - self._running_n
        if start >= 0 and segment[start] == segment[end - 1]:
            self._running = True
            return self._set_baseline(slice(start, end), np.median)
        return None

    def _set_baseline(self, ticks: slice, centre: Callable[..., np.ndarray] = np.mean) -> np.ndarray:
        """Take the histories' window ``ticks`` as the baseline: its command and angles of attack
        (each fin's ``centre``: mean, or median for a running trim; the command returned), roll angle
        (mean and spread), roll-demand spread, mean normalized roll residual and speed."""
        window = np.array(self._cmd)[ticks]
        angles = np.array(self._roll_angle)[ticks]
        demand = window @ self._roll_row
        self._base_roll = (float(np.mean(angles)), float(np.std(angles)), float(np.std(demand)))
        self._base_z_roll = float(np.mean(np.array(self._z_roll)[ticks]))
        self._base_speed = float(np.mean(np.array(self._speed_hist)[ticks]))
        base = centre(window, axis=0)
        self._base_attack = base + centre(np.array(self._flow)[ticks], axis=0)
        return base

    def _dated_baseline(self, gap: int) -> None:
        """Replace the command baseline (and the angles of attack before) with the mean over the
        ``dated_window_s`` ending ``gap`` ticks ago, if the history reaches and the fins held
        still there (no fin spanning more than ``steady_deg``); else keep the steady window's."""
        end = len(self._cmd) - gap
        if end - self._dated_n < 0:
            return
        window = np.array(list(self._cmd)[end - self._dated_n:end])
        if self._segment[end - self._dated_n] != self._segment[end - 1] or not np.all(
                np.ptp(window, axis=0) <= self._steady_rad):
            return
        self._base = np.mean(window, axis=0)
        self._base_speed = float(np.mean(list(self._speed_hist)[end - self._dated_n:end]))
        flow = np.array(list(self._flow)[end - self._dated_n:end])
        self._base_attack = self._base + np.mean(flow, axis=0)

    def _held_roll_sign(self) -> int:
        """Sign of the fault's roll moment where the autopilot holds roll, 0 if unclear.

        A held roll still gives way partly (the roll angle moves with the moment) while the
        autopilot's roll command opposes it: both move, the angle with the moment and the roll
        demand against it, each measured against the baseline in units of its own spread there.
        """
        if self._base is None or not np.isfinite(self._base_roll[0]):
            return 0
        n = self._z.maxlen
        roll_now = float(np.mean(list(self._roll_angle)[-n:]))
        demand_now = float(np.mean(self._recent() @ self._roll_row))
        mean0, roll_sd, demand_sd = self._base_roll
        floor_roll, floor_demand = math.radians(0.05), math.radians(0.05)      # AHRS / command resolution
        k_angle = (roll_now - mean0) / max(roll_sd, floor_roll)
        k_demand = -(demand_now - float(self._trim() @ self._roll_row)) / max(demand_sd, floor_demand)
        score = k_angle + k_demand
        if abs(score) < 2.0 * self.config.significance:
            return 0
        return 1 if score > 0 else -1

    def _plausible(self, fin: str, amplitude: float) -> bool:
        """Can an offset on ``fin`` have caused this much compensation? Where roll is free and lift
        known, the roll balance sizes the offset; the autopilot does not answer with more than it
        (:data:`COMPENSATION_EXCESS`), so a larger command change belongs to a manoeuvre."""
        if self.roll_held:
            return True
        est = self._roll_balance(fin)
        if est is None:
            return True
        share, extra_deg = COMPENSATION_EXCESS
        return math.degrees(amplitude) <= share * abs(est) + extra_deg

    def _explains(self, fin: str, sign: int, amplitude: float) -> bool:
        """The fin's compensation pattern at this amplitude accounts for at least
        ``EXPLAINED_SHARE`` of the command change since the baseline (its squared norm); where
        the window is steady only along some fins' patterns (:meth:`_steady`), ``fin`` must be
        one of them and its pattern must explain ``ramp_share``; where it is steady only in
        ``fin``'s plane (the other pair steering), the whole change still counts: a fault on
        the other pair shows there, and its pattern's part in this plane alone would pass for
        this fin's."""
        share = EXPLAINED_SHARE
        change = self._change()
        if self._ramping is not None and not self._in_plane_only(fin):
            if fin not in self._ramping:
                return False
            share = self.config.ramp_share
        total = float(change @ change)
        rest = change - amplitude * sign * self.compensation[:, FINS.index(fin)]
        return total <= 0 or 1.0 - float(rest @ rest) / total >= share

    def _in_plane_only(self, fin: str) -> bool:
        """The window is steady for ``fin`` only with the other pair's steering taken out
        (:attr:`_in_plane`), not along its own compensation pattern (:attr:`_ramping`, whose
        path, with its lost-blade check, comes first)."""
        return self._ramping is not None and fin in self._in_plane and fin not in self._ramping

    def _other_axis(self, fin: str, zbar: np.ndarray) -> bool:
        """Whether the decision window's residuals point away from ``fin``'s held axis
        (:data:`AXIS_EVIDENCE`): the other axis's mean normalized residual is beyond
        ``significance`` and at least that many times this fin's own. A non-finite channel
        counts as 0 (no evidence, as in the module function :func:`isolate`): on the other
        axis it holds nothing, on the fin's own it can only make the hold likelier."""
        pitch, yaw_acc, yaw_rate = (abs(v) if math.isfinite(v) else 0.0
                                    for v in (float(zbar[c]) for c in (I_PITCH, I_YAW_ACC, I_YAW_RATE)))
        yaw = max(yaw_acc, yaw_rate)
        share = self._axis_share[FINS.index(fin)]
        own = float(share[0] * pitch + share[1] * yaw)
        other = float(share[1] * pitch + share[0] * yaw)
        return other > self.config.significance and other >= AXIS_EVIDENCE * own

    def _window_speed(self) -> float:
        """Mean speed over the decision window (m/s; NaN before any tick of this series)."""
        if not self._z:
            return math.nan
        return float(np.mean(list(self._speed_hist)[-len(self._z):]))

    def _recent(self) -> np.ndarray:
        """The commands of the decision window, (n, 4) rad."""
        return np.array(list(self._cmd)[-self._z.maxlen:])

    def _change(self) -> np.ndarray:
        """Mean command of the decision window minus the baseline, (4,) rad (a baseline is set)."""
        return np.mean(self._recent(), axis=0) - self._trim()

    def _trim(self) -> np.ndarray:
        """The baseline commands as the trim the autopilot needs at the decision window's speed, (4,) rad.

        The pitch trim holds depth against the hydrostatic moment and force (weight and buoyancy,
        centre of gravity off the centre of buoyancy), which do not change with speed, while a
        fin's lift grows as ``V^2 delta``: the pitch part of the trim (its pitch demand, along the
        allocation's pitch row) scales with ``(V_before / V_now)^2``. A fault struck before a turn
        that slows the vehicle otherwise leaves an elevator change that looks like a
        compensation. The roll and yaw parts answer propeller torque and flow asymmetries,
        which grow with ``V^2`` as the lift does: they stay. Unscaled where either speed is
        unknown or not positive; held within the fin limit.
        """
        base = self._base
        v_now = self._window_speed()
        v_base = self._base_speed
        if not (math.isfinite(v_now) and math.isfinite(v_base) and v_now > 0 and v_base > 0):
            return base
        pitch = float(self._demand_of[1] @ base)
        scaled = base + ((v_base / v_now) ** 2 - 1.0) * pitch * self._pitch_row
        return np.clip(scaled, -self._max_rad, self._max_rad)

    def _steady(self) -> bool:
        """Whether the decision window's commands hold still enough to decide on: no fin's
        command spans more than ``steady_deg`` over the window as they are, or once one of two
        things is taken out.

        * The part of the change since the baseline along one fin's compensation pattern: the
          autopilot winding up its answer to an offset moves the commands along that pattern
          for seconds, and a large fault's answer spans more than ``steady_deg``.
        * The other fin pair's steering (:func:`_other_planes`; all four commands must hold
          still once that direction is taken out): a turn moves the rudders together and says
          nothing of an elevator's offset, nor a depth change of a rudder's
          (:data:`IN_PLANE_MIN_DEG`).

        Against a running baseline (``running_window_s``) the commands must hold still as they
        are: a manoeuvre's kick along a fin's pattern is not that fin's answer.

        Sets :attr:`_ramping`: None where the commands held still as they are, else the fins
        along whose pattern they moved; and :attr:`_in_plane`: the fins whose pair held still
        with the other pair's steering taken out (empty where they held still as they are, and
        against a running baseline). Neither set: not steady."""
        recent = self._recent()
        self._ramping = None
        self._in_plane = frozenset()
        if np.all(np.ptp(recent, axis=0) <= self._steady_rad):
            return True
        if self._base is None or self._running:
            return False
        in_plane = set()
        for fin, u in zip(FINS, self._other_plane):
            if u is not None and np.all(np.ptp(recent - np.outer(recent @ u, u), axis=0) <= self._steady_rad):
                in_plane.add(fin)
        self._in_plane = frozenset(in_plane)
        change = recent - self._trim()
        ramping = set()
        for i, fin in enumerate(FINS):
            pattern = self.compensation[:, i]
            norm = float(pattern @ pattern)
            if norm <= 0:
                continue
            rest = change - np.outer(change @ pattern / norm, pattern)
            if np.all(np.ptp(rest, axis=0) <= self._steady_rad):
                ramping.add(fin)
        self._ramping = frozenset(ramping)
        return bool(ramping) or bool(in_plane)

    def _amplitude(self, fin: str, sign: int) -> float | None:
        """Offset (rad) whose compensation best matches the command change since the baseline."""
        if self._base is None:
            return None
        expected = sign * self.compensation[:, FINS.index(fin)]
        norm = float(expected @ expected)
        if norm <= 0:
            return None
        return float(self._change() @ expected / norm)

    def _persistent(self, rolls: np.ndarray) -> bool:
        """A step-like roll residual: one sign throughout, the later half not fading."""
        cfg = self.config
        half = len(rolls) // 2
        mean = float(np.mean(rolls))
        same = float(np.mean(np.sign(rolls) == np.sign(mean)))
        return (same >= cfg.persistence_share
                and abs(float(np.mean(rolls[half:]))) >= cfg.fade_ratio * abs(float(np.mean(rolls[:half]))))
