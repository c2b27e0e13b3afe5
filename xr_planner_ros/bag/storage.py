# Copyright 2026 xr_planner_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Bag access shared by the bag tools, built on ``rosbags`` alone (no ROS needed).

:class:`BagSource` opens a rosbag2 folder (metadata versions 4 to 9, one or
several sqlite3 or mcap files) or a single ``.db3``/``.mcap`` file, and turns
every way a bag can be unreadable into one :class:`BagError` with a one-line
message. It reads the messages through the connections of the data files
themselves, so a folder whose ``metadata.yaml`` QoS disagrees with its data
file still yields its messages; such topics are listed in
:attr:`BagSource.qos_mismatches` for the caller to warn about.
"""

import datetime
import sqlite3
import struct
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Iterable, Iterator, Optional, Sequence

from rosbags.interfaces import (Connection, Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.typesys import get_typestore, Stores

from ..core.units import NS_PER_S as NANOSECONDS_PER_SECOND  # noqa: F401 (bag modules use it)

BAG_VERSION = 9
"""Metadata version written by the bag tools (that of ROS 2 Jazzy)."""

TYPESTORE = Stores.ROS2_JAZZY
"""Message definitions used to describe what we record and to decode reports."""

CDR = 'cdr'
DEFAULT_BAG_PREFIX = 'rosbag2_'
DEFAULT_BAG_TIME_FORMAT = '%Y_%m_%d-%H_%M_%S'

INFINITE_QOS_TIME = QosTime(9223372036, 854775807)
"""How rosbag2 (Iron and later) writes an infinite duration (RMW_DURATION_INFINITE)."""

LEGACY_INFINITE_QOS_TIME = QosTime(2147483647, 4294967295)
"""How rosbag2 Foxy/Galactic wrote an infinite duration."""

UNSPECIFIED_QOS_TIME = QosTime(0, 0)

# What a damaged data file can raise while it is read, besides ReaderError.
_DATA_ERRORS = (ReaderError, OSError, ValueError, KeyError, IndexError, EOFError, TypeError,
                AssertionError, ArithmeticError, MemoryError, RuntimeError, struct.error,
                sqlite3.Error)


class BagError(Exception):
    """A bag cannot be read or written; the message is one line meant for users."""


class StorageFormat(Enum):
    """Storage plugins the recorder can write."""

    SQLITE3 = 'sqlite3'
    MCAP = 'mcap'

    @property
    def plugin(self) -> StoragePlugin:
        """Return the matching ``rosbags`` storage plugin."""
        return StoragePlugin[self.name]

    @classmethod
    def parse(cls, value) -> 'StorageFormat':
        """
        Return the format named by ``value`` (a name such as ``'mcap'`` or a member).

        Raises
        ------
        BagError
            If ``value`` names no supported storage.

        """
        if isinstance(value, cls):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            choices = ', '.join(member.value for member in cls)
            raise BagError(f'unknown storage {value!r} (choose from {choices})') from None


@dataclass(frozen=True)
class BagTopic:
    """
    One topic of a bag as its metadata describes it.

    Attributes
    ----------
    name : str
        Topic name as stored (absolute for bags written by ROS tools).
    msgtype : str
        Message type, e.g. ``'std_msgs/msg/String'``.
    message_count : int
        Number of messages the metadata announces.
    offered_qos_profiles : tuple of rosbags.interfaces.Qos
        QoS offered by the recorded publishers.
    serialization_format : str
        Normally ``'cdr'``.

    """

    name: str
    msgtype: str
    message_count: int
    offered_qos_profiles: tuple
    serialization_format: str = CDR


@dataclass(frozen=True)
class BagMessage:
    """
    One serialized message read from a bag.

    Attributes
    ----------
    topic : str
        Topic it was recorded on.
    msgtype : str
        Its message type.
    timestamp_ns : int
        Receive time stored in the bag, nanoseconds.
    data : bytes
        The CDR bytes, exactly as received.

    """

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


def offered_qos_record(durability: QosDurability = QosDurability.VOLATILE,
                       reliability: QosReliability = QosReliability.RELIABLE) -> Qos:
    """Return a QoS record as the ROS graph reports a publisher's (history and depth unknown)."""
    return Qos(QosHistory.UNKNOWN, 0, reliability, durability, INFINITE_QOS_TIME,
               INFINITE_QOS_TIME, QosLiveliness.AUTOMATIC, INFINITE_QOS_TIME, False)


