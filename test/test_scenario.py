"""Scenario layer of the simulator: library, YAML schema, validation, ``--fault`` specs."""
from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from rudder_fd.errors import ScenarioError
from rudder_fd.fins import FINS, Direction, sign_of
from rudder_fd.sim.scenario import (
    DEFAULT_SCENARIO, LIBRARY_FILES, SCENARIO_DIR, Current, Environment, FaultSpec, FaultType,
    Mission, MissionKind, Scenario, Setpoint, TopicNames, TopicRates, Waves, ZigZag,
    check_topic_name, list_scenarios, load_scenario, parse_fault, scenario_from_dict,
    scenario_names,
)

NAMES = [name for name, _ in list_scenarios()]

MINIMAL = """\
name: mine
duration_s: 600
mission: {kind: lawnmower, speed_mps: 2.0, depth_m: 10}
"""


def write(tmp_path: Path, text: str, name: str = 'my.yaml') -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def load_error(path: Path) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert '\n' not in message, message
    return message


# --- the library -----------------------------------------------------------------------------

@pytest.mark.parametrize('name', NAMES)
def test_every_library_scenario_loads(name):
    scenario = load_scenario(name)
    assert scenario.name == name
    assert scenario.description and '\n' not in scenario.description
    assert all(f.onset_s < scenario.duration_s for f in scenario.faults)


def test_library_lists_files_then_20_fault_scenarios_in_order():
    assert NAMES[:len(LIBRARY_FILES)] == list(LIBRARY_FILES)
    assert NAMES[0] == DEFAULT_SCENARIO
    assert len(NAMES) == len(set(NAMES)) == 13 + 8 + 3 * 4
    assert NAMES == scenario_names()
    assert all(load_scenario(n).faults == () for n in LIBRARY_FILES)
    assert all(len(load_scenario(n).faults) == 1 for n in NAMES[len(LIBRARY_FILES):])


def test_library_files_match_the_directory():
    assert sorted(p.stem for p in SCENARIO_DIR.glob('*.yaml')) == sorted(LIBRARY_FILES)
    for stem in LIBRARY_FILES:
        text = (SCENARIO_DIR / f'{stem}.yaml').read_text()
        assert text.startswith('# '), f'{stem}.yaml needs a comment header'
        assert yaml.safe_load(text)['name'] == stem


def test_default_survey_is_as_specified():
    s = load_scenario('healthy_survey')
    assert s.vehicle == 'sailfish210'
    assert s.duration_s == 1200
    m = s.mission
    assert (m.kind, m.depth_m, m.speed_mps, m.leg_length_m, m.spacing_m) == (
        MissionKind.LAWNMOWER, 10, 2.0, 300, 40)
    assert s.environment.current.speed_mps == 0.1
    assert s.environment.waves.significant_height_m == 0
    assert s.rates == TopicRates() and s.topics == TopicNames()


def test_healthy_library_covers_its_manoeuvres():
    turns = load_scenario('healthy_turns').mission
    steps = [abs((b.heading_deg - a.heading_deg + 180) % 360 - 180)
             for a, b in zip(turns.schedule, turns.schedule[1:])]
    assert min(steps) >= 45 and max(steps) == 180
    assert {s.depth_m for s in turns.schedule} == {None}
    zigzag = load_scenario('healthy_zigzag').mission.zigzag
    assert zigzag == ZigZag(amplitude_deg=20, period_s=30)
    depths = [s.depth_m for s in load_scenario('healthy_depth_changes').mission.schedule]
    assert depths == [5, 20, 10, 30]
    rough = load_scenario('healthy_rough')
    assert rough.mission.depth_m == 5
    assert rough.environment.current == Current(speed_mps=0.4, direction_deg=120, variation_mps=0.1)
    assert (rough.environment.waves.significant_height_m, rough.environment.waves.peak_period_s) == (1.5, 8)
    mixed = load_scenario('healthy_mixed')
    assert mixed.duration_s == 3600
    assert mixed.environment.current.speed_mps == 0.2
    assert mixed.environment.waves.significant_height_m == 1.0
    schedule = mixed.mission.schedule
    assert len({s.heading_deg for s in schedule} - {None}) > 3
    assert len({s.depth_m for s in schedule} - {None}) > 3


