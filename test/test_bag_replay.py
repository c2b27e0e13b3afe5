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

"""``replay`` and ``BagPlayer``: real rosbag2 bags and synthetic runs to rclpy subscribers."""

import threading
import time

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Writer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.bag import record, replay
from xr_planner_ros.bag.replay import BagPlayer, ReplayOptions
from xr_planner_ros.bag.storage import (BagError, BagSource, jazzy_typestore,
                                        NANOSECONDS_PER_SECOND, StorageFormat)
from xr_planner_ros.bag.synthetic import DIAGNOSTICS_PERIOD_S, SyntheticRun, write_bag

TALKER_TEXTS = [f'Hello, world! {index}' for index in range(10)]
WBAG_MESSAGES = 6074
RUN = SyntheticRun(duration_s=0.6, hold_s=0.2)
FAST = 2.0
CLOCK_HZ = 50.0
SHORT_DELAY_S = 0.3
CROSS_PROCESS_DELAY_S = 0.5
SUBSCRIBER_WAIT_S = 20.0
PROCESS_TIMEOUT_S = 60.0
DELIVERY_TIMEOUT_S = 30.0
MATCH_TIMEOUT_S = 60.0
STALL_ALLOWANCE_S = 1.0
EARLY_ALLOWANCE_S = 0.05
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
VOLATILE = QoSProfile(depth=1000)
# Bytes of a JointState's CDR before its frame_id length: the encapsulation
# header (4) and the stamp (8).
CDR_FRAME_ID_OFFSET = 12


class Inbox:
    """Messages received on one topic, with their receive times (ns)."""

    def __init__(self, node: Node, msg_type, topic: str, qos: QoSProfile = VOLATILE):
        self.messages = []
        self.received_ns = []
        self.subscription = node.create_subscription(msg_type, topic, self._on_message, qos)

    def matched(self, player: BagPlayer, topic: str) -> bool:
        """Whether this subscription and the player's publisher of ``topic`` match both ways."""
        return (self.subscription.get_publisher_count() > 0
                and topic not in player.unmatched_topics)

    def _on_message(self, message, info) -> None:
        self.messages.append(message)
        self.received_ns.append(info['received_timestamp'])


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    """Write a short synthetic run once for the module; return its path and counts."""
    path = tmp_path_factory.mktemp('replay') / 'run'
    return path, write_bag(path, RUN, StorageFormat.MCAP)


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_talker_fixture_reaches_a_subscriber(rosbag2_fixtures, ros_context, spinning,
                                             start_tool, wait_for, storage):
    """Replay rosbag2's talker bag: the 10 strings reach a subscriber in order."""
    listener = spinning(Node('listener', context=ros_context))
    inbox = Inbox(listener, String, '/topic', QoSProfile(depth=10))
    process = start_tool('replay', rosbag2_fixtures / storage / 'talker', '--rate', '4',
                         '--wait-for-subscribers', SUBSCRIBER_WAIT_S,
                         '--delay', CROSS_PROCESS_DELAY_S, '--topics', '/topic')
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    assert process.returncode == 0, err
    assert wait_for(lambda: len(inbox.messages) >= len(TALKER_TEXTS), DELIVERY_TIMEOUT_S), \
        ([message.data for message in inbox.messages], out, err)
    assert [message.data for message in inbox.messages] == TALKER_TEXTS
    assert 'differs from the data file' in err  # the folder's metadata QoS is stale
    assert 'replayed 10 messages' in out


def test_uninstalled_types_are_skipped_with_a_warning(rosbag2_fixtures, start_tool):
    """Replay a bag of uninstalled types: a warning per topic, exit 0."""
    process = start_tool('replay', rosbag2_fixtures / 'mcap' /
                         'bag_with_topics_and_service_events', '--delay', '0')
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    assert process.returncode == 0, err
    assert 'skipping /test_topic1: message type test_msgs/msg/Strings is not installed' in err
    assert 'test_msgs/srv/BasicTypes_Event' in err
    assert 'nothing to replay' in err


