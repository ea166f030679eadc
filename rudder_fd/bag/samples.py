"""A bag's five monitor inputs as plain samples, in log-time order (what train / analyze read)."""
from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from rosbags.typesys.store import SerdeError

import msg_adapters as ma
from msg_adapters.fast_decode import decoder_for
from rudder_fd.bag.reader import Bag
from rudder_fd.errors import BagError
from rudder_fd.samples import Sample

INPUT_STREAMS: dict[str, str] = {
    'ahrs': 'the AHRS (sensor_msgs/Imu)',
    'dvl': 'the DVL (geometry_msgs/TwistWithCovarianceStamped, TwistStamped or nav_msgs/Odometry)',
    'thruster': 'the propeller speed (sensor_msgs/JointState)',
    'rudder_command': 'the fin commands (sensor_msgs/JointState)',
    'rudder_current': 'the fin currents (sensor_msgs/JointState)',
}
"""Stream name -> what it carries, for error messages."""


def _converters(origin: int) -> dict[str, Callable[[Any], Sample]]:
    return {
        'ahrs': lambda m: ma.imu_to_ahrs(m, time_origin_ns=origin),
        'dvl': lambda m: ma.twist_to_dvl(m, time_origin_ns=origin),
        'thruster': lambda m: ma.joint_state_to_propeller(m, time_origin_ns=origin),
        'rudder_command': lambda m: ma.joint_state_to_fin_command(m, time_origin_ns=origin),
        'rudder_current': lambda m: ma.joint_state_to_fin_current(m, time_origin_ns=origin),
    }


class BagSamples:
    """Iterate the monitor inputs of ``bag`` as samples; bad messages are skipped and counted.

    Parameters
    ----------
    bag : an open bag
    topics : stream name -> topic, overriding what the bag recorded (default: the bag's
        ``stream_topics``, i.e. the simulator's names)

    Raises
    ------
    BagError
        a required input topic is not in the bag (the message says which).
    """

    def __init__(self, bag: Bag, topics: Mapping[str, str] | None = None) -> None:
        self.bag = bag
        names = {**bag.stream_topics, **(topics or {})}
        self.topics = {stream: names[stream] for stream in INPUT_STREAMS}
        for stream, topic in self.topics.items():
            if topic not in bag.topics or bag.topics[topic].count == 0:
                present = ', '.join(t for t, info in bag.topics.items() if info.count) or 'none'
                raise BagError(f'bag {bag.path} has no messages on {topic} ({INPUT_STREAMS[stream]}); '
                               f'topics with messages: {present}')
        self.dropped: Counter[str] = Counter()

    def __iter__(self) -> Iterator[Sample]:
        origin = self.bag.time_origin_ns
        convert = _converters(origin)
        by_topic = {topic: (stream, convert[stream]) for stream, topic in self.topics.items()}
        # per connection id: (stream, reference converter, fast decoder or None)
        routes: dict[int, tuple[str, Callable[[Any], Sample], Callable[[Any], Sample] | None]] = {}
        deserialize = ma.TYPESTORE.deserialize_cdr
        dropped = self.dropped
        for conn, _, raw in self.bag.raw_messages(list(by_topic)):
            route = routes.get(conn.id)
            if route is None:
                stream, fn = by_topic[conn.topic]
                route = routes[conn.id] = (stream, fn, decoder_for(conn.msgtype, stream, origin))
            stream, fn, fast = route
            if fast is not None:
                try:
                    sample = fast(raw)
                except ma.AdapterError:
                    pass                        # redo it the reference way: same outcome as before
                else:
                    yield sample
                    continue
            try:
                msg = deserialize(raw, conn.msgtype)
            except SerdeError as exc:
                raise BagError(f'bag {self.bag.path}: {" ".join(str(exc).split())}') from exc
            try:
                sample = fn(msg)
            except (ma.AdapterError, AttributeError, TypeError, ValueError):
                dropped[stream] += 1
                continue
            yield sample