def test_generated_deflection_scenarios():
    s = load_scenario('deflection_starboard_down')
    assert s.faults == (FaultSpec('starboard', FaultType.DEFLECTION, 300, offset_deg=-15),)
    assert s.duration_s == 600
    assert s.mission == load_scenario(DEFAULT_SCENARIO).mission
    for fin in FINS:
        for direction in Direction:
            name = f'deflection_{fin}_{direction.value}'
            try:
                sign = sign_of(fin, direction)
            except ValueError:
                assert name not in NAMES
                continue
            fault, = load_scenario(name).faults
            assert fault.direction is direction
            assert fault.offset_deg == 15 * sign
            assert fault.onset_s == 300


@pytest.mark.parametrize('prefix, kind', [
    ('jam', FaultType.JAM), ('blade_off', FaultType.BLADE_OFF), ('loe', FaultType.LOSS_OF_EFFECTIVENESS)])
def test_generated_fault_scenarios(prefix, kind):
    for fin in FINS:
        s = load_scenario(f'{prefix}_{fin}')
        fault, = s.faults
        assert (fault.fin, fault.type, fault.onset_s, s.duration_s) == (fin, kind, 300, 600)
        assert fault.loss == (0.5 if kind is FaultType.LOSS_OF_EFFECTIVENESS else None)
        assert fault.offset_deg is None and fault.direction is None


# --- round trips -----------------------------------------------------------------------------

@pytest.mark.parametrize('name', NAMES)
def test_to_dict_round_trips(name):
    scenario = load_scenario(name)
    data = scenario.to_dict()
    assert scenario_from_dict(data, 'dict') == scenario
    assert scenario_from_dict(json.loads(json.dumps(data)), 'json') == scenario


def test_round_trip_through_a_file_covers_every_field(tmp_path):
    scenario = Scenario(
        name='all', description='every field', vehicle='remus100', duration_s=700,
        mission=Mission(MissionKind.WAYPOINTS, speed_mps=1.5, depth_m=12, heading_deg=-30,
                        waypoints=((100, 0, 12), (100, -80.5, 20)), zigzag=ZigZag(10, 20),
                        acceptance_radius_m=5),
        environment=Environment(Current(0.3, 270, 0.05, 300), Waves(0.8, 6, 45, 16)),
        faults=(FaultSpec('top', 'jam', 100), FaultSpec('port', 'deflection', 50.5, offset_deg=-7.25),
                FaultSpec('bottom', 'loss_of_effectiveness', 0, loss=1)),
        rates=TopicRates(ahrs_hz=100, dvl_hz=1), topics=TopicNames(ahrs='imu/data'),
        start_depth_m=0)
    path = write(tmp_path, yaml.safe_dump(scenario.to_dict()))
    assert load_scenario(path) == scenario
    assert load_scenario(str(path)) == scenario


def test_to_truth_is_json_ready():
    truth = parse_fault('starboard:deflection:-15@120').to_truth()
    assert json.loads(json.dumps(truth)) == {
        'fin': 'starboard', 'type': 'deflection', 'onset_s': 120.0, 'offset_deg': -15.0,
        'loss': None, 'direction': 'down'}
    assert parse_fault('top:jam@60').to_truth()['direction'] is None


# --- --fault specs ---------------------------------------------------------------------------

@pytest.mark.parametrize('spec, expected', [
    ('starboard:deflection:-15@120', FaultSpec('starboard', FaultType.DEFLECTION, 120, offset_deg=-15)),
    ('top:deflection:15@0', FaultSpec('top', FaultType.DEFLECTION, 0, offset_deg=15)),
    ('bottom:deflection:-0.5@12.5', FaultSpec('bottom', FaultType.DEFLECTION, 12.5, offset_deg=-0.5)),
    ('port:deflection:40@1', FaultSpec('port', FaultType.DEFLECTION, 1, offset_deg=40)),
    ('top:jam@60', FaultSpec('top', FaultType.JAM, 60)),
    ('port:blade_off@60', FaultSpec('port', FaultType.BLADE_OFF, 60)),
    ('bottom:loss_of_effectiveness:0.5@90', FaultSpec('bottom', FaultType.LOSS_OF_EFFECTIVENESS, 90, loss=0.5)),
    ('starboard:loss_of_effectiveness:1@90', FaultSpec('starboard', FaultType.LOSS_OF_EFFECTIVENESS, 90, loss=1)),
    (' top : jam @ 60 ', FaultSpec('top', FaultType.JAM, 60)),
])
def test_parse_fault(spec, expected):
    assert parse_fault(spec) == expected


