"""The node's parameter table, parameter files, the /rudder_fault layout and echo lines (no DDS)."""
from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from rudder_fd.chain.diagnosis import ACTION, FaultEvent, FaultLevel
from rudder_fd.chain.monitor import Diagnosis, Status
from rudder_fd.ros import status as st
from rudder_fd.ros.echo import format_report
from rudder_fd.params import SPECS, ParamError, defaults, load_params_file, settings_from, yaml_text

REPO = Path(__file__).resolve().parent.parent
NAN4 = (math.nan,) * 4


def test_shipped_parameter_file_is_the_table(tmp_path):
    shipped = REPO / 'config' / 'rudder_fd.yaml'
    assert shipped.read_text(encoding='utf-8') == yaml_text(), 'regenerate config/rudder_fd.yaml from params.py'
    assert load_params_file(shipped) == defaults()


def test_every_parameter_default_passes_its_own_check():
    for spec in SPECS:
        assert spec.check(spec.default) == spec.default


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'p.yaml'
    path.write_text(text, encoding='utf-8')
    return path


@pytest.mark.parametrize('body, match', [
    ('ahrs_topc: /imu', "unknown parameter 'ahrs_topc'"),
    ('publish_rate_hz: 500.0', r'publish_rate_hz must be in \[0.1, 50.0\]'),
    ('detector: majority', 'detector must be one of cusum, persistence'),
    ('qos_depth: 2.5', 'qos_depth must be an integer'),
    ('fin_order: [top, top, port, starboard]', 'fin_order must name each of'),
    ('fin_signs: [1, 1, 2, 1]', 'fin_signs: each value must be one of'),
    ('publish_signals: 1', 'publish_signals must be true or false'),
    ('timeout_dvl_s: .nan', 'timeout_dvl_s must be finite'),
])
def test_bad_parameter_file_gives_one_line_naming_the_key(tmp_path, body, match):
    path = _write(tmp_path, f'/**:\n  ros__parameters:\n    {body}\n')
    with pytest.raises(ParamError, match=match) as info:
        load_params_file(path)
    assert '\n' not in str(info.value) and str(path) in str(info.value)


def test_parameter_file_shapes(tmp_path):
    with pytest.raises(ParamError, match='not valid YAML'):
        load_params_file(_write(tmp_path, 'a: [\n'))
    with pytest.raises(ParamError, match="no entry for node 'rudder_fd_monitor'"):
        load_params_file(_write(tmp_path, 'other_node:\n  ros__parameters:\n    x: 1\n'))
    with pytest.raises(ParamError, match="has no 'ros__parameters'"):
        load_params_file(_write(tmp_path, 'rudder_fd_monitor:\n  params:\n    x: 1\n'))
    with pytest.raises(ParamError, match='No such file'):
        load_params_file(tmp_path / 'missing.yaml')
    # an int where a float is expected is fine; namespaced node names match
    got = load_params_file(_write(tmp_path, '/auv1/rudder_fd_monitor:\n  ros__parameters:\n    clear_s: 10\n'))
    assert got == {'clear_s': 10.0} and isinstance(got['clear_s'], float)


def test_settings_refuse_two_inputs_on_one_topic():
    with pytest.raises(ParamError, match='same topic /imu'):
        settings_from({'ahrs_topic': '/imu', 'dvl_topic': '/imu'})


def test_launch_file_runs_the_installed_monitor_with_the_config():
    text = (REPO / 'launch' / 'rudder_fd.launch.py').read_text(encoding='utf-8')
    tree = ast.parse(text)
    assert any(isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description' for n in tree.body)
    assert "executable='monitor'" in text and "'rudder_fd.yaml'" in text
    setup = (REPO / 'setup.py').read_text(encoding='utf-8')
    assert "'monitor = rudder_fd.ros.monitor_node:main'" in setup
    # nothing in the package imports launch (it is not installed here)
    for path in (REPO / 'rudder_fd').rglob('*.py'):
        assert 'import launch' not in path.read_text(encoding='utf-8'), path


def _diag(status, fault=None, stale=(), t=312.5):
    return Diagnosis(t, status, fault, stale, (0.01, -0.02, 0.3, 0.04), (0.05, 0.06, 0.7, 0.08))


def _records(diag):
    return st.fault_records(diag, hardware_id='auv7', stamp_of=lambda t: 1767225600.0 + t)


def test_fault_records_warn_on_the_faulty_fin_only():
    fault = FaultEvent.make('deflection', 'starboard', 302.4, 'down', -14.6)
    recs = _records(_diag(Status.WARN, fault))
    assert [r.name for r in recs] == ['rudder_fault', 'fin/top', 'fin/bottom', 'fin/port', 'fin/starboard']
    assert [r.level for r in recs] == [st.WARN, st.OK, st.OK, st.OK, st.WARN]
    assert all(r.hardware_id == 'auv7' for r in recs)
    v = dict(recs[0].values)
    assert (v['state'], v['fault_level'], v['fault_type'], v['fin'], v['direction']) == \
        ('WARN', 'Small', 'deflection', 'starboard', 'down')
    assert v['offset_deg'] == '-14.60' and v['t_detect_s'] == '302.400'
    assert v['detect_stamp'] == '1767225902.400' and v['action'] == ACTION[FaultLevel.SMALL]
    assert v['residual_roll'] == '-0.02' and v['threshold_yaw_rate'] == '0.08'
    assert recs[0].message == ('starboard fin deflected about 15 deg down (Small fault): '
                               'continue to work and wait for the emergent cooperation')


def test_fault_records_error_and_stale_and_warmup():
    jam = FaultEvent.make('jam', 'top', 145.8)
    recs = _records(_diag(Status.ERROR, jam))
    assert recs[0].level == st.ERROR and recs[1].level == st.ERROR and recs[2].level == st.OK
    assert dict(recs[0].values)['fault_level'] == 'Large'
    stale = _records(Diagnosis(50.0, Status.STALE, None, ('dvl',), NAN4, NAN4))
    assert {r.level for r in stale} == {st.STALE}
    assert stale[0].message == 'no data from dvl: no diagnosis'
    assert dict(stale[0].values)['stale_inputs'] == 'dvl' and dict(stale[0].values)['residual_pitch'] == 'nan'
    warm = _records(Diagnosis(1.0, Status.WARMUP, None, (), NAN4, NAN4))
    assert warm[0].level == st.STALE and 'warming up' in warm[0].message


def test_fault_array_round_trip_and_echo_line():
    fault = FaultEvent.make('blade_off', 'port', 102.9)
    diag = _diag(Status.ERROR, fault, t=103.0)
    from builtin_interfaces.msg import Time

    msg = st.diagnostic_array(_records(diag), Time(sec=1767225703, nanosec=0))
    assert msg.status[0].level == b'\x02'            # rclpy: levels are bytes
    report = st.read_fault_array(msg)
    assert report.level_name == 'ERROR' and report.values['fin'] == 'port'
    assert report.key() == ('ERROR', 'blade_off', 'port', '', '')
    line = format_report(report)
    assert line.startswith('2026-01-01 00:01:43.0') and '+103.0 s' in line and 'ERROR' in line
    assert 'port fin lost its blade (Middle fault): continue to work and let the AUV surface using the thrusters' in line


def test_echo_line_before_any_time():
    report = st.FaultReport(0.0, st.STALE, 'no data from ahrs: no diagnosis', {'mission_time_s': 'nan'})
    assert format_report(report).startswith('(no time yet)') and 'STALE' in format_report(report)
