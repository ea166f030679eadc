"""Persistence window, CUSUM and rudder-current detectors (paper sections 3.5.1-3.5.2, 4.2-4.3)."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from rudder_fd.chain.current import CurrentFaultDetector
from rudder_fd.chain.current_model import CurrentLoadModel, fit_current_model, transient_mask
from rudder_fd.chain.detectors import CusumDetector, PersistenceDetector, ShiftDetector
from rudder_fd.chain.diagnosis import FaultType
from rudder_fd.fins import FINS

RATE = 10.0


# -- persistence ------------------------------------------------------------------------------

def test_persistence_step_alarms_on_the_needed_tick_and_clears():
    det = PersistenceDetector(RATE)  # 50-tick window, 40 needed
    assert (det.window_ticks, det.need) == (50, 40)
    first = [k for k in range(100) if det.update([True, False, False, False])[0]]
    assert first[0] == 39  # the 40th outside tick
    assert det.counts == (50, 0, 0, 0)
    cleared = next(k for k in range(100) if not det.update([False] * 4)[0])
    assert cleared == 10  # count 50 - 11 = 39 < 40 on the 11th inside tick


def test_persistence_counts_a_fraction_not_a_run():
    det = PersistenceDetector(RATE)
    out = [det.update([k % 5 != 0] * 4)[0] for k in range(200)]  # 4 of every 5 outside
    assert not any(out[:49])
    assert all(out[60:])
    det.reset()
    out = [det.update([k % 5 < 3] * 4)[0] for k in range(200)]  # 3 of every 5: 60 %
    assert not any(out)


def test_persistence_channels_are_independent_and_validated():
    det = PersistenceDetector(RATE, window_s=1.0, fraction=0.5, channels=2)
    for _ in range(5):
        res = det.update([True, False])
    assert res == (True, False)
    with pytest.raises(ValueError, match='expected 2 flags'):
        det.update([True])
    with pytest.raises(ValueError, match='fraction'):
        PersistenceDetector(RATE, fraction=0.0)


# -- CUSUM ------------------------------------------------------------------------------------

@pytest.mark.parametrize('z', [1.8, 2.0, 2.5, 3.0, 5.0, -3.0, -10.0])
def test_cusum_step_delay_matches_closed_form(z):
    det = CusumDetector()
    k = next(k for k in range(1, 1000) if det.update([z, 0.0, 0.0, 0.0])[0].alarm)
    assert k == det.expected_delay_ticks(z)
    approx = det.h / (min(abs(z), det.z_clip) - 1 - det.drift)
    assert abs(k - approx) <= 1
    assert det.update([z, 0.0, 0.0, 0.0])[0].sign == (1 if z > 0 else -1)


def test_cusum_is_quiet_on_an_hour_of_white_noise_inside_the_band():
    rng = np.random.default_rng(2024)
    det = CusumDetector()
    z = rng.normal(0.0, 1.0 / 1.96, size=(36_000, 4))  # 95 % of ticks inside the band
    alarms = sum(o.alarm for row in z for o in det.update(row))
    assert alarms == 0
    assert max(det.g_pos + det.g_neg) < det.h


def test_cusum_ignores_isolated_spikes_and_releases_after_a_fault():
    det = CusumDetector(channels=1)
    for k in range(3000):
        assert not det.update([50.0 if k % 20 == 0 else 0.0])[0].alarm
    for _ in range(600):
        det.update([6.0])
    assert det.g_pos == (det.cap,)
    released = next(k for k in range(1, 100) if not det.update([0.0])[0].alarm)
    assert released == math.ceil((det.cap - det.h) / (1 + det.drift))


def test_cusum_holds_on_missing_values():
    det = CusumDetector(channels=1)
    for _ in range(3):
        det.update([3.0])
    before = det.g_pos
    det.update([float('nan')])
    assert det.g_pos == before


def test_cusum_validates():
    with pytest.raises(ValueError, match='z_clip'):
        CusumDetector(z_clip=1.2)
    with pytest.raises(ValueError, match='cap'):
        CusumDetector(h=8.0, cap=4.0)
    with pytest.raises(ValueError, match='expected 4 values'):
        CusumDetector().update([0.0])


# -- shift (the CUSUM's slow companion) ---------------------------------------------------------

@pytest.mark.parametrize('z', [0.8, 1.2, -1.4, 3.0])
def test_shift_step_delay_is_the_window_share_the_level_needs(z):
    """A step of z from a zero mean alarms after ceil(window * level / |z|) ticks, with its sign."""
    det = ShiftDetector(200, [0.7])
    for _ in range(200):
        assert not det.update([0.0])[0].alarm
    k = next(k for k in range(1, 1000) if det.update([z])[0].alarm)
    assert k - math.ceil(200 * 0.7 / abs(z) - 1e-9) in (0, 1)     # the float sum may land a hair short
    assert det.update([z])[0].sign == (1 if z > 0 else -1)


def test_shift_sees_what_the_cusum_lets_pass_and_stays_quiet_on_noise():
    """A lasting shift of 1.3 thresholds (under the CUSUM's 1 + drift) alarms; an hour of noise does not."""
    rng = np.random.default_rng(7)
    cusum, shift = CusumDetector(channels=1), ShiftDetector(200, [0.7])
    z = 1.3 + rng.normal(0.0, 0.1, size=3000)
    assert not any(cusum.update([v])[0].alarm for v in z)
    assert sum(shift.update([v])[0].alarm for v in z) == 3000 - 199      # from the first full window on
    shift.reset()
    noise = rng.normal(0.0, 1.0 / 1.96, size=36_000)
    assert not any(shift.update([v])[0].alarm for v in noise)
    assert abs(shift.mean[0] - np.mean(noise[-200:])) < 1e-9


def test_shift_needs_a_full_window_clips_spikes_and_skips_missing_values():
    det = ShiftDetector(10, [0.5, math.inf], z_clip=4.0)
    for _ in range(9):
        assert not det.update([3.0, 3.0])[0].alarm          # window not full yet
        assert math.isnan(det.mean[0])
    det.update([float('nan'), 3.0])                          # not counted
    assert math.isnan(det.mean[0]) and not det.update([3.0, 3.0])[1].alarm   # inf level: off
    assert det.mean[0] == pytest.approx(3.0)
    det.reset()
    for _ in range(10):
        out = det.update([0.0, 0.0])
    out = det.update([1000.0, 0.0])                          # clipped to 4: mean 0.4 < 0.5
    assert not out[0].alarm and det.mean[0] == pytest.approx(0.4)
    with pytest.raises(ValueError, match='window'):
        ShiftDetector(0, [1.0])
    with pytest.raises(ValueError, match='level'):
        ShiftDetector(10, [0.0])
    with pytest.raises(ValueError, match='expected 2 values'):
        det.update([0.0])


# -- rudder current ---------------------------------------------------------------------------

IDLE, GAIN = 0.05, 0.4345  # A; A per (m/s)^2 per rad: 3 A/(N m) * 0.012 m * 12.07 kg/m (Sailfish-210)
MODEL = CurrentLoadModel(FINS, (IDLE,) * 4, (GAIN,) * 4, (0.01,) * 4, (1000,) * 4, (0.02,) * 4, (1.0,) * 4)


def _run(det, currents, commands, speed=2.0, t0=0.0):
    """Feed rows; return the list of per-tick states."""
    return [det.update(t0 + k / RATE, currents[k], commands[k], speed) for k in range(len(currents))]


def test_jam_is_detected_after_the_hold():
    n = 100
    cur = np.full((n, 4), 0.06)
    cur[30:60, 2] = 2.5  # port fin stalled from t = 3.0 s for 3 s
    cmd = np.zeros((n, 4))
    cmd[:, 2] = math.radians(10.0)
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=None), cur, cmd)
    first = next(k for k, s in enumerate(states) if s[2] is not None)
    assert first == 50  # 3.0 s + 2.0 s hold
    ev = states[first][2]
    assert (ev.fin, ev.type, ev.onset_s, ev.detect_s) == ('port', FaultType.JAM, 3.0, 5.0)
    assert ev.type == 'jam'
    assert all(s[2] is not None for s in states[50:60])
    assert all(s[2] is None for s in states[60:])
    assert all(s[i] is None for s in states for i in (0, 1, 3))