@pytest.mark.parametrize('relative', ['sqlite3/wrong_rmw_test', 'sqlite3/no_such_bag'])
def test_unreadable_bag_is_refused(rosbag2_fixtures, start_tool, relative):
    """Replay a wrong-format or missing bag: exit 1 and a one-line error."""
    process = start_tool('replay', rosbag2_fixtures / relative)
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    assert process.returncode == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('replay: error:')
    assert ('wrong_format' if 'wrong' in relative else 'does not exist') in lines[0]


@pytest.mark.parametrize('tool', ['record', 'replay'])
def test_help_mentions_the_ros_arguments(tool, capsys):
    """``record --help`` and ``replay --help`` show ``[--ros-args ...]``, as the README does."""
    module = {'record': record, 'replay': replay}[tool]
    with pytest.raises(SystemExit) as exit_info:
        module.main(['--help'])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith(f'usage: {tool}')
    assert '[--ros-args ...]' in text and 'ROS arguments follow --ros-args' in text


def test_bad_rate_is_an_argument_error():
    """Give ``--rate 0``: an argument error (exit 2) before ROS starts."""
    with pytest.raises(SystemExit) as exit_info:
        replay.main(['some_bag', '--rate', '0'])
    assert exit_info.value.code == 2


def test_run_timing_clock_and_latched_reference(run_bag, ros_context, spinning, wait_for):
    """Replay at twice the speed: counts, timing, /clock and a latched reference."""
    path, counts = run_bag
    listener = spinning(Node('listener', context=ros_context))
    states = Inbox(listener, JointState, '/joint_states')
    clock = Inbox(listener, Clock, '/clock', QoSProfile(depth=100))
    player_node = Node('player', context=ros_context)
    options = ReplayOptions(rate=FAST, clock_hz=CLOCK_HZ, delay_s=SHORT_DELAY_S)
    try:
        with BagPlayer(player_node, path, options) as player:
            # Matched before playing: the delay alone did not always cover discovery.
            assert wait_for(lambda: states.matched(player, '/joint_states'), MATCH_TIMEOUT_S)
            summary = player.play()
            assert wait_for(lambda: len(states.messages) == counts['/joint_states'],
                            DELIVERY_TIMEOUT_S)
            late = Inbox(listener, JointTrajectory, '/reference', LATCHED)
            assert wait_for(lambda: len(late.messages) == 1, DELIVERY_TIMEOUT_S)  # latched
    finally:
        player_node.destroy_node()
    assert summary.published == counts and not summary.interrupted and summary.passes == 1
    bag_span_s = RUN.total_s / FAST  # playback may run late after a stall, never early
    assert SHORT_DELAY_S + bag_span_s <= summary.wall_time_s
    assert summary.wall_time_s < SHORT_DELAY_S + bag_span_s + STALL_ALLOWANCE_S
    received_span_s = (states.received_ns[-1] - states.received_ns[0]) / NANOSECONDS_PER_SECOND
    assert bag_span_s - EARLY_ALLOWANCE_S < received_span_s < bag_span_s + STALL_ALLOWANCE_S
    assert late.messages[0].joint_names == ['x', 'y', 'theta', 'xi']
    with BagSource(path) as bag:
        first_ns, last_ns = bag.start_time_ns, bag.start_time_ns + bag.duration_ns
    clock_ns = np.array([message.clock.sec * NANOSECONDS_PER_SECOND + message.clock.nanosec
                         for message in clock.messages])
    assert len(clock_ns) >= CLOCK_HZ * bag_span_s / 2
    assert np.all(clock_ns >= first_ns) and np.all(clock_ns <= last_ns + NANOSECONDS_PER_SECOND)
    assert np.all(np.diff(clock_ns) >= 0)


