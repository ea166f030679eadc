"""The type resolver: lost blade or stuck offset, and the blade-load evidence that settles it."""
import math

import numpy as np
import pytest

from rudder_fd.chain.resolution import BladeLoadEvidence, ResolutionConfig, TypeResolver, UnloadedLevelEvidence
from rudder_fd.faults import FaultType

RATE = 10.0


def resolver(**kw):
    return TypeResolver(RATE, has_current=True, offset_follows_motion=True, **kw)


def test_a_lost_blade_explains_its_zero_lift_offset_within_the_lift_ratio():
    r = resolver()
    assert r.fits_lost_blade(-5.0, 4.0, 1.0)          # exactly -(command + inflow)
    assert r.fits_lost_blade(-7.2, 4.9, -0.8)         # 1.76x: the nominal lift slope and inflow are off
    assert not r.fits_lost_blade(5.0, 4.0, 1.0)       # the wrong sign: lift added, not lost
    assert not r.fits_lost_blade(-15.0, 3.0, 0.5)     # far more than a lost blade can take away
    assert not r.fits_lost_blade(-1.0, 12.0, 0.0)     # far less than a lost blade takes away
    strict = resolver(config=ResolutionConfig(lost_blade_ratio=1.0))
    assert not strict.fits_lost_blade(-7.2, 4.9, -0.8)


def test_a_lost_blade_read_three_times_its_zero_lift_offset_stays_open():
    """A lost starboard blade of the development set (sailfish210, a zigzag): decided at a
    2.6 deg command and -0.4 deg inflow with an apparent offset of -5.8 deg, 2.7 times its
    zero-lift offset. At a ratio of 1.5 it was named a Small deflection at once (the wrong
    action); at 3 it stays open between the two, and a stuck offset of the other sign is still
    a deflection at once."""
    r = resolver()
    cands = r.decide(1.0, 'starboard', -1, -5.8, 2.55, -0.42, blade_loaded=False)
    assert set(cands) == {FaultType.BLADE_OFF, FaultType.DEFLECTION}
    old = resolver(config=ResolutionConfig(lost_blade_ratio=1.5))
    assert old.decide(1.0, 'starboard', -1, -5.8, 2.55, -0.42, blade_loaded=False) == (FaultType.DEFLECTION,)
    assert resolver().decide(1.0, 'starboard', 1, 5.8, 2.55, -0.42, blade_loaded=False) == (FaultType.DEFLECTION,)


def test_config_checks_the_compensation_ratio():
    with pytest.raises(ValueError, match='compensation_ratio'):
        ResolutionConfig(compensation_ratio=0.9)


def test_a_large_offset_is_a_deflection_at_once_and_a_small_one_stays_open():
    r = resolver()
    assert r.decide(1.0, 'port', -1, -15.0, 3.0, 0.5, blade_loaded=False) == (FaultType.DEFLECTION,)
    r = resolver()
    # a lost port blade at a 4 deg command, its offset estimated 1.7x too large
    cands = r.decide(1.0, 'port', -1, -6.8, 4.0, 0.1, blade_loaded=False)
    assert set(cands) == {FaultType.BLADE_OFF, FaultType.DEFLECTION}
    # the current then shows the blade carrying load: it is there
    assert r.decide(1.1, 'port', -1, -6.8, 4.0, 0.1, blade_loaded=True) == (FaultType.DEFLECTION,)


def test_a_lost_blade_hypothesis_is_dropped_only_when_the_estimate_keeps_contradicting_it():
    r = resolver()
    hold = (0.0, 0.0, 4.0, 0.0)                # the port fin held at 4 deg
    r.observe(hold)
    assert len(r.decide(0.0, 'port', -1, -6.8, 4.0, 0.0, blade_loaded=False)) == 2
    # the estimate stays where a lost blade at 1.7x puts it: both stay open
    for k in range(1, 30):
        r.observe(hold)
        assert len(r.decide(k / RATE, 'port', -1, -6.9, 4.0, 0.0, blade_loaded=False)) == 2
    # the offset grows far beyond what the fin's angle can take away, for over confirm_s
    for k in range(30, 45):
        r.observe(hold)
        cands = r.decide(k / RATE, 'port', -1, -14.0, 4.0, 0.0, blade_loaded=False)
    assert cands == (FaultType.DEFLECTION,)


