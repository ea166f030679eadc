"""The autopilot's allocation, fitted from healthy commands, and isolation from the compensation it predicts."""
from __future__ import annotations

import dataclasses
import math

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
    assert found.attack_range_deg is None              # decided on held commands: no lost-blade check


def test_the_predictor_sees_the_commands_without_their_roll_part_where_roll_is_held():
    """Training recomputes the features from the commands exactly as the monitor's front end forms them."""
    from rudder_fd.chain.allocation import command_transform
    from rudder_fd.chain.features import FeatureFrontEnd
    from rudder_fd.chain.synchronizer import Synchronizer
    from rudder_fd.sim.scenario import load_scenario
    from rudder_fd.sim.simulator import Simulator
    from rudder_fd.training import Segment, _apply_command_transform

    basis = moment_basis(D)
    held = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    free = fit_allocation(_commands(np.linalg.pinv(basis)), D, controls_roll=False)
    assert command_transform(free) is None
    transform = command_transform(held)
    roll = basis[0] / np.linalg.norm(basis[0])
    np.testing.assert_allclose(transform @ roll, 0.0, atol=1e-12)          # the roll part is gone
    np.testing.assert_allclose(transform @ basis[1], basis[1], atol=1e-12)  # pitch and yaw stay
    vehicle = dataclasses.replace(VEHICLE, controls_roll=True)
    rows = {True: [], False: []}
    for with_transform in (True, False):
        sync = Synchronizer(10.0)
        front = FeatureFrontEnd(10.0, vehicle.sensors, command_transform=transform if with_transform else None)
        scenario = load_scenario('healthy_turns').with_duration(60.0).with_roll_control(True)
        for sample in Simulator(scenario, 3).run():
            for frame in sync.push(sample):
                tf = front.push(frame)
                if tf is not None and front.warm:
                    rows[with_transform].append(tf)
    plain = rows[False]
    seg = Segment(*(np.array([getattr(r, f) for r in plain]) for f in
                    ('t', 'x', 'kappa', 'y', 'r', 'speed', 'commands', 'currents', 'flow')))
    _apply_command_transform(seg, transform, vehicle)
    np.testing.assert_allclose(seg.x, np.array([r.x for r in rows[True]]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(seg.kappa, np.array([r.kappa for r in rows[True]]), rtol=1e-12, atol=1e-15)


def _roll_free_at_trim(seed: int, ticks: int):
    """A roll-free minimum-norm allocation and an isolator fed ``ticks`` of healthy trim at 2 m/s
    (rudders 0.3 deg, elevators 5.5 deg): (allocation, isolator, rng, trim commands)."""
    return _at_trim(seed, ticks, roll_held=False)


def _at_trim(seed: int, ticks: int, roll_held: bool):
    """:func:`_roll_free_at_trim`, or with a minimum-norm allocator on all three axes (roll held)."""
    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D)), roll=roll_held), D, controls_roll=roll_held)
    iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
    rng = np.random.default_rng(seed)
    base = np.radians([0.3, 0.3, 5.5, 5.5])
    for _ in range(ticks):
        iso.observe(np.zeros(4), 0.0, 2.0, base + rng.normal(0, 0.002, 4), 0.0)
    return alloc, iso, rng, base