def test_faster_jam_hold_is_a_parameter():
    cur = np.full((40, 4), 2.5)
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=None, jam_hold_s=0.5), cur, np.zeros((40, 4)))
    assert next(k for k, s in enumerate(states) if s[0] is not None) == 5


def test_healthy_high_load_and_start_spikes_are_never_a_jam():
    rng = np.random.default_rng(3)
    n = 600
    cur = 0.9 + rng.normal(0.0, 0.01, (n, 4))
    cur[::50] = 1.9  # start spikes
    cmd = np.full((n, 4), math.radians(30.0))
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL), cur, cmd)
    assert all(s == (None,) * 4 for s in states)


def _step_command(n, deg, at=10):
    cmd = np.zeros((n, 4))
    cmd[at:, 3] = math.radians(deg)
    return cmd


def test_blade_off_detected_at_15_deg_and_2_mps():
    rng = np.random.default_rng(4)
    n = 140
    cur = IDLE + rng.normal(0.0, 0.01, (n, 4))  # no load at all on any fin
    cur[10:13, 3] += 1.0  # start spike of the commanded fin
    cmd = _step_command(n, 15.0)
    cmd[20:, 3] += np.radians(0.2) * np.arange(n - 20)      # the autopilot moves it on, slowly
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL), cur, cmd)
    first = next(k for k, s in enumerate(states) if s[3] is not None)
    # step at tick 10 (1.0 s): 0.5 s transient skipped; 12 judged ticks (80 % of the 1.5 s hold)
    # show no load by tick 26 (16.2 deg). Held unloaded 8 s (blade_long_s) with the command
    # spanning less than half its largest angle: unresolved at tick 95 (lost, or stuck with no
    # lift near these angles); resolved once it has spanned half of it: tick 107, 32.4 deg
    assert first == 95 and states[first][3].resolved is False
    resolved = next(k for k, s in enumerate(states) if s[3] is not None and s[3].resolved)
    assert resolved == 107
    ev = states[resolved][3]
    assert (ev.type, ev.onset_s, ev.detect_s, ev.resolved) == (FaultType.BLADE_OFF, 1.5, 10.7, True)
    assert all(s[3] is not None for s in states[95:])
    assert all(s[i] is None for s in states for i in range(3))  # commanded 0: cannot judge


