"""Play a rosbag2 bag into ROS 2, like ``ros2 bag play --clock`` (Jazzy).

Every selected topic is published with the QoS the bag stored for it, as the raw CDR bytes
of the bag (no deserialization), paced by the log times: message ``i`` goes out at wall time
``start + (t_i - t_0) / rate``. Lateness never accumulates: a message that is due already is
published at once and the next one keeps its own slot of the schedule. ``/clock``
(``rosgraph_msgs/msg/Clock``) carries the bag time of the messages being published; it is
published in steps of ``clock_period_s`` of bag time (default 0.01 s x rate: 100 messages
per second of wall time) before the messages of that time, so nodes with ``use_sim_time``
follow the bag.

The pieces, from plain to ROS:

- :class:`ReplayOptions` (what to play, how fast), :func:`parse_remap`;
- :func:`plan_topics` (bag + options -> the :class:`ReplayTopic` to publish, checked);
- :func:`schedule` (log-time ordered messages -> messages interleaved with clock ticks);
- :class:`Replayer` (publishers on a node; :meth:`Replayer.play` returns
  :class:`ReplayStats`);
- :func:`replay` (the whole lifecycle with a private rclpy context, what the CLI runs).

Examples
--------
A benchmark replaying one bag at several rates and reading the per-topic counts:

>>> for rate in (10.0, 100.0):  # doctest: +SKIP
...     stats = replay('bags/healthy', ReplayOptions(rate=rate, clock=False))
...     print(rate, stats.topics['/ahrs/imu'], stats.real_time_factor)
"""
from __future__ import annotations

import importlib
import math
import struct
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import InvalidTopicNameException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rudder_fd.bag.reader import Bag, QosSummary, open_bag
from rudder_fd.errors import BagError, RudderFdError

if TYPE_CHECKING:
    from rclpy.publisher import Publisher

NODE_NAME: Final[str] = 'rudder_fd_replay'
CLOCK_TOPIC: Final[str] = '/clock'
CLOCK_TYPE: Final[str] = 'rosgraph_msgs/msg/Clock'

DEFAULT_QOS: Final[QosSummary] = QosSummary('reliable', 'volatile', 'keep_last', 10)
"""Offered QoS of a topic the bag stored no (usable) profile for: rclpy's default publisher."""

CLOCK_QOS: Final[QosSummary] = QosSummary('best_effort', 'volatile', 'keep_last', 1)
"""QoS of ``/clock``: rclcpp::ClockQoS (best effort, volatile, keep last 1), which is what
``ros2 bag play --clock`` (rosbag2_transport Player, Jazzy) offers. rclpy's TimeSource
subscribes best effort, depth 1, so nodes with ``use_sim_time`` match it."""

ACK_TIMEOUT_S: Final[float] = 2.0
"""At the end, wait up to this long (s) for reliable subscribers to acknowledge everything."""

_SUBSCRIBER_POLL_S: Final[float] = 0.01
"""Poll period (s) of :meth:`Replayer.wait_for_subscribers`."""

_CDR_LE_HEADER: Final[bytes] = b'\x00\x01\x00\x00'
_CLOCK_CDR: Final[struct.Struct] = struct.Struct('<4siI')
"""A serialized rosgraph_msgs/Clock: CDR little-endian header, int32 sec, uint32 nanosec."""


class ReplayError(RudderFdError, ValueError):
    """Replay options are invalid, or nobody subscribed in time; the message says which."""