def test_a_moving_command_is_not_held_against_a_lagging_estimate():
    """While the command jumps, the estimate (a mean roll balance) lags: no contradiction is
    counted and no travel judged until the command has held its new place for settle_s."""
    r = resolver()
    offset, seen = -5.0, []
    for k in range(200):
        cmd = 3.5 if k < 50 else 33.0          # the autopilot drives the fin to 33 deg at 5 s
        target = -(cmd + 1.5)                   # a lost blade: the zero-lift offset
        offset += (target - offset) / (1.5 * RATE)        # the estimate follows with a 1.5 s lag
        r.observe((0.0, 0.0, 0.0, cmd), (0.0, 0.0, 0.0, 1.5))
        seen.append(r.decide(k / RATE, 'starboard', -1, offset, cmd, r.steady_flow('starboard'), False))
    assert (FaultType.DEFLECTION,) not in seen
    assert seen[-1] == (FaultType.BLADE_OFF,)


def _turn(r, offset_of, n=120):
    """A turn 1 s after the decision: the starboard command steps from 3 to 11 deg and the
    inflow, its slow part, from 1.5 to -1.5 deg, so the fin's angle of attack moves 5 deg, not
    8. ``offset_of(angle of attack)`` gives where the estimate settles; it follows with a 1.5 s
    lag (a mean roll balance)."""
    offset, seen = offset_of(4.5), []
    for k in range(n):
        cmd, flow = (3.0, 1.5) if k < 10 else (11.0, -1.5)
        offset += (offset_of(cmd + flow) - offset) / (1.5 * RATE)
        r.observe((0.0, 0.0, 0.0, cmd), (0.0, 0.0, 0.0, flow))
        seen.append(r.decide(k / RATE, 'starboard', -1, offset, cmd, r.steady_flow('starboard'), False))
    return seen


def test_in_a_turn_a_lost_blade_is_judged_by_its_angle_of_attack_not_its_command():
    """The lagging estimate of a lost blade is still near its old offset when the command has
    held its 8 deg travel for settle_s: against the command it "stayed" (a deflection, the wrong
    action), against the 5 deg the angle of attack moved it followed."""
    seen = _turn(resolver(), lambda a: -a)
    assert (FaultType.DEFLECTION,) not in seen
    assert seen[-1] == (FaultType.BLADE_OFF,)
    assert seen.index((FaultType.BLADE_OFF,)) <= 40


def test_in_a_turn_a_stuck_offset_stays_a_deflection():
    seen = _turn(resolver(), lambda a: -4.5)
    assert (FaultType.BLADE_OFF,) not in seen
    assert seen[-1] == (FaultType.DEFLECTION,)


def _waves(r, offset_of, n=400, seed=3, flow_swing=1.5, flow_phase=1.2):
    """Drive ``r`` with a starboard command swinging 3 deg around 3.6 deg in waves (8 s period)
    and the front end's slow inflow (1.5 deg, what is left of a 6 deg wave swing);
    ``offset_of(angle of attack)`` gives the estimate (the mean command plus the inflow)."""
    rng = np.random.default_rng(seed)
    history, seen = [], []
    for k in range(n):
        t = k / RATE
        cmd = 3.6 + 3.0 * np.sin(2 * np.pi * t / 8.0)
        flow = 1.5 + flow_swing * np.sin(2 * np.pi * t / 8.0 + flow_phase)
        history.append(cmd)
        lagged = float(np.mean(history[-15:]))
        r.observe((0.0, 0.0, 0.0, cmd), (0.0, 0.0, 0.0, flow))
        off = offset_of(lagged + flow) + rng.normal(0.0, 0.4)
        seen.append(r.decide(t, 'starboard', -1, off, cmd, r.steady_flow('starboard'), False))
    return seen