def jazzy_typestore():
    """Return a new ``rosbags`` typestore with the ROS 2 Jazzy message definitions."""
    return get_typestore(TYPESTORE)


def default_bag_path(now: Optional[datetime.datetime] = None) -> Path:
    """Return ``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the working directory, as ``ros2 bag`` does."""
    now = now or datetime.datetime.now()
    return Path(DEFAULT_BAG_PREFIX + now.strftime(DEFAULT_BAG_TIME_FORMAT))


def open_writer(path, storage=StorageFormat.MCAP) -> Writer:
    """
    Create and open a rosbag2 writer (metadata version 9) at a new ``path``.

    Raises
    ------
    BagError
        If ``path`` exists already or cannot be created.

    """
    path = Path(path)
    if path.exists():
        raise BagError(f'{path} exists already; choose another output path')
    try:
        writer = Writer(path, version=BAG_VERSION,
                        storage_plugin=StorageFormat.parse(storage).plugin)
        writer.open()
    except (WriterError, OSError) as error:
        raise BagError(f'cannot create bag {path}: {error}') from error
    return writer


def _one_line(error: BaseException) -> str:
    """Flatten an exception's text to one line."""
    text = ' '.join(str(error).split())
    return text or type(error).__name__


@dataclass(frozen=True)
class _TimeSpan:
    """Timestamps of the first and the last message (ns)."""

    first_ns: int
    last_ns: int


def _storages(reader: Reader) -> list:
    """Return the storage readers of the data files (each split file of a folder)."""
    return list(getattr(reader.storage, 'storages', None) or [reader.storage])


def _time_span(reader: Reader) -> _TimeSpan:
    """Time span from the data files (a folder's metadata.yaml may be wrong about it)."""
    spans = [(item.metadata.start_time, item.metadata.end_time - 1)
             for item in _storages(reader) if item.metadata.message_count]
    if not spans:
        return _TimeSpan(0, 0)
    return _TimeSpan(min(first for first, _ in spans), max(last for _, last in spans))


def _same_qos(left: Sequence[Qos], right: Sequence[Qos]) -> bool:
    return list(left) == list(right)