# --- options and plan (no ROS) -------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class ReplayOptions:
    """What to play and how fast.

    Attributes
    ----------
    rate : playback speed, bag seconds per wall second (> 0); 1 is real time
    topics : bag topics to play (default None: all but the simulator's truth)
    exclude : bag topics not to play
    truth : also play the simulator's truth topics of a rudder_fd bag (:data:`TRUTH_STREAMS`:
        ``/sim/ground_truth``, ``/sim/rudder/angle``); off by default, as no monitor input
        reads them (and ``wait_for_subscribers_s`` would wait for them in vain). Named in
        ``topics``, a truth topic is played anyway.
    remap : bag topic (or ``/clock``) -> topic name to publish it on
    clock : publish ``/clock``
    clock_period_s : step of bag time between two ``/clock`` messages (s, > 0); None
        (default): 0.01 s x rate, i.e. 100 per second of wall time
    start_s : bag time to skip from the bag's first message (s, >= 0)
    duration_s : play only this much bag time from ``start_s`` (s, > 0; None: to the end)
    loop : play again from the start until interrupted
    wait_for_subscribers_s : before playing, wait up to this long (s) until every topic
        but ``/clock`` has a matched subscription; 0 does not wait

    Raises
    ------
    ReplayError
        A number is out of range.
    """

    rate: float = 1.0
    topics: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    truth: bool = False
    remap: Mapping[str, str] = field(default_factory=dict)
    clock: bool = True
    clock_period_s: float | None = None
    start_s: float = 0.0
    duration_s: float | None = None
    loop: bool = False
    wait_for_subscribers_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ReplayError(f'rate must be a number > 0, got {self.rate}')
        if self.clock_period_s is None:
            object.__setattr__(self, 'clock_period_s', 0.01 * self.rate)
        if not (math.isfinite(self.clock_period_s) and self.clock_period_s > 0):
            raise ReplayError(f'clock period must be > 0 s, got {self.clock_period_s}')
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise ReplayError(f'start must be >= 0 s, got {self.start_s}')
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ReplayError(f'duration must be > 0 s, got {self.duration_s}')
        if not (math.isfinite(self.wait_for_subscribers_s) and self.wait_for_subscribers_s >= 0):
            raise ReplayError(f'wait for subscribers must be >= 0 s, got {self.wait_for_subscribers_s}')
        if self.topics is not None:
            object.__setattr__(self, 'topics', tuple(self.topics))
        object.__setattr__(self, 'exclude', tuple(self.exclude))
        object.__setattr__(self, 'remap', dict(self.remap))


def parse_remap(spec: str) -> tuple[str, str]:
    """Split a ``FROM:=TO`` remapping rule into ``(FROM, TO)``.

    Raises
    ------
    ReplayError
        ``spec`` is not of the form ``FROM:=TO`` with both sides non-empty.
    """
    source, sep, target = spec.partition(':=')
    if not sep or not source.strip() or not target.strip():
        raise ReplayError(f'remapping {spec!r} is not of the form FROM:=TO')
    return source.strip(), target.strip()


@dataclass(frozen=True, slots=True)
class ReplayTopic:
    """A topic to publish: its name in the bag, the name published, type, offered QoS."""

    source: str
    name: str
    msgtype: str
    qos: QosSummary
    count: int


TRUTH_STREAMS: tuple[str, ...] = ('truth', 'truth_fins')
"""Streams of a rudder_fd bag that only the simulator knows (not played unless asked for)."""


def plan_topics(bag: Bag, options: ReplayOptions) -> tuple[ReplayTopic, ...]:
    """The topics of ``bag`` that ``options`` select, in the bag's order, remapped.

    The offered QoS is the first profile the bag stored for the topic, else
    :data:`DEFAULT_QOS`.

    Raises
    ------
    BagError
        A topic of ``topics``, ``exclude`` or ``remap`` is not in the bag, or ``start_s`` is
        past its end.
    ReplayError
        Two topics would be published under one name, or nothing is left to play.
    """
    known = set(bag.topics)
    for what, names in (('--topics', options.topics or ()), ('--exclude', options.exclude),
                        ('--remap', [n for n in options.remap if n != CLOCK_TOPIC])):
        missing = [n for n in names if n not in known]
        if missing:
            raise BagError(f'bag {bag.path} has no topic(s) {", ".join(missing)} ({what}); '
                           f'it has {", ".join(bag.topics)}')
    if bag.message_count and options.start_s * 1e9 > bag.end_ns - bag.start_ns:
        raise BagError(f'start {options.start_s:g} s is past the end of bag {bag.path} '
                       f'({bag.duration_s:.3f} s)')
    truth = set() if options.truth else {bag.stream_topics.get(s) for s in TRUTH_STREAMS}
    wanted = set(bag.topics if options.topics is None else options.topics) - set(options.exclude)
    if options.topics is None:
        wanted -= truth
    planned = tuple(
        ReplayTopic(source=t.name, name=options.remap.get(t.name, t.name), msgtype=t.msgtype,
                    qos=t.qos[0] if t.qos else DEFAULT_QOS, count=t.count)
        for t in bag.topics.values() if t.name in wanted)
    if not planned:
        raise ReplayError(f'no topic of bag {bag.path} is left to play')
    names = [p.name for p in planned]
    if options.clock:
        names.append(options.remap.get(CLOCK_TOPIC, CLOCK_TOPIC))
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        raise ReplayError(f'more than one topic would be published as {", ".join(doubled)}')
    return planned