def test_in_waves_an_offset_following_the_command_is_a_lost_blade():
    r = resolver()
    # a lost blade, its offset estimated 1.35x too large (the nominal lift slope is off)
    seen = _waves(r, lambda a: -1.35 * a)
    assert (FaultType.DEFLECTION,) not in seen
    assert seen[-1] == (FaultType.BLADE_OFF,)
    assert seen.index((FaultType.BLADE_OFF,)) <= 30 * RATE


def test_in_waves_an_offset_that_stays_is_a_deflection():
    """A -5 deg offset stays while the angle swings 2.1-8.1 deg: always within the lost-blade
    ratio of the zero-lift offset, so only the regression can tell, and it does within 20 s."""
    r = resolver()
    seen = _waves(r, lambda a: -5.0, flow_swing=0.0)
    assert (FaultType.BLADE_OFF,) not in seen
    assert seen[-1] == (FaultType.DEFLECTION,)
    assert seen.index((FaultType.DEFLECTION,)) <= 20 * RATE


def test_where_the_inflow_swings_against_the_command_the_angle_hardly_moves_and_it_stays_open():
    """A lost blade whose angle of attack stays put (the pitch loop fights the waves' inflow):
    the offset neither follows nor leaves the command's angle, so neither type is named."""
    r = resolver()
    seen = _waves(r, lambda a: -1.35 * a, flow_swing=3.0, flow_phase=np.pi)
    assert (FaultType.DEFLECTION,) not in seen


def test_motion_evidence_only_narrows_an_open_verdict():
    """Without current sensors a jam and a lost blade can remain when the offset followed the
    command; evidence that it stays cannot then empty the set into a deflection."""
    cands = {FaultType.JAM, FaultType.BLADE_OFF}
    TypeResolver._settle_on(cands, stays=True)
    assert cands == {FaultType.JAM, FaultType.BLADE_OFF}
    cands = {FaultType.BLADE_OFF, FaultType.DEFLECTION}
    TypeResolver._settle_on(cands, stays=False)
    assert cands == {FaultType.BLADE_OFF}
    TypeResolver._settle_on(cands, stays=True)
    assert cands == {FaultType.BLADE_OFF}


def test_where_the_autopilot_holds_roll_a_lost_blade_is_judged_by_the_angle_it_had_before():
    """The offset is the compensation's size: a lost blade at angle a before reads -a / (1 - h)."""
    held = TypeResolver(RATE, has_current=True, offset_follows_motion=False, leverage=(0.75,) * 4)
    both = {FaultType.BLADE_OFF, FaultType.DEFLECTION}
    # 3.6 deg before, leverage 0.75: a lost blade reads -14.4 deg, as a 15 deg stuck offset would
    assert set(held.decide(1.0, 'starboard', -1, -14.5, 12.0, -1.0, False, attack_before_deg=3.6)) == both
    held.release()
    # before the integrators settle the compensation is smaller: -12.9 for a settled -16.4, and a PD
    # roll loop answers only part of it (-8 for -14.4): -a / (1 - h) is an upper bound
    assert set(held.decide(1.0, 'starboard', -1, -12.9, 11.5, -0.2, False, attack_before_deg=4.1)) == both
    held.release()
    assert set(held.decide(1.0, 'starboard', -1, -8.0, 7.0, -0.2, False, attack_before_deg=3.6)) == both
    held.release()
    # the same offset on a fin that flew at 0.5 deg: a lost blade takes away 2 deg, not 15
    assert held.decide(1.0, 'starboard', -1, -15.0, 12.0, -1.0, False, attack_before_deg=0.5) == \
        (FaultType.DEFLECTION,)
    held.release()
    # the wrong sign: the compensation adds lift the fin had lost
    assert held.decide(1.0, 'starboard', 1, 14.5, -12.0, -1.0, False, attack_before_deg=3.6) == \
        (FaultType.DEFLECTION,)
    held.release()
    # the blade seen carrying a load settles it
    assert held.decide(1.0, 'starboard', -1, -14.5, 12.0, -1.0, False, attack_before_deg=3.6) != (FaultType.DEFLECTION,)
    assert held.decide(1.1, 'starboard', -1, -14.5, 12.0, -1.0, True, attack_before_deg=3.6) == (FaultType.DEFLECTION,)
    # no angle before (an alarm right after a restart) or no current sensors: a lost blade stays possible
    assert set(TypeResolver(RATE, has_current=True, offset_follows_motion=False).decide(
        1.0, 'port', -1, -15.0, 12.0, 0.0, False)) == both
    assert FaultType.BLADE_OFF in TypeResolver(RATE, has_current=False, offset_follows_motion=False).decide(
        1.0, 'port', -1, -15.0, 12.0, 0.0, False, attack_before_deg=0.5)
    with pytest.raises(ValueError, match='leverage'):
        TypeResolver(RATE, has_current=True, offset_follows_motion=False, leverage=(1.0,) * 4)


