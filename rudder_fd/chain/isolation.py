"""Fault isolation from the residual signs: which fin, which direction (paper section 3.5.3).

An offset on one fin adds a roll / pitch / yaw moment ``f = (f_K, f_M, f_N)`` (Eq. 19) whose
signs depend on the fin and the direction (the paper's Table 4, Eq. 17-18). We derive the
signs from the fin geometry instead of tabulating them: a + deflection moves the trailing
edge toward ``t``, the lift on the fin points along ``-t`` and acts at the fin's centre of
pressure ``r``, so the moment per unit lift is ``r x (-t)`` (body axes K, M, N). This works
for any cross or X layout; for the cross layout it gives DESIGN.md's table.

Sign of the residuals. A residual is *measured minus predicted*. Under the closed-loop
autopilot pitch and yaw are controlled and roll is not:

* roll: the measurement shows the fault's roll moment, the model (fed the commands) does not
  predict it, so the roll residual has the sign of ``f_K``;
* pitch and yaw: the autopilot's compensating command is an input of the model, so the model
  predicts the compensation's effect (opposite to the fault), while the measurement shows
  fault plus compensation, about zero. Measured minus predicted is then again the sign of
  the fault moment.

So the expected residual sign pattern of a fault equals its moment polarity, on every channel.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np

from rudder_fd.fins import FINS, Direction, check_fin, direction_of
from rudder_fd.sim.vehicle import Vehicle

AXES: Final[tuple[str, ...]] = ('roll', 'pitch', 'yaw')
"""Moment axes of the polarity table and of :func:`isolate`'s input: K, M, N."""

PolarityTable = dict[tuple[str, int], tuple[int, int, int]]


def _moment_directions(vehicle: Vehicle) -> np.ndarray:
    """(4, 3) moment per unit lift of a + deflection, ``r x (-t)`` (m), FINS order."""
    r, t = vehicle.fins.geometry()
    return np.cross(r, -t)


def polarity_table(vehicle: Vehicle, rel_tol: float = 0.05) -> PolarityTable:
    """Signs of the moment a fin offset adds (our Table 4), from the fin geometry.

    Parameters
    ----------
    vehicle : the vehicle (fin layout, position and radius are used)
    rel_tol : a component smaller than ``rel_tol`` times the largest one of its row is 0

    Returns
    -------
    mapping ``(fin, sign)`` -> ``(s_K, s_M, s_N)``, each +1, -1 or 0; ``sign`` is +1 or -1 in
    the fin's convention (vertical +: trailing edge to starboard; horizontal +: up).
    """
    if not 0 <= rel_tol < 1:
        raise ValueError(f'polarity_table: rel_tol must be in [0, 1), got {rel_tol}')
    table: PolarityTable = {}
    for fin, row in zip(FINS, _moment_directions(vehicle)):
        big = float(np.max(np.abs(row)))
        signs = tuple(0 if abs(v) < rel_tol * big else (1 if v > 0 else -1) for v in row)
        table[(fin, 1)] = signs
        table[(fin, -1)] = tuple(-s for s in signs)
    return table


def moment_per_rad(vehicle: Vehicle, speed_mps: float) -> np.ndarray:
    """Moment added per radian of + offset on each fin, ``1/2 rho S C_La V^2 (r x -t)``.

    Linear lift (small angles); see :func:`estimate_offset_deg` for the soft stall.

    Parameters
    ----------
    vehicle : the vehicle
    speed_mps : speed through the water (m/s)

    Returns
    -------
    (4, 3) array, N m / rad, rows in FINS order, columns K, M, N
    """
    if not math.isfinite(speed_mps):
        raise ValueError(f'moment_per_rad: speed must be finite, got {speed_mps}')
    return vehicle.fin_lift_coefficient() * speed_mps ** 2 * _moment_directions(vehicle)