def _fin_roll_residual(offset_deg: float, fin: str = 'bottom') -> float:
    """The roll residual (rad) the roll balance reads as ``offset_deg`` on ``fin`` at 2 m/s."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    return 1e-3 * offset_deg / estimate_offset_deg(1e-3, 2.0, fin, VEHICLE)


def _first_decision(iso, rng, answered: np.ndarray, roll_res: float, ticks: int = 40,
                    z: tuple[float, ...] = (0.5, 4.0, 0.0, 3.0)):
    """Feed ``ticks`` of a roll alarm with the commands ``answered`` (plus noise) and the
    normalized residuals ``z`` (pitch, roll, yaw acceleration, yaw rate): the first (fin, sign)
    the isolator names, or None."""
    z = np.array(z)
    found = None
    for _ in range(ticks):
        iso.observe(z, roll_res, 2.0, answered + rng.normal(0, 0.002, 4), roll_res)
        found = found or iso.isolate()
    return found if found is None else (found.fin, found.sign)


@pytest.mark.parametrize('amplitude_deg, expect', [(25.8, None), (8.0, ('bottom', 1))])
def test_a_fin_whose_pattern_does_not_explain_the_command_change_is_not_named(amplitude_deg, expect):
    """Roll free: the rudders' common-mode change is a bottom-fin pattern; where it is too large
    for the roll residual's offset (a manoeuvre, or a compensation the allocation underrates)
    no fin is named, not an elevator whose pattern explains none of it."""
    alloc, iso, rng, base = _roll_free_at_trim(seed=7, ticks=120)
    roll_res = _fin_roll_residual(6.0)
    pattern = alloc.compensation()[:, FINS.index('bottom')]
    answered = base + np.radians(amplitude_deg) * pattern
    assert _first_decision(iso, rng, answered, roll_res) == expect


@pytest.mark.parametrize('other_share, expect', [(0.3, ('bottom', 1)), (0.8, None), (1.25, None)])
def test_a_change_on_both_fin_pairs_names_no_fin_until_one_pattern_explains_most_of_it(other_share, expect):
    """Roll free: the bottom fin's 6 deg offset answered along its pattern while a manoeuvre moves
    the elevators along the port fin's pattern by ``other_share`` of that (of the sign that rolls
    the vehicle the same way). The rudders' pattern then explains ``1 / (1 + other_share^2)`` of
    the change: a fin is named only where that is 0.8 or more, never the elevator the manoeuvre
    moved more."""
    from rudder_fd.chain.isolation import EXPLAINED_SHARE

    assert EXPLAINED_SHARE == pytest.approx(0.8)
    alloc, iso, rng, base = _roll_free_at_trim(seed=11, ticks=120)
    roll_res = _fin_roll_residual(6.0)
    comp = alloc.compensation()
    assert iso.polarity[('port', -1)][0] == iso.polarity[('bottom', 1)][0]      # the same roll sign
    amplitude = np.radians(6.0)
    answered = (base + amplitude * comp[:, FINS.index('bottom')]
                - other_share * amplitude * comp[:, FINS.index('port')])
    # pitch and yaw residuals alike: no axis evidence either way (AXIS_EVIDENCE), the share decides
    assert _first_decision(iso, rng, answered, roll_res, z=(3.0, 4.0, 0.0, 3.0)) == expect


@pytest.mark.parametrize('fin, offset_deg, z, expect', [
    ('bottom', 4.5, (0.5, 4.0, 0.0, 3.0), ('bottom', 1)),   # the rudders' axis stands out: named
    ('bottom', 4.5, (0.5, 4.0, 3.0, 0.0), ('bottom', 1)),   # yaw acceleration counts as yaw rate does
    ('bottom', 4.5, (3.0, 4.0, 0.0, 1.2), ('bottom', 1)),   # both axes move (over a third on its own)
    ('bottom', 4.5, (3.0, 4.0, 0.0, 0.5), None),            # only the elevators' axis: a pitch manoeuvre's
    ('bottom', 4.5, (0.9, 4.0, 0.0, 0.1), ('bottom', 1)),   # the other axis not significant
    ('bottom', 8.0, (3.0, 4.0, 0.0, 0.5), ('bottom', 1)),   # a large offset stands by itself
    ('port', 4.5, (3.0, 4.0, 0.0, 0.5), ('port', 1)),       # an elevator: its own axis is pitch
    ('port', 4.5, (0.5, 4.0, 0.4, 3.0), None),              # only yaw stands out: a turn's
])
def test_a_small_offset_is_not_named_on_a_pair_whose_axis_lies_quiet_while_the_other_stands_out(
        fin, offset_deg, z, expect):
    """Roll free: an offset on ``fin`` answered along its pattern. Its moment on the fin's own
    held axis (yaw for a rudder, pitch for an elevator) is what the predictor does not expect;
    where only the other axis stands out in the residuals (at least three times this one, and
    significant), the change is taken for a manoeuvre and a small offset is not named
    (AXIS_EVIDENCE)."""
    from rudder_fd.chain.isolation import AXIS_EVIDENCE

    assert AXIS_EVIDENCE == pytest.approx(3.0)
    alloc, iso, rng, base = _roll_free_at_trim(seed=5, ticks=120)
    answered = base + np.radians(offset_deg) * alloc.compensation()[:, FINS.index(fin)]
    roll_res = _fin_roll_residual(offset_deg, fin)
    z = (z[0], float(np.sign(roll_res)) * z[1], z[2], z[3])       # the roll residual's own sign
    assert _first_decision(iso, rng, answered, roll_res, z=z) == expect


def test_an_x_layout_is_never_held_by_the_axis_evidence():
    """Every fin of an X layout acts on pitch and yaw alike: its own axis is the other's too,
    so no residual pattern can say that it lies on the other pair's axis."""
    fins = dataclasses.replace(VEHICLE.fins, layout='x')
    vehicle = dataclasses.replace(VEHICLE, fins=fins)
    d = fins.moment_directions()
    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(d))), d, controls_roll=False)
    iso = Isolator(vehicle, alloc, 10.0, IsolationConfig())
    cross = Isolator(VEHICLE, fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False),
                     10.0, IsolationConfig())
    pitch_only, yaw_only = np.array([5.0, 4.0, 0.0, 0.0]), np.array([0.0, 4.0, 5.0, 5.0])
    assert cross._other_axis('top', pitch_only) and cross._other_axis('port', yaw_only)
    assert not any(iso._other_axis(fin, z) for fin in FINS for z in (pitch_only, yaw_only))


def test_the_axis_evidence_needs_the_other_axis_beyond_significance_and_ignores_a_non_finite_channel():
    """The other axis must lie beyond ``significance`` (a strict bound, as everywhere in the
    isolator); a non-finite channel is no evidence, whichever yaw channel it is."""
    iso = Isolator(VEHICLE, fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False),
                   10.0, IsolationConfig())
    at_bound = np.array([1.0, 4.0, 0.0, 0.0])          # pitch exactly at significance, yaw quiet
    assert not iso._other_axis('top', at_bound)
    assert iso._other_axis('top', np.array([1.01, 4.0, 0.0, 0.0]))
    for yaw in ((math.nan, 3.0), (3.0, math.nan), (math.inf, 3.0)):
        z = np.array([0.0, 4.0, *yaw])
        assert iso._other_axis('port', z) is True
    assert iso._other_axis('port', np.array([math.nan, 4.0, 0.0, 3.0]))


def _bottom_offset_under_elevator_sweep(offset_deg, sweep_deg, ticks, shift_deg=0.0, still_after=None,
                                        roll_held=False, seed=11, pitch_yaw=(0.5, 3.0)):
    """Feed a bottom-fin offset answered along its pattern while the elevators sweep together by
    ``sweep_deg`` (1.5 s period) about their trim shifted by ``shift_deg``, for ``ticks`` (the
    sweep stops after ``still_after`` ticks): (tick, decision) of the first decision, or None.
    Roll free, the roll residual shows the offset; roll held, the roll loop answers it (and no
    fin's pattern is then the elevators' common mode, so the sweep is no fin's ramp).
    ``pitch_yaw``: the pitch and yaw rate residuals (normalized) of the decision window."""
    alloc, iso, rng, base = _at_trim(seed, 120, roll_held)
    answered = base + np.radians(offset_deg) * alloc.compensation()[:, FINS.index('bottom')]
    pitch, yaw = pitch_yaw
    if roll_held:
        roll_res, z = 0.0, np.array([pitch, 0.5, 0.0, yaw])
    else:
        roll_res = _fin_roll_residual(offset_deg)
        z = np.array([pitch, 4.0 * float(np.sign(roll_res)), 0.0, yaw])
    common = np.array([0.0, 0.0, 1.0, 1.0])
    for k in range(ticks):
        sweeping = still_after is None or k < still_after
        sweep = np.radians(sweep_deg) * math.sin(2 * math.pi * k / 15) if sweeping else 0.0
        iso.observe(z, roll_res, 2.0, answered + (np.radians(shift_deg) + sweep) * common + rng.normal(0, 0.002, 4),
                    roll_res)
        found = iso.isolate()
        if found is not None:
            return k, found
    return None


