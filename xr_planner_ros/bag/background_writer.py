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
A rosbags writer that lives in a thread of its own.

sqlite3 objects may only be used by the thread that created them, while rclpy
callbacks run in whatever thread the executor picks; and disk writes should not
hold up the executor. :class:`BackgroundWriter` therefore takes requests
through a queue and performs every writer call (open, add connection, write,
close) in one dedicated thread, in the order they were made.
"""

import queue
import threading
from dataclasses import dataclass
from typing import Optional, Sequence

from .storage import BagError, CDR, open_writer, StorageFormat


@dataclass(frozen=True)
class _AddConnection:
    topic: str
    msgtype: str
    offered_qos_profiles: tuple


@dataclass(frozen=True)
class _Write:
    topic: str
    timestamp_ns: int
    data: bytes


_CLOSE = None
"""Queue item that tells the writer thread to close the bag."""


class BackgroundWriter:
    """
    Write a rosbag2 bag from any thread; the bag is created before the constructor returns.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag folder to create (must not exist).
    storage : StorageFormat
        Storage plugin.
    typestore : rosbags Typestore
        Source of the message definitions stored with each connection.

    Raises
    ------
    BagError
        If the bag cannot be created.

    """

    def __init__(self, path, storage: StorageFormat, typestore):
        self._path = path
        self._storage = storage
        self._typestore = typestore
        self._queue = queue.SimpleQueue()
        self._opened = threading.Event()
        self._error: Optional[BagError] = None
        self._thread = threading.Thread(target=self._run, name=f'bag writer {path}',
                                        daemon=True)
        self._thread.start()
        self._opened.wait()
        if self._error is not None:
            self._thread.join()
            raise self._error

    def add_connection(self, topic: str, msgtype: str, offered_qos_profiles: Sequence) -> None:
        """Declare ``topic``; do it before the first :meth:`write` on it."""
        self._queue.put(_AddConnection(topic, msgtype, tuple(offered_qos_profiles)))

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Queue one serialized message of a declared topic."""
        self._queue.put(_Write(topic, timestamp_ns, data))

    def close(self) -> None:
        """
        Write what is queued, close the bag (metadata.yaml) and stop the thread.

        Raises
        ------
        BagError
            If a write failed; the bag is still closed with what was written before.

        """
        self._queue.put(_CLOSE)
        self._thread.join()
        if self._error is not None:
            raise self._error

    def _run(self) -> None:
        try:
            writer = open_writer(self._path, self._storage)
        except BagError as error:
            self._error = error
            return
        finally:
            self._opened.set()
        try:
            self._serve(writer)
        except Exception as error:
            self._error = BagError(f'writing {self._path} failed: {error}')
        finally:
            writer.close()

    def _serve(self, writer) -> None:
        connections = {}
        while (item := self._queue.get()) is not _CLOSE:
            if isinstance(item, _Write):
                writer.write(connections[item.topic], item.timestamp_ns, item.data)
            else:
                connections[item.topic] = writer.add_connection(
                    item.topic, item.msgtype, typestore=self._typestore,
                    serialization_format=CDR, offered_qos_profiles=item.offered_qos_profiles)