def _held_roll(r, residual_of, n=600, seed=3, mean_cmd=3.0, swing=1.5, flow=1.0, before=()):
    """The port fin of a roll-held vehicle, 5 deg of compensation on it (the offset estimate
    stays put), its command swung +-``swing`` deg (7 s period: waves, hunting) about
    ``mean_cmd``; the roll residual is ``residual_of(angle of attack)`` plus noise. Returns the
    candidates of every tick."""
    rng = np.random.default_rng(seed)
    seen = []
    for cmd in before:
        r.observe((0.0, 0.0, cmd, 0.0), (0.0, 0.0, flow, 0.0), 0.0)
    for k in range(n):
        cmd = mean_cmd + swing * math.sin(2 * math.pi * k / (7 * RATE))
        res = residual_of(cmd + flow) + rng.normal(0.0, 5e-4)
        r.observe((0.0, 0.0, cmd, 0.0), (0.0, 0.0, flow, 0.0), res)
        seen.append(r.decide(k / RATE, 'port', -1, -5.0, cmd, flow, False, attack_before_deg=4.0))
    return seen


K_ROLL = 0.0027        # rad of roll residual per deg of the port fin's lift (sailfish210 at 2 m/s)


def test_where_roll_is_held_a_residual_following_the_fins_angle_is_a_lost_blade():
    """The predictor credits the fin with its command's lift: a lost blade's residual is the lift
    of its whole angle, so it swings with the angle; the offset estimate alone (the compensation's
    size, within -a / (1 - h)) cannot tell."""
    held = TypeResolver(RATE, has_current=True, offset_follows_motion=False)
    seen = _held_roll(held, lambda a: K_ROLL * a)
    assert set(seen[0]) == {FaultType.BLADE_OFF, FaultType.DEFLECTION}
    assert (FaultType.DEFLECTION,) not in seen
    assert seen[-1] == (FaultType.BLADE_OFF,)
    assert seen.index((FaultType.BLADE_OFF,)) <= 30 * RATE


def test_where_roll_is_held_a_residual_that_stays_while_the_angle_swings_is_a_deflection():
    """A stuck blade answers its command as the predictor expects: the residual is the offset's
    lift and stays. A slow drift of the predictor (0.002 rad in a minute) is high-passed away."""
    held = TypeResolver(RATE, has_current=True, offset_follows_motion=False)
    seen = _held_roll(held, lambda a: 0.0135)
    assert (FaultType.BLADE_OFF,) not in seen
    assert seen[-1] == (FaultType.DEFLECTION,)
    drift = TypeResolver(RATE, has_current=True, offset_follows_motion=False)
    k = iter(range(10 ** 6))
    seen = _held_roll(drift, lambda a: 0.0135 + 0.002 * next(k) / (60 * RATE))
    assert (FaultType.BLADE_OFF,) not in seen
    assert seen[-1] == (FaultType.DEFLECTION,)


