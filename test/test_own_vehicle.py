"""A user's own vehicle, end to end: train -> analyze -> node, with nothing of ours but the data.

The bags are made foreign on purpose: other topic names, a TwistStamped DVL, another
propeller joint name, fin commands as a Float64MultiArray in another fin order with the
vertical fins' signs reversed, and no fin current topic at all. The vehicle file lives
outside the package, the parameter file says the rest, and the node runs in a namespace.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from rudder_fd.cli import main

ORDER = ('port', 'starboard', 'top', 'bottom')            # the vehicle's array order
SIGNS = {'top': -1.0, 'bottom': -1.0, 'port': 1.0, 'starboard': 1.0}   # its vertical fins count the other way
TOPICS = {'ahrs': 'imu/data', 'dvl': 'auv/dvl', 'propeller': 'auv/thrusters', 'command': 'auv/fins/cmd'}


def make_foreign(src: Path, dst: Path) -> None:
    """Rewrite a simulated bag as another vehicle's driver stack would record it."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys.stores.ros2_jazzy import (builtin_interfaces__msg__Time as Time,
                                                   geometry_msgs__msg__Twist as Twist,
                                                   geometry_msgs__msg__TwistStamped as TwistStamped,
                                                   std_msgs__msg__Float64MultiArray as F64Array,
                                                   std_msgs__msg__MultiArrayLayout as Layout)

    from msg_adapters.convert import TYPESTORE
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.fins import FINS

    with open_bag(src) as bag, Writer(dst, version=8) as writer:
        conns = {
            '/ahrs/imu': writer.add_connection('/imu/data', 'sensor_msgs/msg/Imu', typestore=TYPESTORE),
            '/dvl/twist': writer.add_connection('/auv/dvl', 'geometry_msgs/msg/TwistStamped', typestore=TYPESTORE),
            '/thruster/state': writer.add_connection('/auv/thrusters', 'sensor_msgs/msg/JointState',
                                                     typestore=TYPESTORE),
            '/rudder/command': writer.add_connection('/auv/fins/cmd', 'std_msgs/msg/Float64MultiArray',
                                                     typestore=TYPESTORE),
        }
        for m in bag.messages(list(conns)):
            msg = m.msg
            if m.topic == '/dvl/twist':
                msg = TwistStamped(header=msg.header, twist=Twist(linear=msg.twist.twist.linear,
                                                                  angular=msg.twist.twist.angular))
            elif m.topic == '/thruster/state':
                msg.name = ['shaft']
            elif m.topic == '/rudder/command':
                angle = dict(zip((n.removeprefix('fin_') for n in msg.name), msg.position))
                assert set(angle) == set(FINS)
                msg = F64Array(layout=Layout(dim=[], data_offset=0),
                               data=np.array([SIGNS[f] * angle[f] for f in ORDER], dtype=np.float64))
            writer.write(conns[m.topic], m.t_ns, TYPESTORE.serialize_cdr(msg, conns[m.topic].msgtype))
        del Time
    truth = src / 'truth.json'
    if truth.is_file():
        (dst / 'truth.json').write_text(truth.read_text())


def params_yaml(path: Path, *, absolute: bool) -> Path:
    prefix = '/' if absolute else ''
    values = {'ahrs_topic': prefix + TOPICS['ahrs'], 'dvl_topic': prefix + TOPICS['dvl'],
              'dvl_type': 'geometry_msgs/msg/TwistStamped',
              'propeller_topic': prefix + TOPICS['propeller'], 'propeller_joint': 'shaft',
              'command_topic': prefix + TOPICS['command'], 'command_type': 'std_msgs/msg/Float64MultiArray',
              'fin_order': list(ORDER), 'fin_signs': [SIGNS[f] for f in ('top', 'bottom', 'port', 'starboard')],
              'current_topic': ''}
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return path


