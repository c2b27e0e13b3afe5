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
Record topics into a rosbag2 bag (sqlite3 or mcap, metadata version 9).

The bytes are written exactly as received (``raw=True`` subscriptions, no
re-serialisation), stamped with their receive time. Each topic is subscribed
with a QoS compatible with the publishers found in the ROS graph, and their
offered QoS is stored in the metadata, so latched (TRANSIENT_LOCAL) topics
such as ``reference`` are captured and replayed latched. Topics that appear
later are picked up by a periodic look at the graph.

In-process use from a node the caller spins::

    with Recorder(node, 'run_bag', storage='mcap') as recorder:
        ...   # spin the node
    print(recorder.path)

Command line::

    record [-o PATH] [--storage {sqlite3,mcap}] [--duration SECONDS]
           [--topics TOPIC ...] [--ros-args ...]

Exit codes: 0 bag written (also after Ctrl-C or SIGTERM, whenever it comes:
the bag is then complete; a signal before the bag was created leaves none),
1 the bag could not be created, 2 bad arguments. Start-up and shutdown are
those of every entry point of the package
(:class:`xr_planner_ros.nodes.runner.RosSession`).
"""

import argparse
import sys
import functools
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, Optional

from rclpy.task import Future

from .qos import offered_qos, RECORD_QUEUE_DEPTH, subscription_qos
from .ros_support import (command_line, document_ros_args, EXIT_ERROR, EXIT_OK,
                          import_message_type, parse_without_ros_args, print_error)
from .background_writer import BackgroundWriter
from .storage import BagError, default_bag_path, jazzy_typestore, StorageFormat, TYPESTORE
from ..nodes.runner import RosSession

PROGRAM = 'record'
NODE_NAME = 'bag_recorder'
DEFAULT_TOPICS = ('goal', 'reference', 'joint_states', 'controller/commands', '/diagnostics',
                  'planner/replan_events', 'robot_description')
"""
What a run produces; relative names resolve against the node namespace.