def test_the_residual_test_needs_a_lost_blade_to_lack_lift_and_no_jam_among_the_candidates():
    # the fin's angle swings about zero: a lost blade there lacks no lift to follow
    near_zero = TypeResolver(RATE, has_current=True, offset_follows_motion=False)
    seen = _held_roll(near_zero, lambda a: K_ROLL * a, mean_cmd=-1.0, swing=1.5, flow=1.0)
    assert all(len(c) == 2 for c in seen)
    # without current sensors a jam stays possible (the blade would stand at -2 deg, where the
    # fin was commanded before) and its residual follows the command: not judged
    no_current = TypeResolver(RATE, has_current=False, offset_follows_motion=False)
    seen = _held_roll(no_current, lambda a: 0.0135, before=(-2.0,) * 20)
    assert FaultType.JAM in seen[0] and all(FaultType.JAM in c for c in seen)
    # without a residual (a caller that gives none) nothing changes either
    silent = TypeResolver(RATE, has_current=True, offset_follows_motion=False)
    for k in range(600):
        cmd = 3.0 + 1.5 * math.sin(2 * math.pi * k / 70)
        silent.observe((0.0, 0.0, cmd, 0.0), (0.0, 0.0, 1.0, 0.0))
        cands = silent.decide(k / RATE, 'port', -1, -5.0, cmd, 1.0, False, attack_before_deg=4.0)
    assert len(cands) == 2
    with pytest.raises(ValueError, match='stay_sigmas'):
        ResolutionConfig(stay_sigmas=0.0)


def test_unloaded_level_evidence_sees_a_trim_load_and_never_a_lost_blade():
    rng = np.random.default_rng(11)
    noise = (0.011,) * 4
    ev = UnloadedLevelEvidence(RATE, 0.05, noise)          # 2 s window, 4 sigma
    # a lost blade: the servo draws its idle level, with noise and start-transient spikes
    for k in range(600):
        spike = 0.4 if k % 37 == 0 else 0.0
        assert not ev.update('starboard', 0.05 + rng.normal(0, 0.011) + spike)
    # a deflected elevator held at its trim angle: 0.12 A, 6 sigma above
    ev.reset()
    seen = [ev.update('starboard', 0.12 + rng.normal(0, 0.011)) for _ in range(25)]
    assert not any(seen[:19]) and seen[19] and ev.present
    # another fin starts over; a reading missing (NaN) is skipped
    assert not ev.update('port', float('nan')) and not ev.update('port', 0.2)
    assert len(ev._values) == 1


def test_unloaded_level_evidence_starts_from_the_currents_since_the_change():
    rng = np.random.default_rng(12)
    noise = (0.011,) * 4
    ev = UnloadedLevelEvidence(RATE, 0.05, noise)          # 2 s window
    loaded = [0.12 + rng.normal(0, 0.011) for _ in range(30)]
    ev.start('port', loaded)                               # 3 s since the change: the last 2 s are kept
    assert len(ev._values) == ev.ticks and not ev.present
    assert ev.update('port', 0.12)                         # judged at the decision's first tick
    short = UnloadedLevelEvidence(RATE, 0.05, noise)
    short.start('port', [0.12, float('nan')] * 5)          # 1 s since the change, NaN skipped
    assert len(short._values) == 5
    assert [short.update('port', 0.12) for _ in range(15)] == [False] * 14 + [True]
    lost = UnloadedLevelEvidence(RATE, 0.05, noise)
    lost.start('port', [0.05 + rng.normal(0, 0.011) for _ in range(30)])
    assert not any(lost.update('port', 0.05 + rng.normal(0, 0.011)) for _ in range(100))
    lost.start('top', loaded)                              # a new decision drops the old fin's ticks
    assert lost.fin == 'top' and lost.update('top', 0.12)


