"""The monitor node under hostile input over real DDS (issue 9): a flood, a rogue stamp, a loop.

One ``rudder-fd monitor --use-sim-time`` process, pinned to one core, serves the module; bags
are played into it by ``rudder-fd replay`` and this process listens, and plays the
misbehaving driver (:mod:`rudder_fd.bench.hostile`) itself. Isolation as in test_node_dds.py
(conftest.py: random ROS_DOMAIN_ID, localhost discovery, ROS_PYTHON_CHECK_FIELDS=1).
"""
from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
import rclpy.duration
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu

from dds_helpers import SpinningNode, cli, monitor_process, ros_session
from rudder_fd.bag.reader import open_bag
from rudder_fd.bench.hostile import Flood
from rudder_fd.chain.synchronizer import INPUTS
from rudder_fd.ros.monitor_node import FAULT_QOS
from rudder_fd.ros.status import read_fault_array

TASK = 'rudder_fd_monitor: Rudder fault monitor'
FLOOD_HZ = 2000.0
FLOOD_S = 15.0
MAX_DIAGNOSTICS_GAP_S = 2.5
ALL_SILENT = ','.join(INPUTS)


def _one_core() -> None:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('hostile_bags')
    out = {'healthy': root / 'healthy', 'deflection': root / 'deflection'}
    subprocess.run(cli('simulate', '--duration', '60', '--seed', '5', '--out', str(out['healthy'])),
                   check=True, capture_output=True)
    subprocess.run(cli('simulate', '--duration', '140', '--seed', '7', '--fault', 'starboard:deflection:-15@60',
                        '--out', str(out['deflection'])), check=True, capture_output=True)
    return out


class Listener(SpinningNode):
    """/rudder_fault and /diagnostics of the node, with wall arrival times; a sim-time clock."""

    def __init__(self) -> None:
        super().__init__(rclpy.create_node('hostile_listener',
                                           parameter_overrides=[Parameter('use_sim_time', value=True)]))
        self.reports: list[tuple[float, object]] = []
        self.diagnostics: list[tuple[float, int, str, dict[str, str]]] = []
        self.node.create_subscription(DiagnosticArray, '/rudder_fault', self._on_fault, FAULT_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 10)

    def _on_fault(self, msg) -> None:
        report = read_fault_array(msg)
        if report is not None:
            self.reports.append((time.monotonic(), report))

    def _on_diagnostics(self, msg) -> None:
        for s in msg.status:
            if s.name == TASK:
                self.diagnostics.append((time.monotonic(), s.level[0], s.message,
                                         {kv.key: kv.value for kv in s.values}))

    def spin(self, timeout: float) -> None:
        self.executor.spin_once(timeout_sec=timeout)


@pytest.fixture(scope='module')
def ros():
    with ros_session(Listener) as listener:
        yield listener


@pytest.fixture(scope='module')
def monitor(ros, tmp_path_factory):
    log = tmp_path_factory.mktemp('hostile_monitor') / 'monitor.log'
    with monitor_process(['--use-sim-time'], log, preexec_fn=_one_core) as proc:
        ros.spin_until(lambda: ros.diagnostics, 60, 'the monitor node')
        yield proc