@pytest.mark.parametrize('offset_deg, sweep_deg, expect', [
    (15.0, 0.0, ('bottom', 1)),      # the commands hold still: named as ever
    (15.0, 3.0, ('bottom', 1)),      # the elevators sweep together: the rudders hold still, a large offset
    (8.0, 0.0, ('bottom', 1)),
    (8.0, 3.0, None),                # ... but not a smaller one while the other pair steers
])
def test_a_large_offset_is_named_while_the_other_fin_pair_steers(offset_deg, sweep_deg, expect):
    """Roll free: the bottom fin's offset answered along its pattern while the elevators sweep
    together (a depth change under way, 6 deg from peak to peak within the decision window):
    the commands do not hold still, but the rudders do; a rudder's offset of at least
    IN_PLANE_MIN_DEG is named meanwhile, a smaller one waits."""
    from rudder_fd.chain.isolation import IN_PLANE_MIN_DEG

    assert IN_PLANE_MIN_DEG == pytest.approx(12.0)
    first = _bottom_offset_under_elevator_sweep(offset_deg, sweep_deg, 60)
    assert (first if first is None else (first[1].fin, first[1].sign)) == expect
    if first is not None:
        assert first[1].attack_range_deg is None     # held still in its plane: no ramp check


@pytest.mark.parametrize('shift_deg, expect', [(2.0, ('bottom', 1)), (4.0, None)])
def test_the_other_pairs_shift_still_counts_in_the_change_a_large_offset_must_explain(shift_deg, expect):
    """The elevators' mean shifted by a depth change stays in the change the bottom fin's
    pattern must explain (80 %): 15 deg answered on the rudders is 112.5 deg^2 against 2 * 2^2
    (93 %: named) or 2 * 4^2 (78 %: not named while they sweep), so a fault on the other pair
    cannot pass for one on this pair by its part in this plane."""
    first = _bottom_offset_under_elevator_sweep(15.0, 3.0, 60, shift_deg=shift_deg)
    assert (first if first is None else (first[1].fin, first[1].sign)) == expect


@pytest.mark.parametrize('roll_held', [False, True])
def test_a_large_offset_is_not_named_while_the_other_pair_steers_if_only_that_pairs_axis_stands_out(roll_held):
    """While the elevators sweep, a rudder's 15 deg pattern is not named where the pitch residual
    stands out and yaw lies quiet (AXIS_EVIDENCE): the elevators' movement is then more likely
    the answer to a fault on them than a manoeuvre the predictor follows. Once they hold still,
    the decision is made as ever (an offset that large is not held by the axis evidence)."""
    pitch_only = (3.0, 0.5)
    assert _bottom_offset_under_elevator_sweep(15.0, 3.0, 60, roll_held=roll_held, pitch_yaw=pitch_only) is None
    k, found = _bottom_offset_under_elevator_sweep(15.0, 3.0, 80, still_after=40, roll_held=roll_held,
                                                   pitch_yaw=pitch_only)
    assert 40 <= k < 60 and (found.fin, found.sign) == ('bottom', 1)
    both = (3.0, 1.2)                 # its own axis over a third of the other's: named meanwhile
    k, found = _bottom_offset_under_elevator_sweep(15.0, 3.0, 60, roll_held=roll_held, pitch_yaw=both)
    assert k == 14 and (found.fin, found.sign) == ('bottom', 1)


def test_roll_held_a_large_offset_is_named_while_the_elevators_sweep_and_a_smaller_one_after():
    """Roll held: a 15 deg bottom offset is named while the elevators sweep; an 8 deg one waits,
    and the ticks only the other pair's steering let through are a manoeuvre's, not counted
    toward the 10 s after which a decision starts over with a fresh baseline (one inside the
    fault): after an 11 s sweep it is still compared with the trim before the fault and named
    as the sweep ends."""
    k, found = _bottom_offset_under_elevator_sweep(15.0, 3.0, 60, roll_held=True)
    assert k == 14 and (found.fin, found.sign) == ('bottom', 1) and found.attack_range_deg is None
    assert _bottom_offset_under_elevator_sweep(8.0, 3.0, 60, roll_held=True) is None
    k, found = _bottom_offset_under_elevator_sweep(8.0, 3.0, 140, still_after=110, roll_held=True)
    assert 110 + 14 - 15 < k < 130 and (found.fin, found.sign) == ('bottom', 1)


def test_a_fin_steady_along_its_own_pattern_takes_that_path_first():
    """A fin whose window holds still both along its own compensation pattern and with the other
    pair's steering taken out is decided as a ramp (with the monitor's lost-blade check), not
    by the other plane's rule."""
    _, iso, _, _ = _roll_free_at_trim(seed=3, ticks=20)
    iso._ramping, iso._in_plane = frozenset({'top'}), frozenset({'top', 'bottom'})
    assert not iso._in_plane_only('top') and iso._in_plane_only('bottom')
    iso._ramping = None                               # steady as it is: no exemption needed
    assert not iso._in_plane_only('bottom')