def qos_profile(qos: QosSummary) -> QoSProfile:
    """The rclpy profile offering ``qos``; unset or unknown fields take :data:`DEFAULT_QOS`.

    A keep-last depth of 0 (what some recorders store) becomes the default depth 10.
    """
    reliability = {'reliable': ReliabilityPolicy.RELIABLE,
                   'best_effort': ReliabilityPolicy.BEST_EFFORT}.get(qos.reliability, ReliabilityPolicy.RELIABLE)
    durability = {'volatile': DurabilityPolicy.VOLATILE,
                  'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}.get(qos.durability, DurabilityPolicy.VOLATILE)
    if qos.history == 'keep_all':
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=reliability, durability=durability)
    depth = qos.depth if qos.depth > 0 else DEFAULT_QOS.depth
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


def message_class(msgtype: str, topic: str) -> type:
    """The Python message class of ``msgtype`` (``pkg/msg/Name``), imported from ``pkg.msg``.

    Raises
    ------
    BagError
        The type name is malformed or its package is not installed.
    """
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise BagError(f'unknown message type {msgtype} on {topic} (expected pkg/msg/Name)')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f'unknown message type {msgtype} on {topic}: no Python class '
                       f'{parts[0]}.msg.{parts[2]} is installed') from None


def clock_cdr(t_ns: int) -> bytes:
    """Serialized ``rosgraph_msgs/msg/Clock`` holding the time ``t_ns`` (ns since the epoch)."""
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return _CLOCK_CDR.pack(_CDR_LE_HEADER, sec, nanosec)


def schedule(messages: Iterable[tuple[int, int, bytes]],
             clock_period_ns: int | None) -> Iterator[tuple[int, int, bytes | None]]:
    """Interleave clock ticks with log-time ordered messages.

    Parameters
    ----------
    messages : ``(t_ns, key, raw)`` in non-decreasing ``t_ns`` (ns since the epoch)
    clock_period_ns : largest step between two clock ticks (ns); None yields no ticks

    Yields
    ------
    (t_ns, key, raw)
        The messages unchanged, and clock ticks as ``(t_ns, -1, None)``: one at the time of
        the first message, then one before every message at least a period after the last
        tick (at that message's time), and in a gap longer than the period, ticks every
        period after the last one. So ``/clock`` moves in steps of about a period, never
        behind the messages by more than one, and its rate does not grow with the number of
        topics.
    """
    last: int | None = None
    for t_ns, key, raw in messages:
        if clock_period_ns is not None and (last is None or t_ns >= last + clock_period_ns):
            if last is not None:
                tick = last + clock_period_ns
                while tick < t_ns:
                    yield tick, -1, None
                    tick += clock_period_ns
            yield t_ns, -1, None
            last = t_ns
        yield t_ns, key, raw


# --- results --------------------------------------------------------------------------------

