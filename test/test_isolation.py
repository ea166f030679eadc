"""Fault isolation from the moment polarity (paper section 3.5.3, Table 4, Eq. 17-19)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rudder_fd.fins import FINS, Direction, direction_of
from rudder_fd.chain.isolation import (AXES, estimate_offset_deg, isolate, moment_per_rad,
                                 polarity_table)
from rudder_fd.samples import TruthSample
from rudder_fd.sim.checks import fault_moment_table
from rudder_fd.sim.scenario import load_scenario, parse_fault
from rudder_fd.sim.simulator import Simulator
from rudder_fd.sim.vehicle import load_vehicle

# DESIGN.md's table: (fin, sign) -> (fK, fM, fN)
DESIGN_TABLE = {
    ('top', 1): (-1, 0, 1), ('top', -1): (1, 0, -1),
    ('bottom', 1): (1, 0, 1), ('bottom', -1): (-1, 0, -1),
    ('port', 1): (-1, 1, 0), ('port', -1): (1, -1, 0),
    ('starboard', 1): (1, 1, 0), ('starboard', -1): (-1, -1, 0),
}
SIGN = {'+': 1, '-': -1, '~0': 0}
VEHICLES = ('sailfish210', 'remus100')


def _x_layout(vehicle):
    return dataclasses.replace(vehicle, fins=dataclasses.replace(vehicle.fins, layout='x'),
                               detection=dataclasses.replace(vehicle.detection, fins=dataclasses.replace(
                                   vehicle.detection.fins, layout='x')))


@pytest.mark.parametrize('name', VEHICLES)
def test_cross_polarity_is_design_table(name):
    assert polarity_table(load_vehicle(name).detection) == DESIGN_TABLE


@pytest.mark.parametrize('name', VEHICLES)
@pytest.mark.parametrize('layout', ('cross', 'x'))
def test_polarity_matches_the_plant(name, layout):
    vehicle = load_vehicle(name)
    if layout == 'x':
        vehicle = _x_layout(vehicle)
    table = polarity_table(vehicle.detection)
    for row in fault_moment_table(vehicle):
        sign = 1 if row.offset_deg > 0 else -1
        assert table[(row.fin, sign)] == tuple(SIGN[s] for s in row.signs()), (row.fin, sign)


def test_x_layout_polarity_is_geometrically_sensible():
    table = polarity_table(_x_layout(load_vehicle('sailfish210')).detection)
    assert len(set(table.values())) == 8  # every class distinguishable
    for fin in FINS:
        plus, minus = table[(fin, 1)], table[(fin, -1)]
        assert minus == tuple(-s for s in plus)
        assert 0 not in plus  # an X fin turns both pitch and yaw, and rolls
    # the X "top" fin sits between top and starboard; its + deflection lifts it along
    # -t = (0, -1, -1) / sqrt 2 (toward port and up) at the tail: nose down (M -), nose to
    # starboard (N +)
    assert table[('top', 1)][1:] == (-1, 1)
    # the roll sign of a + deflection is the cross layout's for the same fin
    cross = polarity_table(load_vehicle('sailfish210').detection)
    for fin in FINS:
        assert table[(fin, 1)][0] == cross[(fin, 1)][0]


def test_moment_per_rad_matches_the_plant_at_small_angle():
    vehicle = load_vehicle('sailfish210')
    rows = {(r.fin, r.offset_deg): r for r in fault_moment_table(vehicle, speed_mps=2.0, offset_deg=1.0)}
    mpr = moment_per_rad(vehicle.detection, 2.0)
    for i, fin in enumerate(FINS):
        r = rows[(fin, 1.0)]
        main = 2 if fin in ('top', 'bottom') else 1
        assert r.K == pytest.approx(mpr[i, 0] * math.radians(1.0), rel=0.01)
        assert (r.K, r.M, r.N)[main] == pytest.approx(mpr[i, main] * math.radians(1.0), rel=0.01)


@pytest.mark.parametrize('seed, key', list(enumerate(sorted(DESIGN_TABLE))))
def test_isolate_picks_each_class_from_its_noisy_pattern(seed, key):
    table = polarity_table(load_vehicle('sailfish210').detection)
    rng = np.random.default_rng(seed)
    expected = np.array(table[key], dtype=float)
    for scale in ([3.0, 3.0, 3.0], [8.0, 2.0, 2.0], [2.0, 6.0, 6.0]):
        for _ in range(20):
            z = expected * scale + rng.normal(0.0, 0.3, 3)
            iso = isolate(z, table)
            assert iso is not None
            assert (iso.fin, iso.sign) == key
            assert iso.direction is direction_of(key[0], key[1])
            assert iso.margin > 0.5


def test_isolate_accepts_mappings_and_refuses_insignificant_residuals():
    table = polarity_table(load_vehicle('sailfish210').detection)
    iso = isolate({'roll': -4.0, 'pitch': -3.0, 'yaw': 0.2, 'yaw_acc': 9.0}, table)
    assert (iso.fin, iso.direction) == ('starboard', Direction.DOWN)
    assert iso.score == pytest.approx(7.0)
    assert iso.runner_up_score < iso.score
    assert isolate({'roll': 0.9, 'pitch': -0.5, 'yaw': 0.3}, table) is None
    with pytest.raises(ValueError, match='missing yaw'):
        isolate({'roll': 1.0, 'pitch': 1.0}, table)


def test_isolate_penalizes_residual_on_channels_a_fin_does_not_move():
    table = polarity_table(load_vehicle('sailfish210').detection)
    # roll - and a big yaw -: bottom - (K-, N-) explains it; starboard - (K-, M-) does not
    iso = isolate(np.array([-3.0, 0.0, -3.0]), table)
    assert (iso.fin, iso.direction) == ('bottom', Direction.PORT)
    # roll alone is ambiguous between two fins: the margin says so
    iso = isolate(np.array([-3.0, 0.0, 0.0]), table)
    assert iso.margin == pytest.approx(0.0)
    # a missing channel (NaN) is no evidence
    iso = isolate(np.array([-3.0, -3.0, np.nan]), table)
    assert (iso.fin, iso.direction) == ('starboard', Direction.DOWN)


def test_closed_loop_residual_signs_equal_the_moment_polarity():
    """Measured minus predicted under an autopilot on pitch and yaw (roll free) has the fault's sign.

    A linear three-axis model: roll and pitch have hydrostatic restoring, pitch and yaw are held
    by PD loops, roll is not. The "predictor" is the fault-free model fed the applied commands
    (pitch, roll angles simulated; yaw rate by Eq. 21 over a 2 s window anchored on the measured
    rate). Each class's added moment must show up in the residuals with the table's signs.
    """
    vehicle = load_vehicle('sailfish210').detection
    table = polarity_table(vehicle)
    mpr = moment_per_rad(vehicle, 2.0)
    inertia = np.array([0.5, 40.0, 40.0])
    restoring = np.array([14.0, 14.0, 0.0])       # N m / rad (roll, pitch, yaw)
    damping = np.array([0.5, 60.0, 60.0])
    kp, kd = np.array([0.0, 80.0, 80.0]), np.array([0.0, 60.0, 60.0])
    dt, n = 0.01, 6000
    for i, fin in enumerate(FINS):
        for sign in (1, -1):
            fault = sign * math.radians(15.0) * mpr[i]
            ang, rate = np.zeros(3), np.zeros(3)
            ang_p, rate_p = np.zeros(3), np.zeros(3)
            yaw_rate_hist, yaw_acc_pred = [], []
            for _ in range(n):
                u = -kp * ang - kd * rate
                acc = (u + fault - restoring * ang - damping * rate) / inertia
                acc_p = (u - restoring * ang_p - damping * rate_p) / inertia
                pred_yaw_acc = (u[2] - damping[2] * rate[2]) / inertia[2]  # model on measured rate
                rate, ang = rate + acc * dt, ang + (rate + acc * dt) * dt
                rate_p, ang_p = rate_p + acc_p * dt, ang_p + (rate_p + acc_p * dt) * dt
                yaw_rate_hist.append(rate[2])
                yaw_acc_pred.append(pred_yaw_acc)
            window = round(2.0 / dt)
            yaw_rate_pred = yaw_rate_hist[-window - 1] + dt * sum(yaw_acc_pred[-window:])
            residual = np.array([ang[0] - ang_p[0], ang[1] - ang_p[1], yaw_rate_hist[-1] - yaw_rate_pred])
            expected = table[(fin, sign)]
            for c in range(3):
                if expected[c] != 0:
                    assert np.sign(residual[c]) == expected[c], (fin, sign, AXES[c], residual)
            iso = isolate(residual / (0.05 * np.abs(residual).max()), table)
            assert (iso.fin, iso.sign) == (fin, sign)


def _truth(scenario, seed=3):
    return np.array([(s.t, s.roll, s.pitch, math.sqrt(s.u ** 2 + s.v ** 2 + s.w ** 2))
                     for s in Simulator(scenario, seed).run() if isinstance(s, TruthSample)])


@pytest.mark.parametrize('spec', ['starboard:deflection:-15@30', 'top:deflection:15@30'])
def test_offset_estimate_from_the_roll_residual_on_the_simulator(spec):
    vehicle = load_vehicle('sailfish210')
    base = load_scenario('healthy_survey').with_duration(120)
    healthy = _truth(base)
    faulty = _truth(base.with_faults([parse_fault(spec)]))
    late = healthy[:, 0] > 60.0
    roll_residual = float(np.mean(faulty[late, 1] - healthy[late, 1]))
    fin, offset = spec.split(':')[0], float(spec.split(':')[2].split('@')[0])
    est = estimate_offset_deg(roll_residual, float(np.mean(faulty[late, 3])), fin, vehicle.detection,
                              pitch_rad=float(np.mean(faulty[late, 2])))
    # linear lift: the plant's soft stall makes a 15 deg offset come out somewhat low
    assert est == pytest.approx(offset, rel=0.15)
    assert abs(est) < abs(offset)


def test_offset_estimate_validates():
    vehicle = load_vehicle('sailfish210').detection
    with pytest.raises(ValueError, match='speed must be > 0'):
        estimate_offset_deg(0.1, 0.0, 'top', vehicle)
    with pytest.raises(ValueError, match='unknown fin'):
        estimate_offset_deg(0.1, 2.0, 'left', vehicle)
    big = estimate_offset_deg(1.5, 2.0, 'starboard', vehicle)
    assert big == pytest.approx(vehicle.fins.max_deg)
    # without fin area and lift slope the offset is unknown, not guessed
    no_lift = dataclasses.replace(vehicle, fins=dataclasses.replace(vehicle.fins, area_m2=None,
                                                                    lift_slope_per_rad=None))
    assert estimate_offset_deg(0.05, 2.0, 'top', no_lift) is None
    assert moment_per_rad(no_lift, 2.0) is None


def test_a_small_offset_is_named_once_it_holds_and_taken_back_if_it_fades():
    """A stuck offset keeps its apparent offset, a transient's fades: a decision under
    ``hold_below_deg`` is named after ``hold_s`` on one fin and sign if its estimate ended at
    least ``hold_share`` of where it began (healthy Sailfish-210 yo-yos: estimates of 3-4.5 deg
    falling 10-40 % within 1 s were named Small deflections); one that fades is withdrawn."""
    from rudder_fd.chain.isolation import Candidate, IsolationConfig, OffsetHold

    cfg = IsolationConfig()
    withdrawn = []
    hold = OffsetHold(cfg, lambda: withdrawn.append(True))
    ticks = [100.0 + 0.1 * k for k in range(round(cfg.hold_s * 10) + 1)]
    # a 5 deg offset whose estimate holds (grows a little): named after hold_s, and from then on
    assert [hold.admit(t, Candidate('port', 1, 4.0 + 0.01 * k), None) for k, t in enumerate(ticks)] \
        == [False] * (len(ticks) - 1) + [True]
    assert hold.admit(ticks[-1] + 0.1, Candidate('port', 1, 3.9), None) and not withdrawn
    # a transient's estimate falling 25 % in that time: not named, the decision taken back
    hold.clear()
    fading = [hold.admit(t, Candidate('starboard', 1, 4.0 - 0.1 * k), None) for k, t in enumerate(ticks)]
    assert not any(fading) and withdrawn == [True]
    assert not hold.admit(ticks[-1] + 0.1, Candidate('starboard', 1, 3.0), None) and withdrawn == [True]
    # another fin or sign starts the hold afresh (named hold_s after its own start)
    assert not hold.admit(200.0, Candidate('top', 1, 4.0), None)
    assert not hold.admit(200.1, Candidate('top', -1, -4.0), None)
    assert not hold.admit(200.1 + cfg.hold_s - 0.05, Candidate('top', -1, -4.0), None)
    assert hold.admit(200.1 + cfg.hold_s, Candidate('top', -1, -4.0), None)
    # a large offset, no estimate, or a fin already latched: nothing to hold
    hold.clear()
    assert hold.admit(300.0, Candidate('bottom', 1, cfg.hold_below_deg + 0.5), None)
    assert hold.admit(300.1, Candidate('bottom', 1, None), None)
    assert hold.admit(300.2, Candidate('bottom', 1, 4.0), 'bottom')
    assert not hold.admit(300.3, Candidate('bottom', 1, 4.0), 'top')