def test_a_blade_unloaded_at_one_command_only_is_not_lost():
    """A blade stuck near zero angle of attack looks unloaded, but carries load once its command moves."""
    n = 200
    cmd = _step_command(n, 10.0)
    cur = np.full((n, 4), IDLE)
    cur[:, 3] += 0.0                                         # unloaded at 10 deg ...
    load = GAIN * 4.0 * np.radians(6.0)
    cmd[60:, 3] = np.radians(16.0)                           # ... until the command moves 6 deg on
    cur[65:, 3] = IDLE + load
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, blade_long_s=8.0), cur, cmd)
    assert all(s[3] is None for s in states)


def test_healthy_loaded_fin_is_not_blade_off():
    rng = np.random.default_rng(5)
    n = 300
    cmd = _step_command(n, 15.0)
    cur = IDLE + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    cur[10:14, 3] = IDLE  # servo still on its way: no load yet (transient)
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL), cur, cmd)
    assert all(s == (None,) * 4 for s in states)


def test_blade_off_not_judged_when_expected_load_is_below_the_floor():
    rng = np.random.default_rng(6)
    n = 300
    cur = IDLE + rng.normal(0.0, 0.01, (n, 4))
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL), cur, _step_command(n, 1.0))
    assert all(s == (None,) * 4 for s in states)  # expected load 0.03 A < 3 x 0.02 A sensor noise


def test_blade_off_needs_expected_load_well_above_the_sensor_noise():
    noisy = CurrentLoadModel(FINS, (IDLE,) * 4, (GAIN,) * 4, (0.1,) * 4, (1000,) * 4, (0.2,) * 4, (1.0,) * 4)
    n = 300
    cur = np.full((n, 4), IDLE)
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=noisy), cur, _step_command(n, 15.0))
    assert all(s[3] is None for s in states)  # expected 0.45 A < 3 x 0.2 A