def test_topic_filter_and_start_offset(run_bag, ros_context):
    """Replay one topic from 0.5 s on: only its later messages are published."""
    path, _ = run_bag
    offset_s = 0.5
    with BagSource(path) as bag:
        cut = bag.start_time_ns + int(offset_s * NANOSECONDS_PER_SECOND)
        expected = sum(1 for message in bag.messages(['/joint_states'])
                       if message.timestamp_ns >= cut)
    node = Node('player', context=ros_context)
    try:
        options = ReplayOptions(topics=('joint_states',), rate=10.0, start_offset_s=offset_s,
                                delay_s=0.0)
        with BagPlayer(node, path, options) as player:
            assert player.topics == ('/joint_states',)
            summary = player.play()
    finally:
        node.destroy_node()
    assert summary.published == {'/joint_states': expected}


def test_loop_until_stopped(run_bag, ros_context):
    """Loop until stop(): several complete passes, then interrupted."""
    node = Node('player', context=ros_context)
    try:
        with BagPlayer(node, run_bag[0], ReplayOptions(rate=20.0, loop=True,
                                                       delay_s=0.0)) as player:
            stopper = threading.Timer(1.0, player.stop)
            stopper.start()
            summary = player.play()
            stopper.join()
    finally:
        node.destroy_node()
    assert summary.interrupted and summary.passes >= 2


def test_split_bag_is_replayed_whole(rosbag2_fixtures, ros_context):
    """Replay the split wbag: all 6074 messages of the 8 topics are published."""
    node = Node('player', context=ros_context)
    try:
        with BagPlayer(node, rosbag2_fixtures / 'mcap' / 'wbag',
                       ReplayOptions(delay_s=0.0)) as player:
            summary = player.play()
    finally:
        node.destroy_node()
    assert summary.total == WBAG_MESSAGES and len(summary.published) == 8


def test_mixed_bag_skips_only_what_cannot_be_published(tmp_path, ros_context):
    """Replay a bag with an uninstalled type and an invalid name: only those are skipped."""
    path = tmp_path / 'mixed'
    typestore = jazzy_typestore()
    with Writer(path, version=9) as writer:
        known = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=typestore)
        unknown = writer.add_connection('/odd', 'odd_msgs/msg/Thing', msgdef='int32 value',
                                        rihs01='RIHS01_' + '0' * 64)
        invalid = writer.add_connection('/not a topic!', 'std_msgs/msg/String',
                                        typestore=typestore)
        for index in range(3):
            message = typestore.types['std_msgs/msg/String'](data=f'text {index}')
            data = typestore.serialize_cdr(message, known.msgtype)
            writer.write(known, index, data)
            writer.write(invalid, index, data)
            writer.write(unknown, index, b'\x00\x01\x00\x00\x07\x00\x00\x00')
    node = Node('player', context=ros_context)
    try:
        with BagPlayer(node, path, ReplayOptions(delay_s=0.0)) as player:
            skipped = player.skipped
            summary = player.play()
    finally:
        node.destroy_node()
    assert [(item.name, item.msgtype) for item in skipped] == [
        ('/odd', 'odd_msgs/msg/Thing'), ('/not a topic!', 'std_msgs/msg/String')]
    assert summary.published == {'/chatter': 3}


