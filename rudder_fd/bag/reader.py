"""Read rosbag2 bags: metadata, (topic, t_ns, message) streams and the simulator's truth.json.

Messages are deserialized with the ROS 2 Jazzy typestore of :mod:`msg_adapters.convert`, so
the :mod:`msg_adapters` readers turn them into samples.
"""
from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import yaml
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.typesys.store import SerdeError

from msg_adapters import convert
from rudder_fd.bag.writer import CUSTOM_START_NS, CUSTOM_TOPICS, DEFAULT_TOPICS, TRUTH_FILE
from rudder_fd.errors import BagError

if TYPE_CHECKING:
    from types import TracebackType

    from rosbags.interfaces import Connection, Qos


class BagMessage(NamedTuple):
    """One message of a bag: topic name, log time (ns since the epoch), deserialized message."""

    topic: str
    t_ns: int
    msg: Any


@dataclass(frozen=True, slots=True)
class QosSummary:
    """The parts of an offered QoS profile that decide compatibility."""

    reliability: str
    durability: str
    history: str
    depth: int

    def __str__(self) -> str:
        history = f'keep_last {self.depth}' if self.history == 'keep_last' else self.history
        return f'{self.reliability}, {self.durability}, {history}'


@dataclass(frozen=True, slots=True)
class TopicSummary:
    """A topic of a bag: name, type, message count, offered QoS profiles."""

    name: str
    msgtype: str
    count: int
    qos: tuple[QosSummary, ...]


def _qos_summary(qos: Qos) -> QosSummary:
    return QosSummary(qos.reliability.name.lower(), qos.durability.name.lower(),
                      qos.history.name.lower(), qos.depth)