def _unloaded_flipping(n, every):
    """States of an unloaded starboard blade whose command flips +-15 deg every ``every`` ticks."""
    cmd = np.zeros((n, 4))
    cmd[:, 3] = np.radians(np.where((np.arange(n) // every) % 2 == 0, 15.0, -15.0))
    return _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL), np.full((n, 4), IDLE), cmd)


def test_judged_ticks_between_command_changes_add_up():
    """In a fast manoeuvre the quiet stretches between command steps are judged together."""
    states = _unloaded_flipping(300, 15)                          # flips every 1.5 s
    # judged: ticks 5-14 (0.5 s transient after each step), 20-29, 35-...; 12 judged ticks (80 %
    # of the 1.5 s hold) by tick 21 show no load (from the first judged tick, 0.5 s); the
    # command the blade then reads unloaded at spans 3 deg at the next step's first judged tick
    first = next(k for k, s in enumerate(states) if s[3] is not None)
    assert first == 35 and states[first][3].onset_s == 0.5


def test_judged_ticks_too_far_apart_give_no_verdict():
    states = _unloaded_flipping(400, 6)                           # steps every 0.6 s
    assert all(s[3] is None for s in states)  # one judged tick per step: 12 of them span 6.6 s > 4 x 1.5 s


def test_current_detector_validates_and_resets():
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=None)
    det.update(1.0, [2.5] * 4, [0.0] * 4, 2.0)
    with pytest.raises(ValueError, match='backwards'):
        det.update(0.5, [2.5] * 4, [0.0] * 4, 2.0)
    det.reset()
    assert det.update(0.5, [0.1] * 4, [0.0] * 4, 2.0) == (None,) * 4
    with pytest.raises(ValueError, match='stall_fraction'):
        CurrentFaultDetector(RATE, stall_a=2.5, load_model=None, stall_fraction=1.5)


def test_transient_mask_matches_the_online_rule():
    cmd = _step_command(30, 5.0, at=10)
    mask = transient_mask(cmd, RATE)
    assert mask[:5, 3].all() and not mask[5:10, 3].any()
    assert mask[10:15, 3].all() and not mask[15:, 3].any()


