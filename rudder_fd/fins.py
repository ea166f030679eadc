"""Fin names, fin order and the deflection sign convention, written down once.

Convention (the paper, section 2.2, and the design notes): a fin's deflection is
named by where its trailing edge moves.

* vertical fins (``top``, ``bottom``): + = trailing edge to starboard, - = to port;
* horizontal fins (``port``, ``starboard``): + = trailing edge up, - = down.

Body frame is SNAME (x forward, y starboard, z down). A trailing edge moving toward
the unit vector ``t`` turns the flow toward ``t``, so the lift on the fin points
along ``-t`` (trailing edge to starboard pushes the fin to port; trailing edge up
pushes it down).

Fin positions are given by their angle about the body x axis, ``gamma``, measured
from up (-z) toward starboard (+y): in a cross layout top = 0, starboard = 90,
bottom = 180, port = 270 deg; an X layout adds 45 deg to each. The radial unit
vector of a fin is ``s = (0, sin gamma, -cos gamma)`` and its tangential one is
``ds/dgamma = (0, cos gamma, sin gamma)``. For the paper's signs to hold in the
cross layout, ``t = SENSE[fin] * ds/dgamma`` with the senses below; an X layout
keeps each fin's sense.
"""
from __future__ import annotations

import math
from enum import Enum
from typing import Final

import numpy as np

FINS: Final[tuple[str, ...]] = ('top', 'bottom', 'port', 'starboard')
"""Fin order of every 4-vector in the package (commands, currents, angles)."""

VERTICAL: Final[frozenset[str]] = frozenset({'top', 'bottom'})
HORIZONTAL: Final[frozenset[str]] = frozenset({'port', 'starboard'})

CROSS_GAMMA_DEG: Final[dict[str, float]] = {
    'top': 0.0, 'starboard': 90.0, 'bottom': 180.0, 'port': 270.0}
"""Fin angle about x, from up toward starboard, in a cross layout (deg)."""

LAYOUT_OFFSET_DEG: Final[dict[str, float]] = {'cross': 0.0, 'x': 45.0}

SENSE: Final[dict[str, float]] = {'top': 1.0, 'bottom': -1.0, 'port': 1.0, 'starboard': -1.0}
"""Sign between a fin's tangential vector ds/dgamma and its + trailing-edge direction."""


class Direction(str, Enum):
    """Direction of a fin deflection, named by where the trailing edge goes."""

    PORT = 'port'
    STARBOARD = 'starboard'
    UP = 'up'
    DOWN = 'down'


def direction_of(fin: str, offset: float) -> Direction:
    """Name the direction of a signed offset on ``fin`` (vertical: +starboard, horizontal: +up)."""
    check_fin(fin)
    if fin in VERTICAL:
        return Direction.STARBOARD if offset > 0 else Direction.PORT
    return Direction.UP if offset > 0 else Direction.DOWN


def sign_of(fin: str, direction: Direction | str) -> float:
    """Inverse of :func:`direction_of`: +1 or -1 for a direction valid on ``fin``."""
    check_fin(fin)
    direction = Direction(direction)
    valid = (Direction.STARBOARD, Direction.PORT) if fin in VERTICAL else (Direction.UP, Direction.DOWN)
    if direction not in valid:
        raise ValueError(f'fin {fin!r} deflects {valid[0].value} or {valid[1].value}, not {direction.value}')
    return 1.0 if direction == valid[0] else -1.0


def check_fin(fin: str) -> str:
    """Return ``fin`` if it names a fin, else raise ValueError listing the names."""
    if fin not in FINS:
        raise ValueError(f'unknown fin {fin!r}; fins are {", ".join(FINS)}')
    return fin


def fin_gamma(fin: str, layout: str = 'cross') -> float:
    """Fin angle about the body x axis (rad), from up toward starboard."""
    check_fin(fin)
    if layout not in LAYOUT_OFFSET_DEG:
        raise ValueError(f'unknown fin layout {layout!r}; layouts are {", ".join(LAYOUT_OFFSET_DEG)}')
    return math.radians(CROSS_GAMMA_DEG[fin] + LAYOUT_OFFSET_DEG[layout])


def fin_geometry(fin: str, layout: str, x: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of pressure and + trailing-edge direction of one fin, body frame.

    Parameters
    ----------
    fin : fin name
    layout : 'cross' or 'x'
    x : axial position of the fin's centre of pressure (m, negative aft of the origin)
    radius : radial distance of that centre of pressure from the body x axis (m)

    Returns
    -------
    r : (3,) array, position (m), SNAME body frame
    t : (3,) array, unit vector the trailing edge moves toward for a + deflection
    """
    g = fin_gamma(fin, layout)
    s = np.array([0.0, math.sin(g), -math.cos(g)])
    t = SENSE[fin] * np.array([0.0, math.cos(g), math.sin(g)])
    return np.array([x, 0.0, 0.0]) + radius * s, t