class Bag:
    """An open rosbag2 bag; use :func:`open_bag` (a context manager).

    Attributes
    ----------
    path : bag directory
    storage : 'mcap' or 'sqlite3'
    version : rosbag2 metadata version
    start_ns, end_ns : ns since the epoch, first and last message log time
    message_count : messages in the bag
    topics : topic name -> :class:`TopicSummary`, in the bag's order
    time_origin_ns : stamp of t = 0 (rudder_fd bags record it; else ``start_ns``)
    stream_topics : logical stream name -> topic (as written; else the defaults)
    damage : None for a sound bag; for one cut short (:mod:`rudder_fd.bag.salvage`: no mcap
        footer, a torn sqlite3 page, no metadata.yaml) one line saying what is wrong and where
        the readable part ends
    """

    def __init__(self, path: Path) -> None:
        from rudder_fd.bag.salvage import is_cut_short, salvage, sqlite_torn, storage_file

        self.path = Path(path)
        self.damage: str | None = None
        meta_path = self.path / 'metadata.yaml'
        info: dict[str, Any] = {}
        if not meta_path.is_file():
            try:
                _, storage = storage_file(self.path)
            except (BagError, OSError):
                raise BagError(f'{self.path} is not a rosbag2 bag (no metadata.yaml)') from None
            self.storage, self.version = storage, 0
            self._reader = salvage(self.path, storage, 'no metadata.yaml (recording not closed)')
        else:
            try:
                info = yaml.safe_load(meta_path.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
                self.storage: str = str(info['storage_identifier'])
                self.version: int = int(info['version'])
                self._reader = Reader(self.path)
                self._reader.open()
                torn = sqlite_torn(self.path) if self.storage == 'sqlite3' else None
                if torn is not None:          # SQLite opens it, reading the torn part as zeros
                    self._reader.close()
                    self._reader = salvage(self.path, self.storage, torn)
            except (ReaderError, yaml.YAMLError, OSError, KeyError, TypeError, ValueError) as exc:
                why = is_cut_short(exc, info.get('storage_identifier', '')) if isinstance(exc, ReaderError) else None
                if why is None:
                    reason = ' '.join(str(exc).split())
                    raise BagError(f'{self.path} is not a readable rosbag2 bag: {reason}') from None
                self._reader = salvage(self.path, self.storage, why)
        if not isinstance(self._reader, Reader):
            self.damage = self._reader.damage
        reader = self._reader
        self.message_count: int = reader.message_count
        self.start_ns: int = reader.start_time if self.message_count else 0
        # rosbags reports end_time one ns past the last message
        self.end_ns: int = reader.end_time - 1 if self.message_count else 0
        self._connections: dict[str, list[Connection]] = {}
        for conn in reader.connections:
            self._connections.setdefault(conn.topic, []).append(conn)
        self.topics: dict[str, TopicSummary] = {
            topic: TopicSummary(topic, conns[0].msgtype, sum(c.msgcount for c in conns),
                                tuple(_qos_summary(q) for c in conns
                                      for q in getattr(c.ext, 'offered_qos_profiles', ())))
            for topic, conns in self._connections.items()}
        custom = info.get('custom_data') or {}
        self.time_origin_ns: int = int(custom.get(CUSTOM_START_NS, self.start_ns))
        self.stream_topics: dict[str, str] = {**DEFAULT_TOPICS, **json.loads(custom.get(CUSTOM_TOPICS, '{}'))}

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message (s)."""
        return (self.end_ns - self.start_ns) / 1e9

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Yield the messages of ``topics`` (default: all) in log-time order, deserialized.

        Raises
        ------
        BagError
            A requested topic is not in the bag or cannot be deserialized.
        """
        store = convert.TYPESTORE
        names = list(self._connections) if topics is None else topics
        try:
            for conn, t_ns, raw in self.raw_messages(names):
                yield BagMessage(conn.topic, t_ns, store.deserialize_cdr(raw, conn.msgtype))
        except SerdeError as exc:
            raise BagError(f'bag {self.path}: {" ".join(str(exc).split())}') from exc

    def raw_messages(self, topics: Iterable[str]) -> Iterator[tuple[Connection, int, bytes | memoryview]]:
        """Yield ``(connection, t_ns, raw CDR bytes)`` of ``topics`` in log-time order.

        Like :meth:`messages` (same checks and errors) but without deserializing; use
        ``convert.TYPESTORE.deserialize_cdr(raw, connection.msgtype)`` for a message.
        """
        wanted = list(topics)
        missing = [t for t in wanted if t not in self._connections]
        if missing:
            raise BagError(f'bag {self.path} has no topic(s) {", ".join(missing)}')
        conns = [c for t in wanted for c in self._connections[t]]
        if not conns:
            return
        for conn in conns:
            if conn.msgtype not in convert.TYPESTORE.types:
                raise BagError(f'bag {self.path}: unknown message type {conn.msgtype} on {conn.topic}')
        try:
            yield from self._reader.messages(connections=conns)
        except ReaderError as exc:
            raise BagError(f'bag {self.path}: {" ".join(str(exc).split())}') from exc

    def truth(self) -> dict[str, Any] | None:
        """Contents of the bag's ``truth.json``, or None if it has none."""
        return read_truth(self.path)

    def close(self) -> None:
        """Close the underlying reader."""
        if self._reader.is_open:
            self._reader.close()

    def __enter__(self) -> Bag:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def open_bag(path: Path | str) -> Bag:
    """Open the rosbag2 bag directory ``path`` (use as ``with open_bag(p) as bag:``).

    Raises
    ------
    BagError
        ``path`` is not a readable rosbag2 bag; the message names the path.
    """
    return Bag(Path(path))


def read_truth(path: Path | str) -> dict[str, Any] | None:
    """Read ``truth.json`` of the bag at ``path``; None if absent, BagError if malformed."""
    truth_path = Path(path) / TRUTH_FILE
    if not truth_path.is_file():
        return None
    try:
        data = json.loads(truth_path.read_text(encoding='utf-8'))
    except (OSError, ValueError) as exc:
        raise BagError(f'{truth_path} is not valid JSON: {exc}') from None
    if not isinstance(data, dict):
        raise BagError(f'{truth_path} holds {type(data).__name__}, expected a JSON object')
    return data
