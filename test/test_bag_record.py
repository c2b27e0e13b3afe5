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

"""``Recorder`` and ``record`` against real rclpy publishers (DDS on loopback)."""

import signal
import time

import pytest
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.bag.record import Recorder
from xr_planner_ros.bag.report import compute_report
from xr_planner_ros.bag.ros_support import import_message_type
from xr_planner_ros.bag.storage import NANOSECONDS_PER_SECOND, StorageFormat
from xr_planner_ros.bag.synthetic import SyntheticRun, TOPIC_TYPES

NAMESPACE = '/robot'
RUN = SyntheticRun(duration_s=0.6, hold_s=0.2)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
# Deep enough for every message a test publishes: a reliable KEEP_LAST writer
# drops its oldest unacknowledged sample when the history is full, which lost
# messages when the recorder stalled under load.
VOLATILE = QoSProfile(depth=1000)
FAST_DISCOVERY_S = 0.1
MATCH_TIMEOUT_S = 60.0
DELIVERY_TIMEOUT_S = 60.0
PROCESS_TIMEOUT_S = 60.0
CHATTER_MESSAGES = 100
CHATTER_PERIOD_S = 0.005
# After the recorder acknowledged every message, time for its executor to take
# them from the reader before the signal (record does not drain on a signal).
SETTLE_S = 0.5
# --duration of the first attempt; doubled while the recorder matched the talker
# too late in the run to record it (discovery took most of the duration).
RECORD_DURATIONS_S = (3.0, 6.0, 12.0, 24.0)
# How long the talker must have seen the recorder's subscription before it stopped.
MIN_MATCHED_S = 1.0
STOP_TOLERANCE_S = 0.5


def absolute(topic: str) -> str:
    """Return the fully qualified name of a run topic in the test namespace."""
    return '/diagnostics' if topic == 'diagnostics' else f'{NAMESPACE}/{topic}'


def read_bag(path):
    """Return {topic: (connection, [raw messages])} of a bag."""
    with Reader(path) as reader:
        content = {conn.topic: (conn, []) for conn in reader.connections}
        for conn, _, data in reader.messages():
            content[conn.topic][1].append(bytes(data))
    return content


class RunPublisher:
    """Publishes the synthetic run from a node, with the QoS the real nodes use."""

    def __init__(self, node: Node):
        self.node = node
        self.publishers = {
            topic: node.create_publisher(import_message_type(msgtype), topic if topic !=
                                         'diagnostics' else '/diagnostics',
                                         LATCHED if topic == 'reference' else VOLATILE)
            for topic, msgtype in TOPIC_TYPES.items()}
        self.first = {}

    def publish(self, topic: str, start_ns: int, offset_s: float) -> None:
        """Publish the message of ``topic`` at ``offset_s``; keep the first one of each topic."""
        message = RUN.message(import_message_type, topic, start_ns, offset_s)
        self.first.setdefault(topic, message)
        self.publishers[topic].publish(message)

    def all_matched(self) -> bool:
        """Tell whether every publisher has a subscriber (the recorder)."""
        return all(pub.get_subscription_count() > 0 for pub in self.publishers.values())

    def play(self, start_ns: int) -> dict:
        """Publish everything but the reference in real time; return counts per topic."""
        counts = {}
        began = time.monotonic()
        for item in RUN.schedule():
            if item.topic == 'reference':
                continue
            time.sleep(max(0.0, began + item.offset_s - time.monotonic()))
            self.publish(item.topic, start_ns, item.offset_s)
            counts[absolute(item.topic)] = counts.get(absolute(item.topic), 0) + 1
        return counts


@pytest.mark.parametrize('storage', list(StorageFormat), ids=lambda item: item.value)
def test_round_trip_in_process(tmp_path, ros_context, spinning, wait_for, storage):
    """Record a synthetic run in-process: counts, types, bytes, QoS and report match."""
    publisher_node = Node('run_publisher', namespace=NAMESPACE, context=ros_context)
    try:
        run = RunPublisher(publisher_node)
        start_ns = time.time_ns()
        run.publish('reference', start_ns, 0.0)  # latched before the recorder exists
        recorder_node = spinning(Node('recorder', namespace=NAMESPACE, context=ros_context))
        path = tmp_path / 'run'
        recorder = Recorder(recorder_node, path, storage=storage.value,
                            discovery_period_s=FAST_DISCOVERY_S)
        assert recorder.start() == path
        assert wait_for(run.all_matched, MATCH_TIMEOUT_S)
        expected = {absolute('reference'): 1, **run.play(start_ns)}
        assert wait_for(lambda: recorder.message_counts() == expected, DELIVERY_TIMEOUT_S), \
            recorder.message_counts()
        summary = recorder.close()
    finally:
        publisher_node.destroy_node()
    assert summary.message_counts == expected

    content = read_bag(path)
    assert {name: len(raw) for name, (_, raw) in content.items()} == expected
    for topic, msgtype in TOPIC_TYPES.items():
        connection, raw = content[absolute(topic)]
        assert connection.msgtype == msgtype
        assert deserialize_message(raw[0], type(run.first[topic])) == run.first[topic]
        durability = connection.ext.offered_qos_profiles[0].durability
        latched = topic == 'reference'
        assert durability == (QosDurability.TRANSIENT_LOCAL if latched
                              else QosDurability.VOLATILE)
        assert connection.ext.offered_qos_profiles[0].reliability == QosReliability.RELIABLE
    metadata = (path / 'metadata.yaml').read_text()
    assert 'version: 9' in metadata and f'storage_identifier: {storage.value}' in metadata

    result = compute_report(path)
    assert result['final_position_error_m'] == pytest.approx(0.05, abs=1e-9)
    assert result['controller_samples'] == expected[absolute('controller/commands')]


