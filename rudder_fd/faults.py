"""Fault types, fault levels and recovery actions: the paper's Table 1, written down once.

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

The simulator injects these types and the chain diagnoses them; both use this one enum.
"""
from __future__ import annotations

from enum import Enum
from typing import Final


class FaultType(str, Enum):
    """What is wrong with a fin (Table 1, second column)."""

    DEFLECTION = 'deflection'
    """The blade holds a constant offset from its command (deg)."""
    LOSS_OF_EFFECTIVENESS = 'loss_of_effectiveness'
    """Blade damage: part of the fin's lift is lost (Table 1 puts it with deflection)."""
    BLADE_OFF = 'blade_off'
    """The blade is gone: no lift, almost no load on the servo."""
    JAM = 'jam'
    """The fin sticks where it was; the servo draws stall current when commanded away."""


class FaultLevel(str, Enum):
    """Fault state of Table 1, first column."""

    NORMAL = 'Normal'
    SMALL = 'Small'
    MIDDLE = 'Middle'
    LARGE = 'Large'


LEVEL_OF: Final[dict[FaultType, FaultLevel]] = {
    FaultType.DEFLECTION: FaultLevel.SMALL,
    FaultType.LOSS_OF_EFFECTIVENESS: FaultLevel.SMALL,
    FaultType.BLADE_OFF: FaultLevel.MIDDLE,
    FaultType.JAM: FaultLevel.LARGE,
}
"""Level of each fault type (Table 1)."""

ACTION: Final[dict[FaultLevel, str]] = {
    FaultLevel.NORMAL: 'continue to work',
    FaultLevel.SMALL: 'continue to work and wait for the emergent cooperation',
    FaultLevel.MIDDLE: 'continue to work and let the AUV surface using the thrusters',
    FaultLevel.LARGE: 'turn off the power supply and let the AUV surface using its own buoyancy',
}
"""Recovery operation of each level (Table 1, third column)."""

SEVERITY: Final[dict[FaultLevel, int]] = {
    FaultLevel.NORMAL: 0, FaultLevel.SMALL: 1, FaultLevel.MIDDLE: 2, FaultLevel.LARGE: 3}
"""Order of the levels: jam (Large) > blade off (Middle) > deflection (Small) > Normal."""
