"""Write a time-ordered stream of samples into a rosbag2 bag that ``ros2 bag play`` (Jazzy) plays.

The bag is built in a hidden sibling directory and moved to its place only by a clean
:meth:`BagWriter.finish`, so a crash or an exception never leaves a half-written bag at
``out_dir``. Layout of the result::

    out_dir/
      metadata.yaml         rosbag2 metadata, version 9, offered QoS per topic
      out_dir.mcap          (or out_dir.db3) messages, with ros2msg schemas
      truth.json            what the simulator injected (faults, seed, ...), from finish()

Topics, types, frames and units are those of :mod:`msg_adapters.convert`.
"""
from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError

from msg_adapters import cdr, convert
from rudder_fd.errors import BagError
from rudder_fd.samples import (
    AhrsSample,
    DvlSample,
    FinCommandSample,
    FinCurrentSample,
    PropellerSample,
    TruthSample,
)

if TYPE_CHECKING:
    from types import TracebackType

    from rosbags.interfaces import Connection

    from rudder_fd.samples import Sample

DEFAULT_START_NS: Final[int] = int(datetime(2026, 1, 1, tzinfo=timezone.utc).timestamp()) * 1_000_000_000
"""Stamp of sample time t = 0: 2026-01-01T00:00:00Z in ns, fixed so a seed gives the same bag."""

DEFAULT_TOPICS: Final[Mapping[str, str]] = {
    'ahrs': '/ahrs/imu',
    'dvl': '/dvl/twist',
    'thruster': '/thruster/state',
    'rudder_command': '/rudder/command',
    'rudder_current': '/rudder/current',
    'truth': '/sim/ground_truth',
    'truth_fins': '/sim/rudder/angle',
}
"""Logical stream name -> default topic name."""

STREAM_TYPES: Final[Mapping[str, str]] = {
    'ahrs': convert.IMU,
    'dvl': convert.TWIST_COV_STAMPED,
    'thruster': convert.JOINT_STATE,
    'rudder_command': convert.JOINT_STATE,
    'rudder_current': convert.JOINT_STATE,
    'truth': convert.ODOMETRY,
    'truth_fins': convert.JOINT_STATE,
}
"""Logical stream name -> ROS message type."""

STORAGES: Final[tuple[str, ...]] = ('mcap', 'sqlite3')
METADATA_VERSION: Final[int] = 9
"""rosbag2 metadata version written (Jazzy's)."""
TRUTH_FILE: Final[str] = 'truth.json'
CUSTOM_START_NS: Final[str] = 'rudder_fd.start_ns'
"""metadata.yaml custom_data key: the stamp of t = 0 (ns since the epoch)."""
CUSTOM_TOPICS: Final[str] = 'rudder_fd.topics'
"""metadata.yaml custom_data key: JSON object, logical stream name -> topic."""

_INFINITE: Final[QosTime] = QosTime(9223372036, 854775807)
"""rmw's infinite duration as ``ros2 bag record`` (Jazzy) writes it."""

SENSOR_QOS: Final[Qos] = Qos(
    history=QosHistory.KEEP_LAST, depth=5, reliability=QosReliability.BEST_EFFORT,
    durability=QosDurability.VOLATILE, deadline=_INFINITE, lifespan=_INFINITE,
    liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_INFINITE,
    avoid_ros_namespace_conventions=False)
"""rclpy's qos_profile_sensor_data as offered by a publisher: best effort, volatile, keep last 5."""

RELIABLE_QOS: Final[Qos] = SENSOR_QOS._replace(depth=10, reliability=QosReliability.RELIABLE)
"""rclpy's default publisher profile: reliable, volatile, keep last 10."""

STREAM_QOS: Final[Mapping[str, Qos]] = {
    'ahrs': SENSOR_QOS,
    'dvl': SENSOR_QOS,
    'thruster': SENSOR_QOS,
    'rudder_command': RELIABLE_QOS,
    'rudder_current': SENSOR_QOS,
    'truth': RELIABLE_QOS,
    'truth_fins': RELIABLE_QOS,
}
"""Offered QoS per stream: sensors best effort; autopilot commands and truth reliable."""


