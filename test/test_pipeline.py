"""train -> analyze end to end on simulated bags, and the monitor's handling of bad input."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from rudder_fd.cli import main
from rudder_fd.samples import AhrsSample, DvlSample


@pytest.fixture(scope='module')
def trained(tmp_path_factory):
    """Two short healthy bags, a fault bag and a model trained for a few epochs."""
    root = tmp_path_factory.mktemp('pipeline')
    for name, scenario, seed in (('h1', 'healthy_survey', 11), ('h2', 'healthy_zigzag', 12)):
        assert main(['simulate', '--scenario', scenario, '--duration', '400', '--seed', str(seed),
                     '--out', str(root / name)]) == 0
    assert main(['simulate', '--scenario', 'healthy_survey', '--duration', '200', '--seed', '13',
                 '--fault', 'starboard:deflection:-15@100', '--out', str(root / 'fault')]) == 0
    assert main(['train', '--vehicle', 'sailfish210', '--bag', str(root / 'h1'), '--bag', str(root / 'h2'), '--out',
                 str(root / 'model.pt'), '--epochs', '30', '--quiet']) == 0
    return root


def test_core_imports_no_rclpy():
    code = ('import sys; import rudder_fd.chain.monitor, rudder_fd.training, rudder_fd.analysis; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_runtime_py")]; '
            'print(bad); sys.exit(1 if bad else 0)')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_train_writes_model_and_metadata(trained, capsys):
    meta = json.loads((trained / 'model.json').read_text())
    assert meta['method'] == 'svd-lstm' and meta['vehicle']['name'] == 'sailfish210' and meta['rate_hz'] == 10.0
    assert len(meta['feature_names']) == 27 and meta['target_names'] == ['pitch', 'roll', 'yaw_acc']
    calib = meta['threshold']
    assert len(calib['sigma']) == 4 and all(s > 0 for s in calib['sigma'])
    assert all(0.0 <= p <= 1.0 for p in calib['lilliefors_p'])
    assert len(meta['current_model']['gain']) == 4
    assert [b['name'] for b in meta['provenance']['bags']] == ['h1', 'h2']
    assert '/' not in json.dumps(meta['provenance']['bags'])


def test_analyze_finds_the_fin_and_writes_report_and_figures(trained, capsys):
    out = trained / 'analysis'
    assert main(['analyze', '--bag', str(trained / 'fault'), '--model', str(trained / 'model.pt'),
                 '--out', str(out)]) == 0
    report = json.loads((out / 'report.json').read_text())
    assert set(report['channels']) == {'pitch', 'roll', 'yaw_acc', 'yaw_rate'}
    for ch in report['channels'].values():
        assert {'mae', 'rmse', 'outside_share', 'outside_share_after_onset', 'unit'} <= set(ch)
    events = report['events']
    assert events, 'a 15 deg offset must be detected'
    first = events[0]
    assert set(first) == {'type', 'candidates', 'fin', 'direction', 'level', 'action', 't_detect_s', 'offset_deg_est'}
    assert (first['type'], first['fin'], first['direction'], first['level']) == \
        ('deflection', 'starboard', 'down', 'Small')
    assert 100.0 <= first['t_detect_s'] <= 105.0
    assert first['offset_deg_est'] < 0
    assert report['final']['status'] == 'WARN'
    assert report['truth'][0]['fin'] == 'starboard'
    for png in ('prediction.png', 'residuals.png', 'timeline.png'):
        assert (out / png).stat().st_size > 10_000


def test_healthy_bag_gives_no_event(trained):
    # the zigzag mission; false alarms per hour over 2.5 h of missions are counted by
    # 'rudder-fd evaluate' with fully trained models (this one has 30 epochs on 800 s)
    out = trained / 'healthy_analysis'
    assert main(['analyze', '--bag', str(trained / 'h2'), '--model', str(trained / 'model.pt'),
                 '--out', str(out), '--no-figures']) == 0
    report = json.loads((out / 'report.json').read_text())
    assert report['events'] == []
    assert report['final']['status'] == 'OK'


def test_bad_model_and_bag_are_one_line_errors(trained, tmp_path, capsys):
    assert main(['analyze', '--bag', str(trained / 'fault'), '--model', str(tmp_path / 'none.pt'),
                 '--out', str(tmp_path / 'o')]) == 2
    assert 'does not exist' in capsys.readouterr().err
    meta = json.loads((trained / 'model.json').read_text())
    meta['rate_hz'] = 5.0
    bad = tmp_path / 'bad.pt'
    bad.write_bytes((trained / 'model.pt').read_bytes())
    bad.with_suffix('.json').write_text(json.dumps(meta))
    assert main(['analyze', '--bag', str(trained / 'fault'), '--model', str(bad), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert 'rate_hz' in err and err.count('\n') == 1
    assert main(['analyze', '--bag', str(tmp_path), '--model', str(trained / 'model.pt'),
                 '--out', str(tmp_path / 'o')]) == 2
    assert 'not a rosbag2 bag' in capsys.readouterr().err


def test_bag_without_a_required_topic_names_it(trained, tmp_path, capsys):
    from rudder_fd.bag.writer import BagWriter
    from rudder_fd.sim.scenario import load_scenario
    from rudder_fd.sim.simulator import Simulator
    out = tmp_path / 'nodvl'
    with BagWriter(out) as bag:
        for s in Simulator(load_scenario('healthy_survey').with_duration(20.0), 1).run():
            if not isinstance(s, DvlSample):
                bag.write(s)
        bag.finish({'faults': []})
    assert main(['analyze', '--bag', str(out), '--model', str(trained / 'model.pt'), '--out', str(tmp_path / 'o')]) == 2
    assert '/dvl/twist' in capsys.readouterr().err


def _monitor(trained):
    from rudder_fd.analysis import load_monitor_model
    from rudder_fd.chain.monitor import Monitor
    model, vehicle = load_monitor_model(trained / 'model.pt')
    return Monitor(model, vehicle)


def _healthy_samples(duration, seed=21):
    from rudder_fd.sim.scenario import load_scenario
    from rudder_fd.sim.simulator import Simulator
    return list(Simulator(load_scenario('healthy_survey').with_duration(duration), seed).run())


def test_the_monitor_names_a_small_offset_only_once_it_has_held(trained, monkeypatch):
    """The monitor's wiring of the small-offset hold (isolation.OffsetHold): with a deflection
    alarm up and the isolator naming a 4 deg offset on the bottom fin, nothing is latched for
    hold_s; an estimate that fades meanwhile is taken back (the isolator decides afresh) and
    held anew; one that holds is latched; the alarm's drop clears the hold, so after the fault
    has cleared a new alarm's verdict on the same fin is held again. The alarm and the
    isolator's verdict are set by the test; the rest is the trained chain on healthy flight."""
    from rudder_fd.chain.isolation import Candidate, IsolationConfig, Isolator
    from rudder_fd.chain.monitor import DEFLECTION_CHANNELS

    hold_s = IsolationConfig().hold_s
    up, verdict, withdrawn = [False], [Candidate('bottom', 1, 4.0)], []
    real_withdraw = Isolator.withdraw

    def withdraw(self):
        withdrawn.append(self)
        real_withdraw(self)

    monkeypatch.setattr(Isolator, 'withdraw', withdraw)     # before the monitor binds it to its hold
    mon = _monitor(trained)
    real_update = mon.alarm.update

    def update(z):
        out = list(real_update(z))
        out[DEFLECTION_CHANNELS[0]] = out[DEFLECTION_CHANNELS[0]] or up[0]
        return tuple(out)

    monkeypatch.setattr(mon.alarm, 'update', update)
    monkeypatch.setattr(mon.isolator, 'isolate', lambda *a, **k: verdict[0] if up[0] else None)

    def first(fin):
        return next((e.t_detect_s for e in mon.events if e.fin == fin), None)

    for s in _healthy_samples(110.0):
        up[0] = 40.0 <= s.t < 60.0 or s.t >= 95.0        # the bottom fault clears 30 s after 60 s
        if s.t < 41.0:
            verdict[0] = Candidate('bottom', 1, 4.0)
        elif s.t < 41.5:
            verdict[0] = Candidate('bottom', 1, 3.0)        # faded below 90 % of 4 deg after hold_s
        else:
            verdict[0] = Candidate('bottom', 1, 4.0)
        mon.step(s)
        if s.t < 41.0 + hold_s:
            assert first('bottom') is None, s.t
    assert len(withdrawn) == 1                             # the faded estimate was taken back once
    assert 41.0 + hold_s <= first('bottom') <= 41.0 + hold_s + 0.3     # held anew from 41.1 s
    times = [e.t_detect_s for e in mon.events if e.fin == 'bottom']
    assert len(times) == 2 and 95.0 + hold_s - 0.2 <= times[1] <= 95.0 + hold_s + 0.3   # held again


