"""Fault types, levels and actions (paper Table 1) and the diagnosis latch."""
from __future__ import annotations

import json

import pytest

from rudder_fd.chain.diagnosis import (ACTION, LEVEL_OF, DiagnosisLatch, FaultEvent, FaultLevel,
                                 FaultType)
from rudder_fd.fins import Direction


def test_table1_levels_and_actions():
    assert LEVEL_OF == {FaultType.DEFLECTION: FaultLevel.SMALL, FaultType.LOSS_OF_EFFECTIVENESS: FaultLevel.SMALL,
                        FaultType.BLADE_OFF: FaultLevel.MIDDLE,
                        FaultType.JAM: FaultLevel.LARGE}
    assert ACTION[FaultLevel.NORMAL] == 'continue to work'
    assert ACTION[FaultLevel.SMALL] == 'continue to work and wait for the emergent cooperation'
    assert ACTION[FaultLevel.MIDDLE] == 'continue to work and let the AUV surface using the thrusters'
    assert ACTION[FaultLevel.LARGE] == ('turn off the power supply and let the AUV surface using '
                                        'its own buoyancy')
    assert FaultType('blade_off') is FaultType.BLADE_OFF and FaultLevel('Large') is FaultLevel.LARGE


def test_event_report_format_round_trips():
    ev = FaultEvent.make(FaultType.DEFLECTION, 'starboard', 42.5, Direction.DOWN, -14.2)
    d = ev.to_dict()
    assert d == {'type': 'deflection', 'candidates': ['deflection'], 'fin': 'starboard', 'direction': 'down',
                 'level': 'Small', 'action': 'continue to work and wait for the emergent cooperation',
                 't_detect_s': 42.5, 'offset_deg_est': -14.2}
    assert FaultEvent.from_dict(json.loads(json.dumps(d))) == ev
    jam = FaultEvent.make('jam', 'top', 3.0)
    assert jam.to_dict()['direction'] is None and jam.level is FaultLevel.LARGE
    assert not hasattr(jam, '__dict__')  # slots


def test_unresolved_event_takes_the_most_severe_candidate_and_round_trips():
    ev = FaultEvent.unresolved((FaultType.DEFLECTION, FaultType.BLADE_OFF), 'port', 10.0, offset_deg_est=-2.0)
    assert ev.type is None and not ev.resolved and ev.level is FaultLevel.MIDDLE
    assert ev.action == ACTION[FaultLevel.MIDDLE] and ev.type_name == 'deflection or blade_off'
    d = ev.to_dict()
    assert d['type'] == 'unresolved' and d['candidates'] == ['deflection', 'blade_off']
    assert FaultEvent.from_dict(json.loads(json.dumps(d))) == ev
    with pytest.raises(ValueError, match='two or more'):
        FaultEvent.unresolved((FaultType.JAM,), 'top', 1.0)


def test_latch_lets_a_resolved_report_settle_an_unresolved_fault():
    latch = DiagnosisLatch(clear_s=30.0)
    open_ = FaultEvent.unresolved((FaultType.DEFLECTION, FaultType.BLADE_OFF), 'port', 10.0)
    latch.update(10.0, open_)
    # the same unresolved report refreshes; a deflection elsewhere does not replace it
    assert latch.update(10.1, open_) == open_
    assert latch.update(10.2, FaultEvent.make('deflection', 'top', 10.2, Direction.PORT)) == open_
    # a deflection on that fin settles it, though it is less severe
    settled = latch.update(12.0, FaultEvent.make('deflection', 'port', 12.0, Direction.DOWN, -2.0))
    assert settled.type is FaultType.DEFLECTION and settled.level is FaultLevel.SMALL
    assert [e.type for e in latch.events] == [None, FaultType.DEFLECTION]


def test_event_validates():
    with pytest.raises(ValueError, match='deflects up or down'):
        FaultEvent.make(FaultType.DEFLECTION, 'port', 1.0, Direction.STARBOARD)
    with pytest.raises(ValueError, match='unknown fin'):
        FaultEvent.make(FaultType.JAM, 'rudder', 1.0)
    with pytest.raises(ValueError, match='level Large, not Small'):
        FaultEvent(FaultType.JAM, 'top', None, FaultLevel.SMALL, ACTION[FaultLevel.SMALL], 1.0, None)
    with pytest.raises(ValueError, match='the action of level'):
        FaultEvent(FaultType.JAM, 'top', None, FaultLevel.LARGE, 'keep going', 1.0, None)