def test_the_other_pairs_steering_is_the_other_axis_column_of_the_allocation():
    """A rudder's other plane is the elevators moving together (the pitch column), an
    elevator's the rudders (yaw); an X layout, whose fins all act on both axes, has none."""
    from rudder_fd.chain.isolation import _other_planes

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
    planes = _other_planes(alloc, alloc.compensation(), iso._axis_share)
    for fin, u in zip(FINS, planes):
        other = ('port', 'starboard') if fin in ('top', 'bottom') else ('top', 'bottom')
        expected = np.array([1.0 if f in other else 0.0 for f in FINS]) / math.sqrt(2.0)
        np.testing.assert_allclose(np.abs(u), expected, atol=1e-3)
    fins = dataclasses.replace(VEHICLE.fins, layout='x')
    d = fins.moment_directions()
    x_alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(d))), d, controls_roll=False)
    x_iso = Isolator(dataclasses.replace(VEHICLE, fins=fins), x_alloc, 10.0, IsolationConfig())
    assert _other_planes(x_alloc, x_alloc.compensation(), x_iso._axis_share) == [None] * 4


@pytest.mark.parametrize('fin', FINS)
def test_a_lost_blade_drives_its_command_to_its_angle_over_one_minus_its_leverage(fin):
    """An autopilot integrating on all three axes, one fin's lift gone: the others take it over and
    the dead fin's command runs on with them, to an angle of attack a / (1 - h); the command
    change then reads as an offset of -a / (1 - h) on that fin (what TypeResolver tests)."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    i = FINS.index(fin)
    h = float(alloc.leverage()[i])
    assert 0.6 < h < 0.9                               # 3 axes on 4 fins: the diagonal sums to about 3
    flow = np.radians([1.0, -0.5, 2.0, 1.5])
    tau = np.array([0.0, 0.03, -0.01])
    delta0 = alloc.matrix @ tau
    need = basis @ (delta0 + flow)                     # the moments the autopilot holds
    works = np.ones(4)
    works[i] = 0.0
    for _ in range(4000):
        tau = tau + 0.3 * (need - basis @ (works * (alloc.matrix @ tau + flow)))
    delta = alloc.matrix @ tau
    a = delta0[i] + flow[i]
    assert delta[i] + flow[i] == pytest.approx(a / (1.0 - h), rel=1e-3)
    comp = alloc.compensation()[:, i]
    amplitude = float((delta - delta0) @ comp / (comp @ comp))
    assert amplitude == pytest.approx(-a / (1.0 - h), rel=1e-3)
    assert np.allclose(delta - delta0, amplitude * comp, atol=1e-4)   # the very pattern of an offset


def test_the_isolator_keeps_each_fins_angle_of_attack_before_the_alarm():
    """``attack_before``: command plus inflow over the pre-alarm baseline window, forgotten on release."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    iso = Isolator(dataclasses.replace(VEHICLE, controls_roll=True), alloc, 10.0, IsolationConfig())
    base, flow = np.radians([2.0, 1.0, -1.0, 0.5]), np.radians([0.5, 0.5, 1.2, 1.2])
    for _ in range(120):
        iso.observe(np.zeros(4), 0.0, 2.0, base, 0.0, flow)
    assert iso.attack_before is None                   # no alarm, no decision: no baseline
    for _ in range(5):                                 # the fault: commands and inflow move at once
        iso.observe(np.array([3.0, 0.2, 0.0, 0.5]), 0.0, 2.0, base + np.radians(6.0), 0.0, flow * 3)
        iso.isolate()
    np.testing.assert_allclose(iso.attack_before, base + flow)
    iso.release()
    assert iso.attack_before is None


def test_a_slow_alarm_takes_its_baseline_from_before_the_shift_window():
    """A slow (shift) alarm comes up to its window after the fault: ``isolate(gap_s)`` ends the
    baseline that long before the alarm, so it is the trim before the fault, not the fault's."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    before, during = np.radians([2.0, 1.0, -1.0, 0.5]), np.radians([-1.0, 3.0, -4.0, 2.5])
    seen = {}
    for gap_s in (None, 20.0):
        iso = Isolator(dataclasses.replace(VEHICLE, controls_roll=True), alloc, 10.0, IsolationConfig())
        for _ in range(200):
            iso.observe(np.zeros(4), 0.0, 2.0, before, 0.0)
        for _ in range(150):                            # 15 s of the fault's compensation before the alarm
            iso.observe(np.zeros(4), 0.0, 2.0, during, 0.0)
        iso.observe(np.array([0.0, 1.0, 0.0, 0.0]), 0.0, 2.0, during, 0.0)
        iso.isolate(gap_s)
        seen[gap_s] = iso._base_attack, iso.attack_before
    np.testing.assert_allclose(seen[None][0], during)   # 2 s back: inside the fault
    np.testing.assert_allclose(seen[None][1], during)
    np.testing.assert_allclose(seen[20.0][0], before)
    assert seen[20.0][1] is None      # the fault began somewhere in the window: no angle "before" it


def _roll_held_isolator_after_a_change(during_s: float):
    """A roll-held isolator fed 20 s of commands at one trim, then ``during_s`` at another, no alarm."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    iso = Isolator(dataclasses.replace(VEHICLE, controls_roll=True), alloc, 10.0, IsolationConfig())
    before, during = np.radians([2.0, 1.0, -1.0, 0.5]), np.radians([-1.0, 3.0, -4.0, 2.5])
    for _ in range(200):
        iso.observe(np.zeros(4), 0.0, 2.0, before, 0.0)
    for _ in range(round(during_s * 10)):
        iso.observe(np.zeros(4), 0.0, 2.0, during, 0.0)
    return iso, before, during