def test_parse_fault_directions():
    assert parse_fault('starboard:deflection:-15@120').direction is Direction.DOWN
    assert parse_fault('starboard:deflection:15@120').direction is Direction.UP
    assert parse_fault('port:deflection:-15@120').direction is Direction.DOWN
    assert parse_fault('top:deflection:-3@1').direction is Direction.PORT
    assert parse_fault('bottom:deflection:3@1').direction is Direction.STARBOARD


@pytest.mark.parametrize('spec, match', [
    ('left:jam@60', r"^--fault 'left:jam@60': unknown fin 'left'; fins are top, bottom, port, starboard$"),
    ('top:jamm@60', r"unknown fault type 'jamm' \(did you mean 'jam'\?\)"),
    ('top:jam', r"missing '@ONSET_S'"),
    ('top:jam@60@70', r"more than one '@'"),
    ('top@60', r'expected FIN:TYPE\[:VALUE\]@ONSET_S'),
    ('top:deflection:1:2@60', r'expected FIN:TYPE\[:VALUE\]@ONSET_S'),
    ('', r"missing '@ONSET_S'"),
    ('top:jam@', r"onset_s '' is not a number"),
    ('top:jam@soon', r"onset_s 'soon' is not a number"),
    ('top:jam@-5', r'onset_s must be >= 0'),
    ('top:jam@inf', r'onset_s must be a finite number'),
    ('top:deflection@120', r"offset in degrees \(value required\), e.g. 'top:deflection:15@120'"),
    ('top:deflection:@120', r"offset_deg '' is not a number"),
    ('top:deflection:nan@120', r'offset_deg must be a finite number'),
    ('top:deflection:0@120', r'offset_deg must be nonzero'),
    ('top:deflection:-41@120', r'offset_deg must be >= -40 and <= 40, got -41'),
    ('top:jam:5@60', r"a jam fault takes no value; write 'top:jam@60'"),
    ('port:blade_off:1@60', r"a blade_off fault takes no value"),
    ('port:loss_of_effectiveness@60', r'fraction of lift lost \(value required\)'),
    ('port:loss_of_effectiveness:0@60', r'loss must be > 0 and <= 1, got 0'),
    ('port:loss_of_effectiveness:1.5@60', r'loss must be > 0 and <= 1, got 1.5'),
])
def test_parse_fault_rejects(spec, match):
    with pytest.raises(ScenarioError, match=match) as info:
        parse_fault(spec)
    assert str(info.value).startswith(f'--fault {spec!r}: ')
    assert '\n' not in str(info.value)


faults = st.one_of(
    st.builds(FaultSpec, st.sampled_from(FINS), st.just(FaultType.DEFLECTION),
              st.floats(0, 86400), offset_deg=st.floats(-40, 40).filter(lambda x: x != 0)),
    st.builds(FaultSpec, st.sampled_from(FINS), st.sampled_from([FaultType.JAM, FaultType.BLADE_OFF]),
              st.floats(0, 86400)),
    st.builds(FaultSpec, st.sampled_from(FINS), st.just(FaultType.LOSS_OF_EFFECTIVENESS),
              st.floats(0, 86400), loss=st.floats(0, 1, exclude_min=True)),
)


@given(faults)
def test_to_spec_and_parse_fault_are_inverse(fault):
    assert parse_fault(fault.to_spec()) == fault


# --- validation of files ---------------------------------------------------------------------

