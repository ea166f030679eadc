"""The monitor node over real DDS, across processes: replayed bags give analyze's events.

One ``rudder-fd monitor --use-sim-time`` process serves the whole module; each bag is
played into it by a ``rudder-fd replay`` process at 20x, and this process listens to
``/rudder_fault`` and ``/diagnostics`` like ``rudder-fd echo`` would. Every bag starts at the
same stamp, so each new bag is also a clock jump backwards for the node (a looped bag).
Isolation: conftest.py sets a random ROS_DOMAIN_ID, localhost discovery and
ROS_PYTHON_CHECK_FIELDS=1; the subprocesses inherit them.
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray

from dds_helpers import SpinningNode, cli, monitor_process, ros_session
from rudder_fd.analysis import analyze_bag
from rudder_fd.bag.reader import open_bag
from rudder_fd.ros.monitor_node import FAULT_QOS
from rudder_fd.ros.status import read_fault_array
from rudder_fd.chain.synchronizer import INPUTS

RATE = 20.0
# (name, simulate arguments): 140-160 s missions with the fault early enough to be found
BAGS = {
    'deflection': ['--duration', '140', '--seed', '7', '--fault', 'starboard:deflection:-15@100'],
    'blade_off': ['--duration', '140', '--seed', '7', '--fault', 'port:blade_off@100'],
    'jam': ['--duration', '160', '--seed', '7', '--fault', 'top:jam@120'],
    'healthy': ['--duration', '140', '--seed', '7'],
}
ALL_SILENT = ','.join(INPUTS)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('node_bags')
    out = {}
    for name, args in BAGS.items():
        path = root / name
        subprocess.run(cli('simulate', *args, '--out', str(path)), check=True, capture_output=True)
        out[name] = path
    return out


class Listener(SpinningNode):
    """/rudder_fault and /diagnostics of the node under test, collected by spinning."""

    def __init__(self) -> None:
        super().__init__(rclpy.create_node('test_listener'))
        self.reports = []
        self.diagnostics = []
        self.node.create_subscription(DiagnosticArray, '/rudder_fault', self._on_fault, FAULT_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 10)

    def _on_fault(self, msg):
        report = read_fault_array(msg)
        if report is not None:
            self.reports.append(report)


@pytest.fixture(scope='module')
def ros():
    with ros_session(Listener) as listener:
        yield listener


@pytest.fixture(scope='module')
def monitor(ros, tmp_path_factory):
    log = tmp_path_factory.mktemp('monitor') / 'monitor.log'
    with monitor_process(['--use-sim-time', '-p', 'reorder_window_s:=1.0'], log) as proc:
        yield proc


def _replay(ros: Listener, bag: Path, *extra: str) -> None:
    """Play ``bag`` into the node and spin until the replay ends."""
    proc = subprocess.Popen(cli('replay', str(bag), '--rate', str(RATE), '--wait-for-subscribers', '60',
                                 *extra),   # the simulator's truth topics are not played: no one to wait for
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ros.spin_until(lambda: proc.poll() is not None, 300, f'the replay of {bag.name}')
    output = proc.stdout.read()
    assert proc.returncode == 0, output


def _play_and_settle(ros: Listener, bag: Path, *extra: str) -> list:
    """Replay, then wait for the watchdog's all-silent STALE (the node has drained its queue)."""
    start = len(ros.reports)
    _replay(ros, bag, *extra)
    _settle(ros)
    return ros.reports[start:]


def _settle(ros: Listener) -> None:
    """Wait for the watchdog's STALE of every input published after the replay ended."""
    ended = len(ros.reports)
    ros.spin_until(lambda: any(r.values.get('stale_inputs') == ALL_SILENT for r in ros.reports[ended:]),
                   30, 'STALE of every input after the replay')


def _events(reports) -> list[tuple[str, str, str | None, float]]:
    """Distinct faults in the order the node announced them: (type, fin, direction, detect stamp)."""
    out = []
    for r in reports:
        v = r.values
        if not v.get('fault_type') or v.get('stale_inputs') == ALL_SILENT or v.get('rechecking') == 'true':
            continue                    # the last fault of the previous bag (watchdog STALE, or kept re-checking)
        ev = (v['fault_type'], v['fin'], v['direction'] or None, float(v['detect_stamp']))
        if not out or out[-1][:3] != ev[:3] or abs(out[-1][3] - ev[3]) > 1e-3:
            out.append(ev)
    return out


@pytest.mark.parametrize('name', list(BAGS))
def test_replayed_bag_gives_the_events_of_analyze(name, bags, ros, monitor):
    bag = bags[name]
    offline = analyze_bag(bag, figures=False).report['events']
    with open_bag(bag) as b:
        origin_s = b.time_origin_ns / 1e9
    reports = _play_and_settle(ros, bag)
    online = _events(reports)
    assert [e[:3] for e in online] == [(e['type'], e['fin'], e['direction']) for e in offline], \
        (online, offline, [(r.stamp_s, r.level_name, r.values) for r in reports[:4]])
    for got, want in zip(online, offline):
        assert abs((got[3] - origin_s) - want['t_detect_s']) <= 1.0, (got, want)
    if name == 'healthy':
        assert online == []
        # the previous bag's fault is kept, re-checking, until clear_s of healthy ticks clear it
        assert {r.level_name for r in reports if r.values.get('rechecking') != 'true'} <= {'OK', 'STALE'}
    else:
        assert online, f'{name}: no fault announced'
    assert monitor.poll() is None, 'the monitor died'


