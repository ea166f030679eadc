"""Synchronizer: tick times, hold, staleness, freshness, rejection and resets."""
from __future__ import annotations

import math

import pytest

from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    TruthSample,
)
from rudder_fd.chain.synchronizer import DEFAULT_TIMEOUTS_S, INPUTS, Frame, Synchronizer


def ahrs(t: float, roll: float = 0.0) -> AhrsSample:
    return AhrsSample(t, roll, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -9.81)


def dvl(t: float, u: float = 1.5) -> DvlSample:
    return DvlSample(t, u, 0.0, 0.0)


def prop(t: float) -> PropellerSample:
    return PropellerSample(t, 20.0)


def command(t: float, angle: float = 0.0) -> FinCommandSample:
    return FinCommandSample(t, (angle, 0.0, 0.0, 0.0))


def current(t: float) -> FinCurrentSample:
    return FinCurrentSample(t, (0.3, 0.3, 0.3, 0.3))


def all_inputs(t: float) -> list:
    return [ahrs(t), dvl(t), prop(t), command(t), current(t)]


def feed(sync: Synchronizer, samples) -> list[Frame]:
    frames: list[Frame] = []
    for sample in samples:
        frames.extend(sync.push(sample))
    return frames


def test_tick_times_are_exact_multiples_and_start_at_first_sample():
    sync = Synchronizer(rate_hz=10.0)
    frames = feed(sync, [ahrs(0.03 + 0.01 * k) for k in range(100)])
    # First tick: first multiple of 0.1 >= 0.03; last sample 1.02 completes ticks < 1.02.
    assert [f.t for f in frames] == [k / 10.0 for k in range(1, 11)]
    assert sync.counters.ticks == 10


def test_first_tick_on_a_sample_that_lies_exactly_on_a_tick():
    sync = Synchronizer(rate_hz=10.0)
    assert sync.push(ahrs(0.3, roll=0.1)) == []           # tick 0.3 is not complete yet
    frames = sync.push(ahrs(0.35, roll=0.2))
    assert [f.t for f in frames] == [0.3]
    assert frames[0].ahrs.roll == 0.1                    # the sample stamped 0.3 belongs to 0.3


def test_hold_keeps_latest_value_at_or_before_each_tick():
    sync = Synchronizer(rate_hz=10.0)
    frames = feed(sync, [ahrs(0.0, 1.0), ahrs(0.05, 2.0), ahrs(0.1, 3.0), ahrs(0.15, 4.0),
                         ahrs(0.25, 5.0), ahrs(0.31, 6.0)])
    assert [f.t for f in frames] == [0.0, 0.1, 0.2, 0.3]
    assert [f.ahrs.roll for f in frames] == [1.0, 3.0, 4.0, 5.0]
    assert all(f.dvl is None for f in frames)


def test_other_inputs_complete_ticks_too():
    sync = Synchronizer(rate_hz=10.0)
    sync.push(command(0.0, 0.1))
    frames = sync.push(ahrs(0.25))
    assert [f.t for f in frames] == [0.0, 0.1, 0.2]
    assert all(f.command.angles[0] == 0.1 for f in frames)
    assert all(f.ahrs is None for f in frames)


def test_never_received_inputs_are_stale_in_inputs_order():
    sync = Synchronizer()
    frames = feed(sync, [dvl(0.0), ahrs(0.0), ahrs(0.15)])
    assert frames[0].stale == ('propeller', 'command', 'current')


def test_staleness_by_timeout_per_input():
    sync = Synchronizer(rate_hz=10.0, timeouts_s={'ahrs': 0.25})
    samples = all_inputs(0.0) + [dvl(0.1 * k) for k in range(1, 12)]
    frames = {round(f.t, 6): f for f in feed(sync, samples)}
    # ahrs: 0.0 is older than t - 0.25 from t = 0.3 on; exactly at the timeout is not stale.
    assert 'ahrs' not in frames[0.2].stale
    assert 'ahrs' in frames[0.3].stale
    # propeller, command, current: default 1.0 s; stale from t > 1.0.
    assert frames[1.0].stale == ('ahrs',)
    assert DEFAULT_TIMEOUTS_S['propeller'] == 1.0
    assert 'dvl' not in frames[1.0].stale


def test_dvl_stale_after_its_long_timeout():
    sync = Synchronizer(rate_hz=10.0)
    frames = feed(sync, [dvl(0.0)] + [ahrs(0.1 * k) for k in range(0, 60)])
    by_t = {round(f.t, 6): f for f in frames}
    assert 'dvl' not in by_t[5.0].stale
    assert 'dvl' in by_t[5.1].stale