@pytest.fixture(scope='module')
def own(tmp_path_factory):
    """Foreign bags, a vehicle file outside the package, a parameter file and a model trained on them."""
    root = tmp_path_factory.mktemp('own')
    sims = {'h1': ['--scenario', 'healthy_combined', '--duration', '500', '--seed', '31'],
            'h2': ['--scenario', 'healthy_zigzag', '--duration', '500', '--seed', '32'],
            'fault': ['--scenario', 'healthy_survey', '--duration', '200', '--seed', '33',
                      '--fault', 'starboard:deflection:-15@100']}
    for name, args in sims.items():
        assert main(['simulate', *args, '--out', str(root / f'sim_{name}')]) == 0
        make_foreign(root / f'sim_{name}', root / name)
    vehicle = root / 'elsewhere' / 'my_auv.yaml'
    vehicle.parent.mkdir()
    from rudder_fd.vehicle import load_vehicle, template

    text = template(load_vehicle('sailfish210')).replace('name: sailfish210', 'name: my_auv')
    vehicle.write_text(text)
    params = params_yaml(root / 'my_auv_params.yaml', absolute=True)
    assert main(['train', '--vehicle', str(vehicle), '--params-file', str(params), '--bag', str(root / 'h1'),
                 '--bag', str(root / 'h2'), '--out', str(root / 'my_auv.pt'), '--epochs', '40', '--quiet']) == 0
    return root


def test_the_model_carries_the_users_vehicle_and_inputs(own):
    meta = json.loads((own / 'my_auv.json').read_text())
    assert meta['vehicle']['name'] == 'my_auv' and meta['vehicle']['fins']['x_m'] == -1.367
    assert meta['inputs'] == ['ahrs', 'dvl', 'propeller', 'command']
    assert meta['current_model'] is None and meta['allocation']['active'] == [False, True, True]


def test_analyze_reads_the_bag_as_the_parameter_file_says(own, capsys):
    out = own / 'analysis'
    assert main(['analyze', '--bag', str(own / 'fault'), '--model', str(own / 'my_auv.pt'), '--params-file',
                 str(own / 'my_auv_params.yaml'), '--out', str(out), '--no-figures']) == 0
    report = json.loads((out / 'report.json').read_text())
    assert report['inputs'] == ['ahrs', 'dvl', 'propeller', 'command']
    assert any('current' in c for c in report['checks_off'])
    # the fin and direction are right from the first event on; the type may open unresolved (a
    # blade near zero angle of attack looks lost for a moment) but it is never a wrong one
    events = report['events']
    assert all((e['fin'], e['direction']) == ('starboard', 'down') for e in events)
    assert all(e['type'] == 'deflection' or 'deflection' in e['candidates'] for e in events)
    assert 100.0 <= events[0]['t_detect_s']
    resolved = next(e for e in events if e['type'] != 'unresolved')
    assert resolved['type'] == 'deflection' and resolved['t_detect_s'] <= 106.0
    assert sum(report['dropped_messages'].values()) == 0
    # without the parameter file the node's defaults apply, and they do not fit: one line says why
    capsys.readouterr()
    assert main(['analyze', '--bag', str(own / 'fault'), '--model', str(own / 'my_auv.pt'),
                 '--out', str(own / 'x'), '--no-figures']) == 2
    err = capsys.readouterr().err
    assert err.startswith('ERROR: ') and err.count('\n') == 1 and 'current_topic' in err


def test_a_wrong_fin_sign_shows_as_the_wrong_direction(own, tmp_path):
    """The signs are applied offline as live: without them the vertical fins read mirrored."""
    params = yaml.safe_load((own / 'my_auv_params.yaml').read_text())
    params['/**']['ros__parameters']['fin_signs'] = [1.0, 1.0, 1.0, 1.0]
    bad = tmp_path / 'p.yaml'
    bad.write_text(yaml.safe_dump(params))
    from rudder_fd.bag.reader import open_bag
    from rudder_fd.bag.samples import BagSamples
    from rudder_fd.params import input_options, offline_settings
    from rudder_fd.samples import FinCommandSample

    def first_command(path):
        with open_bag(own / 'fault') as bag:
            return next(s for s in BagSamples(bag, input_options(offline_settings(path)))
                        if isinstance(s, FinCommandSample))

    good, raw = first_command(own / 'my_auv_params.yaml'), first_command(bad)
    assert good.angles[0] == -raw.angles[0] and good.angles[2] == raw.angles[2]


def _stop(node, executor, listener) -> int:
    """Stop the monitor subprocess and the listener's ROS; the monitor's exit code."""
    import rclpy

    node.terminate()
    code = node.wait(timeout=20)
    executor.shutdown()
    listener.destroy_node()
    rclpy.try_shutdown()
    return code