def test_recorder_refuses_an_existing_path(tmp_path, ros_context):
    """Start on an existing folder: BagError, nothing overwritten."""
    node = Node('recorder', context=ros_context)
    try:
        with pytest.raises(Exception, match='exists already'):
            Recorder(node, tmp_path).start()
    finally:
        node.destroy_node()


@pytest.mark.parametrize('stop_signal, storage', [
    pytest.param(signal.SIGINT, 'sqlite3', id='SIGINT-sqlite3'),
    pytest.param(signal.SIGTERM, 'mcap', id='SIGTERM-mcap')])
def test_interrupt_leaves_a_complete_bag(tmp_path, ros_context, start_tool, wait_for,
                                         stop_signal, storage):
    """Stop ``record`` by signal: exit 0, every message kept, latched QoS stored."""
    node = Node('talker', context=ros_context)
    try:
        reference = node.create_publisher(JointTrajectory, 'reference', LATCHED)
        reference.publish(RUN.reference_message(import_message_type, time.time_ns()))
        path = tmp_path / 'interrupted'
        process = start_tool('record', '-o', path, '--storage', storage,
                             '--topics', 'chatter', 'reference')
        assert wait_for(lambda: reference.get_subscription_count() > 0, MATCH_TIMEOUT_S)
        chatter = node.create_publisher(String, 'chatter', VOLATILE)  # appears after start
        assert wait_for(lambda: chatter.get_subscription_count() > 0, MATCH_TIMEOUT_S)
        for index in range(CHATTER_MESSAGES):
            chatter.publish(String(data=f'message {index}'))
            time.sleep(CHATTER_PERIOD_S)
        assert chatter.wait_for_all_acked(Duration(seconds=DELIVERY_TIMEOUT_S)), \
            'the recorder did not acknowledge every message'
        time.sleep(SETTLE_S)
        process.send_signal(stop_signal)
        out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    finally:
        node.destroy_node()
    assert process.returncode == 0, err
    assert f'Recording to {path}' in out and f'Wrote {CHATTER_MESSAGES + 1} messages' in out
    content = read_bag(path)
    assert len(content['/chatter'][1]) == CHATTER_MESSAGES
    assert deserialize_message(content['/chatter'][1][-1], String).data == 'message 99'
    connection, raw = content['/reference']
    assert len(raw) == 1
    assert connection.ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL


def record_for(tmp_path, start_tool, chatter, duration_s):
    """
    Run ``record --duration`` in the namespace while ``chatter`` publishes.

    Returns ``(process, out, err, path, matched_s)``; ``matched_s`` is how long
    before the recorder stopped the talker had seen its subscription.
    """
    path = tmp_path / f'timed_{duration_s:g}'
    began = time.monotonic()
    process = start_tool('record', '-o', path, '--duration', duration_s,
                         '--topics', 'chatter', '--ros-args', '-r', f'__ns:={NAMESPACE}')
    matched_at = None
    while process.poll() is None and time.monotonic() - began < PROCESS_TIMEOUT_S:
        chatter.publish(String(data='tick'))
        if matched_at is None and chatter.get_subscription_count() > 0:
            matched_at = time.monotonic()
        time.sleep(CHATTER_PERIOD_S)
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    matched_s = 0.0 if matched_at is None else time.monotonic() - matched_at
    return process, out, err, path, matched_s


def test_duration_limit_and_namespace(tmp_path, ros_context, start_tool):
    """
    Run ``record --duration`` in a namespace: stops by itself, topic resolved.

    The duration runs from the recorder's start, discovery included; under
    load the recorder once matched the talker only after its 3 s and recorded
    nothing. A run in which the talker saw the recorder's subscription for
    less than ``MIN_MATCHED_S`` proves nothing: it is run again with twice
    the duration.
    """
    node = Node('talker', namespace=NAMESPACE, context=ros_context)
    try:
        chatter = node.create_publisher(String, 'chatter', VOLATILE)
        for duration_s in RECORD_DURATIONS_S:
            process, out, err, path, matched_s = record_for(tmp_path, start_tool, chatter,
                                                            duration_s)
            assert process.returncode == 0, err
            if matched_s >= MIN_MATCHED_S:
                break
    finally:
        node.destroy_node()
    assert matched_s >= MIN_MATCHED_S, \
        f'the recorder never matched the talker within {RECORD_DURATIONS_S} s'
    content = read_bag(path)
    assert list(content) == [f'{NAMESPACE}/chatter']
    assert len(content[f'{NAMESPACE}/chatter'][1]) > 0, (matched_s, err)
    with Reader(path) as reader:
        assert reader.duration < (duration_s + STOP_TOLERANCE_S) * NANOSECONDS_PER_SECOND


def test_existing_output_is_refused(tmp_path, start_tool):
    """Give ``record`` an existing output folder: exit 1 and a one-line error."""
    process = start_tool('record', '-o', tmp_path)
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    assert process.returncode == 1
    assert err.strip().startswith('record: error:') and 'exists already' in err