def test_fit_current_model_recovers_idle_and_gain():
    rng = np.random.default_rng(8)
    n = 4000
    idle = np.array([0.05, 0.06, 0.07, 0.08])
    gain = np.array([0.43, 0.40, 0.30, 0.45])
    cmd = np.repeat(rng.uniform(-0.4, 0.4, (n // 20, 4)), 20, axis=0)  # held 2 s each
    speed = np.repeat(rng.uniform(1.0, 2.5, n // 20), 20)
    cur = idle + gain * speed[:, None] ** 2 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    change = np.vstack([np.ones((1, 4), bool), np.abs(np.diff(cmd, axis=0)) > math.radians(1.0)])
    cur[change] += 1.0  # start spikes on every step, which the fit must skip
    model = fit_current_model(cur, cmd, speed, rate_hz=RATE)
    np.testing.assert_allclose(model.idle_a, idle, atol=0.003)
    np.testing.assert_allclose(model.gain, gain, rtol=0.02)
    np.testing.assert_allclose(model.residual_std_a, 0.01, rtol=0.1)
    assert CurrentLoadModel.from_dict(json.loads(json.dumps(model.to_dict()))) == model
    np.testing.assert_allclose(model.expected_current(cmd[0], speed[0]),
                               idle + gain * speed[0] ** 2 * np.abs(cmd[0]), rtol=0.02, atol=0.003)


def test_fit_current_model_finds_how_much_of_the_inflow_the_servo_feels():
    """A hinge load that follows command + 0.5 inflow on the elevators and the command alone on
    the rudders: the fitted weights are 0.5 and 0, and so are idle and gain; an older model's
    dict without weights reads as 1."""
    rng = np.random.default_rng(9)
    n = 6000
    idle, gain = np.array([0.05, 0.05, 0.06, 0.06]), np.array([0.3, 0.3, 0.25, 0.25])
    weight = np.array([0.0, 0.0, 0.5, 0.5])
    cmd = np.repeat(rng.uniform(-0.3, 0.3, (n // 20, 4)), 20, axis=0)
    flow = np.repeat(rng.uniform(-0.15, 0.15, (n // 20, 4)), 20, axis=0)
    speed = np.repeat(rng.uniform(1.5, 2.5, n // 20), 20)
    cur = idle + gain * speed[:, None] ** 2 * np.abs(cmd + weight * flow) + rng.normal(0.0, 0.01, (n, 4))
    model = fit_current_model(cur, cmd, speed, rate_hz=RATE, flow=flow)
    assert model.flow_weight == (0.0, 0.0, 0.5, 0.5)
    np.testing.assert_allclose(model.idle_a, idle, atol=0.003)
    np.testing.assert_allclose(model.gain, gain, rtol=0.03)
    old = model.to_dict()
    del old['flow_weight']
    assert CurrentLoadModel.from_dict(old).flow_weight == (1.0,) * 4
    with pytest.raises(ValueError, match='flow_weight'):
        dataclasses.replace(model, flow_weight=(0.0, 0.0, 0.5, 1.5))


def test_fit_current_model_without_fin_motion_gives_no_blade_off_test():
    n = 100
    model = fit_current_model(np.full((n, 4), 0.05), np.zeros((n, 4)), np.full(n, 2.0))
    assert model.gain == (0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(model.idle_a, 0.05)
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=model)
    for k in range(200):       # a silent fin at 15 deg: no expected load, so never 'blade off'
        assert det.update(k / RATE, (0.05,) * 4, (math.radians(15),) * 4, 2.0) == (None,) * 4
    with pytest.raises(ValueError, match='need currents and commands'):
        fit_current_model(np.zeros((n, 3)), np.zeros((n, 4)), np.zeros(n))


def test_current_levels_are_fitted_not_copied():
    """Unloaded level and healthy peak come from the data; without a stall current the jam level is fitted."""
    rng = np.random.default_rng(5)
    n = 4000
    cmd = np.repeat(np.radians(rng.uniform(-15, 15, (n // 20, 4))), 20, axis=0)   # held 2 s each
    cmd[rng.random(n // 20).repeat(20) < 0.2] = 0.0
    speed = np.full(n, 2.0)
    cur = 0.08 + 0.02 * 4.0 * np.abs(cmd) + rng.normal(0, 0.01, (n, 4))
    model = fit_current_model(cur, cmd, speed, rate_hz=RATE)
    assert all(0.005 < u < 0.02 for u in model.noise_a)      # the sensor's 0.01 A
    assert all(0.08 < p < 0.2 for p in model.peak_current_a)
    assert CurrentLoadModel.from_dict(json.loads(json.dumps(model.to_dict()))) == model
    det = CurrentFaultDetector(RATE, load_model=model)          # the vehicle file gives no stall current
    assert det._jam_level == [pytest.approx(2.0 * p) for p in model.peak_current_a]
    assert CurrentFaultDetector(RATE, load_model=None)._jam_level == [math.inf] * 4


def test_a_deflected_partner_is_no_reference_for_a_blade():
    """Starboard deflected +26 deg carries far more than its command gives it: port, compared
    with it, would read unloaded (4 / 30 of its load) though its blade is there."""
    rng = np.random.default_rng(8)
    n = 300
    cmd = np.zeros((n, 4))
    cmd[:, 2:] = np.radians(4.0)                             # the pair commanded alike
    cur = IDLE + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    cur[:, 3] = IDLE + GAIN * 4.0 * np.radians(30.0) + rng.normal(0.0, 0.01, n)   # blade at 4 + 26 deg
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = _run(det, cur, cmd)
    assert all(s[2] is None for s in states)
    lost_cmd = cmd.copy()
    lost_cmd[:, 2:] += np.radians(3.0) * np.sin(np.arange(n) / 20.0)[:, None]      # the pair moves
    lost = IDLE + GAIN * 4.0 * np.abs(lost_cmd) + rng.normal(0.0, 0.01, (n, 4))    # a sound partner ...
    lost[:, 2] = IDLE + rng.normal(0.0, 0.01, n)                                    # ... and port's blade lost
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2),
                                       blade_long_s=60.0), lost, lost_cmd)
    assert any(s[2] is not None and s[2].type is FaultType.BLADE_OFF for s in states)


def test_a_blade_unloaded_at_one_command_for_long_stays_unresolved():
    """Lost, or stuck where it has no lift: the current cannot tell at one command."""
    n = 150
    cmd = _step_command(n, 10.0)
    cur = np.full((n, 4), IDLE)
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, blade_long_s=8.0), cur, cmd)
    first = next(k for k, s in enumerate(states) if s[3] is not None)
    ev = states[first][3]
    # unloaded from the first judged tick (1.5 s) on; 8 s later, unresolved
    assert (first, ev.type, ev.onset_s, ev.resolved) == (95, FaultType.BLADE_OFF, 1.5, False)
    moved = cmd.copy()
    moved[120:, 3] = np.radians(20.0)                         # moved on, still unloaded: lost
    later = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, blade_long_s=8.0), cur, moved)
    assert later[119][3].resolved is False and later[-1][3].resolved is True


def test_a_pair_commanded_apart_is_judged_by_the_load_model():
    """A roll loop commands the pair apart (starboard 8 +- 3 deg, port a third of it): the pair test
    does not apply, and the load model judges each clearly loaded blade."""
    rng = np.random.default_rng(9)
    n = 400
    cmd = np.zeros((n, 4))
    cmd[:, 3] = np.radians(8.0 + 3.0 * np.sin(np.arange(n) / 15.0))
    cmd[:, 2] = cmd[:, 3] / 3.0
    sound = IDLE + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    assert all(s == (None,) * 4 for s in _run(det, sound, cmd))
    lost = sound.copy()
    lost[:, 3] = IDLE + rng.normal(0.0, 0.01, n)              # starboard's blade gone
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2)), lost, cmd)
    found = [s[3] for s in states if s[3] is not None]
    assert found and found[-1].type is FaultType.BLADE_OFF and found[-1].resolved
    assert all(s[2] is None for s in states)                  # port, sound, is never blade off
    pair_only = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2),
                                     model_min_angle_deg=None)
    assert all(s[3] is None for s in _run(pair_only, lost, cmd))
    # while the inflow estimate swings (a hard manoeuvre; it lags the water) the model does not judge
    # a blade its swing could unload (its range, 8 deg, widened by as much on either side)
    swing = np.radians(4.0) * np.sin(np.arange(n) / 10.0)
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = [det.update(k / RATE, lost[k], cmd[k], 2.0, [swing[k]] * 4) for k in range(n)]
    assert all(s[3] is None for s in states)
    assert not det._flow_steady(3)
    steady = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    # a steady inflow of -1 deg: the load angle spans 4-10 deg, more than half its largest value
    states = [steady.update(k / RATE, lost[k], cmd[k], 2.0, [np.radians(-1.0)] * 4) for k in range(n)]
    assert states[-1][3] is not None and states[-1][3].resolved
    gap = [np.radians(1.0)] * 4
    steady.update(n / RATE, lost[0], cmd[0], 2.0, [math.nan] * 4)     # an inflow the tick could not compute
    assert not steady._flow_steady(3)
    steady.update((n + 1) / RATE, lost[0], cmd[0], 2.0, gap)
    assert not steady._flow_steady(3)                                  # not until it has held 5 s again


def test_while_the_inflow_swings_the_load_model_judges_a_blade_commanded_beyond_it():
    """A zigzag: starboard's command swings to the 30 deg limit and rests there, port a third of it
    (commanded apart: no pair test), the inflow estimate swings +-4 deg. Only where the command
    stands beyond the inflow's range widened by that range (12 deg) is the blade judged: sound, it
    is never lost; lost, it is found, and over the span of its command."""
    rng = np.random.default_rng(12)
    n = 600
    k = np.arange(n)
    cmd = np.zeros((n, 4))
    cmd[:, 3] = np.radians(np.clip(40.0 * np.sin(k / 25.0), -30.0, 30.0))
    cmd[:, 2] = cmd[:, 3] / 3.0
    swing = np.radians(4.0) * np.sin(k / 8.0)
    flow = np.repeat(swing[:, None], 4, axis=1)
    sound = IDLE + GAIN * 4.0 * np.abs(cmd + 0.25 * flow) + rng.normal(0.0, 0.01, (n, 4))
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    assert not any(det._flow_steady(3) or s != (None,) * 4
                   for s in [det.update(t / RATE, sound[t], cmd[t], 2.0, flow[t]) for t in k])
    lost = sound.copy()
    lost[:, 3] = IDLE + rng.normal(0.0, 0.01, n)              # starboard's blade gone
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = [det.update(t / RATE, lost[t], cmd[t], 2.0, flow[t]) for t in k]
    found = [s[3] for s in states if s[3] is not None]
    assert found and found[-1].type is FaultType.BLADE_OFF and found[-1].resolved
    assert all(s[2] is None for s in states)
    judged = [round(w[2] * RATE) for w in det._window[3]]
    assert judged and all(abs(np.degrees(cmd[t, 3])) >= 12.0 + 3.0 for t in judged)   # beyond the widened swing
    # the same zigzag with the old rule (the model judges only a steady inflow): never found
    held = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    held._inflow_readings = lambda i, inflow: (0.0, inflow) if held._flow_steady(i) else ()
    assert all(s[3] is None for s in [held.update(t / RATE, lost[t], cmd[t], 2.0, flow[t]) for t in k])


def test_an_unresolved_finding_of_the_load_model_alone_needs_a_load_clear_of_its_fit_error():
    """Commanded apart, so the model alone judges: a starboard blade reading unloaded at one 3 deg
    trim command is an (unresolved) finding for a tight fit, none for one whose residual spread is
    as large as that load (a trim fin's fitted idle holds part of its trim load); at 8 deg both
    find it."""
    rng = np.random.default_rng(11)
    n = 300
    loose = CurrentLoadModel(FINS, (IDLE,) * 4, (GAIN,) * 4, (0.05,) * 4, (1000,) * 4, (0.02,) * 4, (1.0,) * 4)
    for deg, tight_finds, loose_finds in ((3.0, True, False), (8.0, True, True)):
        cmd = np.zeros((n, 4))
        cmd[:, 3] = np.radians(deg)
        cmd[:, 2] = np.radians(deg / 3.0)
        cur = IDLE + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
        cur[:, 3] = IDLE + rng.normal(0.0, 0.01, n)            # unloaded
        for model, finds in ((MODEL, tight_finds), (loose, loose_finds)):
            det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=model, partners=(1, 0, 3, 2))
            states = _run(det, cur, cmd)
            assert any(s[3] is not None for s in states) is finds, (deg, model.residual_std_a)
            assert all(s[2] is None for s in states)


def _zigzag_at_the_limit(n):
    """The pair rests 2 s at +30 deg and sweeps to -10 deg and back at 20 deg/s, never resting
    there: only the ticks at the limit are quiet enough to judge."""
    k = np.arange(n) % 60
    deg = np.where(k < 20, 30.0, np.where(k < 40, 30.0 - 2.0 * (k - 19), -10.0 + 2.0 * (k - 39)))
    return np.radians(np.minimum(deg, 30.0))


def test_a_sweep_between_rests_at_the_limit_shows_the_span():
    rng = np.random.default_rng(10)
    n = 400
    cmd = np.zeros((n, 4))
    cmd[:, 2] = cmd[:, 3] = _zigzag_at_the_limit(n)
    cur = IDLE + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    lost = cur.copy()
    lost[:, 3] = IDLE + rng.normal(0.0, 0.01, n)
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = _run(det, lost, cmd)
    found = [s[3] for s in states if s[3] is not None]
    # unloaded at the limit, and all through the sweeps while the partner carries: lost
    assert found and found[-1].type is FaultType.BLADE_OFF and found[-1].resolved
    # stuck where it makes no lift at the limit (an offset of -30 deg): loaded as soon as it moves
    stuck = cur.copy()
    stuck[:, 3] = IDLE + GAIN * 4.0 * np.abs(cmd[:, 3] - np.radians(30.0)) + rng.normal(0.0, 0.01, n)
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = _run(det, stuck, cmd)
    assert not any(s[3] is not None and s[3].resolved for s in states)


def test_the_load_model_alone_never_overrules_or_outguesses_the_pair():
    n = 300
    # commanded alike and both unloaded: the water cancels their angle, the pair test says so
    cmd = np.zeros((n, 4))
    cmd[:, 2:] = np.radians(5.0)
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    assert all(s == (None,) * 4 for s in _run(det, np.full((n, 4), IDLE), cmd))
    # commanded apart, starboard deflected -8 deg (known): its blade sits at zero lift at an 8 deg
    # command, so unloaded is what a deflection gives too; not judged by the model alone
    apart = np.zeros((n, 4))
    apart[:, 3] = np.radians(8.0)
    apart[:, 2] = np.radians(2.0)
    cur = IDLE + GAIN * 4.0 * np.abs(apart)
    cur[:, 3] = IDLE
    known = [0.0, 0.0, 0.0, np.radians(-8.0)]
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = [det.update(k / RATE, cur[k], apart[k], 2.0, None, known) for k in range(n)]
    assert all(s[3] is None for s in states)
    # without the offset the same blade is unloaded at 8 deg: a finding, unless the monitor says
    # the load model must not judge alone (a fault re-checked after a restart of time)
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    assert any(s[3] is not None for s in _run(det, cur, apart))
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = [det.update(k / RATE, cur[k], apart[k], 2.0, None, None, model_alone=False) for k in range(n)]
    assert all(s[3] is None for s in states)


def test_a_pair_moving_together_is_compared_in_its_transients():
    """A yaw oscillation after a lost rudder blade: the pair is commanded alike, 0-30 deg and back
    every 4 s, so nearly every tick lies within 0.5 s of a command change of more than 1 deg and
    no tick is quiet. Both servos draw the same rate and start currents; the lost blade's adds
    to its idle only, its sound partner's to its load. Compared tick by tick all the same, the
    blade is found lost; a sound pair in the same oscillation never is."""
    rng = np.random.default_rng(12)
    n = 400
    t = np.arange(n) / RATE
    cmd = np.zeros((n, 4))
    cmd[:, 0] = cmd[:, 1] = np.radians(15.0 - 15.0 * np.cos(2 * np.pi * t / 4.0))   # top and bottom
    moving = np.zeros((n, 4))
    moving[1:] = 0.01 * np.abs(np.diff(cmd, axis=0)) / np.radians(1.0)          # rate current (A)
    sound = IDLE + moving + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    mask = transient_mask(cmd, RATE)
    assert mask[20:, 0].mean() >= 0.85                                             # hardly a quiet tick
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    assert all(s == (None,) * 4 for s in _run(det, sound, cmd))
    lost = sound.copy()
    lost[:, 0] = IDLE + moving[:, 0] + rng.normal(0.0, 0.01, n)                 # the top blade gone
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = _run(det, lost, cmd)
    found = next(k for k, s in enumerate(states) if s[0] is not None)
    assert states[found][0].type is FaultType.BLADE_OFF and states[found][0].resolved
    assert found <= 60                                                             # within 6 s
    assert all(s[1] is None for s in states)                                      # bottom, sound


def _stuck_at_zero_lift(n=300, seed=13):
    """A pair commanded alike at 4 deg; the starboard blade stuck where it makes no lift there
    (it reads its idle current), the port blade sound."""
    rng = np.random.default_rng(seed)
    cmd = np.zeros((n, 4))
    cmd[:, 2] = cmd[:, 3] = np.radians(4.0)
    cur = IDLE + GAIN * 4.0 * np.abs(cmd) + rng.normal(0.0, 0.01, (n, 4))
    cur[:, 3] = IDLE + rng.normal(0.0, 0.01, n)
    return cmd, cur


def test_an_inflow_estimate_that_moves_alone_does_not_span_a_blade_stuck_at_zero_lift():
    """The command holds 4 deg while the inflow estimate drifts 5 deg (the estimate, not the
    water: the stuck blade stays unloaded): the load angle spans 5 deg, the command none, and
    the verdict stays open between a stuck offset and a lost blade."""
    cmd, cur = _stuck_at_zero_lift()
    n = len(cmd)
    flow = np.radians(np.linspace(3.0, -2.0, n))
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = [det.update(k / RATE, cur[k], cmd[k], 2.0, [flow[k]] * 4) for k in range(n)]
    found = [s[3] for s in states if s[3] is not None]
    assert found and not any(f.resolved for f in found)


def test_a_command_step_s_first_tick_does_not_span_a_blade_stuck_at_zero_lift():
    """At a step to 30 deg the first tick still reads the currents from before (the servos have
    not moved): compared in the transient it reads unloaded, but its command is not where the
    blade is, and it must not widen the span; after it, the stuck blade carries its load."""
    cmd, cur = _stuck_at_zero_lift()
    n = len(cmd)
    step = 200
    cmd[step:, 2] = cmd[step:, 3] = np.radians(30.0)
    cur[step + 1:, 2] = IDLE + GAIN * 4.0 * np.radians(30.0)
    cur[step + 1:, 3] = IDLE + GAIN * 4.0 * np.radians(26.0)
    states = _run(CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2)), cur, cmd)
    assert states[step - 1][3] is not None and not states[step - 1][3].resolved     # open at 4 deg
    assert not any(s[3] is not None and s[3].resolved for s in states)


def test_a_pair_with_different_inflows_is_not_commanded_alike():
    """Commanded alike, but a roll rate gives the starboard fin 5 deg more inflow than port: the
    two do not meet the same water, so a weak starboard load is not held against port's."""
    rng = np.random.default_rng(14)
    n = 300
    cmd = np.zeros((n, 4))
    cmd[:, 2] = cmd[:, 3] = np.radians(np.linspace(-6.0, -2.0, n))
    flow = np.zeros(4)
    flow[3] = np.radians(5.0)
    angle = cmd + flow
    cur = IDLE + GAIN * 4.0 * np.abs(angle) + rng.normal(0.0, 0.01, (n, 4))
    det = CurrentFaultDetector(RATE, stall_a=2.5, load_model=MODEL, partners=(1, 0, 3, 2))
    states = [det.update(k / RATE, cur[k], cmd[k], 2.0, flow) for k in range(n)]
    assert all(s[3] is None for s in states)