def test_nan_samples_are_skipped_and_counted_never_a_fault(trained):
    mon = _monitor(trained)
    n_bad = 0
    for s in _healthy_samples(120.0):
        if isinstance(s, AhrsSample) and 60.0 < s.t < 70.0:
            s = replace(s, roll=math.nan)
            n_bad += 1
        diag = mon.step(s)
        assert all(math.isfinite(v) or math.isnan(v) for v in diag.residual)
    assert mon.sync.counters.rejected_nonfinite['ahrs'] == n_bad
    assert mon.events == []
    assert mon.diagnosis.status.value == 'OK'


def test_silent_input_goes_stale_then_recovers(trained):
    mon = _monitor(trained)
    states = []
    for s in _healthy_samples(120.0):
        if isinstance(s, DvlSample) and 50.0 < s.t < 65.0:
            continue
        diag = mon.step(s)
        states.append((diag.t, diag.status.value, diag.stale))
    stale = [t for t, status, names in states if status == 'STALE' and t > 10.0]
    assert stale and all('dvl' in names for t, status, names in states if status == 'STALE' and t > 10.0)
    assert 55.0 < min(stale) < 56.5 and max(stale) < 66.0
    assert states[-1][1] == 'OK'
    assert mon.events == []


def test_a_dvl_dropout_across_a_fault_onset_keeps_the_trim_before_it(trained):
    """The DVL silent from 4 s before a 15 deg offset until 3 s after (STALE from 1 s after the
    onset): the residual stages restart when it is back, the isolator's command history does
    not, so the fault is named on the trim before it (sailfish210_roll, development set: three
    deflections lost when a dropout's restart had emptied that history)."""
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.bag.samples import BagSamples

    mon = _monitor(trained)
    statuses = set()
    with open_bag(trained / 'fault') as bag:
        for s in BagSamples(bag):
            if isinstance(s, DvlSample) and 96.0 < s.t < 103.0:
                continue
            statuses.add(mon.step(s).status.value)
    assert 'STALE' in statuses
    first = mon.events[0]
    assert (first.type.value, first.fin, first.direction.value) == ('deflection', 'starboard', 'down')
    assert 103.0 < first.t_detect_s < 112.0