BAD_FILES = [
    ('unknown fin', MINIMAL + 'faults:\n  - {fin: left, type: jam, onset_s: 60}\n',
     r"^scenario '.*my\.yaml': faults\[0\]\.fin: unknown fin 'left'; fins are top, bottom, port, starboard$"),
    ('negative duration', MINIMAL.replace('duration_s: 600', 'duration_s: -5'),
     r"^scenario '.*my\.yaml': duration_s: must be > 0 and <= 86400, got -5$"),
    ('duration over 24 h', MINIMAL.replace('duration_s: 600', 'duration_s: 90000'), r'duration_s: must be > 0 and <= 86400'),
    ('onset after end', MINIMAL + 'faults:\n  - {fin: top, type: jam, onset_s: 60}\n'
                                  '  - {fin: port, type: jam, onset_s: 900}\n',
     r'faults\[1\]\.onset_s: 900 is after the end of the mission \(600 s\)$'),
    ('onset at end', MINIMAL + 'faults:\n  - {fin: top, type: jam, onset_s: 600}\n',
     r'faults\[0\]\.onset_s: 600 is at the end of the mission'),
    ('unknown key', MINIMAL.replace('speed_mps', 'sped_mps'),
     r"mission\.sped_mps: unknown key \(did you mean 'speed_mps'\?\); known keys are kind, speed_mps, "),
    ('unknown top-level key', MINIMAL + 'duration: 5\n', r": duration: unknown key .*known keys are name, "),
    ('unknown nested key', MINIMAL + 'environment: {current: {speed: 1}}\n',
     r'environment\.current\.speed: unknown key'),
    ('missing key', 'duration_s: 60\nmission: {kind: lawnmower, depth_m: 10}\n',
     r'mission\.speed_mps: required key is missing'),
    ('missing mission', 'duration_s: 60\n', r': mission: required key is missing'),
    ('string for number', MINIMAL.replace('depth_m: 10', 'depth_m: deep'),
     r"mission\.depth_m: must be a number, got 'deep' \(a string\)"),
    ('quoted number', MINIMAL.replace('duration_s: 600', "duration_s: '600'"),
     r"duration_s: must be a number, got '600' \(a string\)"),
    ('bool for number', MINIMAL.replace('depth_m: 10', 'depth_m: true'),
     r'mission\.depth_m: must be a number, got true \(a boolean\)'),
    ('null for number', MINIMAL.replace('duration_s: 600', 'duration_s: null'),
     r'duration_s: must be a number, got null'),
    ('NaN', MINIMAL.replace('depth_m: 10', 'depth_m: .nan'), r'mission\.depth_m: must be a finite number, got nan'),
    ('inf', MINIMAL + 'environment: {waves: {significant_height_m: .inf}}\n',
     r'environment\.waves\.significant_height_m: must be a finite number'),
    ('float for integer', MINIMAL.replace('depth_m: 10', 'depth_m: 10, legs: 2.5'),
     r'mission\.legs: must be an integer, got 2.5'),
    ('two faults on one fin', MINIMAL + 'faults:\n  - {fin: top, type: jam, onset_s: 60}\n'
                                        '  - {fin: top, type: blade_off, onset_s: 90}\n',
     r"faults\[1\]\.fin: a second fault on fin 'top' \(first in faults\[0\]\); at most one fault per fin"),
    ('deflection without offset', MINIMAL + 'faults: [{fin: top, type: deflection, onset_s: 60}]\n',
     r'faults\[0\]\.offset_deg: a deflection needs its signed offset'),
    ('offset on a jam', MINIMAL + 'faults: [{fin: top, type: jam, onset_s: 60, offset_deg: 5}]\n',
     r'faults\[0\]\.offset_deg: only a deflection has an offset, not a jam fault'),
    ('loss on a deflection', MINIMAL + 'faults: [{fin: top, type: deflection, onset_s: 6, offset_deg: 5, loss: 1}]\n',
     r'faults\[0\]\.loss: only a loss_of_effectiveness fault has a loss'),
    ('unknown fault type', MINIMAL + 'faults: [{fin: top, type: stuck, onset_s: 60}]\n',
     r"faults\[0\]\.type: unknown fault type 'stuck'; fault types are deflection, loss_of_effectiveness, "),
    ('faults not a list', MINIMAL + 'faults: {fin: top}\n', r'faults: must be a list of faults, got a mapping'),
    ('fault not a mapping', MINIMAL + 'faults: [top]\n', r'faults\[0\]: must be a mapping'),
    ('bad topic name', MINIMAL + "topics: {dvl: '/dvl//twist'}\n",
     r"topics\.dvl: '/dvl//twist' is not a valid ROS 2 topic name"),
    ('duplicate topic', MINIMAL + "topics: {dvl: /ahrs/imu}\n",
     r"topics\.dvl: '/ahrs/imu' is already the topic of ahrs"),
    ('rate 0', MINIMAL + 'rates: {ahrs_hz: 0}\n', r'rates\.ahrs_hz: must be > 0 and <= 100, got 0$'),
    ('rate 500', MINIMAL + 'rates: {dvl_hz: 500}\n', r'rates\.dvl_hz: must be > 0 and <= 100, got 500$'),
    ('unknown mission kind', MINIMAL.replace('lawnmower', 'spiral'),
     r"mission\.kind: unknown mission kind 'spiral'; mission kinds are lawnmower, waypoints, schedule"),
    ('key of another kind', MINIMAL.replace('lawnmower', 'schedule').replace(
        'depth_m: 10', 'depth_m: 10, legs: 3, schedule: [{t_s: 0, depth_m: 3}]'),
     r"mission\.legs: only used when kind is 'lawnmower', not 'schedule'"),
    ('empty schedule', MINIMAL.replace('lawnmower', 'schedule'),
     r'mission\.schedule: a schedule mission needs at least one setpoint'),
    ('schedule not starting at 0', MINIMAL.replace('lawnmower', 'schedule').replace(
        'depth_m: 10', 'depth_m: 10, schedule: [{t_s: 5, depth_m: 3}]'),
     r'mission\.schedule\[0\]\.t_s: the first setpoint must be at 0, got 5'),
    ('schedule out of order', MINIMAL.replace('lawnmower', 'schedule').replace(
        'depth_m: 10', 'depth_m: 10, schedule: [{t_s: 0, depth_m: 3}, {t_s: 50, depth_m: 4}, {t_s: 50, depth_m: 5}]'),
     r'mission\.schedule\[2\]\.t_s: must be after schedule\[1\] \(50 s\), got 50'),
    ('empty setpoint', MINIMAL.replace('lawnmower', 'schedule').replace(
        'depth_m: 10', 'depth_m: 10, schedule: [{t_s: 0}]'),
     r'mission\.schedule\[0\]: a setpoint must set at least one of depth_m, heading_deg, speed_mps'),
    ('setpoint too deep', MINIMAL.replace('lawnmower', 'schedule').replace(
        'depth_m: 10', 'depth_m: 10, schedule: [{t_s: 0, depth_m: 301}]'),
     r'mission\.schedule\[0\]\.depth_m: must be >= 0 and <= 300, got 301'),
    ('waypoint missing depth', MINIMAL.replace('lawnmower', 'waypoints').replace(
        'depth_m: 10', 'depth_m: 10, waypoints: [{north_m: 1, east_m: 2}]'),
     r'mission\.waypoints\[0\]\.depth_m: required key is missing'),
    ('waypoints missing', MINIMAL.replace('lawnmower', 'waypoints'),
     r'mission\.waypoints: a waypoints mission needs at least one waypoint'),
    ('speed too high', MINIMAL.replace('speed_mps: 2.0', 'speed_mps: 5'),
     r'mission\.speed_mps: must be > 0 and <= 4, got 5'),
    ('two-line description', MINIMAL + 'description: "one\\ntwo"\n', r'description: must be a single line'),
    ('empty vehicle', MINIMAL + "vehicle: ''\n", r'vehicle: must not be empty'),
    ('not a mapping', '- duration_s: 600\n- mission: {}\n',
     r"^scenario '.*my\.yaml': the top level must be a mapping of keys to values, got a list$"),
    ('a bare string', 'healthy_survey\n', r'the top level must be a mapping of keys to values, got '),
    ('empty file', '# nothing\n', r"^scenario '.*my\.yaml': the file is empty$"),
    ('syntax error', 'duration_s: 600\nmission: {kind: lawnmower\n  speed_mps: 2\n',
     r"^scenario '.*my\.yaml': invalid YAML at line \d+, column \d+: "),
    ('bad indentation', 'duration_s: 600\n mission: 3\n', r'invalid YAML at line 2, column \d+'),
    ('duplicate key', 'duration_s: 600\nduration_s: 700\n', r"invalid YAML at line 2, column 1: duplicate key 'duration_s'"),
]