``planner/replan_events`` carries the planner's splices and recoveries and
``robot_description`` the URDF (when robot_state_publisher runs), so that
``report`` can count the events and draw the arm from the bag alone.
"""

DISCOVERY_PERIOD_S = 0.5
"""How often the ROS graph is checked for publishers of topics not yet recorded."""


@dataclass
class TopicRecording:
    """State of one topic being recorded."""

    name: str
    msgtype: str
    subscription: object
    message_count: int = 0


@dataclass(frozen=True)
class RecordingSummary:
    """
    What a closed recording contains.

    Attributes
    ----------
    path : pathlib.Path
        The bag folder.
    storage : StorageFormat
        Storage plugin used.
    message_counts : dict
        Messages written per topic.

    """

    path: Path
    storage: StorageFormat
    message_counts: Dict[str, int] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """Total number of messages written."""
        return sum(self.message_counts.values())


class Recorder:
    """
    Record topics of the ROS graph into a bag, using an existing node.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that owns the subscriptions and the discovery timer; the caller spins it.
    path : str or pathlib.Path, optional
        Bag folder to create (must not exist). Default ``rosbag2_<date-time>``.
    topics : iterable of str, optional
        Topic names, relative ones resolved against the node namespace.
        Default :data:`DEFAULT_TOPICS`.
    storage : str or StorageFormat
        ``'mcap'`` (default) or ``'sqlite3'``.
    discovery_period_s : float
        Period of the look for new publishers.
    queue_depth : int
        Subscription queue depth.

    """

    def __init__(self, node, path=None, topics: Optional[Iterable[str]] = None,
                 storage='mcap', discovery_period_s: float = DISCOVERY_PERIOD_S,
                 queue_depth: int = RECORD_QUEUE_DEPTH):
        self._node = node
        self._path = Path(path) if path is not None else default_bag_path()
        self._storage = StorageFormat.parse(storage)
        wanted = DEFAULT_TOPICS if topics is None else tuple(topics)
        self._wanted = tuple(dict.fromkeys(node.resolve_topic_name(name) for name in wanted))
        self._discovery_period_s = discovery_period_s
        self._queue_depth = queue_depth
        self._typestore = jazzy_typestore()
        self._lock = threading.Lock()
        self._writer = None
        self._timer = None
        self._recordings: Dict[str, TopicRecording] = {}
        self._refused = set()
        self._summary: Optional[RecordingSummary] = None

    @property
    def path(self) -> Path:
        """Return the bag folder."""
        return self._path

    @property
    def topics(self) -> tuple:
        """Fully qualified names of the topics to record."""
        return self._wanted

    @property
    def recording(self) -> bool:
        """Tell whether recording is on (between :meth:`start` and :meth:`close`)."""
        return self._writer is not None

    def __enter__(self) -> 'Recorder':
        self.start()
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        self.close()

    def start(self) -> Path:
        """
        Create the bag, subscribe to the topics already published, return the bag path.

        Raises
        ------
        BagError
            If the bag cannot be created (for instance the path exists).

        """
        if self._writer is not None or self._summary is not None:
            raise BagError('a Recorder can be started only once')
        self._writer = BackgroundWriter(self._path, self._storage, self._typestore)
        self._node.get_logger().info(f'recording to {self._path} ({self._storage.value})')
        self.discover()
        self._timer = self._node.create_timer(self._discovery_period_s, self.discover)
        return self._path

    def discover(self) -> list:
        """Subscribe to wanted topics that now have publishers; return the new topic names."""
        if self._writer is None:
            return []
        added = []
        for name in self._wanted:
            if name not in self._recordings and name not in self._refused:
                if self._subscribe(name):
                    added.append(name)
        return added

    def message_counts(self) -> Dict[str, int]:
        """Messages written so far per topic being recorded."""
        with self._lock:
            return {name: item.message_count for name, item in self._recordings.items()}

    def close(self) -> RecordingSummary:
        """Stop recording, write the metadata, return the summary (idempotent)."""
        if self._summary is not None:
            return self._summary
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None
        with self._lock:
            writer, self._writer = self._writer, None
            recordings = list(self._recordings.values())
        for item in recordings:
            self._node.destroy_subscription(item.subscription)
        if writer is not None:
            writer.close()
        counts = {item.name: item.message_count for item in recordings}
        self._summary = RecordingSummary(self._path, self._storage, counts)
        if self._node.context.ok():  # after a Ctrl-C the log could not reach /rosout
            self._node.get_logger().info(
                f'wrote {self._summary.total} messages on {len(counts)} topics to {self._path}')
        return self._summary

    def _refuse(self, name: str, reason: str) -> bool:
        self._refused.add(name)
        self._node.get_logger().warning(f'not recording {name}: {reason}')
        return False

    def _subscribe(self, name: str) -> bool:
        publishers = self._node.get_publishers_info_by_topic(name)
        if not publishers:
            return False
        types = list(dict.fromkeys(info.topic_type for info in publishers))
        msgtype = types[0]
        if len(types) > 1:
            self._node.get_logger().warning(
                f'{name} is published with several types {types}; recording {msgtype}')
            publishers = [info for info in publishers if info.topic_type == msgtype]
        if msgtype not in self._typestore.fielddefs:
            return self._refuse(name, f'type {msgtype} is not in the rosbags '
                                f'{TYPESTORE.value} typestore')
        msg_class = import_message_type(msgtype)
        if msg_class is None:
            return self._refuse(name, f'type {msgtype} is not installed')
        offers = [offered_qos(info.qos_profile) for info in publishers]
        with self._lock:
            self._writer.add_connection(name, msgtype, offers)
            recording = TopicRecording(name, msgtype, None)
            recording.subscription = self._node.create_subscription(
                msg_class, name, functools.partial(self._on_message, recording),
                subscription_qos(offers, self._queue_depth), raw=True)
            self._recordings[name] = recording
        self._node.get_logger().info(f'recording {name} [{msgtype}]')
        return True

    def _on_message(self, recording: TopicRecording, data: bytes, info: dict) -> None:
        stamp = (info or {}).get('received_timestamp') or time.time_ns()
        with self._lock:
            if self._writer is None:
                return
            self._writer.write(recording.name, stamp, data)
            recording.message_count += 1


ROS_ARGS_EXAMPLE = ("'--ros-args -r __ns:=/arm1' (relative topics such as joint_states then "
                    'resolve to /arm1/joint_states)')


def build_parser() -> argparse.ArgumentParser:
    """Command-line parser of ``record``."""
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description='Record topics into a rosbag2 bag (raw CDR, real QoS). '
        'Stops on Ctrl-C, SIGTERM or after --duration, always leaving a valid bag.')
    parser.add_argument('-o', '--output', type=Path,
                        help='bag folder to create (default: rosbag2_<date-time>)')
    parser.add_argument('-s', '--storage', choices=[item.value for item in StorageFormat],
                        default=StorageFormat.MCAP.value, help='storage plugin (default mcap)')
    parser.add_argument('--duration', type=_positive_float, metavar='SECONDS',
                        help='stop after this many seconds')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='topics to record; relative names resolve against the node '
                        f'namespace (default: {" ".join(DEFAULT_TOPICS)})')
    return document_ros_args(parser, ROS_ARGS_EXAMPLE)


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'must be positive, got {text}')
    return value


def _stop_after(node, duration_s: Optional[float]) -> Future:
    """Return a future that completes after ``duration_s`` (never if None)."""
    stop = Future()
    if duration_s is not None:
        def expire():
            timer.cancel()
            stop.set_result(True)
        timer = node.create_timer(duration_s, expire)
    return stop


def main(args=None) -> int:
    """Run ``record``; ``args`` are the command-line arguments without the program name."""
    argv = command_line(args)
    options = parse_without_ros_args(build_parser(), argv)
    output = options.output or default_bag_path()
    if output.exists():
        print_error(PROGRAM, f'{output} exists already; choose another output path')
        return EXIT_ERROR
    summary = None
    with RosSession(argv) as session:
        if session.stopping:
            return EXIT_OK
        node = session.create_node(NODE_NAME)
        recorder = Recorder(node, output, options.topics, options.storage)
        try:
            print(f'Recording to {recorder.start()}', flush=True)
            session.spin_until(node, _stop_after(node, options.duration))
        except BagError as error:
            print_error(PROGRAM, str(error))
            return EXIT_ERROR
        finally:
            summary = recorder.close()
    if summary is not None and summary.path.exists():
        print(f'Wrote {summary.total} messages to {summary.path}', flush=True)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