def test_clock_jump_backwards_resets_instead_of_faulting(trained):
    mon = _monitor(trained)
    samples = _healthy_samples(60.0)
    for s in samples + samples:          # a looped bag
        mon.step(s)
    assert mon.sync.counters.resets == 1
    assert mon.events == []
    assert np.isfinite(mon.diagnosis.residual).all()


def test_a_looped_fault_bag_keeps_its_fault_rechecking_until_fresh_evidence(trained):
    """A restart of time alone never clears a latched fault (issue 9, item 2): it stays, marked
    re-checking, until clear_s of judged healthy ticks clear it; then the fault is found again."""
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.bag.samples import BagSamples
    from rudder_fd.ros.status import describe

    mon = _monitor(trained)
    with open_bag(trained / 'fault') as bag:
        samples = list(BagSamples(bag))
    for s in samples:
        mon.step(s)
    assert mon.diagnosis.fault is not None and mon.diagnosis.fault.fin == 'starboard'
    assert not mon.diagnosis.rechecking
    seen = []
    for s in samples:                     # the bag again from its start: the clock jumps back 200 s
        d = mon.step(s)
        seen.append((s.t, d))
    assert mon.sync.counters.resets == 1
    kept = [d for t, d in seen if t < 30.0]
    assert all(d.fault is not None and d.fault.fin == 'starboard' and d.rechecking for d in kept)
    assert kept[-1].status.value == 'WARN' and 're-checking' in describe(kept[-1])
    cleared = [t for t, d in seen if d.fault is None]
    assert cleared and 30.0 <= min(cleared) < 45.0          # clear_s of judged healthy ticks after warm-up
    assert not any(d.rechecking for t, d in seen if t > 45.0)
    last = mon.diagnosis
    assert last.fault is not None and last.fault.fin == 'starboard' and not last.rechecking


def test_a_dvl_reading_zero_speed_during_a_fault_is_no_crash(trained):
    """A DVL that says 0 m/s (the vehicle stopped, or a broken driver's valid-looking message) while
    the isolator weighs a fault: no roll balance at zero speed, never an exception (the soak found it)."""
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.bag.samples import BagSamples

    mon = _monitor(trained)
    with open_bag(trained / 'fault') as bag:
        for s in BagSamples(bag):
            if isinstance(s, DvlSample) and 100.0 < s.t < 130.0:
                s = replace(s, u=0.0, v=0.0, w=0.0)
            mon.step(s)
    assert mon.ticks > 1900


# -- bugs found by reading (issue 8), each pinned ---------------------------------------------------