@pytest.mark.parametrize('text, match', [case[1:] for case in BAD_FILES], ids=[case[0] for case in BAD_FILES])
def test_bad_file_is_one_error_line_naming_the_field(tmp_path, text, match):
    path = write(tmp_path, text)
    message = load_error(path)
    assert message.startswith(f'scenario {str(path)!r}: ')
    assert re.search(match, message), message


def test_zigzag_and_yaml_1_2_floats(tmp_path):
    text = ('duration_s: 1.2e3\n'
            'mission: {kind: lawnmower, speed_mps: 2, depth_m: 1e1, zigzag: {amplitude_deg: 20, period_s: 30}}\n')
    scenario = load_scenario(write(tmp_path, text, 'ok.yaml'))
    assert scenario.duration_s == 1200
    assert scenario.mission.depth_m == 10
    assert scenario.mission.zigzag == ZigZag(20, 30)
    assert scenario.name == 'ok'
    bad = write(tmp_path, text.replace('amplitude_deg: 20', 'amplitude_deg: 0'))
    assert 'mission.zigzag.amplitude_deg: must be > 0 and <= 90, got 0' in load_error(bad)


def test_minimal_file_gets_the_defaults(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL))
    assert (s.name, s.description, s.vehicle, s.faults, s.start_depth_m) == ('mine', '', 'sailfish210', (), None)
    assert s.environment == Environment() and s.rates == TopicRates() and s.topics == TopicNames()
    assert isinstance(s.duration_s, float) and isinstance(s.mission.depth_m, float)