class BagSource:
    """
    A rosbag2 bag opened for reading, with clear errors.

    Parameters
    ----------
    path : str or pathlib.Path
        A bag folder (with ``metadata.yaml``) or a single ``.db3``/``.mcap`` file.

    Use it as a context manager, or call :meth:`open` and :meth:`close`.

    Examples
    --------
    >>> with BagSource('my_bag') as bag:                 # doctest: +SKIP
    ...     for message in bag.messages(['/joint_states']):
    ...         print(message.timestamp_ns, len(message.data))

    """

    def __init__(self, path):
        self.path = Path(path)
        self._reader: Optional[Reader] = None
        self._topics: dict = {}
        self._storage_connections: list = []
        self._qos_mismatches: tuple = ()
        self._span = _TimeSpan(0, 0)

    def __enter__(self) -> 'BagSource':
        self.open()
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        self.close()

    def open(self) -> None:
        """
        Open the bag and check it can be read.

        Raises
        ------
        BagError
            If the path does not exist, is no bag, has missing or corrupt files,
            an unsupported storage or a serialization format other than CDR.

        """
        if not self.path.exists():
            raise BagError(f'bag {self.path} does not exist')
        try:
            reader = Reader(self.path)
            reader.open()
        except FileNotFoundError as error:
            raise BagError(f'{self.path} is not a rosbag2 bag (no metadata.yaml, and not a '
                           '.db3 or .mcap file)') from error
        except _DATA_ERRORS as error:
            raise BagError(f'cannot read bag {self.path}: {_one_line(error)}') from error
        self._reader = reader
        self._storage_connections = [conn for storage in _storages(reader)
                                     for conn in storage.connections]
        self._span = _time_span(reader)
        self._topics = self._collect_topics(reader.connections)
        self._qos_mismatches = self._find_qos_mismatches(reader.connections)

    def close(self) -> None:
        """Close the bag (harmless if it is not open)."""
        reader, self._reader = self._reader, None
        if reader is not None and reader.is_open:
            reader.close()

    @property
    def topics(self) -> dict:
        """Map of topic name to :class:`BagTopic`, in metadata order."""
        self._require_open()
        return dict(self._topics)

    @property
    def qos_mismatches(self) -> tuple:
        """Topics whose QoS in ``metadata.yaml`` differs from that of the data files."""
        self._require_open()
        return self._qos_mismatches

    @property
    def start_time_ns(self) -> int:
        """Timestamp of the earliest message (ns), from the data files' own indexes."""
        self._require_open()
        return self._span.first_ns

    @property
    def duration_ns(self) -> int:
        """Time from the earliest to the latest message (ns); 0 for an empty bag."""
        self._require_open()
        return self._span.last_ns - self._span.first_ns

    @property
    def message_count(self) -> int:
        """Total number of messages the metadata announces."""
        self._require_open()
        return self._reader.message_count

    def messages(self, topics: Optional[Iterable[str]] = None,
                 start_ns: Optional[int] = None) -> Iterator[BagMessage]:
        """
        Yield the messages of ``topics`` (all if None) from ``start_ns`` on, in time order.

        Raises
        ------
        BagError
            If a data file turns out to be corrupt while it is read, or (when read
            from the start) yields fewer messages than its own index announces.

        """
        self._require_open()
        wanted = None if topics is None else set(topics)
        connections = [conn for conn in self._storage_connections
                       if wanted is None or conn.topic in wanted]
        if not connections:
            return
        announced = sum(conn.msgcount for conn in connections)
        read = 0
        try:
            for connection, timestamp, data in self._reader.messages(connections, start=start_ns):
                read += 1
                yield BagMessage(connection.topic, connection.msgtype, timestamp, bytes(data))
        except _DATA_ERRORS as error:
            raise BagError(f'corrupt data in bag {self.path}: {_one_line(error)}') from error
        if start_ns is None and read < announced:
            raise BagError(f'corrupt data in bag {self.path}: read {read} of the {announced} '
                           'messages its index announces')

    def count_messages(self, topics: Optional[Iterable[str]] = None) -> dict:
        """Count the messages actually stored per topic, by reading them all."""
        counts = {name: 0 for name in self._topics if topics is None or name in set(topics)}
        for message in self.messages(topics):
            counts[message.topic] = counts.get(message.topic, 0) + 1
        return counts

    def _require_open(self) -> None:
        if self._reader is None:
            raise BagError(f'bag {self.path} is not open')

    @staticmethod
    def _collect_topics(connections: Sequence[Connection]) -> dict:
        topics = {}
        for conn in connections:
            known = topics.get(conn.topic)
            count = conn.msgcount + (known.message_count if known else 0)
            profiles = tuple(conn.ext.offered_qos_profiles)
            topics[conn.topic] = BagTopic(conn.topic, conn.msgtype, count, profiles,
                                          conn.ext.serialization_format)
        return topics

    def _find_qos_mismatches(self, connections: Sequence[Connection]) -> tuple:
        mismatched = []
        for conn in connections:
            stored = [item for item in self._storage_connections
                      if item.topic == conn.topic and item.msgtype == conn.msgtype]
            if stored and not any(_same_qos(item.ext.offered_qos_profiles,
                                            conn.ext.offered_qos_profiles) for item in stored):
                mismatched.append(conn.topic)
        return tuple(dict.fromkeys(mismatched))
