"""How the vehicle's autopilot moves its four fins together, fitted from healthy commands.

An autopilot turns the roll / pitch / yaw moments it wants into four fin commands through
some allocation; rudder_fd does not know it and does not rebuild it. It fits it: with ``D``
the (3, 4) matrix of moment directions per unit deflection of each fin (from the fin
geometry of the vehicle file, rows scaled to unit length), a command vector ``delta``
carries the moment demand ``m = D delta`` and the autopilot's allocation is the (4, 3)
matrix ``A`` that best reproduces the commands from their own moment demand::

    delta ~= A m = A D delta          (least squares over the healthy ticks, ridge-regularized)

``A`` says, per unit of moment demand on each axis, which fins the autopilot moves and how
much: for a cross layout and a minimum-norm allocator, half a unit on each fin of the pair
for pitch or yaw; for an allocator that steers pitch with one fin only, that fin. Axes the
autopilot does not actuate (roll on many vehicles) carry no demand in healthy data; their
columns are set to zero (the vehicle file says whether the autopilot holds roll, and the fit
checks that the data agree).

What isolation uses it for: a stuck offset ``o`` on fin ``i`` adds the moment ``o D e_i``; an
autopilot that holds an axis answers with the command change that cancels that axis's
moment, ``-o A P D e_i`` (``P`` keeps the actuated axes). :meth:`Allocation.compensation`
gives that pattern per fin; the observed command change is compared with it.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from rudder_fd.errors import ModelError
from rudder_fd.fins import FINS

AXES: Final[tuple[str, ...]] = ('roll', 'pitch', 'yaw')

RIDGE: Final[float] = 1e-6
"""Ridge weight of the allocation fit, relative to the mean squared moment demand (dimensionless)."""

ACTIVE_FRACTION: Final[float] = 0.05
"""An axis counts as actuated when the RMS of its moment demand is at least this share of the
largest axis's (the data's verdict, checked against the vehicle file)."""

MAX_LEVERAGE: Final[float] = 0.95
"""Cap of :meth:`Allocation.leverage` (dimensionless): a lost blade's settled offset is then at
most 20 times its angle of attack before; a fitted diagonal near 1 (a fin the autopilot answers
with alone) would make it unbounded."""


def moment_basis(moment_directions: np.ndarray) -> np.ndarray:
    """(3, 4) moment direction per unit deflection of each fin, each axis row scaled to unit norm.

    Parameters
    ----------
    moment_directions : (4, 3) ``r x (-t)`` per fin (m), FINS order (the vehicle file's geometry)
    """
    d = np.asarray(moment_directions, dtype=float).T.copy()
    if d.shape != (3, len(FINS)):
        raise ValueError(f'moment_basis: expected (4, 3) moment directions, got {np.shape(moment_directions)}')
    d[np.abs(d) < 1e-12 * max(1e-300, float(np.abs(d).max()))] = 0.0
    norms = np.linalg.norm(d, axis=1, keepdims=True)
    return d / np.where(norms > 0, norms, 1.0)


@dataclass(frozen=True)
class Allocation:
    """The autopilot's fitted allocation.

    Attributes
    ----------
    basis : (3, 4) :func:`moment_basis` of the vehicle (rows roll, pitch, yaw)
    matrix : (4, 3) ``A``, fin command (rad) per unit moment demand on each axis
    active : (3,) whether the autopilot actuates each axis
    demand_rms : (3,) RMS of the healthy moment demand per axis (rad), for the record
    n_samples : ticks of the fit
    """

    basis: np.ndarray
    matrix: np.ndarray
    active: tuple[bool, bool, bool]
    demand_rms: tuple[float, float, float]
    n_samples: int

    def demand(self, commands: np.ndarray) -> np.ndarray:
        """(..., 3) moment demand ``D delta`` of fin commands (..., 4) (rad)."""
        return np.asarray(commands) @ self.basis.T

    def compensation(self) -> np.ndarray:
        """(4, 4): column ``i`` is the command change that cancels a unit + offset on fin ``i``
        on every actuated axis, ``-A P D e_i``."""
        keep = np.diag([1.0 if a else 0.0 for a in self.active])
        return -self.matrix @ keep @ self.basis

    def leverage(self) -> np.ndarray:
        """(4,) ``h_i``: the share of a change of fin ``i``'s own command that the autopilot answers
        on fin ``i`` itself (the diagonal of ``A P D``, minus that of :meth:`compensation`; in
        [0, 1) for a sound allocation). Where the autopilot integrates on every axis it holds, a
        fin that makes no lift has its angle of attack (command plus inflow) driven to
        ``1 / (1 - h_i)`` times the one it had before (:mod:`rudder_fd.chain.resolution`).
        Clipped to [0, :data:`MAX_LEVERAGE`]."""
        return np.clip(-np.diag(self.compensation()), 0.0, MAX_LEVERAGE)

    def compensation_by_axis(self) -> np.ndarray:
        """(3, 4, 4): ``[k][:, i]`` is the part of :meth:`compensation` column ``i`` that answers axis ``k``."""
        out = np.zeros((3, len(FINS), len(FINS)))
        for k in range(3):
            if self.active[k]:
                out[k] = -np.outer(self.matrix[:, k], self.basis[k])
        return out

    def partners(self) -> list[int]:
        """For each fin, the fin the autopilot moves most like it (its pair: top-bottom, port-starboard).

        Only pitch and yaw count: a roll loop moves the two fins of a pair in opposite senses,
        and would pair a fin with a neighbour of the other pair."""
        steer = [1.0 if a and axis != 'roll' else 0.0 for a, axis in zip(self.active, AXES)]
        p = self.matrix @ np.diag(steer) @ self.basis
        cols = p / np.maximum(np.linalg.norm(p, axis=0), 1e-12)
        sim = cols.T @ cols
        np.fill_diagonal(sim, -np.inf)
        return [int(j) for j in np.argmax(sim, axis=1)]

    def to_dict(self) -> dict[str, Any]:
        return {'axes': list(AXES), 'basis': self.basis.tolist(), 'matrix': self.matrix.tolist(),
                'active': [bool(a) for a in self.active], 'demand_rms': [float(v) for v in self.demand_rms],
                'n_samples': int(self.n_samples)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Allocation:
        try:
            basis = np.asarray(data['basis'], dtype=float)
            matrix = np.asarray(data['matrix'], dtype=float)
            active = tuple(bool(a) for a in data['active'])
            demand_rms = tuple(float(v) for v in data['demand_rms'])
            n = int(data['n_samples'])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f'allocation: {exc!r}') from None
        if basis.shape != (3, 4) or matrix.shape != (4, 3) or len(active) != 3 or not np.all(np.isfinite(matrix)):
            raise ModelError('allocation: expected a (3, 4) basis, a finite (4, 3) matrix and 3 axis flags')
        return cls(basis, matrix, active, demand_rms, n)  # type: ignore[arg-type]


def fit_allocation(commands: np.ndarray, moment_directions: np.ndarray, *, controls_roll: bool) -> Allocation:
    """Fit the autopilot's allocation from healthy fin commands (see the module docstring).

    Parameters
    ----------
    commands : (N, 4) healthy fin commands (rad), FINS order; rows with a NaN are skipped
    moment_directions : (4, 3) the vehicle file's ``r x (-t)`` per fin
    controls_roll : the vehicle file's ``autopilot.controls_roll``; pitch and yaw are taken
        as actuated (depth and heading control)

    Raises
    ------
    ValueError
        fewer than 50 usable ticks, or the commands never move (nothing to fit).
    """
    cmd = np.asarray(commands, dtype=float)
    if cmd.ndim != 2 or cmd.shape[1] != len(FINS):
        raise ValueError(f'fit_allocation: commands must be (N, {len(FINS)}), got {cmd.shape}')
    cmd = cmd[np.all(np.isfinite(cmd), axis=1)]
    if cmd.shape[0] < 50:
        raise ValueError(f'fit_allocation: only {cmd.shape[0]} usable command ticks (need 50)')
    basis = moment_basis(moment_directions)
    m = cmd @ basis.T                                     # (N, 3) moment demand
    rms = np.sqrt(np.mean(m ** 2, axis=0))
    if not float(rms.max()) > 0:
        raise ValueError('fit_allocation: the fin commands never move; record a mission with turns and '
                         'depth changes')
    active = (bool(controls_roll), True, True)
    cols = [k for k in range(3) if active[k]]
    mk = m[:, cols]
    gram = mk.T @ mk
    lam = RIDGE * float(np.trace(gram)) / len(cols)
    coef = np.linalg.solve(gram + lam * np.eye(len(cols)), mk.T @ cmd)     # (k, 4)
    matrix = np.zeros((len(FINS), 3))
    matrix[:, cols] = coef.T
    return Allocation(basis, matrix, active, tuple(float(v) for v in rms), int(cmd.shape[0]))


def command_transform(allocation: Allocation) -> np.ndarray | None:
    """What the predictor should see of the commands where the autopilot holds roll, or None.

    A roll loop answers every roll moment, a fault's included, with differential commands. A
    predictor fed those learns the loop's inverse (the roll angle from the roll command) and
    would then explain a fault's roll away. So where roll is held the predictor sees the
    commands without their roll-demand part: ``delta' = (I - r r^T) delta`` with ``r`` the unit
    roll row of the moment basis; it learns how the vehicle rolls in manoeuvres under its loop,
    and a fault's roll shows in the residual. (4, 4) matrix, stored in the model.
    """
    if not allocation.active[0]:
        return None
    r = allocation.basis[0] / max(float(np.linalg.norm(allocation.basis[0])), 1e-12)
    return np.eye(len(FINS)) - np.outer(r, r)


def roll_actuated_in_data(allocation: Allocation) -> bool:
    """The data's verdict: does the roll demand move as much as :data:`ACTIVE_FRACTION` of the largest?"""
    rms = allocation.demand_rms
    return math.isfinite(rms[0]) and rms[0] >= ACTIVE_FRACTION * max(rms)