class BagWriter:
    """Context manager writing samples into a rosbag2 bag at ``out_dir``.

    Parameters
    ----------
    out_dir : directory of the bag to create
    topics : logical stream name -> topic name; missing streams keep :data:`DEFAULT_TOPICS`
    storage : 'mcap' or 'sqlite3'
    start_ns : ns since the epoch of sample time t = 0 (header stamps and log times)
    overwrite : replace an existing ``out_dir`` (at the final rename only)
    sigmas : standard deviations written into the message covariances

    Raises
    ------
    BagError
        ``out_dir`` exists and ``overwrite`` is False, unknown storage or stream name.

    Examples
    --------
    >>> with BagWriter(Path('bags/run1')) as bag:  # doctest: +SKIP
    ...     for sample in samples:
    ...         bag.write(sample)
    ...     bag.finish({'seed': 1, 'faults': []})
    """

    def __init__(self, out_dir: Path, topics: Mapping[str, str] | None = None, storage: str = 'mcap',
                 start_ns: int = DEFAULT_START_NS, overwrite: bool = False,
                 sigmas: convert.Sigmas = convert.DEFAULT_SIGMAS) -> None:
        self.out_dir = Path(out_dir)
        if storage not in STORAGES:
            raise BagError(f'unknown bag storage {storage!r}; choices are {", ".join(STORAGES)}')
        unknown = sorted(set(topics or {}) - set(DEFAULT_TOPICS))
        if unknown:
            raise BagError(f'unknown stream name(s) {", ".join(unknown)}; '
                           f'streams are {", ".join(DEFAULT_TOPICS)}')
        if self.out_dir.exists() and not overwrite:
            raise BagError(f'{self.out_dir} exists; pass --force to overwrite')
        self.topics: dict[str, str] = {**DEFAULT_TOPICS, **(topics or {})}
        self.storage = storage
        self.start_ns = start_ns
        self.overwrite = overwrite
        self.sigmas = sigmas
        self._partial = self.out_dir.parent / f'.{self.out_dir.name}.partial-{os.getpid()}'
        self._bag_dir = self._partial / self.out_dir.name
        self._writer: Writer | None = None
        self._finished = False
        self._handlers: dict[type, Callable[[Any], None]] = {}

    # --- lifecycle -----------------------------------------------------------------

    def open(self) -> BagWriter:
        """Create the temporary bag and register every topic; called by ``__enter__``."""
        if self._writer is not None or self._finished:
            raise BagError(f'bag writer for {self.out_dir} was opened already')
        shutil.rmtree(self._partial, ignore_errors=True)
        self._partial.mkdir(parents=True)
        plugin = StoragePlugin.MCAP if self.storage == 'mcap' else StoragePlugin.SQLITE3
        writer = Writer(self._bag_dir, version=METADATA_VERSION, storage_plugin=plugin)
        writer.set_custom_data(CUSTOM_START_NS, str(self.start_ns))
        writer.set_custom_data(CUSTOM_TOPICS, json.dumps(self.topics, sort_keys=True))
        try:
            writer.open()
            conns = {stream: writer.add_connection(topic, STREAM_TYPES[stream], typestore=convert.TYPESTORE,
                                                   offered_qos_profiles=[STREAM_QOS[stream]])
                     for stream, topic in self.topics.items()}
        except (WriterError, OSError) as exc:
            writer.abort()
            shutil.rmtree(self._partial, ignore_errors=True)
            raise BagError(f'cannot create bag {self.out_dir}: {exc}') from exc
        self._writer = writer
        self._handlers = self._make_handlers(writer, conns)
        return self

    def _make_handlers(self, writer: Writer, conns: Mapping[str, Connection]) -> dict[type, Callable[[Any], None]]:
        """One closure per sample type: convert, serialize (struct cached per shape), write."""
        origin, sigmas = self.start_ns, self.sigmas
        put = writer.write

        def emit(stream: str, make: Callable[[Any], Any]) -> Callable[[Any], None]:
            conn, pack = conns[stream], cdr.packer_for(STREAM_TYPES[stream])

            def handle(sample: Any) -> None:
                msg = make(sample)
                stamp = msg.header.stamp
                put(conn, stamp.sec * 1_000_000_000 + stamp.nanosec, pack(msg))
            return handle

        odometry = emit('truth', lambda s: convert.truth_to_odometry(s, origin))
        blades = emit('truth_fins', lambda s: convert.truth_to_blade_state(s, origin))

        def truth(sample: TruthSample) -> None:
            odometry(sample)
            blades(sample)

        return {
            AhrsSample: emit('ahrs', lambda s: convert.ahrs_to_imu(s, origin, sigmas)),
            DvlSample: emit('dvl', lambda s: convert.dvl_to_twist(s, origin, sigmas)),
            PropellerSample: emit('thruster', lambda s: convert.propeller_to_joint_state(s, origin)),
            FinCommandSample: emit('rudder_command', lambda s: convert.fin_command_to_joint_state(s, origin)),
            FinCurrentSample: emit('rudder_current', lambda s: convert.fin_current_to_joint_state(s, origin)),
            TruthSample: truth,
        }

    def write(self, sample: Sample) -> None:
        """Convert ``sample`` to its ROS message(s) and write with log time = header stamp.

        A TruthSample writes two messages (odometry and blade angles).
        """
        try:
            handler = self._handlers[type(sample)]
        except KeyError:
            if self._writer is None:
                raise BagError(f'bag writer for {self.out_dir} is not open') from None
            raise BagError(f'cannot write {type(sample).__name__} into a bag') from None
        handler(sample)

    def finish(self, truth: Mapping[str, Any]) -> Path:
        """Close the bag, write ``truth.json`` (indent 2, sorted keys), move it to ``out_dir``.

        Returns
        -------
        out_dir : the finished bag directory
        """
        if self._writer is None:
            raise BagError(f'bag writer for {self.out_dir} is not open')
        try:
            text = json.dumps(truth, indent=2, sort_keys=True, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise BagError(f'truth for {self.out_dir} is not plain JSON: {exc}') from exc
        writer, self._writer = self._writer, None
        self._handlers = {}
        writer.close()
        (self._bag_dir / TRUTH_FILE).write_text(text + '\n', encoding='utf-8')
        if self.out_dir.exists():
            if not self.overwrite:
                raise BagError(f'{self.out_dir} exists; pass --force to overwrite')
            self.out_dir.rename(self._partial / 'replaced')
        self._bag_dir.rename(self.out_dir)
        shutil.rmtree(self._partial, ignore_errors=True)
        self._finished = True
        return self.out_dir

    def discard(self) -> None:
        """Abort writing and delete the temporary directory (nothing appears at ``out_dir``)."""
        writer, self._writer = self._writer, None
        self._handlers = {}
        if writer is not None:
            writer.abort()
        shutil.rmtree(self._partial, ignore_errors=True)

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._finished:
            return
        self.discard()
        if exc_type is None:
            raise BagError(f'bag {self.out_dir} discarded: finish() was not called')