def test_cusum_levels_are_calibrated_on_the_threshold_the_monitor_uses(trained, monkeypatch):
    """The CUSUM runs on (residual - mean) / (1.96 sigma + growth term + sensor term); it must be calibrated on that."""
    from rudder_fd import training
    from rudder_fd.chain.residuals import ResidualEngine
    from rudder_fd.chain.threshold import ThresholdCalibration
    from rudder_fd.chain.predictor import load_model
    from rudder_fd.vehicle import load_vehicle

    seen = {}
    real = training.calibrate_cusum

    def spy(z_segments, **kw):
        seen['z'] = [np.array(z) for z in z_segments]
        return real(z_segments, **kw)

    monkeypatch.setattr(training, 'calibrate_cusum', spy)
    vehicle = load_vehicle('sailfish210')
    out = trained / 'spy' / 'm.pt'
    training.train_model([trained / 'h1'], out, vehicle, epochs=2, progress=False)
    model = load_model(out)
    calib = ThresholdCalibration.from_dict(model.metadata['threshold'])
    segments = training.bag_segments([trained / 'h1'], vehicle, rate_hz=10.0, denoise=True)
    seg = segments[0]
    tail = seg.tail(int(len(seg) * 0.8))
    from rudder_fd.chain.features import FeatureFrontEnd
    kappa_out = FeatureFrontEnd(10.0, vehicle.sensors).kappa_out
    engine = ResidualEngine(model, calib, 10.0, 20, 2.0, 5.0, kappa_out)
    z = []
    for i in range(len(tail)):
        _, _, r, th = engine.push(training._TickView(tail, i))
        if engine.ready:
            z.append((r - np.asarray(calib.mean)) / th)
    np.testing.assert_allclose(seen['z'][0], np.array(z), rtol=1e-9)
    # the sensor term is in the band: the monitor's z is smaller than residual / the model band alone
    band = calib.model_band                     # 1.96 sigma, or 1.96 s0 where a growth is fitted
    assert np.all(np.abs(np.array(z)) <= np.abs(np.array(z) * np.array(th) / band) + 1e-12)


def test_training_fits_how_the_yaw_band_grows_with_the_manoeuvre(trained):
    """The model stores s1 per channel: roll and yaw channels fitted (>= 0), pitch none."""
    from rudder_fd.analysis import load_monitor_model
    from rudder_fd.chain.threshold import ThresholdCalibration

    model, _ = load_monitor_model(trained / 'model.pt')
    calib = ThresholdCalibration.from_dict(model.metadata['threshold'])
    assert all(np.isfinite(calib.relative)) and min(calib.relative) >= 0.0
    assert max(calib.relative[2:]) > 0.0       # the healthy missions turn: the yaw residual grows with it
    assert calib.relative[0] == 0.0 and calib.base[0] == 0.0      # pitch has no activity measure
    for s0, s1, sigma in zip(calib.base, calib.relative, calib.sigma):
        assert (s0 > 0) == (s1 > 0) and s0 <= sigma * 1.5             # a base only with a growth


def test_shift_levels_are_the_largest_held_out_mean_with_margin():
    """calibrate_shift: the largest |mean| of a full window (clipped ticks) per channel, times the
    CUSUM margin, floored; segments shorter than the window say nothing; none: off."""
    from rudder_fd import training

    seg = np.zeros((300, 4))
    seg[100:150, 1] = 0.5                 # 50 ticks of 0.5 on roll: a 100-tick mean of 0.25
    seg[200, 3] = 100.0                   # one spike on yaw rate, clipped to 8: a mean of 0.08
    seg[:, 0] = -2.0                      # pitch shifted all along
    short = np.full((99, 4), 5.0)         # shorter than the window
    cal = training.calibrate_shift([seg, short], 10.0, 10.0, z_clip=8.0, floor=0.1)
    np.testing.assert_allclose(cal['healthy_peak'], [2.0, 0.25, 0.0, 0.08])
    np.testing.assert_allclose(cal['level'], [3.0, 0.375, 0.1, 0.12])
    assert cal['window_s'] == 10.0 and cal['margin'] == training.CUSUM_MARGIN
    assert training.calibrate_shift([short], 10.0, 10.0)['level'] is None