def test_diagnostics_follow_sim_time_and_count_inputs(ros, monitor, bags):
    _play_and_settle(ros, bags['healthy'], '--duration', '30')
    start = len(ros.diagnostics)
    ros.spin_until(lambda: len(ros.diagnostics) > start, 10, '/diagnostics')
    last = ros.diagnostics[-1]
    status, *fins = last.status
    assert status.name == 'rudder_fd_monitor: Rudder fault monitor'
    # one status per fin too, for diagnostic_aggregator (config/diagnostic_analyzers.yaml)
    assert [f.name for f in fins] == [f'rudder_fd_monitor: fin {fin}' for fin in ('top', 'bottom', 'port', 'starboard')]
    assert all(f.hardware_id == status.hardware_id for f in fins)
    values = {kv.key: kv.value for kv in status.values}
    for kind in INPUTS:
        # each bag starts at the same stamp: the first messages of a replay may come before its
        # /clock and are dropped as a jump not yet confirmed (stamp_jump); nothing else is dropped
        dropped = int(values[f'{kind}.dropped'])
        assert int(values[f'{kind}.received']) > 0 and dropped == int(values.get(f'{kind}.dropped.stamp_jump', 0))
        assert dropped <= 0.01 * int(values[f'{kind}.received'])
    assert float(values['latency_ms_p99']) > 0
    # use_sim_time: the header follows the replayed /clock (the bags start 2026-01-01), not the wall clock
    with open_bag(bags['healthy']) as b:
        start_s, end_s = b.start_ns / 1e9, b.end_ns / 1e9
    assert start_s - 1 <= last.header.stamp.sec <= end_s + 1


def test_a_silent_input_gives_stale_naming_it_then_recovery(ros, monitor, bags):
    bag = bags['healthy']
    start = len(ros.reports)
    _replay(ros, bag, '--duration', '40')
    _replay(ros, bag, '--start', '40', '--duration', '20', '--exclude', '/dvl/twist')
    _replay(ros, bag, '--start', '60', '--duration', '30')
    _settle(ros)
    reports = [r for r in ros.reports[start:] if r.values.get('stale_inputs') != ALL_SILENT]
    states = [(r.values['state'], r.values['stale_inputs'], float(r.values['mission_time_s'])) for r in reports]
    dvl_stale = [s for s in states if s[:2] == ('STALE', 'dvl') and s[2] > 5.0]   # not the start (DVL 5 Hz)
    assert dvl_stale, states
    assert all(44.5 <= t <= 61.0 for _, _, t in dvl_stale), dvl_stale
    assert 'no data from dvl' in next(r.message for r in reports if r.values['stale_inputs'] == 'dvl')
    after = [s for s in states if s[2] > dvl_stale[-1][2]]
    assert any(s[0] == 'OK' for s in after), f'no recovery after the DVL came back: {after}'
    assert not any(r.values['fault_type'] for r in reports), 'a silent input raised a fault'


@pytest.mark.parametrize('args, match', [
    (['--model', 'no/such/model.pt'], "model 'no/such/model.pt' does not exist"),
    (['-p', 'publish_rate_hz:=500.0'], r'publish_rate_hz must be in \[0.1, 50.0\]'),
    (['--ros-args', '-p', 'qos_depth:=0'], 'qos_depth'),
    (['--ros-args', '-p', 'ahrs_topc:=/imu'], "unknown parameter"),
])
def test_bad_setup_stops_the_node_with_one_line(args, match, tmp_path):
    proc = subprocess.run(cli('monitor', *args), capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONWARNINGS='ignore'))
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith('ERROR: '), proc.stderr
    import re

    assert re.search(match, lines[0]), lines[0]


def test_parameters_are_checked_when_set_at_run_time(ros, monitor):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(ros.node, 'rudder_fd_monitor')
    ros.spin_until(lambda: client.services_are_ready(), 30, 'the parameter services of the node')

    def set_one(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        ros.spin_until(future.done, 30, f'setting {name}')
        return future.result().results[0]

    refused = set_one('publish_rate_hz', 500.0)
    assert not refused.successful and 'publish_rate_hz' in refused.reason
    read_only = set_one('detector', 'persistence')
    assert not read_only.successful
    assert set_one('hardware_id', 'auv9').successful
    start = len(ros.diagnostics)
    ros.spin_until(lambda: any(s.hardware_id == 'auv9' for d in ros.diagnostics[start:] for s in d.status),
                   10, 'a /diagnostics status with the new hardware_id')
    assert set_one('hardware_id', 'auv').successful
