"""The simulator's physics: numbers and signs that follow from the vehicle, not just 'it runs'."""
from __future__ import annotations

import math

import numpy as np
import pytest

from rudder_fd.fins import FINS, direction_of
from rudder_fd.samples import AhrsSample, DvlSample, FinCommandSample, FinCurrentSample, TruthSample
from rudder_fd.sim.autopilot import fin_effect_matrix
from rudder_fd.sim.checks import fault_moment_table, straight_run, turning_circle
from rudder_fd.sim.scenario import load_scenario, parse_fault
from rudder_fd.sim.simulator import Simulator
from rudder_fd.sim.vehicle import load_vehicle, vehicle_from_dict

# DESIGN.md's table (the paper's Table 4, first-order columns): signs of fK, fM, fN.
EXPECTED_SIGNS = {
    ('top', +1): ('-', '~0', '+'), ('top', -1): ('+', '~0', '-'),
    ('bottom', +1): ('+', '~0', '+'), ('bottom', -1): ('-', '~0', '-'),
    ('port', +1): ('-', '+', '~0'), ('port', -1): ('+', '-', '~0'),
    ('starboard', +1): ('+', '+', '~0'), ('starboard', -1): ('-', '-', '~0'),
}


def collect(scenario, seed=1):
    """Run a scenario; return the samples grouped by type."""
    out: dict[type, list] = {}
    for s in Simulator(scenario, seed).run():
        out.setdefault(type(s), []).append(s)
    return out


@pytest.mark.parametrize('vehicle', ['sailfish210', 'remus100'])
def test_fault_moment_signs_follow_the_geometry(vehicle):
    rows = fault_moment_table(load_vehicle(vehicle), offset_deg=15.0)
    assert len(rows) == 8
    for row in rows:
        assert row.signs() == EXPECTED_SIGNS[(row.fin, int(math.copysign(1, row.offset_deg)))], row
    # the roll moment of a single fin is lift times its radial arm, a tenth of the main moment or so
    top = rows[0]
    assert 0.05 < abs(top.K) / abs(top.N) < 0.3


def test_fault_moment_magnitude_is_lift_times_arm():
    v = load_vehicle('sailfish210')
    u = 2.0
    lift = v.fin_lift_coefficient() * u ** 2 * v.fins.stall_deg * math.pi / 180 * math.tanh(15 / v.fins.stall_deg)
    row = fault_moment_table(v, speed_mps=u, offset_deg=15.0)[0]   # top, +15
    assert row.N == pytest.approx(lift * abs(v.fins.x_m), rel=0.02)
    assert row.K == pytest.approx(-lift * v.fins.radius_m, rel=0.02)


@pytest.mark.parametrize('vehicle, speed', [('sailfish210', 2.0), ('remus100', 1.5)])
def test_straight_run_settles_at_the_commanded_speed(vehicle, speed):
    u = straight_run(load_vehicle(vehicle), speed_mps=speed, duration_s=120.0)
    tail = u[-300:]                       # last 30 s
    assert tail.mean() == pytest.approx(speed, rel=0.01)
    assert tail.std() < 0.01


def test_turning_circle_at_15_deg_is_plausible():
    v = load_vehicle('sailfish210')
    turn = turning_circle(v, rudder_deg=15.0)
    # + vertical fins (trailing edges to starboard) turn the vehicle to starboard: r > 0
    assert turn.yaw_rate_deg_s > 0
    # between 5 and 15 vehicle lengths, like torpedo AUVs at moderate rudder; README quotes it
    assert 5 * v.hull.length_m < turn.diameter_m < 15 * v.hull.length_m
    assert turning_circle(v, rudder_deg=-15.0).yaw_rate_deg_s < 0
    tighter = turning_circle(v, rudder_deg=40.0)
    assert tighter.diameter_m < turn.diameter_m