def test_a_namespaced_node_reads_and_publishes_in_its_namespace(own, tmp_path):
    rclpy = pytest.importorskip('rclpy')
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor

    from rudder_fd.ros.monitor_node import FAULT_QOS
    from rudder_fd.ros.status import read_fault_array

    params = params_yaml(tmp_path / 'relative.yaml', absolute=False)
    log = tmp_path / 'monitor.log'
    cli = [sys.executable, '-m', 'rudder_fd']
    with log.open('w') as sink:
        node = subprocess.Popen(cli + ['monitor', '--use-sim-time', '--model', str(own / 'my_auv.pt'),
                                       '--params-file', str(params), '-p', 'reorder_window_s:=1.0',
                                       '--ros-args', '-r', '__ns:=/auv1'], stdout=sink, stderr=subprocess.STDOUT)
    rclpy.init()
    listener = rclpy.create_node('own_vehicle_listener')
    executor = EventsExecutor()
    executor.add_node(listener)
    faults, diags = [], []
    listener.create_subscription(DiagnosticArray, '/auv1/rudder_fault',
                                 lambda m: faults.append(read_fault_array(m)), FAULT_QOS)
    listener.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)

    def spin_until(cond, timeout, what):
        deadline = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < deadline, f'timed out waiting for {what}; node log:\n{log.read_text()[-2000:]}'
            executor.spin_once(timeout_sec=0.05)

    try:
        remaps = [arg for kind, topic in TOPICS.items() for arg in ('--remap', f'/{topic}:=/auv1/{topic}')]
        replay = subprocess.Popen(cli + ['replay', str(own / 'fault'), '--rate', '20', '--wait-for-subscribers',
                                         '60', *remaps], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        spin_until(lambda: replay.poll() is not None, 300, 'the replay')
        assert replay.returncode == 0, replay.stdout.read()
        spin_until(lambda: any(r is not None and r.values.get('fault_type') == 'deflection' for r in faults), 30,
                   'a fault on /auv1/rudder_fault')
        spin_until(lambda: any(s.name.endswith('Rudder fault monitor') for d in diags for s in d.status), 10,
                   '/diagnostics')
    finally:
        code = _stop(node, executor, listener)
    assert code == 0, log.read_text()[-2000:]
    found = [r.values for r in faults if r is not None and r.values.get('fault_type')]
    assert all((v['fin'], v['direction']) == ('starboard', 'down') for v in found)
    assert 'deflection' in [v['fault_type'] for v in found]
    status = next(s for d in diags for s in d.status if s.name.endswith('Rudder fault monitor'))
    assert status.name == 'rudder_fd_monitor: Rudder fault monitor'
    values = {kv.key: kv.value for kv in status.values}
    assert values['ahrs.topic'] == '/auv1/imu/data' and 'current.topic' not in values
    assert 'current' in values['checks_off']


def test_the_shipped_parameter_file_reaches_a_namespaced_node_through_rcl(tmp_path):
    """``--ros-args --params-file`` (what ros2 launch passes) under a namespace: the shipped key
    ``/**/rudder_fd_monitor`` reaches the node; a bare node name would be ignored by rcl."""
    rclpy = pytest.importorskip('rclpy')
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor

    shipped = Path(__file__).resolve().parents[1] / 'config' / 'rudder_fd.yaml'
    params = tmp_path / 'params.yaml'
    text = shipped.read_text(encoding='utf-8')
    assert 'ahrs_topic: "ahrs/imu"' in text
    params.write_text(text.replace('ahrs_topic: "ahrs/imu"', 'ahrs_topic: "imu/data"'), encoding='utf-8')
    log = tmp_path / 'monitor.log'
    with log.open('w') as sink:
        node = subprocess.Popen([sys.executable, '-m', 'rudder_fd', 'monitor', '--ros-args', '-r', '__ns:=/auv2',
                                 '--params-file', str(params)], stdout=sink, stderr=subprocess.STDOUT)
    rclpy.init()
    listener = rclpy.create_node('params_listener')
    executor = EventsExecutor()
    executor.add_node(listener)
    diags = []
    listener.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    try:
        deadline = time.monotonic() + 60
        while not any(s.name.endswith('Rudder fault monitor') for d in diags for s in d.status):
            assert node.poll() is None and time.monotonic() < deadline, log.read_text()[-2000:]
            executor.spin_once(timeout_sec=0.05)
    finally:
        code = _stop(node, executor, listener)
    assert code == 0, log.read_text()[-2000:]
    status = next(s for d in diags for s in d.status if s.name.endswith('Rudder fault monitor'))
    values = {kv.key: kv.value for kv in status.values}
    assert values['ahrs.topic'] == '/auv2/imu/data'