@dataclass(slots=True)
class ReplayStats:
    """What a replay published, updated while it plays.

    Attributes
    ----------
    topics : published topic name (after remapping) -> messages published; /clock not counted
    clock : /clock messages published
    bag_s : bag time played (s), summed over the passes
    wall_s : wall time from the first message to the end (s)
    rate : the requested rate
    loops : passes through the bag begun (1 without ``loop``)
    interrupted : Ctrl-C (or an external shutdown) ended the playback
    """

    topics: dict[str, int]
    rate: float
    clock: int = 0
    bag_s: float = 0.0
    wall_s: float = 0.0
    loops: int = 0
    interrupted: bool = False

    @property
    def messages(self) -> int:
        """Messages published on the bag's topics (without /clock)."""
        return sum(self.topics.values())

    @property
    def real_time_factor(self) -> float:
        """Bag seconds played per wall second (0 when no bag time was played)."""
        if self.bag_s <= 0:
            return 0.0
        return self.bag_s / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> str:
        """The one line the CLI prints at the end."""
        return (f'published {self.messages} messages on {len(self.topics)} topics, '
                f'{self.bag_s:.1f} s of bag time in {self.wall_s:.2f} s wall '
                f'({self.real_time_factor:.1f}x real time)')

    def to_json(self) -> dict[str, Any]:
        """``{"topics": {topic: count}, "bag_s", "wall_s", "rate", "loops", "clock", "interrupted"}``."""
        return {'topics': dict(self.topics), 'bag_s': self.bag_s, 'wall_s': self.wall_s,
                'rate': self.rate, 'loops': self.loops, 'clock': self.clock,
                'interrupted': self.interrupted}


# --- publishing -----------------------------------------------------------------------------