def test_allocation_reproduces_the_demanded_moments_for_cross_and_x():
    base = load_vehicle('sailfish210')
    for layout in ('cross', 'x'):
        data = {'name': 'v', **{k: _as_dict(getattr(base, k)) for k in
                                ('hull', 'added_mass', 'damping', 'fins', 'propeller',
                                 'servo', 'sensors', 'autopilot')}}
        data['fins']['layout'] = layout
        v = vehicle_from_dict(data, 'test')
        b = fin_effect_matrix(v)
        np.testing.assert_allclose(b @ np.linalg.pinv(b), np.eye(3), atol=1e-12)


def _as_dict(record):
    import dataclasses
    return {k: list(val) if isinstance(val, tuple) else val for k, val in dataclasses.asdict(record).items()}


@pytest.mark.parametrize('fin', FINS)
@pytest.mark.parametrize('sign', [+1, -1])
def test_closed_loop_roll_follows_the_fault_moment(fin, sign):
    """Roll is not controlled, so a fin offset shifts the mean roll by the sign of its fK."""
    sc = load_scenario('healthy_survey').with_duration(90.0)
    healthy = collect(sc, seed=3)[TruthSample]
    faulty = collect(sc.with_faults([parse_fault(f'{fin}:deflection:{15 * sign}@30')]), seed=3)[TruthSample]
    def mean_roll(samples):
        return np.mean([s.roll for s in samples if s.t > 60.0])
    shift = math.degrees(mean_roll(faulty) - mean_roll(healthy))
    expected = EXPECTED_SIGNS[(fin, sign)][0]
    assert abs(shift) > 1.0, f'{fin} {direction_of(fin, sign).value}: roll shift {shift:.2f} deg'
    assert (shift > 0) == (expected == '+')


def test_healthy_survey_holds_depth_and_currents_are_small():
    sc = load_scenario('healthy_survey').with_duration(1200.0)
    data = collect(sc, seed=4)
    truth = [s for s in data[TruthSample] if s.t > 30.0]
    depth_err = np.array([s.z - sc.mission.depth_m for s in truth])
    assert np.abs(depth_err).max() < 0.5
    amps = np.array([s.currents for s in data[FinCurrentSample]])
    assert np.median(amps, axis=0).max() < 0.3          # cruising fins carry little load
    assert amps.max() < 2.0                              # nothing near stall when healthy


def _commanded(commands, t):
    """Fin command (rad, (4,)) the servos were following just before time t."""
    times = np.array([c.t for c in commands])
    return np.array(commands[max(0, np.searchsorted(times, t, side='left') - 1)].angles)


def test_jammed_fin_draws_stall_current_while_commanded_away():
    sc = load_scenario('healthy_turns').with_duration(300.0).with_faults([parse_fault('top:jam@40')])
    sim = Simulator(sc, seed=5)
    data: dict[type, list] = {}
    for s in sim.run():
        data.setdefault(type(s), []).append(s)
    jam = math.radians(sim.fault_log[0]['jam_angle_deg'])
    away = [s.currents[0] for s in data[FinCurrentSample]
            if s.t > 40.0 and abs(_commanded(data[FinCommandSample], s.t)[0] - jam) > math.radians(3.0)]
    assert len(away) > 100, 'the scenario must command the jammed fin away for a while'
    assert min(away) >= 2.3
    # the other fins stay healthy
    assert max(s.currents[1] for s in data[FinCurrentSample]) < 2.0


def test_bladeless_fin_draws_almost_nothing_outside_start_transients():
    sc = load_scenario('healthy_zigzag').with_duration(300.0).with_faults([parse_fault('port:blade_off@30')])
    data = collect(sc, seed=6)
    commands = data[FinCommandSample]
    cmd_t = np.array([c.t for c in commands])
    cmd = np.array([c.angles for c in commands])
    # a start transient: within 1 s of a command step of more than 1 deg on that fin
    steps = cmd_t[1:][np.abs(np.diff(cmd[:, 2])) > math.radians(1.0)]
    quiet = [s.currents[2] for s in data[FinCurrentSample]
             if s.t > 31.0 and (steps.size == 0 or np.min(np.abs(s.t - steps[steps <= s.t]), initial=9.0) > 1.0)]
    assert len(quiet) > 1000
    assert max(quiet) < 0.15
    # the healthy starboard fin does the work of the pair and carries load
    assert np.median([s.currents[3] for s in data[FinCurrentSample] if s.t > 31.0]) > np.median(quiet)


