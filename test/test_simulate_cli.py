"""``rudder-fd simulate`` as a user runs it: bags on disk, truth.json, bad input, determinism."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from rosbags.rosbag2 import Reader

from rudder_fd.cli import main


def _simulate(tmp_path, name, *extra):
    out = tmp_path / name
    code = main(['simulate', '--duration', '30', '--seed', '1', '--out', str(out), *extra])
    return code, out


def test_list_shows_the_library(capsys):
    assert main(['simulate', '--list']) == 0
    text = capsys.readouterr().out
    for name in ('healthy_survey', 'healthy_mixed', 'deflection_starboard_down', 'jam_top',
                 'blade_off_port', 'loe_bottom'):
        assert name in text


def test_simulate_writes_a_complete_bag_with_truth(tmp_path, capsys):
    code, out = _simulate(tmp_path, 'bag', '--fault', 'starboard:deflection:-15@10', '--fault', 'top:jam@20')
    assert code == 0
    assert 'wrote' in capsys.readouterr().out
    truth = json.loads((out / 'truth.json').read_text())
    faults = {f['fin']: f for f in truth['faults']}
    assert faults['starboard']['type'] == 'deflection'
    assert faults['starboard']['offset_deg'] == -15.0
    assert faults['starboard']['direction'] == 'down'
    assert faults['starboard']['onset_s'] == 10.0
    assert faults['top']['type'] == 'jam' and 'jam_angle_deg' in faults['top']
    assert truth['seed'] == 1 and truth['vehicle'] == 'sailfish210'
    with Reader(out) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        assert all(c.msgdef.data for c in reader.connections)
    assert counts['/ahrs/imu'] == 1500 and counts['/rudder/current'] == 600
    assert counts['/rudder/command'] == 300 and counts['/thruster/state'] == 300
    assert types == {'/ahrs/imu': 'sensor_msgs/msg/Imu',
                     '/dvl/twist': 'geometry_msgs/msg/TwistWithCovarianceStamped',
                     '/thruster/state': 'sensor_msgs/msg/JointState',
                     '/rudder/command': 'sensor_msgs/msg/JointState',
                     '/rudder/current': 'sensor_msgs/msg/JointState',
                     '/sim/ground_truth': 'nav_msgs/msg/Odometry',
                     '/sim/rudder/angle': 'sensor_msgs/msg/JointState'}
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag']


def test_same_seed_gives_the_same_bag_bytes(tmp_path):
    # the bag's name is recorded inside it, so compare bags of one name in two folders
    for folder in ('a', 'b'):
        (tmp_path / folder).mkdir()
        assert _simulate(tmp_path / folder, 'run', '--scenario', 'healthy_rough')[0] == 0
    a = (tmp_path / 'a' / 'run' / 'run.mcap').read_bytes()
    assert a == (tmp_path / 'b' / 'run' / 'run.mcap').read_bytes()
    assert (tmp_path / 'a' / 'run' / 'metadata.yaml').read_text() == (tmp_path / 'b' / 'run' / 'metadata.yaml').read_text()
    (tmp_path / 'c').mkdir()
    assert _simulate(tmp_path / 'c', 'run', '--scenario', 'healthy_rough', '--seed', '2')[0] == 0
    assert (tmp_path / 'c' / 'run' / 'run.mcap').read_bytes() != a


def test_sqlite3_storage(tmp_path):
    code, out = _simulate(tmp_path, 'sq', '--storage', 'sqlite3')
    assert code == 0
    assert (out / 'sq.db3').is_file()
    with Reader(out) as reader:
        assert reader.message_count > 2000


@pytest.mark.parametrize('args, message', [
    (['--scenario', 'healthy_survy'], "unknown scenario 'healthy_survy'"),
    (['--fault', 'left:jam@10'], "unknown fin 'left'"),
    (['--fault', 'top:jam@100'], 'onset_s'),
    (['--fault', 'top:deflection@10'], 'deflection'),
    (['--duration', '-5'], 'duration_s'),
    (['--vehicle', 'nautilus'], "unknown vehicle 'nautilus'"),
])
def test_bad_input_is_one_line_and_leaves_no_bag(tmp_path, capsys, args, message):
    out = tmp_path / 'bag'
    code = main(['simulate', '--duration', '30', '--out', str(out), *args])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith('ERROR: ') and err.count('\n') == 1
    assert message in err
    assert list(tmp_path.iterdir()) == []


def test_bad_scenario_and_vehicle_files(tmp_path, capsys):
    scen = tmp_path / 'scen.yaml'
    scen.write_text('duration_s: 60\nmission: {kind: lawnmower, speed_mps: 2, depth_m: 10}\n'
                    'faults: [{fin: rudder, type: jam, onset_s: 10}]\n')
    assert main(['simulate', '--scenario', str(scen), '--out', str(tmp_path / 'x')]) == 2
    assert 'faults[0].fin' in capsys.readouterr().err
    veh = tmp_path / 'veh.yaml'
    veh.write_text('name: v\nhull: {mass_kg: 1}\n')
    assert main(['simulate', '--vehicle', str(veh), '--duration', '10', '--out', str(tmp_path / 'y')]) == 2
    assert "vehicle 'veh.yaml'" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['scen.yaml', 'veh.yaml']


def test_existing_output_needs_force(tmp_path, capsys):
    assert _simulate(tmp_path, 'bag')[0] == 0
    first = (tmp_path / 'bag' / 'truth.json').read_text()
    assert _simulate(tmp_path, 'bag')[0] == 2
    assert 'exists' in capsys.readouterr().err
    assert _simulate(tmp_path, 'bag', '--force', '--seed', '3')[0] == 0
    assert json.loads((tmp_path / 'bag' / 'truth.json').read_text())['seed'] == 3
    assert first != (tmp_path / 'bag' / 'truth.json').read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag']


def test_exit_code_and_stderr_from_a_real_process(tmp_path):
    proc = subprocess.run([sys.executable, '-m', 'rudder_fd', 'simulate', '--scenario', 'nope',
                           '--out', str(tmp_path / 'b')], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("ERROR: unknown scenario 'nope'")
    assert len(proc.stderr.strip().splitlines()) == 1


def test_vehicle_command_prints_the_table(capsys):
    assert main(['vehicle', 'remus100']) == 0
    text = capsys.readouterr().out
    assert 'fault-moment table' in text and 'turning circle' in text
    assert text.count(' starboard ') >= 2