@pytest.mark.parametrize('fin, sign', [('starboard', 1), ('top', -1)])
def test_a_prompt_alarm_that_came_late_takes_its_baseline_from_before_the_change_it_saw_begin(fin, sign):
    """A small offset's residual builds a CUSUM alarm only 5 s after the fault, while the
    autopilot's compensation, the isolator's evidence, was there from the start: a baseline
    2 s before the alarm lies inside it and names nothing; one that ends where the change the
    alarm dates began (``change_s``) is the trim before the fault and names the fin."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    rng = np.random.default_rng(5)
    base = np.radians([2.0, 1.0, -1.0, 0.5])
    answered = base + sign * np.radians(6.0) * alloc.compensation()[:, FINS.index(fin)]
    z = np.array([0.0, 2.0, 0.0, 0.0])
    found = {}
    for dated in (False, True):
        iso = Isolator(dataclasses.replace(VEHICLE, controls_roll=True), alloc, 10.0, IsolationConfig())
        for _ in range(200):
            iso.observe(np.zeros(4), 0.0, 2.0, base + rng.normal(0, 0.002, 4), 0.0)
        for _ in range(50):                         # the fault, answered at once, before any alarm
            iso.observe(np.zeros(4), 0.0, 2.0, answered + rng.normal(0, 0.002, 4), 0.0)
        out = None
        for k in range(40):
            iso.observe(z, 0.0, 2.0, answered + rng.normal(0, 0.002, 4), 0.0)
            out = out or iso.isolate(None, (5.1 + 0.1 * k) if dated else None)
        found[dated] = out
    assert found[False] is None
    assert found[True] is not None and (found[True].fin, found[True].sign) == (fin, sign)
    assert found[True].offset_deg == pytest.approx(sign * 6.0, abs=0.5)


def test_a_fault_during_a_manoeuvre_is_compared_with_the_commands_it_found():
    """Roll free: the elevators climb 6 deg in a depth change, hold, and then the starboard fin
    sticks 10 deg up; the pitch loop has answered 4 deg of it when the alarm decides. Against
    the mean of the 4 s window 2 s before the alarm (mostly the climb) the elevators still look
    raised, the pattern of the port fin stuck down, which rolls the vehicle the same way; against
    the short window just before the change the alarm dates they went down: the starboard fin."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    rng = np.random.default_rng(11)
    climb = [np.radians([0.0, 0.0, v, v]) for v in np.linspace(0.0, 6.0, 30)]
    held = np.radians([0.0, 0.0, 6.0, 6.0])
    answered = held + np.radians(4.0) * alloc.compensation()[:, FINS.index('starboard')]
    roll_res = 1e-3 * 10.0 / estimate_offset_deg(1e-3, 2.0, 'starboard', VEHICLE)
    z = np.array([0.5, 4.0 * np.sign(roll_res), 0.0, 0.0])
    found = {}
    for dated in (False, True):
        iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
        for cmd in [np.zeros(4)] * 100 + climb + [held] * 15:
            iso.observe(np.zeros(4), 0.0, 2.0, cmd + rng.normal(0, 0.002, 4), 0.0)
        for _ in range(3):                                   # the fault, before the alarm
            iso.observe(np.zeros(4), roll_res, 2.0, answered + rng.normal(0, 0.002, 4), roll_res)
        out = None
        for k in range(20):
            iso.observe(z, roll_res, 2.0, answered + rng.normal(0, 0.002, 4), roll_res)
            out = out or iso.isolate(None, (0.3 + 0.1 * k) if dated else None)
        found[dated] = out and (out.fin, out.sign)
    assert found == {False: ('port', -1), True: ('starboard', 1)}


def test_fins_that_moved_in_the_second_before_the_dated_change_leave_the_steady_baseline():
    """The short window before the dated change is the baseline only where the fins held still
    there (no fin spanning more than ``steady_deg``); a swing there is a manoeuvre, not the
    trim the fault found, and the steady 4 s window's mean stays the baseline."""
    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    up = np.radians([0.0, 0.0, 6.0, 6.0])
    swing = [v * up for v in np.linspace(0.0, 1.0, 10)]
    bases = {}
    for held_still in (True, False):
        iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
        history = [np.zeros(4)] * 100 + [up] * 25 if held_still else [np.zeros(4)] * 107 + swing + [up] * 8
        for cmd in history:                      # the dated window: 1.8-0.8 s before the last tick
            iso.observe(np.zeros(4), 0.0, 2.0, cmd, 0.0)
        iso.isolate(None, 0.3)
        steady = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
        for cmd in list(iso._cmd):
            steady.observe(np.zeros(4), 0.0, 2.0, cmd, 0.0)
        steady.isolate(None, None)
        bases[held_still] = (iso._base, steady._base)
    np.testing.assert_allclose(bases[True][0], up, atol=1e-12)                # the second before: held
    assert not np.allclose(bases[True][1], up)                                # not the 4 s window's mean
    np.testing.assert_allclose(bases[False][0], bases[False][1], atol=1e-12)  # a swing there: the 4 s mean


def test_a_decision_that_starts_over_within_one_alarm_takes_a_fresh_baseline():
    """The change the alarm dates is spent on the alarm's first decision: where nothing was named
    within ``decide_within_s`` (a manoeuvre's command change that no fin's pattern explains),
    the decision starts over on the trim 2 s before its own first tick, as without ``change_s``;
    an alarm that drops and comes back dates its change afresh."""
    iso, before, during = _roll_held_isolator_after_a_change(5.0)
    z = np.array([0.0, 2.0, 0.0, 0.0])
    bases = []
    for k in range(120):                                 # 12 s of one alarm, its change 5.1 s back at its start
        iso.observe(z, 0.0, 2.0, during, 0.0)
        assert iso.isolate(None, 5.1 + 0.1 * k) is None
        bases.append(None if iso._base is None else iso._base.copy())
    np.testing.assert_allclose(bases[0], before, atol=1e-12)
    np.testing.assert_allclose(bases[-1], during, atol=1e-12)
    iso.release()                                        # the alarm dropped; a new one
    iso.observe(z, 0.0, 2.0, during, 0.0)
    iso.isolate(None, 17.1)
    np.testing.assert_allclose(iso._base, before, atol=1e-12)