def test_fresh_marks_inputs_refreshed_since_previous_tick():
    sync = Synchronizer(rate_hz=10.0)
    samples = []
    for k in range(0, 21):                       # AHRS at 20 Hz, DVL at 5 Hz
        t = k / 20.0
        samples.append(ahrs(t))
        if k % 4 == 0:
            samples.append(dvl(t))
    frames = feed(sync, samples)
    assert [f.t for f in frames] == [k / 10.0 for k in range(10)]
    assert all('ahrs' in f.fresh for f in frames)
    assert [('dvl' in f.fresh) for f in frames] == [k % 2 == 0 for k in range(10)]
    assert all(name in INPUTS for f in frames for name in f.fresh)


def test_fresh_only_on_first_tick_of_a_multi_tick_push():
    sync = Synchronizer(rate_hz=10.0)
    sync.push(ahrs(0.0))
    frames = sync.push(ahrs(0.45))
    assert [f.fresh for f in frames] == [('ahrs',), (), (), (), ()]


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_nonfinite_samples_are_rejected_counted_and_never_shown(bad):
    sync = Synchronizer(rate_hz=10.0)
    pushed = [ahrs(0.0, 1.0), ahrs(0.05, bad), AhrsSample(0.07, 0, 0, 0, 0, 0, 0, 0, 0, bad),
              command(0.08, bad), FinCurrentSample(0.09, (0.0, bad, 0.0, 0.0)),
              DvlSample(bad, 1.0, 0.0, 0.0), ahrs(0.15, 2.0)]
    frames = feed(sync, pushed)
    assert [f.t for f in frames] == [0.0, 0.1]
    assert frames[1].ahrs.roll == 1.0
    assert all(f.command is None and f.current is None and f.dvl is None for f in frames)
    counters = sync.counters
    assert counters.rejected_nonfinite == {'ahrs': 2, 'dvl': 1, 'propeller': 0,
                                           'command': 1, 'current': 1}
    assert counters.received['ahrs'] == 4


def test_out_of_order_sample_of_one_input_is_dropped_and_counted():
    sync = Synchronizer(rate_hz=10.0)
    frames = feed(sync, [ahrs(0.0, 1.0), ahrs(0.08, 2.0), ahrs(0.06, 9.0), ahrs(0.12, 3.0)])
    assert frames[-1].t == 0.1 and frames[-1].ahrs.roll == 2.0
    assert sync.counters.out_of_order['ahrs'] == 1


def test_small_disorder_between_inputs_is_accepted():
    sync = Synchronizer(rate_hz=10.0)
    frames = feed(sync, [ahrs(0.0), ahrs(0.12), dvl(0.05, 2.0), ahrs(0.22)])
    assert [f.t for f in frames] == [0.0, 0.1, 0.2]
    assert frames[1].dvl is None                 # the tick 0.1 was out before the DVL arrived
    assert frames[2].dvl.u == 2.0 and 'dvl' in frames[2].fresh
    assert sync.counters.out_of_order == dict.fromkeys(INPUTS, 0)


def test_time_jump_backwards_resets_and_restarts_from_new_time():
    sync = Synchronizer(rate_hz=10.0)
    first = feed(sync, [ahrs(100.0 + 0.05 * k) for k in range(41)] + [dvl(101.0)])
    assert first[0].first_after_reset
    assert not any(f.first_after_reset for f in first[1:])
    again = feed(sync, [ahrs(3.02 + 0.05 * k) for k in range(10)])
    assert sync.counters.resets == 1
    assert again[0].t == pytest.approx(3.1) and again[0].first_after_reset
    assert not any(f.first_after_reset for f in again[1:])
    assert all(f.dvl is None for f in again)     # held values were forgotten
    assert sync.counters.out_of_order['ahrs'] == 0


def test_small_step_back_within_jump_back_is_out_of_order_not_reset():
    sync = Synchronizer(rate_hz=10.0, jump_back_s=1.0)
    feed(sync, [ahrs(10.0), ahrs(10.5), ahrs(9.7)])
    assert sync.counters.resets == 0
    assert sync.counters.out_of_order['ahrs'] == 1