def test_config_checks_the_lost_blade_ratio():
    with pytest.raises(ValueError, match='lost_blade_ratio'):
        ResolutionConfig(lost_blade_ratio=0.5)


def test_blade_load_evidence_finds_a_small_load_in_noise_and_never_a_lost_blade():
    rng = np.random.default_rng(7)
    sigma, predicted = 0.011, 0.045            # A: a blade at 2.5 deg, noise of the Sailfish sensor
    floor = 3 * sigma
    present = BladeLoadEvidence(RATE)
    ticks = next((k for k in range(600) if present.update('port', 0.5 * predicted + rng.normal(0, sigma),
                                                          predicted, floor, sigma)), None)
    assert ticks is not None and ticks >= RATE - 1       # never before min_s of judged ticks
    lost = BladeLoadEvidence(RATE)
    assert not any(lost.update('port', rng.normal(0, sigma), predicted, floor, sigma) for _ in range(3000))
    # below the floor a tick says nothing; another fin starts over
    quiet = BladeLoadEvidence(RATE)
    assert not any(quiet.update('port', 1.0, 0.5 * floor, floor, sigma) for _ in range(100))
    assert present.present and not present.update('starboard', 0.0, predicted, floor, sigma)


def test_blade_load_evidence_checks_its_arguments():
    with pytest.raises(ValueError):
        BladeLoadEvidence(RATE, present_ratio=1.5)


def test_beyond_lost_blade_bounds_a_dead_fins_apparent_offset_by_its_angles_of_attack():
    """A lost blade's apparent offset is the zero-lift offset ``-(angle)`` of an angle of attack
    the fin had, within the tolerance, or a small one of that sign at most ``lost_blade_ratio``
    times it (roll free: the estimate follows the blade); where the offset is the
    compensation's size (roll held), of the angle the autopilot drives the dead fin to, ``a /
    (1 - h)``, at most ``compensation_ratio`` times it, of either sign (the compensation's sign
    is a pattern match's). A decision made while the commands move names a fin only beyond that; where roll
    is free, an offset of the sign no angle gives is beyond it."""
    free = resolver()
    assert free.beyond_lost_blade('port', -15.0, (-2.0, 2.0))       # large: only within the tolerance
    assert not free.beyond_lost_blade('port', -5.0, (-2.0, 2.0))
    assert not free.beyond_lost_blade('port', -15.0, (-1.0, 14.0))  # zero-lift -14: within 2.5 deg
    assert free.beyond_lost_blade('port', -18.0, (-1.0, 14.0))      # large: only within the tolerance
    assert free.beyond_lost_blade('port', 15.0, (-1.0, 9.0))        # zero-lift offsets -9 .. 1 deg
    assert free.beyond_lost_blade('port', 6.0, (0.0, 7.7))          # of the sign no angle gives
    assert not free.beyond_lost_blade('port', 6.0, (-2.5, 7.7))     # 3 * 2.5 + 2.5 = 10: 6 < 10 deg, ...
    assert free.beyond_lost_blade('port', 6.0, (-0.9, 7.7))         # ... 3 * 0.9 + 2.5 = 5.2 < 6
    assert not free.beyond_lost_blade('port', None, (0.0, 0.0))     # no size: it cannot be ruled out
    assert not free.beyond_lost_blade('port', 15.0, (-math.inf, math.inf))   # no angle before: nor can it
    held = TypeResolver(RATE, has_current=True, offset_follows_motion=False, leverage=(0.75,) * 4)
    assert not held.beyond_lost_blade('top', 15.0, (-2.2, 0.5))     # driven on to 2.2 / 0.25 = 8.8 deg: 15.7
    assert held.beyond_lost_blade('top', 15.0, (-1.5, 0.5))         # 6 deg: 1.5 * 6 + 2.5 = 11.5
    assert not held.beyond_lost_blade('top', 15.0, (0.0, 2.2))      # unsigned: the sign is a pattern match's