def test_an_alarm_held_up_by_a_saturated_turn_is_decided_on_the_trim_before_it():
    """Roll held: the starboard fin sticks 6 deg up; a second later a hard turn drives the rudders
    to their limit for 11 s. The saturated ticks decide nothing, and they do not count against the
    decision's ``decide_within_s``: the decision does not start over on a baseline inside the
    fault and the turn, and names the fin against the trim before it once the turn is over."""
    basis = moment_basis(D)
    alloc = fit_allocation(_commands(np.linalg.pinv(basis), roll=True), D, controls_roll=True)
    iso = Isolator(dataclasses.replace(VEHICLE, controls_roll=True), alloc, 10.0, IsolationConfig())
    rng = np.random.default_rng(3)
    base = np.radians([2.0, 1.0, -1.0, 0.5])
    answered = base + np.radians(6.0) * alloc.compensation()[:, FINS.index('starboard')]
    turn = np.radians([VEHICLE.fins.max_deg, VEHICLE.fins.max_deg, 0.0, 0.0])
    for _ in range(200):
        iso.observe(np.zeros(4), 0.0, 2.0, base + rng.normal(0, 0.002, 4), 0.0)
    z = np.array([0.0, 2.0, 0.0, 0.0])
    found = None
    for k in range(200):                                  # 1 s, 11 s in the turn, 8 s after it
        cmd = np.where(turn > 0, turn, answered) if 10 <= k < 120 else answered
        iso.observe(z, 0.0, 2.0, cmd + rng.normal(0, 0.002, 4), 0.0)
        found = found or iso.isolate(None, 0.1 * (k + 1))
    assert found is not None and (found.fin, found.sign) == ('starboard', 1)
    assert found.offset_deg == pytest.approx(6.0, abs=0.5)
    np.testing.assert_allclose(iso._base, base, atol=np.radians(0.1))


@pytest.mark.parametrize('speed_after', [2.0, 1.5])
def test_the_elevator_trim_a_slower_vehicle_needs_is_no_compensation(speed_after):
    """Roll free: the bottom fin sticks 6 deg to starboard while the vehicle slows from 2.0 to
    1.5 m/s. The elevators' trim, which holds depth against a hydrostatic moment, grows as
    ``1 / V^2`` (5.5 -> 9.8 deg): more than the rudders' answer to the offset, and along an
    elevator's pattern of the same roll sign. It is the trim at the new speed, not a port
    elevator's compensation: the bottom fin is named."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc, iso, rng, base = _roll_free_at_trim(seed=11, ticks=200)
    trim = base.copy()
    trim[2:] *= (2.0 / speed_after) ** 2
    answered = trim + np.radians(6.0) * alloc.compensation()[:, FINS.index('bottom')]
    roll_res = 1e-3 * 6.0 / estimate_offset_deg(1e-3, speed_after, 'bottom', VEHICLE)
    z = np.array([0.5, 4.0, 0.0, 3.0])
    found = None
    for _ in range(40):
        iso.observe(z, roll_res, speed_after, answered + rng.normal(0, 0.002, 4), roll_res)
        found = found or iso.isolate()
    assert found is not None and (found.fin, found.sign) == ('bottom', 1)
    assert found.offset_deg == pytest.approx(6.0, abs=0.5)


def test_an_open_decision_held_up_only_by_the_slow_alarm_starts_over_before_its_window():
    """The CUSUM started a decision on the short gap and dropped; the slow alarm holds it: it
    starts over with the baseline before the slow alarm's window, and no angle "before"."""
    iso, before, during = _roll_held_isolator_after_a_change(15.0)
    for gap_s in (None, None, 20.0):                     # two CUSUM ticks, then the slow alarm alone
        iso.observe(np.array([0.0, 1.0, 0.0, 0.0]), 0.0, 2.0, during, 0.0)
        assert iso.isolate(gap_s) is None
    np.testing.assert_allclose(iso._base, before, atol=1e-12)
    assert iso.attack_before is None
    iso.observe(np.array([0.0, 1.0, 0.0, 0.0]), 0.0, 2.0, during, 0.0)
    iso.isolate(None)                                    # the CUSUM back: the decision goes on
    np.testing.assert_allclose(iso._base, before, atol=1e-12)