def test_truth_and_unknown_samples_are_ignored():
    sync = Synchronizer()
    truth = TruthSample(0.5, *([0.0] * 12), fin_angles=(0.0, 0.0, 0.0, 0.0))
    sync.push(ahrs(0.0))
    assert sync.push(truth) == []
    assert sync.push('not a sample') == []
    assert sync.counters.received == {'ahrs': 1, 'dvl': 0, 'propeller': 0, 'command': 0,
                                      'current': 0}
    assert sync.counters.ticks == 0


def test_gap_within_cap_emits_every_tick():
    sync = Synchronizer(rate_hz=10.0, max_gap_s=600.0)
    frames = feed(sync, [ahrs(0.0), ahrs(300.0)])
    assert len(frames) == 3000
    assert frames[-1].t == pytest.approx(299.9)
    assert 'ahrs' in frames[-1].stale
    assert sync.counters.resets == 0


def test_gap_beyond_cap_is_a_reset_without_frames():
    sync = Synchronizer(rate_hz=10.0, max_gap_s=600.0)
    feed(sync, [ahrs(0.0), ahrs(0.05)])
    frames = sync.push(ahrs(3600.0))
    assert frames == []
    assert sync.counters.resets == 1
    nxt = sync.push(ahrs(3600.05))
    assert [f.t for f in nxt] == [3600.0]
    assert nxt[0].first_after_reset and nxt[0].ahrs.t == 3600.0


def test_explicit_reset_restarts_series_but_keeps_counters():
    sync = Synchronizer(rate_hz=10.0)
    feed(sync, [ahrs(0.0), ahrs(0.15)])
    sync.reset()
    frames = feed(sync, [ahrs(0.17), ahrs(0.25)])
    assert [f.t for f in frames] == [0.2]
    assert frames[0].first_after_reset
    assert sync.counters.resets == 0 and sync.counters.ticks == 3


def test_all_inputs_held_and_not_stale():
    sync = Synchronizer(rate_hz=10.0)
    frames = feed(sync, all_inputs(0.0) + all_inputs(0.1) + [ahrs(0.2)])
    assert [f.t for f in frames] == [0.0, 0.1]
    assert frames[1].stale == ()
    assert frames[1].fresh == INPUTS
    assert frames[1].current.currents == (0.3, 0.3, 0.3, 0.3)


@pytest.mark.parametrize('kwargs, match', [
    ({'rate_hz': 0.0}, 'rate_hz'),
    ({'rate_hz': -5.0}, 'rate_hz'),
    ({'rate_hz': math.nan}, 'rate_hz'),
    ({'timeouts_s': {'ahrs': 0.0}}, "timeouts_s\\['ahrs'\\]"),
    ({'timeouts_s': {'sonar': 1.0}}, "unknown input 'sonar'"),
    ({'jump_back_s': 0.0}, 'jump_back_s'),
    ({'max_gap_s': -1.0}, 'max_gap_s'),
])
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Synchronizer(**kwargs)


def test_partial_timeouts_keep_defaults():
    sync = Synchronizer(timeouts_s={'dvl': 2.0})
    assert sync.timeouts_s['dvl'] == 2.0
    assert sync.timeouts_s['ahrs'] == DEFAULT_TIMEOUTS_S['ahrs']


def test_an_input_lagging_the_others_is_not_a_clock_jump():
    """A reliable topic catching up 1.5 s behind the rest: held late, stale, no reset."""
    sync = Synchronizer(rate_hz=10.0, timeouts_s={'command': 1.0})
    feed(sync, [ahrs(0.02 * k) for k in range(150)])            # ahrs up to 2.98 s
    frames = feed(sync, [command(1.5), ahrs(3.0), ahrs(3.02)])
    assert sync.counters.resets == 0
    assert sync.counters.out_of_order['command'] == 0
    assert frames[-1].command.t == 1.5 and 'command' in frames[-1].stale


def test_after_a_jump_stragglers_of_the_old_series_are_dropped():
    """A looped bag: AHRS jumps back first; a DVL sample of the old loop still arrives."""
    sync = Synchronizer(rate_hz=10.0)
    feed(sync, [ahrs(100.0 + 0.05 * k) for k in range(41)] + [dvl(101.0), dvl(101.9)])
    feed(sync, [ahrs(0.0), ahrs(0.05)])
    assert sync.counters.resets == 1
    assert sync.push(dvl(102.1)) == []                          # old loop, in flight
    assert sync.counters.out_of_order['dvl'] == 1
    frames = feed(sync, [dvl(0.06), ahrs(0.1), ahrs(0.15)])     # the DVL joins the new loop
    assert sync.counters.resets == 1
    assert frames[-1].t == pytest.approx(0.1) and frames[-1].dvl.t == 0.06
