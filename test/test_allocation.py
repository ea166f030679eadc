"""The autopilot's allocation, fitted from healthy commands, and isolation from the compensation it predicts."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rudder_fd.chain.allocation import Allocation, fit_allocation, moment_basis, roll_actuated_in_data
from rudder_fd.chain.isolation import IsolationConfig, Isolator
from rudder_fd.fins import FINS
from rudder_fd.vehicle import load_vehicle

VEHICLE = load_vehicle('sailfish210')
D = VEHICLE.fins.moment_directions()


def _commands(allocator: np.ndarray, n: int = 2000, roll: bool = False, seed: int = 1) -> np.ndarray:
    """Commands of an allocator (4, 3) driven by random roll / pitch / yaw demands."""
    rng = np.random.default_rng(seed)
    demand = rng.normal(0.0, [0.02 if roll else 0.0, 0.1, 0.15], (n, 3))
    return demand @ allocator.T


def test_a_minimum_norm_allocator_is_recovered():
    basis = moment_basis(D)
    pinv = np.linalg.pinv(basis)
    alloc = fit_allocation(_commands(pinv), D, controls_roll=False)
    assert alloc.active == (False, True, True)
    np.testing.assert_allclose(alloc.matrix[:, 1:], pinv[:, 1:], atol=1e-4)   # ridge-regularized
    assert not roll_actuated_in_data(alloc)
    assert alloc.partners() == [FINS.index('bottom'), FINS.index('top'), FINS.index('starboard'),
                                FINS.index('port')]
    # compensation of a unit + offset on the port fin: both horizontal fins take half, against it
    comp = alloc.compensation()[:, FINS.index('port')]
    np.testing.assert_allclose(comp, [0.0, 0.0, -0.5, -0.5], atol=1e-4)
    assert Allocation.from_dict(alloc.to_dict()).to_dict() == alloc.to_dict()


def test_an_allocator_that_pitches_with_one_fin_is_learnt_not_assumed():
    basis = moment_basis(D)
    one_fin = np.linalg.pinv(basis)
    one_fin[:, 1] = 0.0
    one_fin[FINS.index('starboard'), 1] = 1.0 / basis[1, FINS.index('starboard')]   # pitch: starboard fin only
    alloc = fit_allocation(_commands(one_fin), D, controls_roll=False)
    comp = alloc.compensation()[:, FINS.index('port')]
    # an offset on the port fin is answered by the starboard fin alone
    assert abs(comp[FINS.index("port")]) < 1e-3 and comp[FINS.index("starboard")] == pytest.approx(-1.0, abs=1e-3)


def test_roll_held_in_the_data():
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    assert alloc.active == (True, True, True) and roll_actuated_in_data(alloc)
    comp = alloc.compensation()
    # full three-axis compensation tells the two fins of a pair apart by its roll part
    assert not np.allclose(comp[:, FINS.index('port')], comp[:, FINS.index('starboard')])


@pytest.mark.parametrize('fin', FINS)
@pytest.mark.parametrize('sign', (1, -1))
def test_isolation_from_the_compensation_alone_when_roll_is_held(fin, sign):
    """No roll residual, no roll angle change (the autopilot holds roll); the command change decides,
    its roll part giving the roll moment's sign."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    vehicle = dataclasses.replace(VEHICLE, controls_roll=True)
    iso = Isolator(vehicle, alloc, 10.0, IsolationConfig())
    rng = np.random.default_rng(4)
    base = np.radians([2.0, 1.0, -1.0, 0.5])
    offset = np.radians(8.0)
    for _ in range(120):                               # healthy: commands wander about their trim
        iso.observe(np.zeros(4), 0.0, 2.0, base + rng.normal(0, 0.002, 4), 0.0)
    answered = base + sign * offset * alloc.compensation()[:, FINS.index(fin)]
    found = None
    z = np.array([3.0, 0.2, 0.0, 0.5])                 # a pitch / yaw alarm, roll inside its band
    for _ in range(40):
        iso.observe(z, 0.0, 2.0, answered + rng.normal(0, 0.002, 4), 0.0)   # roll held: the angle stays
        found = found or iso.isolate()
    assert found is not None and (found.fin, found.sign) == (fin, sign)
    assert found.offset_deg == pytest.approx(sign * 8.0, abs=0.5)