def test_an_alarm_without_a_trim_before_it_names_no_fin():
    """Roll free, a clear roll residual and pitch / yaw residuals of a bottom fin's signs, right
    after a restart: no command history holds a trim before the alarm, so nothing is named,
    prompt or slow alarm (the residual signs of the axes the autopilot holds are no evidence of
    which fin; sailfish210, development set: a standing roll bias named "port down" just after
    a stale DVL's restart). The same residuals after a steady trim and a compensation along the
    bottom fin's pattern name it."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    z = np.array([0.5, 4.0, 0.0, 3.0])
    roll_res = 1e-3 * 8.0 / abs(estimate_offset_deg(1e-3, 2.0, 'bottom', VEHICLE))   # an 8 deg offset's
    during = np.radians([0.3, 0.3, 5.5, 5.5])
    for gap_s in (None, 20.0):
        iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
        for _ in range(round(IsolationConfig().decide_within_s * 10.0)):    # one decision's time
            iso.observe(z, roll_res, 2.0, during, roll_res)
            assert iso.isolate(gap_s) is None
    iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
    trim = during - 8.0 / 15.0 * np.radians(15.0) * alloc.compensation()[:, FINS.index('bottom')] * np.sign(
        estimate_offset_deg(roll_res, 2.0, 'bottom', VEHICLE))
    for _ in range(100):
        iso.observe(np.zeros(4), 0.0, 2.0, trim, 0.0)
    out = None
    for _ in range(40):
        iso.observe(z, roll_res, 2.0, during, roll_res)
        out = out or iso.isolate(None)
    assert out is not None and out.fin == 'bottom'


@pytest.mark.parametrize('offset_deg', (0.0, 8.0))
def test_a_vehicle_that_never_holds_still_is_compared_with_its_running_trim(offset_deg):
    """Roll free, setpoints streamed every 3 s: each kicks the rudders 10 deg for half a second,
    so no 4 s window of the command history is quasi-steady and there is no steady trim to
    compare with. Each fin's median over the last ``running_window_s`` before the alarm stands in
    for it (the kicks leave it): an 8 deg bottom-fin offset is named from the compensation it
    leaves between the kicks; the same roll residual with no compensation behind it names no fin."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
    rng = np.random.default_rng(12)
    trim = np.radians([0.3, 0.3, 5.5, 5.5])
    kick = np.radians([10.0, 10.0, 0.0, 0.0])
    roll_res = 1e-3 * 8.0 / abs(estimate_offset_deg(1e-3, 2.0, 'bottom', VEHICLE))
    sign = 1 if estimate_offset_deg(roll_res, 2.0, 'bottom', VEHICLE) > 0 else -1
    answer = sign * np.radians(offset_deg) * alloc.compensation()[:, FINS.index('bottom')]
    z = np.array([0.5, 4.0, 0.0, 1.5])

    def cmd(k, after):
        return trim + (answer if after else 0.0) + (kick if k % 30 < 5 else 0.0) + rng.normal(0, 0.002, 4)

    for k in range(600):                                     # 60 s of streamed setpoints
        iso.observe(np.zeros(4), 0.0, 2.0, cmd(k, False), 0.0)
    for k in range(600, 630):                                # the fault, before the alarm
        iso.observe(np.zeros(4), roll_res, 2.0, cmd(k, True), roll_res)
    out = None
    for k in range(630, 730):
        iso.observe(z, roll_res, 2.0, cmd(k, True), roll_res)
        out = out or iso.isolate(None)
    assert iso._running
    assert (out and (out.fin, out.sign)) == (('bottom', sign) if offset_deg else None)


@pytest.mark.parametrize('fin', FINS)
@pytest.mark.parametrize('sign', (1, -1))
def test_the_autopilot_winding_up_its_answer_to_an_offset_does_not_hold_the_decision(fin, sign):
    """Roll free: a 15 deg offset whose compensation the autopilot winds up over 2 s; within the
    1.5 s decision window its pair's commands span more than ``steady_deg``, all of it along the
    fin's compensation pattern. The fin is named as soon as the window has filled, not after the
    ramp (remus100, development set: up to 3.7 s of a 15 deg fault's delay was this wait)."""
    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    from rudder_fd.chain.isolation import estimate_offset_deg

    config = IsolationConfig()
    iso = Isolator(VEHICLE, alloc, 10.0, config)
    rng = np.random.default_rng(5)
    base = np.radians([0.5, 0.5, 2.0, 2.0])
    for _ in range(100):
        iso.observe(np.zeros(4), 0.0, 2.0, base + rng.normal(0, 0.002, 4), 0.0)
    roll_res = sign * 1e-3 * 15.0 / estimate_offset_deg(1e-3, 2.0, fin, VEHICLE)
    z = np.array([0.5, 4.0 * np.sign(roll_res), 0.0, 0.0])
    pattern = alloc.compensation()[:, FINS.index(fin)]
    window = round(config.window_s * 10.0)
    for k in range(window):
        cmd = base + sign * np.radians(15.0) * min(1.0, (k + 1) / 20) * pattern
        iso.observe(z, roll_res, 2.0, cmd + rng.normal(0, 0.002, 4), roll_res)
        found = iso.isolate()
        assert (found is None) == (k < window - 1)
    assert np.degrees(np.ptp(iso._recent(), axis=0)).max() > config.steady_deg
    assert (found.fin, found.sign) == (fin, sign)
    # decided in a ramp: the range of angles of attack the fin had (no inflow here), for the lost-blade check
    i = FINS.index(fin)
    angles = np.append(iso._recent()[:, i], base[i])
    assert found.attack_range_deg == pytest.approx(np.degrees((angles.min(), angles.max())), abs=0.05)
    iso.withdraw()                                     # taken back: the next tick decides afresh
    iso.observe(z, roll_res, 2.0, cmd + rng.normal(0, 0.002, 4), roll_res)
    again = iso.isolate()
    assert (again.fin, again.sign) == (fin, sign) and again.attack_range_deg is not None