def test_the_model_s_shift_level_turns_the_slow_roll_alarm_on(trained):
    """A trained model carries the shift calibration; a lasting roll shift under the CUSUM's
    allowance alarms through it alone, and not without it."""
    from rudder_fd.analysis import load_monitor_model
    from rudder_fd.chain.monitor import I_ROLL, DeflectionAlarm, MonitorConfig

    model, _ = load_monitor_model(trained / 'model.pt')
    cal = model.metadata['cusum']
    shift = cal['shift']
    assert shift['window_s'] == 20.0 and len(shift['level']) == 4 and min(shift['level']) >= 0.5
    z = np.zeros(4)
    z[I_ROLL] = 1.4 * shift['level'][I_ROLL]
    assert z[I_ROLL] < 1.0 + cal['drift'] or cal['h'][I_ROLL] > 1e3      # the CUSUM lets it pass
    for on in (True, False):
        alarm = DeflectionAlarm(MonitorConfig(shift_detector=on), cal)
        out = [alarm.update(z) for _ in range(400)]
        assert any(o[I_ROLL] for o in out) is on
        assert (alarm.shift_ticks > 0) is on
        if on:       # the fault began up to the window before the shift alarm's first tick
            assert alarm.fault_window_s() == pytest.approx(20.0 + alarm.shift_ticks / 10.0)
        assert not any(o[i] for o in out for i in (0, 2, 3))     # roll only
    older = {k: v for k, v in cal.items() if k != 'shift'}      # a model from before: the CUSUM alone
    alarm = DeflectionAlarm(MonitorConfig(), older)
    assert not any(alarm.update(z)[I_ROLL] for _ in range(400)) and alarm.shift_window_s is None


def test_the_shift_alarm_is_roll_only_resets_and_refuses_a_malformed_level():
    """Every channel shifted past its shift level and inside the CUSUM's allowance: roll alone
    alarms; reset forgets it; the persistence rule has none; a malformed level is a ModelError."""
    from rudder_fd.chain.monitor import I_ROLL, DeflectionAlarm, MonitorConfig
    from rudder_fd.errors import ModelError

    cal = {'h': [8.0] * 4, 'drift': 0.5, 'z_clip': 8.0, 'shift': {'window_s': 2.0, 'level': [0.6] * 4}}
    alarm = DeflectionAlarm(MonitorConfig(), cal)
    out = [alarm.update(np.full(4, 1.0)) for _ in range(40)]
    assert [o[I_ROLL] for o in out] == [False] * 19 + [True] * 21      # a full 20-tick window
    assert not any(o[i] for o in out for i in (0, 2, 3)) and not alarm.prompt
    assert alarm.shift_ticks == 21 and alarm.fault_window_s() == pytest.approx(2.0 + 2.1)
    alarm.reset()
    assert alarm.shift_ticks == 0 and not alarm.update(np.full(4, 1.0))[I_ROLL]
    persistence = DeflectionAlarm(MonitorConfig(detector='persistence'), cal)
    assert persistence.shift_window_s is None
    for shift in ({'window_s': 2.0, 'level': 0.6}, {'window_s': 2.0, 'level': [0.6] * 3},
                  {'level': [0.6] * 4}, {'window_s': float('nan'), 'level': [0.6] * 4},
                  {'window_s': 2.0, 'level': [0.6, 0.0, 0.6, 0.6]}):
        with pytest.raises(ModelError, match='shift calibration'):
            DeflectionAlarm(MonitorConfig(), {**cal, 'shift': shift})
    assert DeflectionAlarm(MonitorConfig(shift_detector=False), {**cal, 'shift': {'level': 1}}).shift_window_s is None


def test_a_pitch_residual_alone_starts_no_isolation():
    """A long climb's pitch residual (the regressors do not say which pitch the vehicle holds):
    the pitch CUSUM alarms, yet nothing prompts isolation; a roll or yaw-rate alarm does."""
    from rudder_fd.chain.monitor import DEFLECTION_CHANNELS, DeflectionAlarm, MonitorConfig
    from rudder_fd.chain.isolation import I_PITCH, I_ROLL, I_YAW_RATE

    cal = {'h': [8.0] * 4, 'drift': 0.5, 'z_clip': 8.0}
    for channel, prompts in ((I_PITCH, False), (I_ROLL, True), (I_YAW_RATE, True)):
        alarm = DeflectionAlarm(MonitorConfig(), cal)
        z = np.zeros(4)
        z[channel] = 4.0
        out = [alarm.update(z) for _ in range(10)]
        assert out[-1][channel] and alarm.prompt is prompts
        assert any(out[-1][i] for i in DEFLECTION_CHANNELS) is prompts