def test_sensor_rates_noise_and_dropouts():
    sc = load_scenario('healthy_survey').with_duration(600.0)
    sim = Simulator(sc, seed=7)
    data: dict[type, list] = {}
    for s in sim.run():
        data.setdefault(type(s), []).append(s)
    assert len(data[AhrsSample]) == pytest.approx(600 * 50, abs=2)
    assert len(data[FinCurrentSample]) == pytest.approx(600 * 20, abs=2)
    assert len(data[FinCommandSample]) == pytest.approx(600 * 10, abs=2)
    n_dvl = len(data[DvlSample])
    assert n_dvl + sim.n_dvl_dropped == pytest.approx(600 * 5, abs=2)
    assert 0 < sim.n_dvl_dropped < 0.1 * 600 * 5
    # DVL noise: about 1 % of speed (1 sigma), so its accuracy of 2 % holds at ~95 %
    truth = {round(s.t, 2): s for s in data[TruthSample]}
    err = np.array([d.u - truth[round(d.t, 2)].u for d in data[DvlSample] if round(d.t, 2) in truth])
    assert 0.005 * 2.0 < err.std() < 0.015 * 2.0
    # AHRS at rest-equivalent: specific force z is about -g (level, steady)
    az = np.median([a.az for a in data[AhrsSample]])
    assert az == pytest.approx(-9.81, abs=0.2)
    times = [s.t for samples in data.values() for s in samples]
    assert all(np.isfinite(times))


def test_two_hour_mixed_mission_stays_bounded():
    sc = load_scenario('healthy_mixed').with_duration(7200.0)
    worst_depth, worst_roll, n = 0.0, 0.0, 0
    for s in Simulator(sc, seed=8).run():
        if isinstance(s, TruthSample):
            assert math.isfinite(s.x) and math.isfinite(s.u) and math.isfinite(s.roll)
            worst_roll = max(worst_roll, abs(s.roll))
            worst_depth = max(worst_depth, s.z)
            assert 0.5 < s.u < 3.0
            n += 1
    assert n == pytest.approx(7200 * 10, abs=2)
    assert worst_depth < 40.0
    assert math.degrees(worst_roll) < 30.0


def test_same_seed_same_samples_other_seed_differs():
    sc = load_scenario('healthy_rough').with_duration(60.0)
    a = list(Simulator(sc, seed=11).run())
    b = list(Simulator(sc, seed=11).run())
    c = list(Simulator(sc, seed=12).run())
    assert a == b
    assert a != c


def test_x_layout_vehicle_flies_and_each_fin_acts_on_pitch_and_yaw():
    base = load_vehicle('sailfish210')
    data = {'name': 'sailfish_x', **{k: _as_dict(getattr(base, k)) for k in
                                     ('hull', 'added_mass', 'damping', 'fins', 'propeller',
                                      'servo', 'sensors', 'autopilot')}}
    data['fins']['layout'] = 'x'
    v = vehicle_from_dict(data, 'x.yaml')
    for row in fault_moment_table(v):
        signs = row.signs()
        assert '~0' not in signs, row           # at 45 deg every fin moves roll, pitch and yaw
        assert abs(row.M) == pytest.approx(abs(row.N), rel=0.05)
    sc = load_scenario('healthy_turns').with_duration(200.0)
    truth = [s for s in Simulator(sc, seed=9, vehicle=v).run() if isinstance(s, TruthSample)]
    depth_err = [abs(s.z - sc.mission.depth_m) for s in truth if s.t > 30.0]
    assert max(depth_err) < 1.0
    assert abs(math.degrees(truth[-1].yaw) - math.degrees(truth[0].yaw)) > 10.0
