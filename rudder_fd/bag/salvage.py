"""What is readable of a bag cut short: power lost on the vehicle, a recorder killed.

A rosbag2 recorder writes the mcap summary and footer, and ``metadata.yaml``, only when it
closes the bag; a bag cut short has neither, and rosbags refuses it (``File end magic is
invalid``). An sqlite3 bag whose last page was torn is "malformed" to SQLite. Both still hold
most of the mission. :func:`salvage` reads them up to their last complete record:

- mcap: the records after the header are walked by their length fields up to the first that
  is incomplete (or the data-end record); schemas, channels, messages and chunks up to there
  are read by rosbags' own unindexed scan;
- sqlite3: a copy (in the temporary directory) is padded with empty pages to the size its
  header states (SQLite then opens it) and the messages are read in insertion order until the
  first unreadable one.

Messages come in file (insertion) order, which is log-time order as a recorder writes them;
the monitor's adapters drop and count any that step back. Only single-file bags are read so.

:class:`SalvagedReader` offers the part of ``rosbags.rosbag2.Reader`` that
:class:`~rudder_fd.bag.reader.Bag` uses; its :attr:`~SalvagedReader.damage` says, in one
line, what was wrong and where the readable part ends.
"""
from __future__ import annotations

import os
import shutil
import sqlite3
import struct
import tempfile
from collections import Counter
from collections.abc import Collection, Iterator
from io import BytesIO
from pathlib import Path
from typing import Final

from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import McapReader, read_sized, read_string

from rudder_fd.errors import BagError

MCAP_MAGIC: Final[bytes] = b'\x89MCAP0\r\n'
_OP_HEADER, _OP_FOOTER, _OP_DATA_END = 0x01, 0x02, 0x0F
_RECORD_HEAD: Final = struct.Struct('<BQ')
"""An mcap record: opcode (uint8), content length (uint64)."""
_SQLITE_MAGIC: Final[bytes] = b'SQLite format 3\x00'


def _mib(n: int) -> str:
    return f'{n / 2**20:.1f} MiB'


class _CutMcap(McapReader):
    """rosbags' mcap reader over the complete records of a file without summary or footer."""

    def _open(self) -> None:
        bio = self.bio
        assert bio is not None
        if bio.read(8) != MCAP_MAGIC:
            raise ReaderError('File magic is invalid.')
        if bio.read(1) != bytes([_OP_HEADER]):
            raise ReaderError('Unexpected record.')
        if read_string(BytesIO(read_sized(bio))) != 'ros2':
            raise ReaderError('Profile is not ros2.')
        self.data_start = bio.tell()
        self.file_size = os.fstat(bio.fileno()).st_size
        self.data_end = self._complete_end(self.data_start)
        self.meta_scan()
        stats = self.statistics
        assert stats is not None
        self.connections = [c._replace(msgcount=stats.channel_message_counts.get(c.id, 0)) for c in self.connections]
        n = stats.message_count
        self.metadata = self.metadata._replace(
            duration=stats.end_time - stats.start_time + 1 if n else 0,
            start_time=stats.start_time if n else 2**63 - 1, end_time=stats.end_time + 1 if n else 0, message_count=n)

    def _complete_end(self, pos: int) -> int:
        """Offset after the last complete record of the data section (from ``pos``)."""
        bio = self.bio
        assert bio is not None
        size = self.file_size
        while pos + _RECORD_HEAD.size <= size:
            _ = bio.seek(pos)
            op, length = _RECORD_HEAD.unpack(bio.read(_RECORD_HEAD.size))
            end = pos + _RECORD_HEAD.size + length
            if op in (_OP_FOOTER, _OP_DATA_END) or end > size:
                break
            pos = end
        return pos


