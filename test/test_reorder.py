"""ReorderBuffer: live samples back into stamp order, bounded wait, clock jumps."""
from __future__ import annotations

import random

import pytest

from rudder_fd.chain.reorder import ReorderBuffer
from rudder_fd.samples import AhrsSample, DvlSample, FinCurrentSample


def ahrs(t):
    return AhrsSample(t, *([0.0] * 9))


def dvl(t):
    return DvlSample(t, 1.0, 0.0, 0.0)


def current(t):
    return FinCurrentSample(t, (0.1, 0.1, 0.1, 0.1))


def test_window_zero_passes_everything_through():
    buf = ReorderBuffer(0.0)
    assert [s.t for s in buf.push(ahrs(2.0)) + buf.push(dvl(1.0))] == [2.0, 1.0]


def test_jittered_topics_come_out_in_stamp_order():
    """Three topics, one delivered up to 0.4 s late: the output is the bag's order."""
    rng = random.Random(4)
    samples = [ahrs(0.02 * k) for k in range(500)] + [dvl(0.2 * k) for k in range(50)] \
        + [current(0.05 * k) for k in range(200)]
    ordered = sorted(samples, key=lambda s: s.t)
    arrives, late = {}, 0.0
    for s in samples:                   # the current topic is late, but stays in its own order (DDS)
        if isinstance(s, FinCurrentSample):
            late = max(late, s.t + rng.uniform(0, 0.4))
            arrives[id(s)] = late
        else:
            arrives[id(s)] = s.t
    arrival = sorted(samples, key=lambda s: arrives[id(s)])
    buf = ReorderBuffer(1.0)
    out = [r for s in arrival for r in buf.push(s)] + buf.flush()
    assert [s.t for s in out] == [s.t for s in ordered]


def test_a_silent_input_holds_samples_back_at_most_the_window():
    buf = ReorderBuffer(0.5)
    assert [s.t for s in buf.push(ahrs(0.0))] == [0.0]          # the only input so far
    assert buf.push(dvl(0.0))[0].t == 0.0
    out = []
    for k in range(1, 51):                                      # the DVL is silent from here on
        released = [s.t for s in buf.push(ahrs(0.02 * k))]
        assert all(t <= 0.02 * k for t in released)
        if 0.02 * k < 0.5 - 1e-9:
            assert released == [], (k, released)                # waiting for the DVL
        out += released
    # once the DVL is 0.5 s behind it no longer counts: everything up to the newest comes out
    assert out == pytest.approx([0.02 * k for k in range(1, 51)])
    assert len(buf) == 0


def test_clock_jump_releases_the_old_series_first():
    buf = ReorderBuffer(1.0)
    released = []
    for k in range(10):
        released += buf.push(ahrs(100.0 + 0.02 * k))
        released += buf.push(current(100.0 + 0.02 * k - 0.3))
    held = len(buf)
    assert held > 0                                 # AHRS waits for the lagging current topic
    out = buf.push(ahrs(0.0))                        # the bag looped
    assert [s.t for s in out[:held]] == sorted(s.t for s in out[:held]) and all(s.t > 99.0 for s in out[:held])
    assert [s.t for s in out[held:]] == [0.0]        # then the new series (its only input so far)
    assert [s.t for s in buf.push(current(0.0))] == [0.0]


def test_bad_windows_are_refused():
    with pytest.raises(ValueError, match='window_s'):
        ReorderBuffer(-1.0)
    with pytest.raises(ValueError, match='jump_back_s'):
        ReorderBuffer(1.0, jump_back_s=0.0)