DEFL = FaultEvent.make(FaultType.DEFLECTION, 'starboard', 10.0, Direction.DOWN, -12.0)
DEFL_OTHER = FaultEvent.make(FaultType.DEFLECTION, 'top', 11.0, Direction.PORT, -9.0)
BLADE = FaultEvent.make(FaultType.BLADE_OFF, 'top', 20.0)
JAM = FaultEvent.make(FaultType.JAM, 'port', 30.0)


def test_latch_holds_first_report_and_upgrades_on_severity():
    latch = DiagnosisLatch(clear_s=30.0)
    assert latch.update(0.0, None) is None
    assert latch.update(10.0, DEFL) is DEFL
    assert latch.update(11.0, DEFL_OTHER) is DEFL            # equal level: first report wins
    refined = FaultEvent.make(FaultType.DEFLECTION, 'starboard', 12.0, Direction.DOWN, -15.0)
    now = latch.update(12.0, refined)
    assert now.t_detect_s == 10.0 and now.offset_deg_est == -15.0
    assert latch.update(20.0, BLADE) is BLADE                 # Middle replaces Small
    assert latch.update(25.0, DEFL) is BLADE                  # Small does not replace Middle
    assert latch.update(30.0, JAM) is JAM                     # Large replaces Middle
    assert latch.update(31.0, BLADE) is JAM
    assert [e.type for e in latch.events] == [FaultType.DEFLECTION, FaultType.BLADE_OFF, FaultType.JAM]
    assert latch.events[0].offset_deg_est == -15.0


def test_latch_clears_after_clear_s_without_evidence():
    latch = DiagnosisLatch(clear_s=30.0)
    latch.update(10.0, DEFL)
    latch.update(15.0, DEFL_OTHER)                            # any evidence keeps it alive
    t = 15.0
    while t < 44.9:
        t += 0.1
        assert latch.update(t, None) is DEFL
    assert latch.update(45.0, None) is None
    again = FaultEvent.make(FaultType.DEFLECTION, 'starboard', 50.0, Direction.DOWN, -12.0)
    assert latch.update(50.0, again) is again
    assert latch.events == [DEFL, again]                      # a new event after a clear


def test_latch_validates_time_and_resets():
    latch = DiagnosisLatch()
    latch.update(5.0, JAM)
    with pytest.raises(ValueError, match='backwards'):
        latch.update(4.0, None)
    latch.reset()
    assert latch.latched is None and latch.events == []
    with pytest.raises(ValueError, match='clear_s'):
        DiagnosisLatch(clear_s=0.0)


def test_latch_keeps_a_fault_across_a_restart_of_time_until_fresh_evidence_decides():
    latch = DiagnosisLatch(clear_s=30.0)
    latch.update(10.0, DEFL)
    latch.restart()                                           # the clock jumped back
    assert latch.latched is DEFL and latch.rechecking
    assert latch.update(1.0, None) is DEFL                    # the new time base starts low
    for k in range(1, 1000):                                  # windows filling, stale: never cleared
        assert latch.update(1.0 + 0.1 * k, None, judged=False) is DEFL
    assert latch.rechecking
    assert latch.update(101.0, DEFL) is DEFL and not latch.rechecking     # confirmed
    latch.restart()
    t = 0.0
    while t < 29.85:                                          # judged, healthy: cleared after clear_s
        t += 0.1
        assert latch.update(t, None) is DEFL and latch.rechecking
    assert latch.update(30.1, None) is None and not latch.rechecking
    assert latch.events == [DEFL]


def test_latch_does_not_clear_while_the_chain_cannot_judge():
    latch = DiagnosisLatch(clear_s=30.0)
    latch.update(10.0, DEFL)
    assert latch.update(100.0, None, judged=False) is DEFL    # 90 s of stale inputs
    assert latch.update(110.0, None) is DEFL                  # 10 s judged
    assert latch.update(130.0, None) is None                  # 30 s judged
