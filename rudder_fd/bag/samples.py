"""A bag's monitor inputs as plain samples, in log-time order (what train / analyze read).

Read exactly as the node reads the live topics: the same :class:`~msg_adapters.validate.InputOptions`
(topics, types, joints, fin order and signs, frame; from the node's parameter file) and one
validating :class:`~msg_adapters.validate.InputAdapter` per input sharing one time base, so
a bad message is dropped and counted here by the same rule as live.
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Iterator

from msg_adapters.validate import InputAdapter, InputOptions, TimeBase
from rudder_fd.bag.reader import Bag
from rudder_fd.errors import BagError
from rudder_fd.samples import Sample

INPUT_NAMES: dict[str, str] = {
    'ahrs': 'the AHRS',
    'dvl': 'the DVL',
    'propeller': 'the propeller speed',
    'command': 'the fin commands',
    'current': 'the fin currents',
}
"""Input kind -> what it carries, for error messages."""


def default_inputs() -> InputOptions:
    """The node's default inputs (``config/rudder_fd.yaml``)."""
    from rudder_fd.params import input_options, settings_from

    return input_options(settings_from({}))


class BagSamples:
    """Iterate the monitor inputs of ``bag`` as samples; bad messages are skipped and counted.

    Parameters
    ----------
    bag : an open bag
    options : inputs as the node reads them (default: the node's default parameters)
    namespace : the node's namespace, for relative topic names (default: ``/``)

    Attributes
    ----------
    topics : input kind -> the bag topic read
    adapters : input kind -> its adapter (counters of received / dropped messages by reason)

    Raises
    ------
    BagError
        an input topic is not in the bag, has no messages, or holds another message type
        (the message names the topic, the type found and the types expected).
    """

    def __init__(self, bag: Bag, options: InputOptions | None = None, namespace: str = '/') -> None:
        self.bag = bag
        self.options = options = options if options is not None else default_inputs()
        self.topics = {kind: options.topic(kind, namespace) for kind in options.inputs}
        for kind, topic in self.topics.items():
            info = bag.topics.get(topic)
            if info is None or info.count == 0:
                present = ', '.join(t for t, i in bag.topics.items() if i.count) or 'none'
                raise BagError(f'bag {bag.path} has no messages on {topic} ({INPUT_NAMES[kind]}, '
                               f'{kind}_topic); topics with messages: {present}')
            wanted = options.msg_type(kind)
            if info.msgtype != wanted:
                from msg_adapters.validate import INPUT_TYPES

                also = [t for t in INPUT_TYPES[kind] if t != wanted]
                hint = (f' (set {kind}_type: {info.msgtype} in the parameter file)' if info.msgtype in also else '')
                setting = f'{kind}_type is {wanted}; ' if also else ''
                raise BagError(f'bag {bag.path}: {topic} ({INPUT_NAMES[kind]}) holds {info.msgtype}, but '
                               f'{setting}{kind} accepts {", ".join(INPUT_TYPES[kind])}{hint}')
        self.time_base = TimeBase()
        self.adapters: dict[str, InputAdapter] = options.adapters(self.time_base)

    @property
    def dropped(self) -> Counter[str]:
        """Messages dropped per input kind (all reasons)."""
        return Counter({kind: sum(a.counters.dropped.values()) for kind, a in self.adapters.items()
                        if sum(a.counters.dropped.values())})

    def dropped_by_reason(self) -> dict[str, dict[str, int]]:
        """Per input kind, the dropped messages by reason."""
        return {kind: dict(a.counters.dropped) for kind, a in self.adapters.items() if a.counters.dropped}

    def __iter__(self) -> Iterator[Sample]:
        by_topic = {topic: self.adapters[kind] for kind, topic in self.topics.items()}
        routes: dict[int, InputAdapter] = {}
        for conn, t_ns, raw in self.bag.raw_messages(list(by_topic)):
            adapter = routes.get(conn.id)
            if adapter is None:
                adapter = routes[conn.id] = by_topic[conn.topic]
            sample = adapter.convert_raw(raw, t_ns)
            if sample is not None:
                yield sample
