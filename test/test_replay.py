"""``rudder-fd replay`` over real DDS: bytes, order, /clock, offered QoS, counts, loop, Ctrl-C.

A 20 s simulated bag is replayed by a ``python -m rudder_fd replay`` subprocess; this
process subscribes (raw) to every topic and /clock and spins an executor until what it
waits for has arrived, with a timeout. The domain is the random one of conftest.py.
"""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from rudder_fd.bag.reader import QosSummary, open_bag
from rudder_fd.cli import main
from rudder_fd.errors import BagError
from rudder_fd.ros.replay import (
    ReplayError,
    ReplayOptions,
    clock_cdr,
    message_class,
    parse_remap,
    qos_profile,
    schedule,
)

REPO = Path(__file__).resolve().parents[1]
RELIABLE_TOPICS = ('/rudder/command', '/sim/ground_truth')
BEST_EFFORT_TOPIC = '/ahrs/imu'
RATE = 20.0  # the 20 s bag plays in about 1 s
WAIT_S = 30.0  # timeout of every wait on DDS (s)
CLOCK_SLACK_NS = 1_000_000_000  # bag time the first/last best-effort /clock may miss (ns)


@dataclass(frozen=True)
class Recorded:
    """The bag as the tests expect it back: raw messages per topic, counts, QoS, times."""

    path: Path
    raw: dict[str, list[bytes]]
    stamps: dict[str, list[int]]
    types: dict[str, str]
    qos: dict[str, QosSummary]
    start_ns: int
    end_ns: int


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    path = tmp_path_factory.mktemp('replay') / 'bag'
    assert main(['simulate', '--duration', '20', '--seed', '3', '--out', str(path)]) == 0
    raw: dict[str, list[bytes]] = {}
    stamps: dict[str, list[int]] = {}
    with open_bag(path) as b:
        for conn, t_ns, data in b.raw_messages(b.topics):
            raw.setdefault(conn.topic, []).append(bytes(data))
            stamps.setdefault(conn.topic, []).append(t_ns)
        return Recorded(path, raw, stamps, {t: s.msgtype for t, s in b.topics.items()},
                        {t: s.qos[0] for t, s in b.topics.items()}, b.start_ns, b.end_ns)


@dataclass
class Listener:
    """A node subscribing raw to every topic of the bag and to /clock, in its own context."""

    context: Context
    node: Node
    executor: Executor
    received: dict[str, list[bytes]] = field(default_factory=dict)
    clock_ns: list[int] = field(default_factory=list)

    def spin_until(self, condition: Callable[[], bool], timeout_s: float = WAIT_S) -> bool:
        """Spin until ``condition()`` holds or ``timeout_s`` passes; return ``condition()``."""
        deadline = time.monotonic() + timeout_s
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def clear(self) -> None:
        self.received = {topic: [] for topic in self.received}
        self.clock_ns = []