def test_scenario_from_dict_names_the_source():
    with pytest.raises(ScenarioError, match=r"^scenario 'cli': duration_s: must be > 0"):
        scenario_from_dict({'duration_s': 0, 'mission': {'kind': 'lawnmower', 'speed_mps': 1, 'depth_m': 1}}, 'cli')
    with pytest.raises(ScenarioError, match=r"^scenario 'cli': the top level must be a mapping"):
        scenario_from_dict([1, 2], 'cli')
    with pytest.raises(ScenarioError, match=r"scenario 'cli': 3: keys must be strings"):
        scenario_from_dict({3: 1}, 'cli')


# --- names and paths -------------------------------------------------------------------------

def test_unknown_name_suggests_close_matches():
    with pytest.raises(ScenarioError, match=r"^unknown scenario 'healty_survey' \(did you mean 'healthy_survey'"
                                            r".*\); run 'rudder-fd simulate --list' for the library$"):
        load_scenario('healty_survey')
    with pytest.raises(ScenarioError, match=r"^unknown scenario 'foo'; run 'rudder-fd simulate --list'"):
        load_scenario('foo')


def test_missing_or_wrong_files(tmp_path):
    with pytest.raises(ScenarioError, match=r"^scenario file 'nowhere/x.yaml' does not exist$"):
        load_scenario('nowhere/x.yaml')
    with pytest.raises(ScenarioError, match=r'does not exist'):
        load_scenario(tmp_path / 'absent.yml')
    with pytest.raises(ScenarioError, match=r'must be a .yaml or .yml file'):
        load_scenario(write(tmp_path, MINIMAL, 'my.json'))
    with pytest.raises(ScenarioError, match=r'is not a file'):
        load_scenario(tmp_path)
    (tmp_path / 'bin.yaml').write_bytes(b'\xff\xfe\x00')
    assert 'cannot be read' in load_error(tmp_path / 'bin.yaml')


# --- with_duration / with_faults -------------------------------------------------------------

def test_with_duration_revalidates_onsets():
    s = load_scenario('jam_top')
    longer = s.with_duration(900)
    assert longer.duration_s == 900 and longer.faults == s.faults
    assert s.duration_s == 600
    assert s.with_duration(300.5).duration_s == 300.5
    with pytest.raises(ScenarioError, match=r"^scenario 'jam_top': faults\[0\]\.onset_s: 300 is at the end "
                                            r"of the mission \(300 s\)$"):
        s.with_duration(300)
    with pytest.raises(ScenarioError, match=r"^scenario 'jam_top': duration_s: must be > 0"):
        s.with_duration(-1)
    with pytest.raises(ScenarioError, match=r'duration_s: must be a number'):
        s.with_duration('60')  # type: ignore[arg-type]