@pytest.mark.parametrize('fin', ('top', 'bottom'))
@pytest.mark.parametrize('sign', (1, -1))
@pytest.mark.parametrize('elevators_deg', (10.0, -10.0))
def test_a_depth_change_returning_along_an_elevators_pattern_is_not_named(fin, sign, elevators_deg):
    """Roll free: a rudder sticks 5 deg just as the elevators return from a depth change. The
    return lies along either elevator's compensation pattern and is larger than the rudder's
    answer; only a pattern that explains ``ramp_share`` of the change since the fault may be
    named while the commands move (remus100, development set: at the share a steady window
    needs, a 5 deg top fin offset was named "starboard down")."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    held = np.radians([0.0, 0.0, elevators_deg, elevators_deg])
    roll_res = sign * 1e-3 * 5.0 / estimate_offset_deg(1e-3, 2.0, fin, VEHICLE)
    z = np.array([0.5, 4.0 * np.sign(roll_res), 0.0, 0.0])
    answer = sign * np.radians(5.0) * alloc.compensation()[:, FINS.index(fin)]
    named = {}
    for share in (IsolationConfig().ramp_share, 0.5):
        iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig(ramp_share=share))
        rng = np.random.default_rng(5)
        for _ in range(100):
            iso.observe(np.zeros(4), 0.0, 2.0, held + rng.normal(0, 0.002, 4), 0.0)
        found = None
        for k in range(40):
            cmd = held * max(0.0, 1.0 - (k + 1) / 20) + answer       # back to trim in 2 s
            iso.observe(z, roll_res, 2.0, cmd + rng.normal(0, 0.002, 4), roll_res)
            found = found or iso.isolate(None, 0.2 + 0.1 * k)
        named[share] = found and found.fin
    assert named[IsolationConfig().ramp_share] is None
    assert named[0.5] in ('port', 'starboard')       # what the guard keeps out


@pytest.mark.parametrize('before', (0.0, -2.0, 2.0))
def test_an_alarms_first_decision_needs_the_roll_residual_quiet_over_the_baseline(before):
    """Roll free: the port fin's compensation pattern appears in the commands and the roll
    residual alarms at 4 thresholds. Where the normalized roll residual averaged within its
    threshold over the baseline window, the fin is named; where it stood 2 thresholds off
    there (either side: the predictor already off, in a manoeuvre it never learnt), the trim
    there is no healthy reference and the alarm's first decision names nothing (sailfish210,
    development set, a healthy helix: the roll residual swung from -2.4 to +3.5 thresholds in
    3 s and was named a starboard deflection)."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    config = IsolationConfig()
    fin, sign = 'port', 1
    iso = Isolator(VEHICLE, alloc, 10.0, config)
    rng = np.random.default_rng(3)
    base = np.radians([0.5, 0.5, 2.0, 2.0])
    for _ in range(100):
        iso.observe(np.array([0.0, before, 0.0, 0.0]), 0.0, 2.0, base + rng.normal(0, 0.002, 4), 0.0)
    roll_res = sign * 1e-3 * 8.0 / estimate_offset_deg(1e-3, 2.0, fin, VEHICLE)
    z = np.array([0.5, 4.0 * np.sign(roll_res), 0.0, 0.0])
    answered = base + sign * np.radians(8.0) * alloc.compensation()[:, FINS.index(fin)]
    for _ in range(20):                                      # the change, before the alarm
        iso.observe(np.zeros(4), roll_res, 2.0, answered + rng.normal(0, 0.002, 4), roll_res)
    found = [None]
    for _ in range(round(config.window_s * 10.0) + 5):
        iso.observe(z, roll_res, 2.0, answered + rng.normal(0, 0.002, 4), roll_res)
        found.append(iso.isolate())
    named = [f for f in found if f is not None]
    if before == 0.0:
        assert named and (named[0].fin, named[0].sign) == (fin, sign)
    else:
        assert not named


def test_a_roll_residual_with_no_command_change_behind_it_names_no_fin():
    """Roll free, a clear, steady roll residual (an 8 deg offset's) and commands that stay at the
    trim: no compensation names no fin, neither on the baseline before the alarm nor on the
    fresh one a decision started over inside the alarm takes (the roll sign alone would pick a
    side by the noise: sailfish210, development set, a healthy helix named "starboard up").
    The same residual with the autopilot's answer (the bottom fin's compensation) names it."""
    from rudder_fd.chain.isolation import estimate_offset_deg

    alloc = fit_allocation(_commands(np.linalg.pinv(moment_basis(D))), D, controls_roll=False)
    roll_res = 1e-3 * 8.0 / abs(estimate_offset_deg(1e-3, 2.0, 'bottom', VEHICLE))
    sign = 1 if estimate_offset_deg(roll_res, 2.0, 'bottom', VEHICLE) > 0 else -1
    trim = np.radians([0.5, 0.5, 2.0, 2.0])
    answer = trim + sign * np.radians(8.0) * alloc.compensation()[:, FINS.index('bottom')]
    rng = np.random.default_rng(3)
    found = {}
    for name, during in (('none', trim), ('answered', answer)):
        iso = Isolator(VEHICLE, alloc, 10.0, IsolationConfig())
        for _ in range(100):
            iso.observe(np.zeros(4), 0.0, 2.0, trim + rng.normal(0, 0.002, 4), 0.0)
        out = []
        for _ in range(250):                              # two decisions' time and more
            iso.observe(np.array([0.0, 4.0, 0.0, 0.0]), roll_res, 2.0, during + rng.normal(0, 0.002, 4), roll_res)
            out.append(iso.isolate(None))
        found[name] = [c for c in out if c is not None]
    assert found['none'] == []
    assert found['answered'] and {(c.fin, c.sign) for c in found['answered']} == {('bottom', sign)}


def test_a_silent_input_keeps_the_command_history_but_no_window_spans_the_silence():
    """Roll held: a trim, an input falls silent (suspend) while an offset strikes, and the
    alarm comes after the warm-up: the decision compares with the trim before the silence, not
    with a window across it, and the decision window holds only ticks after it."""
    iso, before, during = _roll_held_isolator_after_a_change(0.0)
    iso.suspend()
    assert len(iso._z) == 0                              # the decision window starts afresh
    for _ in range(30):                                  # the new series: 3 s at the fault's commands
        iso.observe(np.zeros(4), 0.0, 2.0, during, 0.0)
    iso.isolate(None)                                    # the alarm's first tick takes the baseline
    np.testing.assert_allclose(iso._base, before, atol=1e-12)    # not a mean across the silence
    iso.reset()                                          # a restart of time forgets the history
    for _ in range(30):
        iso.observe(np.zeros(4), 0.0, 2.0, during, 0.0)
        assert iso.isolate(None) is None
    assert iso._base is None