def test_a_cusum_alarm_dates_the_change_it_saw_to_when_its_statistic_left_zero():
    """A small step (z = 2: 0.5 thresholds a tick past the allowance) takes 16 ticks to alarm;
    the alarm puts the change that many ticks back (Page's estimate), on the side that alarms,
    counting on while it lasts; noise inside the band before it does not move the estimate;
    the persistence rule and a quiet CUSUM give none."""
    from rudder_fd.chain.monitor import I_ROLL, I_YAW_RATE, DeflectionAlarm, MonitorConfig

    cal = {'h': [8.0] * 4, 'drift': 0.5, 'z_clip': 8.0}
    rng = np.random.default_rng(3)
    for sign in (1, -1):
        alarm = DeflectionAlarm(MonitorConfig(), cal)
        for _ in range(200):                      # healthy: inside the band, the statistics stay at 0
            alarm.update(rng.uniform(-1.0, 1.0, 4))
            assert alarm.change_s() is None
        z = np.zeros(4)
        z[I_ROLL] = 2.0 * sign
        out = [alarm.update(z)[I_ROLL] for _ in range(16)]
        assert out == [False] * 15 + [True]
        assert alarm.change_s() == pytest.approx(1.6)
        for _ in range(10):
            alarm.update(z)
        assert alarm.change_s() == pytest.approx(2.6)
    z = np.zeros(4)
    z[I_YAW_RATE] = 4.0                           # a second channel alarms later: the earlier change counts
    for _ in range(4):
        alarm.update(np.where(np.arange(4) == I_ROLL, -2.0, z))
    assert alarm.change_s() == pytest.approx(3.0)
    persistence = DeflectionAlarm(MonitorConfig(detector='persistence'), cal)
    for _ in range(40):
        persistence.update(np.full(4, 3.0))
    assert persistence.change_s() is None


def test_held_out_data_is_the_tail_of_every_block_not_of_the_bag():
    """holdout_blocks: 300 s blocks; a short remainder joins the block before; nothing lost or repeated."""
    from rudder_fd import training

    n = 7000
    seg = training.Segment(np.arange(n) * 0.1, np.arange(n)[:, None] * np.ones((1, 27)), np.zeros((n, 27)),
                           np.zeros((n, 3)), np.zeros(n), np.ones(n), np.zeros((n, 4)), np.zeros((n, 4)),
                           np.zeros((n, 4)))
    blocks = training.holdout_blocks([seg, seg.part(0, 1000), seg.part(0, 4600)], 3000)
    assert [len(b) for b in blocks] == [3000, 4000, 1000, 3000, 1600]
    np.testing.assert_array_equal(np.concatenate([b.t for b in blocks[:2]]), seg.t)
    assert blocks[1].x[0, 0] == 3000.0 and blocks[1].tail(3200).t[0] == seg.t[6200]
    with pytest.raises(ValueError, match='block_ticks'):
        training.holdout_blocks([seg], 0)


def test_a_model_without_cusum_calibration_is_refused_not_guessed(trained):
    from rudder_fd.analysis import load_monitor_model
    from rudder_fd.chain.monitor import Monitor, MonitorConfig
    from rudder_fd.errors import ModelError

    model, vehicle = load_monitor_model(trained / 'model.pt')
    model.metadata = {k: v for k, v in model.metadata.items() if k != 'cusum'}
    with pytest.raises(ModelError, match='no CUSUM calibration'):
        Monitor(model, vehicle)
    Monitor(model, vehicle, MonitorConfig(detector='persistence'))       # that rule needs none


def test_monitor_config_refuses_a_zero_clear_time():
    from rudder_fd.chain.monitor import MonitorConfig

    with pytest.raises(ValueError, match='clear_s must be a finite number > 0'):
        MonitorConfig(clear_s=0)


def test_no_threshold_before_the_window_is_full_after_a_reset():
    """The sensor term comes from a full predictor window, not a one-row one held for 5 s."""
    from rudder_fd.chain.residuals import ResidualEngine
    from rudder_fd.chain.threshold import ThresholdCalibration

    class Fake:
        metadata: dict = {}
        rows_seen: list = []

        def predict_window(self, x):
            return np.zeros(3)

        def sensitivity(self, x):
            self.rows_seen.append(x.shape[0])
            return np.ones((3, 27))

    calib = ThresholdCalibration(('pitch', 'roll', 'yaw_acc', 'yaw_rate'), (0.0,) * 4, (0.01,) * 4, 1.96,
                                 (0.5,) * 4, (True,) * 4, 100)
    fake = Fake()
    engine = ResidualEngine(fake, calib, 10.0, 20, 2.0, 5.0, np.zeros(4))
    tick = type('T', (), {'x': np.zeros(27), 'kappa': np.full(27, 0.01), 'y': np.zeros(3), 'r': 0.0})()
    for round_ in range(2):
        thresholds = [engine.push(tick)[3] for _ in range(25)]
        assert all(np.isinf(th).all() for th in thresholds[:19])
        assert np.isfinite(thresholds[19]).all()
        engine.reset()
    assert set(fake.rows_seen) == {20}