class SalvagedReader:
    """A bag's single storage file read up to where it is readable (see the module doc).

    Parameters
    ----------
    file : the .mcap or .db3 file
    storage : 'mcap' or 'sqlite3'
    why : what is wrong, for :attr:`damage` (e.g. ``'no summary / footer'``)

    Attributes
    ----------
    connections, message_count, start_time, end_time : as ``rosbags.rosbag2.Reader``
    damage : one line: what is wrong and where the readable part ends
    """

    def __init__(self, file: Path, storage: str, why: str) -> None:
        self.file = Path(file)
        self.storage = storage
        self.is_open = False
        self._tmp: Path | None = None
        try:
            if storage == 'mcap':
                self._mcap: _CutMcap | None = _CutMcap(self.file)
                self._mcap.open()
                self.connections: list[Connection] = list(self._mcap.connections)
                meta = self._mcap.metadata
                self.message_count, self.start_time, self.end_time = (meta.message_count, meta.start_time,
                                                                      meta.end_time)
                where = f'{_mib(self._mcap.data_end)} of {_mib(self._mcap.file_size)} readable'
            else:
                self._mcap = None
                where = self._open_sqlite()
        except (ReaderError, sqlite3.Error, OSError, struct.error) as exc:
            self.close()
            raise BagError(f'{self.file} is cut short ({why}) and nothing of it is readable: '
                           f'{" ".join(str(exc).split())}') from None
        if not self.message_count:
            self.close()
            raise BagError(f'{self.file} is cut short ({why}) and holds no readable message')
        self.is_open = True
        end = (self.end_time - 1 - self.start_time) / 1e9 if self.message_count else 0.0
        self.damage = (f'{self.file.name}: {why}; read {self.message_count} messages up to '
                       f'{end:.1f} s after its first ({where})')

    # -- sqlite3 ---------------------------------------------------------------------------
    def _open_sqlite(self) -> str:
        with self.file.open('rb') as fh:
            head = fh.read(100)
        if not head.startswith(_SQLITE_MAGIC):
            raise ReaderError('not an SQLite database')
        page, pages, _ = _sqlite_pages(head)
        self._tmp = Path(tempfile.mkdtemp(prefix='rudder_fd_salvage_'))
        padded = self._tmp / self.file.name
        shutil.copyfile(self.file, padded)
        size = padded.stat().st_size
        with padded.open('r+b') as fh:           # sparse: the missing pages read as zeros
            fh.truncate(max(size, page * pages))
        self._db = sqlite3.connect(padded.as_uri() + '?immutable=1', uri=True)
        columns = {row[1] for row in self._db.execute('PRAGMA table_info(topics)')}
        qos = 'offered_qos_profiles' if 'offered_qos_profiles' in columns else "''"
        topics = self._db.execute(f'SELECT id, name, type, serialization_format, {qos} FROM topics ORDER BY id')
        rows = list(topics)
        ids = {row[0] for row in rows}
        counts: Counter[int] = Counter()
        self._readable = 0
        first = last = None
        try:
            for topic_id, t_ns in self._db.execute('SELECT topic_id, timestamp FROM messages ORDER BY id'):
                if topic_id not in ids or not isinstance(t_ns, int):
                    break                           # a row of a torn page: the readable part ends
                counts[topic_id] += 1
                self._readable += 1
                first = t_ns if first is None else min(first, t_ns)
                last = t_ns if last is None else max(last, t_ns)
        except sqlite3.DatabaseError:
            pass
        nodef = MessageDefinition(MessageDefinitionFormat.NONE, '')
        self.connections = [Connection(cid, name, msgtype, nodef, '', counts[cid],
                                       ConnectionExtRosbag2(fmt, parse_qos(q) if q else []), self)
                            for cid, name, msgtype, fmt, q in rows]
        self.message_count = self._readable
        self.start_time = first if first is not None else 2**63 - 1
        self.end_time = last + 1 if last is not None else 0
        return f'{self._readable} readable rows'

    # -- the Reader interface ----------------------------------------------------------------
    def messages(self, connections: Collection[Connection] = ()) -> Iterator[tuple[Connection, int, bytes]]:
        """``(connection, log time ns, raw CDR)`` of the readable messages of ``connections``."""
        if self._mcap is not None:
            # in file order: without its index an mcap's messages cannot be merged by log time,
            # and rosbags' own unindexed read stops at the first one out of order
            yield from self._mcap.messages_scan([c._replace(owner=self._mcap) for c in connections]
                                                if connections else self._mcap.connections)
            return
        wanted = {c.id: c for c in (connections or self.connections)}
        rows = self._db.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')
        try:
            for _, (topic_id, t_ns, data) in zip(range(self._readable), rows):
                conn = wanted.get(topic_id)
                if conn is not None:
                    yield conn, t_ns, data
        except sqlite3.DatabaseError:
            return                  # a row whose data lies in the torn part: the readable part ends

    def close(self) -> None:
        self.is_open = False
        if getattr(self, '_mcap', None) is not None:
            self._mcap.close()
        if getattr(self, '_db', None) is not None:
            self._db.close()
            self._db = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None


def storage_file(path: Path, storage: str | None = None) -> tuple[Path, str]:
    """The single storage file of bag directory ``path`` and its storage; BagError if not one."""
    files = sorted(p for p in Path(path).iterdir() if p.suffix in ('.mcap', '.db3')
                   and (storage is None or p.suffix == ('.mcap' if storage == 'mcap' else '.db3')))
    if len(files) != 1:
        raise BagError(f'{path}: expected one .mcap or .db3 file to read a bag cut short, found {len(files)}')
    return files[0], 'mcap' if files[0].suffix == '.mcap' else 'sqlite3'


def salvage(path: Path, storage: str | None, why: str) -> SalvagedReader:
    """Open the readable part of the bag at ``path`` (see the module doc); BagError if none."""
    file, kind = storage_file(path, storage)
    return SalvagedReader(file, kind, why)


def sqlite_torn(path: Path) -> str | None:
    """Why the sqlite3 bag at ``path`` is torn though SQLite opens it, or None.

    SQLite reads a short last page as zeros and calls the database sound, so a tear of less
    than a page is found here: the file is shorter than the pages its header states (where
    that count is valid), or not a whole number of pages.
    """
    try:
        file, _ = storage_file(Path(path), 'sqlite3')
        with file.open('rb') as fh:
            head = fh.read(100)
        size = file.stat().st_size
    except (BagError, OSError):
        return None
    if len(head) < 100 or not head.startswith(_SQLITE_MAGIC):
        return None
    page, pages, valid = _sqlite_pages(head)
    short = size < page * pages if pages and valid else size % page != 0
    return 'damaged sqlite3 database (torn last page)' if short else None


def _sqlite_pages(head: bytes) -> tuple[int, int, bool]:
    """From an SQLite file's 100-byte header: page size (bytes), page count, and whether that
    count is valid (its version-valid-for number equals the change counter)."""
    page = struct.unpack('>H', head[16:18])[0]
    counter, pages = struct.unpack('>II', head[24:32])
    valid_for = struct.unpack('>I', head[92:96])[0]
    return (65536 if page == 1 else page), pages, valid_for == counter


def is_cut_short(exc: BaseException, storage: str) -> str | None:
    """What a rosbags open error says about a bag cut short (for :attr:`SalvagedReader.damage`), or None."""
    text = str(exc)
    if storage == 'mcap' and ('end magic' in text or 'Invalid MCAP footer' in text or 'summary offset' in text):
        return 'no mcap summary / footer (recording not closed)'
    if storage == 'sqlite3' and 'malformed' in text:
        return 'damaged sqlite3 database (torn last page)'
    return None


__all__ = ['SalvagedReader', 'is_cut_short', 'salvage', 'sqlite_torn', 'storage_file']