class Replayer:
    """Publishers for the topics of a bag on ``node``, and the paced playback.

    Parameters
    ----------
    node : the node to publish on (it needs no ``use_sim_time``: pacing uses the wall clock)
    bag : an open bag; it must stay open while playing
    options : what to play and how fast (default :class:`ReplayOptions`)

    Raises
    ------
    BagError, ReplayError
        As :func:`plan_topics`; a message type is not installed; a remapped name is invalid.
    """

    def __init__(self, node: Node, bag: Bag, options: ReplayOptions | None = None) -> None:
        self.node = node
        self.bag = bag
        self.options = options if options is not None else ReplayOptions()
        self.topics: tuple[ReplayTopic, ...] = plan_topics(bag, self.options)
        classes = [message_class(t.msgtype, t.source) for t in self.topics]
        clock_class = message_class(CLOCK_TYPE, CLOCK_TOPIC) if self.options.clock else None
        self.clock_topic = self.options.remap.get(CLOCK_TOPIC, CLOCK_TOPIC)
        try:
            self._publishers: list[Publisher] = [
                node.create_publisher(cls, t.name, qos_profile(t.qos)) for cls, t in zip(classes, self.topics)]
            self._clock: Publisher | None = (
                node.create_publisher(clock_class, self.clock_topic, qos_profile(CLOCK_QOS))
                if clock_class is not None else None)
        except InvalidTopicNameException as exc:
            raise ReplayError(f'invalid topic name: {" ".join(str(exc).split())}') from None
        self.stats = ReplayStats(topics={t.name: 0 for t in self.topics}, rate=self.options.rate)

    def wait_for_subscribers(self, timeout_s: float) -> None:
        """Return once every topic but /clock has a matched subscription.

        Raises
        ------
        ReplayError
            After ``timeout_s`` (s) some topic still has none; the message names them.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            missing = [t.name for t, pub in zip(self.topics, self._publishers)
                       if pub.get_subscription_count() == 0]
            if not missing:
                return
            if time.monotonic() >= deadline:
                raise ReplayError(f'nobody subscribed to {", ".join(missing)} within {timeout_s:g} s')
            time.sleep(_SUBSCRIBER_POLL_S)

    def play(self) -> ReplayStats:
        """Publish the bag (again and again with ``loop``) and return :attr:`stats`.

        :attr:`stats` is updated while playing, and stays valid when an exception
        (KeyboardInterrupt) ends the playback. At the end, reliable topics wait up to
        :data:`ACK_TIMEOUT_S` for their subscribers to acknowledge everything.
        """
        stats = self.stats
        wall_start = time.perf_counter()
        try:
            while True:
                stats.loops += 1
                published = self._play_once()
                if not (self.options.loop and published):
                    break
        finally:
            stats.wall_s = time.perf_counter() - wall_start
        timeout = Duration(seconds=ACK_TIMEOUT_S)
        for topic, pub in zip(self.topics, self._publishers):
            if topic.qos.reliability != 'best_effort':
                pub.wait_for_all_acked(timeout)
        return stats

    def _messages(self) -> Iterator[tuple[int, int, bytes]]:
        """``(t_ns, publisher index, raw)`` of the selected topics inside the time window."""
        index = {t.source: i for i, t in enumerate(self.topics)}
        begin = self.bag.start_ns + round(self.options.start_s * 1e9)
        end = None if self.options.duration_s is None else begin + round(self.options.duration_s * 1e9)
        for conn, t_ns, raw in self.bag.raw_messages(index):
            if t_ns < begin:
                continue
            if end is not None and t_ns >= end:
                break
            yield t_ns, index[conn.topic], raw if isinstance(raw, bytes) else bytes(raw)

    def _play_once(self) -> int:
        """One pass through the window; returns the messages published (without /clock)."""
        stats, counts = self.stats, self.stats.topics
        names = [t.name for t in self.topics]
        publishers = [pub.publish for pub in self._publishers]
        clock = self._clock.publish if self._clock is not None else None
        period_ns = round(self.options.clock_period_s * 1e9) if clock is not None else None
        s_per_ns = 1e-9 / self.options.rate  # wall s per bag ns
        perf_counter, sleep, pack = time.perf_counter, time.sleep, clock_cdr
        published = clock_count = 0
        t_first = t_done = None
        wall0 = 0.0
        try:
            for t_ns, key, raw in schedule(self._messages(), period_ns):
                if t_first is None:
                    t_first, t_done, wall0 = t_ns, t_ns, perf_counter()
                # the slot of this message on the schedule; if late, publish at once
                delay = wall0 + (t_ns - t_first) * s_per_ns - perf_counter()
                if delay > 0:
                    sleep(delay)
                if key < 0:
                    clock(pack(t_ns))
                    clock_count += 1
                else:
                    publishers[key](raw)
                    counts[names[key]] += 1
                    published += 1
                t_done = t_ns
        finally:
            stats.clock += clock_count
            if t_first is not None:
                stats.bag_s += (t_done - t_first) / 1e9
        return published


def replay(bag_path: Path | str, options: ReplayOptions | None = None, *,
           domain_id: int | None = None, on_start: Callable[[ReplayStats], None] | None = None) -> ReplayStats:
    """Open the bag, play it on a node ``rudder_fd_replay`` in a private context, clean up.

    Ctrl-C (KeyboardInterrupt) or an external shutdown ends the playback early; the
    returned stats then have ``interrupted`` set. A private context installs no signal
    handlers, so Ctrl-C reaches Python as KeyboardInterrupt.

    Parameters
    ----------
    bag_path : rosbag2 bag directory
    options : what to play and how fast (default :class:`ReplayOptions`)
    domain_id : ROS domain (default: ``ROS_DOMAIN_ID``)
    on_start : called with the stats object (updated while playing) before the playback starts

    Raises
    ------
    BagError
        Not a bag, missing topic, unknown message type.
    ReplayError
        Invalid options; nobody subscribed within ``options.wait_for_subscribers_s``.
    """
    options = options if options is not None else ReplayOptions()
    with open_bag(bag_path) as bag:
        for topic in plan_topics(bag, options):  # fail on bad input before starting DDS
            message_class(topic.msgtype, topic.source)
        context = Context()
        # args: not sys.argv, whose FROM:=TO remaps are the replay's own, not rcl's
        rclpy.init(args=['rudder-fd-replay'], context=context, domain_id=domain_id)
        try:
            node = Node(NODE_NAME, context=context)
            try:
                replayer = Replayer(node, bag, options)
                if on_start is not None:
                    on_start(replayer.stats)
                try:
                    if options.wait_for_subscribers_s > 0:
                        replayer.wait_for_subscribers(options.wait_for_subscribers_s)
                    replayer.play()
                except (KeyboardInterrupt, ExternalShutdownException):
                    replayer.stats.interrupted = True
                return replayer.stats
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