def test_a_new_alarm_on_a_fin_does_not_reopen_its_resolved_fault(trained):
    """A later alarm's pre-alarm window lies inside the latched fault: the offset it finds fits a
    lost blade as well, but the deflection the fault's onset settled stays (it flipped unresolved /
    deflection on every alarm of a zigzag)."""
    from types import SimpleNamespace

    from rudder_fd.chain.diagnosis import FaultEvent
    from rudder_fd.chain.isolation import Candidate
    from rudder_fd.faults import FaultType
    from rudder_fd.fins import direction_of

    tf = SimpleNamespace(commands=np.radians([0.0, 0.0, 4.0, 4.0]), flow=np.radians([0.0, 0.0, 0.1, 0.1]),
                         currents=np.full(4, math.nan))
    found = Candidate('port', -1, -6.8)               # a lost port blade at 4 deg reads about -4 deg
    fresh = _monitor(trained)
    assert fresh._typed(130.0, found, tf).type is None                    # alone: unresolved
    mon = _monitor(trained)
    mon.latch.update(100.0, FaultEvent.make(FaultType.DEFLECTION, 'port', 100.0, direction_of('port', -1), -9.5))
    kept = mon._typed(130.0, found, tf)
    assert kept.type is FaultType.DEFLECTION and kept.direction == direction_of('port', -1)
    assert kept.offset_deg_est == -9.5 and kept.t_detect_s == 100.0    # the onset's, not this alarm's
    other = _monitor(trained)                         # a deflection the other way is no such evidence
    other.latch.update(100.0, FaultEvent.make(FaultType.DEFLECTION, 'port', 100.0, direction_of('port', 1), 6.8))
    assert other._typed(130.0, found, tf).type is None


def test_a_decision_judges_the_blade_by_its_currents_since_the_change_its_alarm_dated(trained):
    """The blade-present test starts from the fin's currents since the change the alarm dates: a
    15 deg stuck offset that the autopilot's compensation brings to a lost blade's zero-lift
    offset is named at its decision (it was "unresolved" for the test's 2 s window: make demo,
    15 deg starboard down). Loaded currents from before that change (a healthy blade's, then
    lost) or an alarm that dates no change leave the verdict open."""
    from types import SimpleNamespace

    from rudder_fd.chain.isolation import Candidate
    from rudder_fd.faults import FaultType

    found = Candidate('port', -1, -6.8)               # a lost port blade at 4 deg reads about -4 deg
    outcome = {}
    for case in ('loaded since the change', 'loaded before the change', 'not dated'):
        mon = _monitor(trained)
        unloaded = mon._unloaded.unloaded_a
        loaded = unloaded + 10 * max(mon._unloaded.noise_a[2], 1e-3)
        lost_later = case == 'loaded before the change'
        for k in range(40):                           # 4 s of ticks; the change 2.5 s before the decision
            t = 126.0 + 0.1 * k
            port = loaded if (t < 130.0 - 2.5) == lost_later else unloaded
            mon._currents.append((t, (unloaded, unloaded, port, unloaded)))
        tf = SimpleNamespace(commands=np.radians([0.0, 0.0, 4.0, 4.0]), flow=np.radians([0.0, 0.0, 0.1, 0.1]),
                             currents=np.array([unloaded, unloaded, unloaded if lost_later else loaded, unloaded]))
        outcome[case] = mon._typed(130.0, found, tf, None if case == 'not dated' else 2.5)
    assert outcome['loaded since the change'].type is FaultType.DEFLECTION
    assert outcome['loaded since the change'].t_detect_s == 130.0
    assert outcome['loaded before the change'].type is None            # unresolved
    assert outcome['not dated'].type is None


def test_an_open_verdict_is_settled_by_its_blade_carrying_a_load_after_its_alarm_dropped(trained):
    """A verdict open between a stuck offset and a lost blade (the autopilot held the deflected
    fin near zero lift) stays latched after its alarm drops; once a manoeuvre loads the blade,
    the servo, its command held still, draws clearly more than an unloaded one: the blade is
    there, the verdict is a stuck offset. A blade at the unloaded level, a command still
    swinging, or a verdict re-checked after the clock jumped (a blade loaded in another bag),
    settles nothing."""
    from types import SimpleNamespace

    from rudder_fd.chain.diagnosis import FaultEvent
    from rudder_fd.faults import FaultType
    from rudder_fd.fins import direction_of

    down = direction_of('starboard', -1)
    outcome = {}
    for case in ('unloaded', 'swinging', 'rechecking', 'loaded'):
        mon = _monitor(trained)
        unloaded = mon._unloaded_open.unloaded_a
        loaded = unloaded + 10 * max(mon._unloaded_open.noise_a[3], 1e-3)
        mon.latch.update(10.0, FaultEvent.unresolved((FaultType.BLADE_OFF, FaultType.DEFLECTION), 'starboard',
                                                     10.0, down, -8.5))
        if case == 'rechecking':
            mon.latch.restart()                   # the clock jumped (another bag): the verdict is re-checked
        found = None
        for k in range(100):
            t = 20.0 + 0.1 * k
            starboard = 8.0 + (6.0 * (k % 2) if case == 'swinging' else 0.0)
            current = unloaded if case == 'unloaded' else loaded
            tf = SimpleNamespace(commands=np.radians([0.0, 0.0, 0.0, starboard]), flow=np.zeros(4),
                                 currents=np.array([unloaded, unloaded, unloaded, current]))
            mon.resolver.observe(tuple(np.degrees(tf.commands)), (0.0,) * 4)
            found = found or mon._blade_seen_since(t, tf)
        outcome[case] = found
    assert outcome['unloaded'] is None and outcome['swinging'] is None and outcome['rechecking'] is None
    ev = outcome['loaded']
    assert ev.type is FaultType.DEFLECTION and ev.fin == 'starboard' and ev.direction == down
    assert ev.offset_deg_est == -8.5 and ev.resolves(FaultEvent.unresolved(
        (FaultType.BLADE_OFF, FaultType.DEFLECTION), 'starboard', 10.0, down, -8.5))