def corrupt_bag(path, storage):
    """
    Write a synthetic run and flip 8 bytes mid-file, inside a joint_states message.

    The bytes flipped are the frame_id length and the first name characters of
    the middle JointState, so that message no longer decodes (as in the bag
    that ``replay`` published with exit 0). Returns the topic counts.
    """
    counts = write_bag(path, RUN, storage)
    typestore = jazzy_typestore()
    with BagSource(path) as bag:
        states = [message.data for message in bag.messages(['/joint_states'])]
    target = states[len(states) // 2]
    data_file = next(f for f in path.iterdir() if f.suffix in ('.mcap', '.db3'))
    raw = bytearray(data_file.read_bytes())
    start = raw.find(target)
    assert start > 0 and raw.find(target, start + 1) < 0, 'the message must be stored once'
    for offset in range(start + CDR_FRAME_ID_OFFSET, start + CDR_FRAME_ID_OFFSET + 8):
        raw[offset] ^= 0xFF
    data_file.write_bytes(bytes(raw))
    with BagSource(path) as bag:
        broken = 0
        for message in bag.messages(['/joint_states']):
            try:
                typestore.deserialize_cdr(message.data, 'sensor_msgs/msg/JointState')
            except Exception:  # noqa: B902 - any decoder error marks the corrupt one
                broken += 1
    assert broken == 1, 'the corruption must break exactly one JointState'
    return counts


@pytest.mark.parametrize('storage', [StorageFormat.SQLITE3, StorageFormat.MCAP])
def test_replay_refuses_a_corrupt_bag_before_publishing(tmp_path, ros_context, spinning,
                                                        start_tool, storage):
    """8 bytes flipped in a JointState: exit 1, one line naming it, nothing published."""
    path = tmp_path / 'corrupt'
    counts = corrupt_bag(path, storage)
    listener = spinning(Node('listener', context=ros_context))
    inboxes = [Inbox(listener, JointState, '/joint_states'),
               Inbox(listener, JointTrajectory, '/reference', LATCHED)]
    process = start_tool('replay', path, '--delay', '0')
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    assert process.returncode == 1, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('replay: error: corrupt data'), err
    middle = counts['/joint_states'] // 2 + 1
    assert f'message {middle} on /joint_states' in lines[0]
    assert 'not a valid sensor_msgs/msg/JointState' in lines[0]
    assert '1 of ' in lines[0] and 'nothing was published' in lines[0]
    assert not out
    assert not any(inbox.messages for inbox in inboxes)


def test_player_checks_every_message_it_would_publish(tmp_path, ros_context):
    """BagPlayer: check_messages counts a sound bag, raises on a corrupt one."""
    sound, broken = tmp_path / 'sound', tmp_path / 'broken'
    counts = write_bag(sound, RUN, StorageFormat.SQLITE3)
    corrupt_bag(broken, StorageFormat.SQLITE3)
    node = Node('player', context=ros_context)
    try:
        with BagPlayer(node, sound, ReplayOptions(delay_s=0.0)) as player:
            assert player.check_messages() == sum(counts.values())
        with BagPlayer(node, broken, ReplayOptions(topics=('/goal', '/diagnostics'),
                                                   delay_s=0.0)) as player:
            assert player.check_messages() == counts['/goal'] + counts['/diagnostics']
        with BagPlayer(node, broken, ReplayOptions(delay_s=0.0)) as player:
            with pytest.raises(BagError, match='corrupt data'):
                player.play()
    finally:
        node.destroy_node()


def test_player_refuses_an_unreadable_bag(rosbag2_fixtures, ros_context):
    """Open the wrong-format bag in BagPlayer: BagError naming the format."""
    node = Node('player', context=ros_context)
    try:
        with pytest.raises(BagError, match='wrong_format'):
            BagPlayer(node, rosbag2_fixtures / 'sqlite3' / 'wrong_rmw_test')
    finally:
        node.destroy_node()


def test_options_are_validated():
    """Build ReplayOptions with impossible values: ValueError."""
    for bad in ({'rate': 0.0}, {'start_offset_s': -1.0}, {'clock_hz': 0.0},
                {'wait_for_subscribers_s': -1.0}):
        with pytest.raises(ValueError):
            ReplayOptions(**bad)


def test_playback_waits_for_the_recorded_gaps(tmp_path, ros_context):
    """Replay 1 Hz diagnostics at rate 4: playback takes the scaled bag time."""
    path = tmp_path / 'long'
    counts = write_bag(path, SyntheticRun(), StorageFormat.SQLITE3)
    rate = 4.0
    node = Node('player', context=ros_context)
    began = time.monotonic()
    try:
        with BagPlayer(node, path, ReplayOptions(topics=('/goal', '/diagnostics'), rate=rate,
                                                 delay_s=0.0)) as player:
            summary = player.play()
    finally:
        node.destroy_node()
    assert summary.published == {'/goal': counts['/goal'],
                                 '/diagnostics': counts['/diagnostics']}
    last_diagnostics_s = (counts['/diagnostics'] - 1) * DIAGNOSTICS_PERIOD_S
    assert time.monotonic() - began >= last_diagnostics_s / rate
