"""The benchmark: disjoint sets, strict scoring, Wilson intervals, and ``evaluate --quick`` end to end (resumable)."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from rudder_fd.cli import main
from rudder_fd.evaluation import scoring
from rudder_fd.evaluation.suite import (CONFIG_BY_NAME, CONFIGS, DEV_FAMILIES, FULL_PLANS, LOCKED_FAMILIES,
                                        TRAIN_SCENARIOS, Run, fault_runs, healthy_runs, scenario_data, train_runs)


def test_the_three_sets_are_disjoint_in_families_and_seeds():
    assert not set(DEV_FAMILIES) & set(LOCKED_FAMILIES)
    assert not (set(DEV_FAMILIES) | set(LOCKED_FAMILIES)) & set(TRAIN_SCENARIOS)
    seeds = {name: {r.seed for r in fault_runs(name, FULL_PLANS[name]) + healthy_runs(name, FULL_PLANS[name])}
             for name in ('dev', 'locked')}
    seeds['train'] = {r.seed for r in train_runs()}
    assert not seeds['dev'] & seeds['locked'] and not seeds['train'] & (seeds['dev'] | seeds['locked'])
    locked = fault_runs('locked', FULL_PLANS['locked'])
    assert {r.family for r in locked} == set(LOCKED_FAMILIES)
    # at least 8 runs per fin and direction at 15 deg; random onsets
    per_class: dict[str, int] = {}
    for r in locked:
        if r.degrees == 15.0:
            per_class[r.fault.split('@')[0]] = per_class.get(r.fault.split('@')[0], 0) + 1
    assert len(per_class) == 8 and min(per_class.values()) >= 8
    assert len({r.fault.split('@')[1] for r in locked}) > 100
    assert {r.kind for r in locked} == {'deflection', 'loss_of_effectiveness', 'jam', 'blade_off'}
    hours = sum(r.duration_s for r in healthy_runs('locked', FULL_PLANS['locked'])) / 3600
    assert hours >= 10.0


def test_missions_are_reproducible_and_valid():
    from rudder_fd.sim.scenario import scenario_from_dict

    for family in (*DEV_FAMILIES, *LOCKED_FAMILIES):
        run = Run('x', family, 7, 900.0)
        for config in CONFIGS:
            a, b = scenario_data(run, config), scenario_data(run, config)
            assert a == b
            sc = scenario_from_dict(a, 'x')
            assert sc.roll_control is config.roll_control and sc.vehicle == config.vehicle
            assert 1.5 <= sc.mission.speed_mps <= 2.5


def test_wilson_interval():
    lo, hi = scoring.wilson(8, 8)
    assert hi == 1.0 and lo == pytest.approx(0.6756, abs=1e-3)
    lo, hi = scoring.wilson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-3)
    lo, hi = scoring.wilson(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-3) and hi == pytest.approx(0.5962, abs=1e-3)
    lo, hi = scoring.poisson_rate_interval(0, 10.0)
    assert lo == 0.0 and hi == pytest.approx(0.3689, abs=1e-3)


def _event(kind, fin, t, direction=None, level='Small', action=None):
    from rudder_fd.faults import ACTION, LEVEL_OF, FaultType

    action = action or ACTION[LEVEL_OF[FaultType(kind)]]
    return {'type': kind, 'fin': fin, 'direction': direction, 't_detect_s': t, 'action': action,
            'offset_deg_est': None, 'level': level}


def test_strict_scoring():
    run = Run('r', 'dev_schedule', 1, 300.0, 'deflection', 'port:deflection:-10@200', 10.0)
    truth = {'fin': 'port', 'type': 'deflection', 'onset_s': 200.0, 'offset_deg': -10.0, 'direction': 'down'}
    ok = scoring.score_fault_run(run, truth, [_event('deflection', 'port', 202.0, 'down')], 200.0, 60.0)
    assert ok['outcome'] == 'correct' and ok['delay_s'] == pytest.approx(2.0)
    wrong_dir = scoring.score_fault_run(run, truth, [_event('deflection', 'port', 202.0, 'up')], 200.0, 60.0)
    assert wrong_dir['outcome'] == 'wrong_fin_or_direction'
    late = scoring.score_fault_run(run, truth, [_event('deflection', 'port', 261.0, 'down')], 200.0, 60.0)
    assert late['outcome'] == 'missed'
    # a wrong type first is wrong even if the right one follows: the action was wrong
    blade = scoring.score_fault_run(run, truth, [_event('blade_off', 'port', 201.0),
                                                 _event('deflection', 'port', 205.0, 'down')], 200.0, 60.0)
    assert blade['outcome'] == 'wrong_action'
    # an unresolved verdict names no type: the first named one decides
    unresolved = {**_event('deflection', 'port', 201.0), 'type': 'unresolved'}
    later = scoring.score_fault_run(run, truth, [unresolved, _event('deflection', 'port', 204.0, 'down')], 200.0, 60.0)
    assert later['outcome'] == 'correct' and later['first_alarm_delay_s'] == pytest.approx(1.0)
    # jam: delay from when it became observable; never observable -> left out
    jam = Run('j', 'dev_schedule', 2, 400.0, 'jam', 'top:jam@200')
    jtruth = {'fin': 'top', 'type': 'jam', 'onset_s': 200.0, 'jam_angle_deg': 1.0}
    j = scoring.score_fault_run(jam, jtruth, [_event('jam', 'top', 251.0)], 250.0, 60.0)
    assert j['outcome'] == 'correct' and j['delay_s'] == pytest.approx(1.0)
    assert scoring.score_fault_run(jam, jtruth, [], None, 60.0)['outcome'] == 'not_observable'


def test_observable_time():
    import numpy as np

    t = np.arange(0.0, 10.0, 0.1)
    cmd = np.zeros((t.size, 4))
    cmd[t >= 6.0, 0] = np.radians(4.0)
    assert scoring.observable_time({'type': 'jam', 'fin': 'top', 'onset_s': 2.0, 'jam_angle_deg': 0.5}, t, cmd) == \
        pytest.approx(6.0)
    assert scoring.observable_time({'type': 'blade_off', 'fin': 'bottom', 'onset_s': 2.0}, t, cmd) is None


def test_quick_evaluation_writes_results_and_resumes(tmp_path, capsys):
    args = ['evaluate', '--quick', '--config', 'sailfish210', '--work', str(tmp_path / 'work'),
            '--out', str(tmp_path / 'out'), '--workers', '2']
    assert main(args) == 0
    results = json.loads((tmp_path / 'out' / 'evaluation.json').read_text())
    entry = results['sets']['dev']['configs']['sailfish210']
    assert set(entry['table5']) == {'svd-lstm', 'rls'}
    assert entry['faults']['deflection 15 deg']['runs'] == 8
    assert {'jam', 'blade_off'} <= set(entry['faults'])
    assert entry['false_alarms']['hours'] > 0
    assert str(tmp_path) not in (tmp_path / 'out' / 'evaluation.json').read_text()   # no machine paths
    assert results['training'][0]['path'] == 'models/sailfish210/svd-lstm.pt'
    md = (tmp_path / 'out' / 'evaluation.md').read_text()
    assert 'Table 5' in md and 'false alarms' in md and 'never to tune' in md
    capsys.readouterr()
    assert main(args) == 0          # everything cached: nothing is simulated or analyzed again
    out = capsys.readouterr().out
    assert 'to run' not in out


def test_a_bad_parameter_file_stops_evaluate_before_any_work(tmp_path, capsys):
    bad = tmp_path / 'p.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    clear_s: -1.0\n')
    assert main(['evaluate', '--quick', '--params-file', str(bad), '--work', str(tmp_path / 'w'),
                 '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.startswith('ERROR: ') and 'clear_s' in err and err.count('\n') == 1
    assert not (tmp_path / 'w' / 'train_bags').exists()


def test_the_spent_locked_families_fly_their_shapes():
    """The fourth locked set's families, development families since. Racetrack: laps of one loop,
    parallel legs opposite ways joined by 90 deg corners; helix: heading steps one way round,
    shallow (4-15 m) and deep (30-50 m) in turn; terrain: depth steps of at most 12 m in 4-50 m."""
    import math

    from rudder_fd.evaluation import suite

    for seed in range(5):
        mission, env = suite.DEV_FAMILIES['dev_racetrack'](np.random.default_rng([seed, 7]), 1800.0)
        pts = [(p['north_m'], p['east_m']) for p in mission['waypoints']]
        assert pts[4:8] == pts[:4] and pts[3] == (0.0, 0.0)           # laps of one closed loop
        legs = [np.subtract(b, a) for a, b in zip(pts, pts[1:4])]
        assert abs(float(np.dot(legs[0], legs[1]))) < 0.01 * float(np.hypot(*legs[0]) * np.hypot(*legs[1]))
        np.testing.assert_allclose(legs[2], -legs[0], atol=0.2)      # the turns: both ends alike
        np.testing.assert_allclose(pts[0], -legs[1], atol=0.2)       # parallel legs, opposite ways
        assert 300 <= float(np.hypot(*legs[1])) <= 800.1 and 49.9 <= float(np.hypot(*legs[0])) <= 150.1
        assert 0.1 <= env['current']['speed_mps'] <= 0.5
        assert all(4 <= p['depth_m'] <= 50 for p in mission['waypoints'])

        mission, _ = suite.DEV_FAMILIES['dev_helix'](np.random.default_rng([seed, 7]), 1800.0)
        headings = [p['heading_deg'] for p in mission['schedule'] if 'heading_deg' in p]
        steps = [(b - a + 180) % 360 - 180 for a, b in zip(headings, headings[1:])]
        assert len(set(np.sign(steps))) == 1 and all(29.9 <= abs(d) <= 90.1 for d in steps)   # one way round
        depths = [p['depth_m'] for p in mission['schedule'] if 'depth_m' in p]
        assert all(30 <= d <= 50 for d in depths[1::2]) and all(4 <= d <= 15 for d in depths[0::2])

        mission, _ = suite.DEV_FAMILIES['dev_terrain'](np.random.default_rng([seed, 7]), 1800.0)
        depths = [p['depth_m'] for p in mission['schedule'] if 'depth_m' in p]
        assert all(4 <= d <= 50 for d in depths)
        assert all(abs(b - a) <= 12.05 for a, b in zip(depths, depths[1:]))


def test_the_sixth_locked_sets_families_fly_their_shapes():
    """The development families dev_eight, dev_spiral and dev_weave (the sixth locked set's).
    Eight: circles of 12 waypoints at one radius (60-200 m) and depth, touching at the crossing
    and flown opposite ways round, transits of 200-500 m, route for the whole run; spiral: out
    from 40 m to 250-400 m and back, gliding in depth within 4-50 m; weave: setpoints every 5 s,
    heading steps no larger than the steepest swing's (45 deg in 30 s), depths within 4-50 m,
    speeds within 1.5-2.5 m/s."""
    import math

    from rudder_fd.evaluation import suite

    def route(pts):
        return [math.dist((a['north_m'], a['east_m']), (b['north_m'], b['east_m'])) for a, b in zip(pts, pts[1:])]

    for seed in range(5):
        mission, env = suite.DEV_FAMILIES['dev_eight'](np.random.default_rng([seed, 7]), 1800.0)
        pts = mission['waypoints']
        assert env['current']['speed_mps'] <= 0.5 and env['waves']['significant_height_m'] <= 2.5
        assert sum(route(pts)) >= (mission['speed_mps'] + 0.5) * 1800.0
        crossing = (pts[11]['north_m'], pts[11]['east_m'])
        assert math.dist(crossing, (pts[23]['north_m'], pts[23]['east_m'])) < 0.2     # both circles end there
        for circle in (pts[0:12], pts[12:24]):
            q = [(p['north_m'], p['east_m']) for p in circle]
            centre = np.mean(q, axis=0)
            radii = [math.dist(centre, x) for x in q]
            assert 59.5 <= min(radii) and max(radii) <= 200.5 and max(radii) - min(radii) < 0.5
        turn = [np.cross(np.subtract(b, a), np.subtract(c, b)) for a, b, c in zip(
            *[[(p['north_m'], p['east_m']) for p in pts[k:24]] for k in range(3)])]
        assert np.sign(turn[3]) == -np.sign(turn[15])                     # one each way round
        assert len({p['depth_m'] for p in pts[:24]}) == 1
        hops = [d for d in route(pts) if d > 2 * 200 * math.sin(math.pi / 12) + 0.5]
        assert all(199.8 <= d <= 500.2 for d in hops)

        mission, _ = suite.DEV_FAMILIES['dev_spiral'](np.random.default_rng([seed, 7]), 1800.0)
        pts = mission['waypoints']
        depths = [p['depth_m'] for p in pts]
        assert all(4 <= d <= 50 for d in depths) and all(abs(b - a) <= 3.0 for a, b in zip(depths, depths[1:]))
        assert sum(route(pts)) >= (mission['speed_mps'] + 0.5) * 1800.0

        mission, _ = suite.DEV_FAMILIES['dev_weave'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        assert [p['t_s'] for p in sched[:3]] == [0.0, 5.0, 10.0]
        speeds = [p['speed_mps'] for p in sched if 'speed_mps' in p]
        depths = [p['depth_m'] for p in sched]
        steps = [abs((b['heading_deg'] - a['heading_deg'] + 180) % 360 - 180) for a, b in zip(sched, sched[1:])]
        assert all(1.5 <= v <= 2.5 for v in speeds) and len(speeds) >= 3
        assert all(4 <= d <= 50 for d in depths) and max(steps) <= 2 * math.pi * 45 / 30 * 5 + 0.3 * 5 + 0.2


def _steps(sched, key):
    """(change, time between) of setpoint ``key`` along a schedule; headings wrapped to +-180 deg."""
    vals = [(p['t_s'], p[key]) for p in sched if key in p]
    return [((b - a + 180) % 360 - 180 if key == 'heading_deg' else b - a, tb - ta)
            for (ta, a), (tb, b) in zip(vals, vals[1:])]


def test_the_seventh_locked_sets_families_fly_their_shapes():
    """The development families dev_pursuit, dev_sawtooth and dev_sturn (the seventh locked
    set's). Pursuit: setpoints every 2 s, depths within 4-50 m, new speeds within 1.5-2.5 m/s;
    sawtooth: the depth ramped at most 0.4 m/s between turn points in 4-15 m and 25-50 m, course
    changes of 20-120 deg; S-turns: the heading ramped at 2-8 deg/s, alternating turn directions."""
    from rudder_fd.evaluation import suite

    for seed in range(5):
        rng = np.random.default_rng([seed, 7])
        mission, env = suite.DEV_FAMILIES['dev_pursuit'](rng, 1800.0)
        sched = mission['schedule']
        assert env['current']['speed_mps'] <= 0.5 and env['waves']['significant_height_m'] <= 2.5
        assert [p['t_s'] for p in sched[:3]] == [0.0, 2.0, 4.0]
        assert all(4 <= p['depth_m'] <= 50 for p in sched)
        speeds = [p['speed_mps'] for p in sched if 'speed_mps' in p]
        assert all(1.5 <= v <= 2.5 for v in speeds) and len(speeds) >= 3

        mission, _ = suite.DEV_FAMILIES['dev_sawtooth'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        assert all(abs(d) <= 0.4 + 0.051 and dt == 1.0 for d, dt in _steps(sched, "depth_m"))
        depths = np.array([p['depth_m'] for p in sched])
        turns = depths[1:-1][(np.diff(depths)[:-1] * np.diff(depths)[1:]) < 0]
        assert len(turns) >= 2 and all(4 <= d <= 15.05 or 24.95 <= d <= 50 for d in turns)
        course = [abs(d) for d, _ in _steps(sched, 'heading_deg')]
        assert course and all(19.9 <= d <= 120.1 for d in course)

        mission, _ = suite.DEV_FAMILIES['dev_sturn'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        turn = _steps(sched, 'heading_deg')
        ramps = [d for d, dt in turn if dt == 1.0]
        assert ramps and all(abs(d) <= 8.05 for d in ramps)
        signs = [np.sign(d) for d, dt in turn if dt == 1.0 and d != 0]
        assert len(set(signs)) == 2                                       # turns both ways round


def _within_the_envelope(mission, env):
    """Assert a family's draw keeps to the envelope (currents to 0.5 m/s, Hs to 2.5 m, depths
    4-50 m, speeds 1.5-2.5 m/s) with its setpoints in time order; return its schedule."""
    sched = mission['schedule']
    assert env['current']['speed_mps'] <= 0.5 and env['waves']['significant_height_m'] <= 2.5
    assert all(4 <= p['depth_m'] <= 50 for p in sched if 'depth_m' in p)
    assert all(1.5 <= p['speed_mps'] <= 2.5 for p in sched if 'speed_mps' in p)
    assert [p['t_s'] for p in sched] == sorted({p['t_s'] for p in sched})
    return sched


def test_the_eighth_locked_sets_families_fly_their_shapes():
    """The development families dev_slalom, dev_popup and dev_inspect (the eighth locked set's).
    Slalom: heading swings every 1 s of at most 15 deg about a course (steps no larger than the
    steepest swing's, 15 deg in 15 s); popup: the depth ramped at most 0.5 m/s between 4-6 m and
    20-50 m; inspection: heading steps of 3-25 deg and depth steps of at most 4 m, but for
    repositionings (turns of 60-180 deg); all within 4-50 m and 1.5-2.5 m/s."""
    import math

    from rudder_fd.evaluation import suite

    for seed in range(5):
        for family in ('dev_slalom', 'dev_popup', 'dev_inspect'):
            _within_the_envelope(*suite.DEV_FAMILIES[family](np.random.default_rng([seed, 7]), 1800.0))

        mission, _ = suite.DEV_FAMILIES['dev_slalom'](np.random.default_rng([seed, 7]), 1800.0)
        swings = [d for d, dt in _steps(mission['schedule'], 'heading_deg') if dt == 1.0]
        assert len(swings) > 300 and max(abs(d) for d in swings) <= 2 * math.pi * 15 / 15 + 0.1

        mission, _ = suite.DEV_FAMILIES['dev_popup'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        assert all(abs(d) <= 0.5 + 0.051 for d, dt in _steps(sched, 'depth_m'))
        depths = np.array([p['depth_m'] for p in sched if 'depth_m' in p])
        turns = depths[1:-1][(np.diff(depths)[:-1] * np.diff(depths)[1:]) <= 0]
        assert depths.min() <= 6 and all(d <= 6.05 or d >= 19.95 for d in turns)

        mission, _ = suite.DEV_FAMILIES['dev_inspect'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        turns = [abs(d) for d, _ in _steps(sched, 'heading_deg')]
        assert all(2.9 <= d <= 25.1 or 59.9 <= d <= 180.0 for d in turns) and sum(d < 25.1 for d in turns) > 20
        dives = [abs(d) for d, _ in _steps(sched, 'depth_m')]
        assert sum(0.4 <= d <= 4.05 for d in dives) > 20


def test_the_locked_families_fly_their_shapes():
    """Line tracking: heading and depth setpoints every 1 s, the heading moving at most 4.7 deg
    a second (but where a new line begins, with its turn) and the depth within 4-50 m, both
    moving at once; undulation: the depth swung every 1 s by 2-8 m about a leg's mean, course
    changes of 30-150 deg between legs; beam seas: 180 deg reversals in two 90 deg halves,
    alternating sides, at 4-10 m, Hs 1-2.5 m from abeam of every line, a current of 0.2-0.5 m/s.
    All within 4-50 m and 1.5-2.5 m/s; the first locked runs are valid scenarios on every variant."""
    from rudder_fd.evaluation import suite
    from rudder_fd.evaluation.runner import run_scenario

    for seed in range(5):
        for family in suite.LOCKED_FAMILIES:
            sched = _within_the_envelope(*suite.LOCKED_FAMILIES[family](np.random.default_rng([seed, 7]), 1800.0))
            assert sched[0]['t_s'] == 0.0 and {'heading_deg', 'depth_m', 'speed_mps'} <= set(sched[0])

        mission, _ = suite.LOCKED_FAMILIES['locked9_track'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        assert len(sched) == 1800 and all({'heading_deg', 'depth_m'} <= set(p) for p in sched)
        lines = [k for k, p in enumerate(sched) if 'speed_mps' in p]           # where each line begins
        steps = [abs(d) for d, _ in _steps(sched, 'heading_deg')]
        # three sines of spread 6 deg at most: amplitudes summing to 6 sqrt(2) sqrt(3) deg, periods of 20 s
        # or more, so at most 4.62 deg a second
        assert 1 <= len(lines) <= 5 and max(d for k, d in enumerate(steps) if k + 1 not in lines) <= 4.7
        assert np.ptp([p['depth_m'] for p in sched]) >= 2.0

        mission, _ = suite.LOCKED_FAMILIES['locked9_undulate'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        steps = _steps(sched, 'depth_m')
        course = [abs(d) for d, _ in _steps(sched, 'heading_deg')]
        assert course and all(29.9 <= d <= 150.1 for d in course)
        # within a leg the swing moves at most 2 pi 8 m / 40 s; only a new leg's mean steps further
        assert all(dt == 1.0 for _, dt in steps) and sum(abs(d) > 1.31 for d, _ in steps) <= len(course)

        mission, env = suite.LOCKED_FAMILIES['locked9_beam'](np.random.default_rng([seed, 7]), 1800.0)
        sched = mission['schedule']
        turn = _steps(sched, 'heading_deg')
        assert turn and all(abs(abs(d) - 90.0) < 0.11 for d, _ in turn)
        halves = [float(np.sign(d)) for d, _ in turn]
        pairs = list(zip(halves[0::2], halves[1::2]))
        assert len(pairs) >= 2 and all(a == b for a, b in pairs)                 # one way round a turn
        assert all(a != b for (a, _), (b, _) in zip(pairs, pairs[1:]))           # the next the other way
        assert all(4 <= p['depth_m'] <= 10 for p in sched if 'depth_m' in p)
        assert env['waves']['significant_height_m'] >= 1.0 and env['current']['speed_mps'] >= 0.2
        for p in sched:
            if 'depth_m' in p:                  # a line begins: the waves come from abeam
                off = (env['waves']['direction_deg'] - p['heading_deg']) % 180
                assert abs(off - 90.0) < 0.11

    for run in suite.fault_runs('locked', suite.FULL_PLANS['locked'])[:12]:
        for config in suite.CONFIGS:
            run_scenario(run, config)


def test_every_fin_and_direction_flies_several_families():
    """A size's runs come in rounds of the 8 fins and directions; round by round a fin and
    direction goes through the families (17 in the development set, 3 locked): no family twice
    before every other, none left out of a size with as many rounds as families."""
    from collections import Counter

    from rudder_fd.evaluation import suite

    for set_name, families in (('dev', suite.DEV_FAMILIES), ('locked', suite.LOCKED_FAMILIES)):
        flown: dict[tuple[float, str], list[str]] = {}
        for run in suite.fault_runs(set_name, suite.FULL_PLANS[set_name]):
            if run.kind == 'deflection':
                flown.setdefault((run.degrees, run.label.rsplit('_', 1)[0]), []).append(run.family)
        assert len(flown) == 8 * len(suite.FULL_PLANS[set_name].deflection)
        for (degrees, pair), f in flown.items():
            counts = Counter(f)
            assert max(counts.values()) - (min(counts.values()) if len(counts) == len(families) else 0) <= 1, \
                (set_name, degrees, pair, f)
            assert len(counts) == min(len(f), len(families))


def test_a_new_family_changes_no_training_key(monkeypatch):
    """What a run flies is keyed by its scenario, not by suite.py's text: a family added or
    changed leaves the simulator hash and the training missions' keys as they were, and changes
    the key of the runs that fly it."""
    from rudder_fd.evaluation import runner, suite

    config = CONFIG_BY_NAME['remus100_roll']
    assert not any('suite' in part for part in runner.SIM_SOURCES)
    train_keys = [runner._scenario_key(r, config) for r in train_runs(quick=False)]
    run = suite.fault_runs('dev', suite.FULL_PLANS['dev'])[0]
    before = runner._scenario_key(run, config)

    def other(rng, duration):
        mission, env = suite._dev_schedule(rng, duration)
        return {**mission, 'speed_mps': 1.5}, env

    monkeypatch.setitem(suite.FAMILIES, run.family, other)
    assert runner._scenario_key(run, config) != before
    assert [runner._scenario_key(r, config) for r in train_runs(quick=False)] == train_keys


def test_a_cached_run_is_keyed_on_the_worker_and_the_observability_rule(monkeypatch):
    """A cached run stores what the worker made of it and the time the fault became observable:
    a change of either rule is a new key (neither is chain or simulator code)."""
    from rudder_fd.evaluation import runner, scoring

    before = runner._run_code()
    assert runner._run_code() == before
    monkeypatch.setattr(scoring, 'OBSERVABLE_DEG', scoring.OBSERVABLE_DEG + 1.0)
    assert runner._run_code() != before
    monkeypatch.undo()
    assert runner._run_code() == before
    config = CONFIG_BY_NAME['sailfish210']
    run = fault_runs('dev', FULL_PLANS['dev'])[0]
    key = runner._run_key(('sim', 'chain', before), run, config, [('svd-lstm', 'cusum')], {'svd-lstm': 'x'}, None)
    assert runner._run_key(('sim', 'chain', before + '0'), run, config, [('svd-lstm', 'cusum')],
                           {'svd-lstm': 'x'}, None) != key


def test_a_kept_bag_is_simulated_again_when_the_simulator_changed(tmp_path):
    """A bag is reused only if it holds this run and was made by this simulator code: a bag of an
    older simulator (same scenario, same seed) would train or score on stale physics."""
    from rudder_fd.evaluation.runner import SIM_STAMP, _sim_code, simulate

    run = dataclasses.replace(train_runs(quick=True)[0], duration_s=20.0)
    out = simulate(run, CONFIG_BY_NAME['sailfish210'], tmp_path / run.label)
    assert (out / SIM_STAMP).read_text().strip() == _sim_code()
    mcap = next(out.glob('*.mcap'))
    first = mcap.read_bytes()
    mcap.write_bytes(b'not a bag')
    simulate(run, CONFIG_BY_NAME['sailfish210'], out)
    assert mcap.read_bytes() == b'not a bag'            # same run, same code: kept
    (out / SIM_STAMP).write_text('0123456789abcdef\n')
    simulate(run, CONFIG_BY_NAME['sailfish210'], out)
    assert next(out.glob('*.mcap')).read_bytes() == first   # another simulator's bag: made again (same bytes)
    (out / SIM_STAMP).unlink()
    mcap.write_bytes(b'not a bag')
    simulate(run, CONFIG_BY_NAME['sailfish210'], out)
    assert next(out.glob('*.mcap')).read_bytes() == first   # no stamp: made again


def test_a_locked_run_extends_the_earlier_report_s_list_and_warns_where_there_is_none(tmp_path):
    """The dated list of locked runs is read from the report it extends; a report written to a
    folder without one starts a new list and says so, never silently."""
    from rudder_fd.evaluation.runner import Options, _locked_history

    results = {'sets': {'locked': {'run_date': '2026-12-25'}}, 'chain_code': 'c', 'sim_code': 's',
               'suite_code': 'u'}
    lines: list[str] = []
    first = _locked_history(tmp_path / 'evaluation.json', results, Options(), lines.append)
    assert len(first) == 1 and first[0]['chain_code'] == 'c'
    assert len(lines) == 1 and 'starts with this one' in lines[0]
    (tmp_path / 'evaluation.json').write_text(json.dumps({'locked_history': first}), encoding='utf-8')
    lines.clear()
    second = _locked_history(tmp_path / 'evaluation.json', results, Options(), lines.append)
    assert len(second) == 2 and not lines
    assert _locked_history(tmp_path / 'none.json', {'sets': {'dev': {}}}, Options(), lines.append) == []
    assert not lines                         # no locked run: nothing to record, nothing to say