def test_an_unresolved_lost_blade_finding_resolves_once_its_command_moves_on(trained):
    """The current rules find starboard's blade unloaded at one command (20 deg, 16 s: lost, or
    stuck at zero lift there), then the command moves to 8 deg and the blade still carries
    nothing: lost. The finding's own offset (-20 deg, held from when it was found) is not fed back
    as a diagnosed offset, which would put the blade's two readings on opposite sides of zero lift
    and never let it be judged again."""
    from types import SimpleNamespace

    from rudder_fd.faults import FaultType

    mon = _monitor(trained)
    idle = np.array(mon._current._idle)
    events = []
    for k in range(260):
        t = 0.1 * k
        starboard = 20.0 if t < 16.0 else 8.0
        tf = SimpleNamespace(commands=np.radians([0.0, 0.0, 0.0, starboard]), flow=np.zeros(4),
                             currents=idle.copy(), speed=2.0)        # port at 0 deg: no pair test
        ev = mon._current_event(t, tf)
        mon.latch.update(t, ev, judged=True)
        events.append(ev)
    open_ = [e for e in events if e is not None and e.type is None]
    assert open_ and open_[0].fin == 'starboard' and set(open_[0].candidates) == {FaultType.BLADE_OFF,
                                                                                  FaultType.DEFLECTION}
    assert all(e.offset_deg_est == pytest.approx(-20.0) for e in open_)      # where it was found
    assert open_[0].t_detect_s < 16.0
    assert events[-1] is not None and events[-1].type is FaultType.BLADE_OFF and events[-1].fin == 'starboard'


def test_the_current_rules_open_finding_is_settled_by_the_roll_residual(trained):
    """The current rules find starboard's blade unloaded at a 5 deg command swinging +-1 deg (a
    span too short for them: lost, or stuck at zero lift). The roll residual settles it: one
    that follows the fin's angle is a lost blade, one that stays while the angle swings a blade
    stuck where the finding put it (-5 deg: down); without a residual the finding stays open."""
    import math
    from types import SimpleNamespace

    from rudder_fd.faults import FaultType
    from rudder_fd.fins import direction_of

    rng = np.random.default_rng(5)
    outcome = {}
    for case in ('follows', 'stays', 'none'):
        mon = _monitor(trained)
        idle = np.array(mon._current._idle)
        events = []
        for k in range(700):
            t = 0.1 * k
            starboard = 5.0 + math.sin(2 * math.pi * t / 7.0)
            tf = SimpleNamespace(commands=np.radians([0.0, 0.0, 0.0, starboard]), flow=np.zeros(4),
                                 currents=idle.copy(), speed=2.0)
            mon.resolver.observe(tuple(np.degrees(tf.commands)), (0.0,) * 4)
            roll = {'follows': 0.0027 * starboard, 'stays': 0.0135, 'none': None}[case]
            if roll is not None:
                roll += rng.normal(0.0, 5e-4)
            ev = mon._current_event(t, tf, roll)
            mon.latch.update(t, ev, judged=True)
            events.append(ev)
        first = next(e for e in events if e is not None)
        assert first.type is None and first.fin == 'starboard'
        outcome[case] = events[-1]
    assert outcome['none'].type is None
    assert outcome['follows'].type is FaultType.BLADE_OFF and outcome['follows'].fin == 'starboard'
    stuck = outcome['stays']
    assert stuck.type is FaultType.DEFLECTION and stuck.fin == 'starboard'
    assert stuck.direction == direction_of('starboard', -1) and stuck.offset_deg_est == pytest.approx(-5.0, abs=1.1)