def test_with_faults_appends_and_revalidates():
    s = load_scenario('healthy_survey')
    extra = parse_fault('starboard:deflection:-15@300')
    both = s.with_faults([extra]).with_faults([parse_fault('top:jam@400')])
    assert both.faults == (extra, FaultSpec('top', FaultType.JAM, 400))
    assert s.faults == ()
    with pytest.raises(ScenarioError, match=r"^scenario 'healthy_survey': faults\[1\]\.fin: a second fault on "
                                            r"fin 'starboard'"):
        s.with_faults([extra, parse_fault('starboard:jam@10')])
    with pytest.raises(ScenarioError, match=r"faults\[0\]\.onset_s: 1300 is after the end of the mission \(1200 s\)"):
        s.with_faults([parse_fault('top:jam@1300')])
    with pytest.raises(ScenarioError, match=r'faults\[0\]: must be a FaultSpec'):
        s.with_faults(['top:jam@10'])  # type: ignore[list-item]


# --- records built in code -------------------------------------------------------------------

def test_records_validate_when_built_in_code():
    with pytest.raises(ScenarioError, match=r"^fin: unknown fin 'left'"):
        FaultSpec('left', FaultType.JAM, 1)
    with pytest.raises(ScenarioError, match=r'^type: unknown fault type'):
        FaultSpec('top', 'stuck', 1)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r'^speed_mps: must be >= 0'):
        Current(speed_mps=-1)
    with pytest.raises(ScenarioError, match=r'^components: must be an integer'):
        Waves(components=True)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r'^waypoints\[0\]: must be \(north_m, east_m, depth_m\)'):
        Mission(MissionKind.WAYPOINTS, 1, 1, waypoints=((1, 2),))  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"^schedule: only used when kind is 'schedule'"):
        Mission(MissionKind.LAWNMOWER, 1, 1, schedule=(Setpoint(0, depth_m=1),))
    assert FaultSpec('top', 'jam', 1).type is FaultType.JAM  # type: ignore[arg-type]
    assert Mission('schedule', 1, 1, schedule=[Setpoint(0, depth_m=1)]).schedule == (  # type: ignore[arg-type]
        Setpoint(0, depth_m=1),)
    assert dataclasses.is_dataclass(Scenario) and Scenario.__dataclass_params__.frozen  # type: ignore[attr-defined]


@pytest.mark.parametrize('name', [
    '/ahrs/imu', 'imu', 'imu/data_raw', '/a1/b_2', '_private/x', '/sim/rudder/angle'])
def test_valid_topic_names(name):
    assert check_topic_name(name) == name


@pytest.mark.parametrize('name', [
    '', '/', 'imu/', '/dvl//twist', '/1imu', '/a/2b', '/a__b', '/a b', '/a-b', 'a.b', '~/x', '//x', 5])
def test_invalid_topic_names(name):
    with pytest.raises(ScenarioError, match=r'^topics\.x: '):
        check_topic_name(name, 'topics.x')


def test_numbers_stay_exact():
    fault = parse_fault('port:deflection:-0.1@0.3')
    assert fault.offset_deg == -0.1 and fault.onset_s == 0.3
    assert math.copysign(1, fault.offset_deg) == -1


def test_errors_survive_pickling():
    import pickle

    with pytest.raises(ScenarioError) as info:
        Current(speed_mps=-1)
    copy = pickle.loads(pickle.dumps(info.value))
    assert isinstance(copy, ScenarioError) and str(copy) == str(info.value)


def test_the_envelope_training_missions_are_the_drawn_ones():
    """healthy_envelope_k.yaml is exactly what its seed draws (so the library file can be checked)."""
    from rudder_fd.evaluation.suite import envelope_scenario_yaml
    from rudder_fd.sim.scenario.library import SCENARIO_DIR

    for k in range(1, 7):
        assert (SCENARIO_DIR / f'healthy_envelope_{k}.yaml').read_text() == envelope_scenario_yaml(k)
        sc = load_scenario(f'healthy_envelope_{k}')
        turns = [s.heading_deg for s in sc.mission.schedule if s.heading_deg is not None]
        assert len(turns) >= 6 and sc.duration_s == 900