@dataclass(frozen=True)
class Isolation:
    """Best explanation of a residual sign pattern.

    Attributes
    ----------
    fin : the faulty fin
    sign : +1 or -1, the offset's sign in the fin's convention
    direction : the same as a :class:`rudder_fd.fins.Direction`
    score : the best candidate's score (see :func:`isolate`)
    runner_up : ``(fin, sign)`` of the second-best candidate
    runner_up_score : its score
    """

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
    over the detection window (mean residual / threshold, so ``|z| <= 1`` is inside the band)
    and ``e`` a candidate's expected signs from ``table``::

        score = sum_{c: e_c != 0} e_c z_c  -  penalty * sum_{c: e_c = 0} max(0, |z_c| - 1)

    Channels the candidate moves add their residual with the expected sign (support, or
    contradiction when the sign is wrong); channels it leaves at ~0 are penalized by how far
    their residual is outside the band. The candidate with the highest score wins; ties go to
    the first in ``table``'s order. Non-finite entries of ``z`` count as 0 (no evidence).

    Parameters
    ----------
    z : mapping with keys 'roll', 'pitch', 'yaw', or a (3,) array in that order
    table : from :func:`polarity_table`
    penalty : weight of the residual on channels a candidate leaves at ~0 (>= 0)
    significance : nothing is isolated unless some ``|z_c|`` exceeds this (in thresholds)

    Returns
    -------
    The best :class:`Isolation` with the runner-up's score, or None when no channel is
    significant or no candidate scores above 0.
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


def estimate_offset_deg(roll_residual_rad: float, speed_mps: float, fin: str, vehicle: Vehicle, *,
                        pitch_rad: float = 0.0, stall_correction: bool = True) -> float:
    """Offset of ``fin`` that explains a steady roll residual (deg, signed in the fin's convention).

    Roll is not controlled, so in steady state the fault's roll moment is balanced by the
    hydrostatic restoring moment: ``f_K = W z_G cos(theta) sin(phi_res)`` (the CG sits
    ``z_G`` below the centre of buoyancy, the origin of the body frame). Dividing by the roll
    moment per radian of that fin at this speed (:func:`moment_per_rad`) gives the offset in
    the linear lift range. The simulator's fins (and real ones) stall softly,
    ``C_L = C_La a_s tanh(alpha / a_s)`` with ``a_s`` = ``vehicle.fins.stall_deg``; with
    ``stall_correction`` the linear estimate is mapped back through that curve,
    ``alpha = a_s atanh(alpha_lin / a_s)``, capped at the fin limit ``max_deg``.

    Parameters
    ----------
    roll_residual_rad : mean roll residual (measured minus predicted) once settled (rad)
    speed_mps : speed through the water (m/s), > 0
    fin : the isolated fin
    vehicle : the vehicle (weight, z_G, fin geometry and lift)
    pitch_rad : mean pitch angle (rad); the restoring arm shrinks with cos(pitch)
    stall_correction : undo the soft stall (see above)

    Returns
    -------
    offset (deg); + is trailing edge to starboard (vertical fins) or up (horizontal fins)

    Raises
    ------
    ValueError
        the speed is not > 0, or the fin makes no roll moment in this layout.
    """
    check_fin(fin)
    if not (math.isfinite(speed_mps) and speed_mps > 0):
        raise ValueError(f'estimate_offset_deg: speed must be > 0, got {speed_mps}')
    hull = vehicle.hull
    moment = hull.weight_n * hull.cg_m[2] * math.cos(pitch_rad) * math.sin(roll_residual_rad)
    k_per_rad = float(moment_per_rad(vehicle, speed_mps)[FINS.index(fin), 0])
    if abs(k_per_rad) < 1e-12:
        raise ValueError(f'estimate_offset_deg: fin {fin} makes no roll moment in this layout')
    alpha = moment / k_per_rad
    fins = vehicle.fins
    if stall_correction:
        a_s = math.radians(fins.stall_deg)
        limit = math.tanh(math.radians(fins.max_deg) / a_s)
        alpha = math.copysign(a_s * math.atanh(min(abs(alpha) / a_s, limit)), alpha)
    return math.degrees(alpha)