def _start_replay(bag: Path, rate: float, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(cli('replay', str(bag), '--rate', str(rate), *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _finish(ros: Listener, proc: subprocess.Popen) -> None:
    ros.spin_until(lambda: proc.poll() is not None, 300, 'the replay')
    output = proc.stdout.read()
    assert proc.returncode == 0, output


def _state(report) -> str:
    return report.values.get('state', '')


def test_a_2khz_flood_on_one_input_leaves_the_node_sighted(ros, monitor, bags):
    """Diagnostics keep 1 Hz, no valid input is called stale, every bad message is counted, no fault."""
    start_r, start_d = len(ros.reports), len(ros.diagnostics)
    replay = _start_replay(bags['healthy'], 2.0)
    ros.spin_until(lambda: any(_state(r) == 'OK' for _, r in ros.reports[start_r:]), 60, 'OK before the flood')
    flood = Flood(ros.node, 'ahrs/imu', 'sensor_msgs/msg/Imu', FLOOD_HZ, seed=3)
    t0 = time.monotonic()
    took = flood.run(FLOOD_S, spin=ros.spin)
    t1 = time.monotonic()
    _finish(ros, replay)
    assert took < FLOOD_S + 1.0 and flood.sent == round(FLOOD_HZ * FLOOD_S)

    arrivals = [t for t, *_ in ros.diagnostics[start_d:] if t <= t1 + 1.0]
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
    assert arrivals and max(gaps) <= MAX_DIAGNOSTICS_GAP_S, max(gaps)
    during = [r for t, r in ros.reports[start_r:] if t0 <= t <= t1]
    assert during and {_state(r) for r in during} == {'OK'}, \
        sorted({(_state(r), r.values.get('stale_inputs'), r.message) for r in during})
    assert not [r for _, r in ros.reports[start_r:] if _state(r) in ('WARN', 'ERROR')]

    flooded = [(level, msg, v) for t, level, msg, v in ros.diagnostics[start_d:] if t0 + 2.0 <= t <= t1]
    assert flooded and all(v['misbehaving_inputs'] == 'ahrs' and level == 1 and 'ahrs (/ahrs/imu)' in msg
                           for level, msg, v in flooded), flooded[:2]
    assert all(float(v['ahrs.rate_hz']) > 0.5 * FLOOD_HZ for _, _, v in flooded)
    last = ros.diagnostics[-1][3]
    for reason in ('nonfinite', 'no_orientation', 'malformed', 'stamp_backwards', 'stamp_jump', 'stamp_future'):
        assert int(last.get(f'ahrs.dropped.{reason}', 0)) > 0, (reason, last)
    assert int(last['ahrs.dropped']) >= 0.95 * flood.sent       # best effort: DDS may lose a few
    assert last['resets'] == '0' and 'ahrs.time_jumps' not in last
    for kind in ('dvl', 'propeller', 'command', 'current'):
        assert last[f'{kind}.dropped'] == '0' and float(last[f'{kind}.drop_rate_hz']) == 0.0
    assert monitor.poll() is None


def test_one_rogue_old_stamp_keeps_the_fault_and_a_loop_still_resets(ros, monitor, bags):
    """A stamp 100 s in the past is dropped and counted; the looped bag resets, the fault is kept
    (re-checking) and found again."""
    bag = bags['deflection']
    start_r = len(ros.reports)
    replay = _start_replay(bag, 10.0)
    # the verdict may first be "type unresolved" (ERROR) for about a second: wait for the resolved one
    ros.spin_until(lambda: any(r.values.get('fin') == 'starboard' and _state(r) == 'WARN'
                               for _, r in ros.reports[start_r:]), 60, 'the deflection')
    before = ros.diagnostics[-1][3]          # counters of the whole module (the flood's drops too)
    resets = before['resets']                # the previous bag began at the same stamp: a jump
    rogue = ros.node.create_publisher(Imu, 'ahrs/imu', qos_profile_sensor_data)
    # best effort: a sample published before discovery has matched the monitor's reader is lost
    ros.spin_until(lambda: rogue.get_subscription_count() > 0, 10, "the monitor's match of the rogue publisher")
    msg = Imu()
    msg.orientation.w = 1.0
    msg.linear_acceleration.z = 9.81
    msg.header.stamp = (ros.node.get_clock().now() - rclpy.duration.Duration(seconds=100)).to_msg()
    rogue.publish(msg)
    t_rogue = time.monotonic()
    _finish(ros, replay)
    after = [r for t, r in ros.reports[start_r:] if t > t_rogue and r.values.get('stale_inputs') != ALL_SILENT]
    assert after and all(r.values['fin'] == 'starboard' and _state(r) == 'WARN' for r in after), \
        sorted({(_state(r), r.message) for r in after})
    ros.spin_until(lambda: ros.diagnostics[-1][0] > t_rogue + 1.0, 10, '/diagnostics after the rogue')
    values = ros.diagnostics[-1][3]
    jumps = int(values['ahrs.dropped.stamp_jump']) - int(before.get('ahrs.dropped.stamp_jump', 0))
    assert values['resets'] == resets and jumps == 1

    start_r = len(ros.reports)        # the bag again: every input jumps back 140 s together
    replay = _start_replay(bag, 10.0)
    _finish(ros, replay)
    reports = [r for _, r in ros.reports[start_r:]]
    # bag time from the reports' stamps: mission_time_s counts from the first stamp the node ever
    # accepted, which under load can lie seconds into the first bag of this module
    with open_bag(bag) as b:
        start_s = b.start_ns / 1e9
    first_jumped = next(i for i, r in enumerate(reports) if r.stamp_s - start_s < 100.0)
    kept = [r for r in reports[first_jumped:] if r.stamp_s - start_s < 30.0
            and r.values.get('stale_inputs') == '']
    assert kept and all(r.values['fin'] == 'starboard' and r.values['rechecking'] == 'true' for r in kept)
    assert any('re-checking' in r.message for r in kept)
    assert any(_state(r) == 'OK' for r in reports[first_jumped:])          # cleared by healthy evidence
    found = [r for r in reports if r.values.get('fin') == 'starboard' and r.values['rechecking'] == 'false'
             and r.stamp_s - start_s > 60.0]
    assert found, 'the deflection was not found again'
    ros.spin_until(lambda: int(ros.diagnostics[-1][3]['resets']) > int(resets), 10, 'the reset in /diagnostics')