@pytest.fixture(scope='module')
def listener(bag: Recorded) -> Iterator[Listener]:
    context = Context()
    rclpy.init(context=context)
    node = Node('test_replay_listener', context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    lis = Listener(context, node, executor, received={t: [] for t in bag.raw})

    def keep(topic: str) -> Callable[[bytes], None]:
        return lambda data: lis.received[topic].append(data)

    for topic, msgtype in bag.types.items():
        reliability = (ReliabilityPolicy.RELIABLE if bag.qos[topic].reliability == 'reliable'
                       else ReliabilityPolicy.BEST_EFFORT)
        node.create_subscription(message_class(msgtype, topic), topic, keep(topic),
                                 QoSProfile(depth=10_000, reliability=reliability), raw=True)

    def on_clock(data: bytes) -> None:
        stamp = deserialize_message(data, Clock).clock
        lis.clock_ns.append(stamp.sec * 1_000_000_000 + stamp.nanosec)

    node.create_subscription(Clock, '/clock', on_clock,
                             QoSProfile(depth=10_000, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
    yield lis
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def start_replay(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, '-m', 'rudder_fd', 'replay', *args], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def is_subsequence(part: list[bytes], whole: list[bytes]) -> bool:
    rest = iter(whole)
    return all(any(x == y for y in rest) for x in part)


def stop_with_sigint(proc: subprocess.Popen[str], sig: int = signal.SIGINT) -> tuple[str, str]:
    proc.send_signal(sig)
    return proc.communicate(timeout=WAIT_S)


# --- over DDS ---------------------------------------------------------------------------------

def test_replay_delivers_the_bag(bag: Recorded, listener: Listener, tmp_path: Path) -> None:
    listener.clear()
    stats_file = tmp_path / 'stats.json'
    proc = start_replay(str(bag.path), '--rate', str(RATE), '--wait-for-subscribers', str(WAIT_S),
                        '--stats', str(stats_file), '--with-truth')
    try:
        def done() -> bool:
            return proc.poll() is not None and all(
                len(listener.received[t]) >= len(bag.raw[t]) for t in RELIABLE_TOPICS)
        listener.spin_until(done)
        out, err = proc.communicate(timeout=WAIT_S)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert err == ''
    assert out.startswith('published 2273 messages on 7 topics, 20.0 s of bag time in ')

    for topic in RELIABLE_TOPICS:  # every message, byte-identical, in order
        assert listener.received[topic] == bag.raw[topic], topic
    for topic, got in listener.received.items():  # best effort: what arrives is the bag's
        assert got and is_subsequence(got, bag.raw[topic]), topic

    clock = listener.clock_ns
    assert all(a <= b for a, b in zip(clock, clock[1:])), 'clock went back within one pass'
    assert clock[0] <= bag.start_ns + CLOCK_SLACK_NS
    assert clock[-1] >= bag.end_ns - CLOCK_SLACK_NS
    assert bag.start_ns <= clock[0] and clock[-1] <= bag.end_ns

    stats = json.loads(stats_file.read_text())
    assert stats['topics'] == {t: len(v) for t, v in bag.raw.items()}
    assert stats['loops'] == 1 and stats['rate'] == RATE
    assert stats['bag_s'] == pytest.approx((bag.end_ns - bag.start_ns) / 1e9)
    period_s = 0.01 * RATE          # the default: 100 /clock messages per second of wall time
    assert stats['bag_s'] / period_s - 1 <= stats['clock'] <= stats['bag_s'] / period_s + 2
    assert len(clock) >= 0.9 * stats['clock']
    # paced: the last message is due 1 s after the first; never early
    assert stats['bag_s'] / RATE - 0.005 <= stats['wall_s'] < stats['bag_s'] / RATE + 1.0


def test_offered_qos_is_the_stored_one(bag: Recorded, listener: Listener) -> None:
    proc = start_replay(str(bag.path), '--loop', '--rate', '5', '--topics', BEST_EFFORT_TOPIC, *RELIABLE_TOPICS)
    try:
        topics = (BEST_EFFORT_TOPIC, *RELIABLE_TOPICS)

        def offered() -> dict[str, QoSProfile]:
            infos = {t: listener.node.get_publishers_info_by_topic(t) for t in topics}
            return {t: i[0].qos_profile for t, i in infos.items() if len(i) == 1}
        assert listener.spin_until(lambda: len(offered()) == len(topics)), offered()
        for topic, qos in offered().items():
            stored = qos_profile(bag.qos[topic])
            assert (qos.reliability, qos.durability) == (stored.reliability, stored.durability), topic
        assert offered()[BEST_EFFORT_TOPIC].reliability == ReliabilityPolicy.BEST_EFFORT
        assert offered()[RELIABLE_TOPICS[0]].reliability == ReliabilityPolicy.RELIABLE
        out, err = stop_with_sigint(proc)
    finally:
        proc.kill()
    assert proc.returncode == 130, err


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_loop_jumps_the_clock_back_and_a_signal_exits_130(bag: Recorded, listener: Listener,
                                                          tmp_path: Path, sig: int) -> None:
    """SIGTERM (a process manager's stop) ends a replay as Ctrl-C does: summary, stats, 130."""
    listener.clear()
    stats_file = tmp_path / 'stats.json'
    proc = start_replay(str(bag.path), '--loop', '--rate', '50', '--topics', '/rudder/command',
                        '--wait-for-subscribers', str(WAIT_S), '--stats', str(stats_file))
    try:
        def this_run() -> list[int]:
            # from this replay's first tick on: a late /clock of an earlier test is no jump
            c = listener.clock_ns
            first = next((i for i, v in enumerate(c) if v <= bag.start_ns + CLOCK_SLACK_NS), len(c))
            return c[first:]

        def jumped_back() -> bool:
            # twice: one jump may be a late /clock of an earlier replay followed by this one's start
            c = this_run()
            return sum(b < a for a, b in zip(c, c[1:])) >= 2
        assert listener.spin_until(jumped_back), 'the clock never jumped back twice'
        out, err = stop_with_sigint(proc, sig)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert 'Traceback' not in err and err == ''
    assert out.count('\n') == 1 and out.startswith('published ')
    clock = this_run()
    jumps = [b for a, b in zip(clock, clock[1:]) if b < a]
    assert all(b <= bag.start_ns + CLOCK_SLACK_NS for b in jumps)
    stats = json.loads(stats_file.read_text())
    assert stats['interrupted'] is True and stats['loops'] >= 2
    assert stats['topics']['/rudder/command'] >= len(bag.raw['/rudder/command'])


def test_not_a_bag_is_one_error_line(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, '-m', 'rudder_fd', 'replay', str(tmp_path)], cwd=REPO,
                          capture_output=True, text=True, timeout=WAIT_S)
    assert proc.returncode == 2
    assert proc.stderr.startswith('ERROR: ') and proc.stderr.count('\n') == 1, proc.stderr
    assert str(tmp_path) in proc.stderr


# --- in process (no subscribers needed) --------------------------------------------------------

def test_a_remap_is_the_replays_own_not_rcls(bag: Recorded, tmp_path: Path) -> None:
    """``FROM:=TO`` on the command line is not read by rcl too (its "deprecated" remap warning)."""
    proc = subprocess.run([sys.executable, '-m', 'rudder_fd', 'replay', str(bag.path), '--rate', '1000', '--no-clock',
                           '--duration', '2', '--remap', '/rudder/command:=/renamed/command'],
                          cwd=REPO, text=True, capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert 'remap rule' not in proc.stderr and 'deprecated' not in proc.stderr, proc.stderr


def run_replay(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(['replay', *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_topics_and_exclude_restrict(bag: Recorded, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    stats_file = tmp_path / 'only.json'
    code, out, err = run_replay(capsys, str(bag.path), '--rate', '1000', '--no-clock', '--stats', str(stats_file),
                                '--topics', '/rudder/command', BEST_EFFORT_TOPIC)
    assert code == 0, err
    assert json.loads(stats_file.read_text())['topics'] == {
        '/rudder/command': len(bag.raw['/rudder/command']), BEST_EFFORT_TOPIC: len(bag.raw[BEST_EFFORT_TOPIC])}
    assert json.loads(stats_file.read_text())['clock'] == 0

    stats_file = tmp_path / 'exclude.json'         # the simulator's truth is not played by default
    code, out, err = run_replay(capsys, str(bag.path), '--rate', '1000', '--stats', str(stats_file),
                                '--remap', '/rudder/command:=/renamed/command', '--start', '2', '--duration', '5')
    assert code == 0, err
    begin = bag.start_ns + 2_000_000_000
    window = {t: sum(begin <= s < begin + 5_000_000_000 for s in stamps) for t, stamps in bag.stamps.items()}
    expected = {t: n for t, n in window.items() if not t.startswith('/sim/')}
    expected['/renamed/command'] = expected.pop('/rudder/command')
    stats = json.loads(stats_file.read_text())
    assert stats['topics'] == expected
    assert f'published {sum(expected.values())} messages on 5 topics' in out


@pytest.mark.parametrize(('args', 'match'), [
    (('--topics', '/no/such'), 'no topic.*/no/such'),
    (('--exclude', '/no/such'), 'no topic.*/no/such'),
    (('--rate', '0'), 'rate must be'),
    (('--remap', '/ahrs/imu'), 'FROM:=TO'),
    (('--remap', '/ahrs/imu:=/dvl/twist'), 'more than one topic'),
    (('--start', '100'), 'past the end'),
])
def test_bad_input_is_one_error_line(bag: Recorded, capsys: pytest.CaptureFixture[str],
                                     args: tuple[str, ...], match: str) -> None:
    code, out, err = run_replay(capsys, str(bag.path), *args)
    assert code == 2
    assert err.startswith('ERROR: ') and err.count('\n') == 1
    assert re.search(match, err), err


# --- the plain parts ----------------------------------------------------------------------------

def test_schedule_ticks_the_clock_before_messages_and_in_gaps() -> None:
    period = 10
    messages = [(100, 0, b'a'), (100, 1, b'b'), (105, 0, b'c'), (150, 1, b'd')]
    out = list(schedule(messages, period))
    assert [m for m in out if m[1] >= 0] == messages
    ticks = [t for t, key, _ in out if key < 0]
    assert ticks == [100, 110, 120, 130, 140, 150]
    for i, (t, key, _) in enumerate(out):  # the clock is within a period of a message's time before it
        if key >= 0:
            assert t - period < max(tt for tt, k, _ in out[:i] if k < 0) <= t
    assert list(schedule(messages, None)) == messages


def test_clock_cdr_is_rclpy_serialization() -> None:
    t_ns = 1_767_225_600_123_456_789
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
    assert clock_cdr(t_ns) == serialize_message(msg)


def test_qos_profile_maps_the_stored_profile() -> None:
    be = qos_profile(QosSummary('best_effort', 'volatile', 'keep_last', 5))
    assert (be.reliability, be.durability, be.history, be.depth) == (
        ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, HistoryPolicy.KEEP_LAST, 5)
    tl = qos_profile(QosSummary('reliable', 'transient_local', 'keep_all', 0))
    assert (tl.reliability, tl.durability, tl.history) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, HistoryPolicy.KEEP_ALL)
    unknown = qos_profile(QosSummary('unknown', 'system_default', 'keep_last', 0))
    assert (unknown.reliability, unknown.durability, unknown.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10)


def test_options_and_names_are_validated() -> None:
    assert parse_remap('/a:=/b') == ('/a', '/b')
    with pytest.raises(ReplayError, match='FROM:=TO'):
        parse_remap(':=/b')
    with pytest.raises(ReplayError, match='clock period'):
        ReplayOptions(clock_period_s=0.0)
    with pytest.raises(ReplayError, match='duration'):
        ReplayOptions(duration_s=-1.0)
    with pytest.raises(BagError, match='unknown message type'):
        message_class('no_such_pkg/msg/Thing', '/x')
    with pytest.raises(BagError, match='unknown message type'):
        message_class('sensor_msgs/Imu', '/x')
