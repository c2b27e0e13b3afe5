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
``record`` and ``replay`` stopped by a signal at any moment of start-up (issue 14, item 7).

SIGTERM while ``record`` looked for its topics ended it with exit code 1
(``RCLError: failed to initialize wait set: the given context is not
valid``, or ``Failed to create subscription``). Both tools now share the
nodes' start-up and shutdown path: a SIGINT or SIGTERM at any moment from
the start of ``main`` (its handlers installed: the process catches
SIGTERM) ends them with exit code 0 and no traceback, and a bag that was
created is complete.
"""

from pathlib import Path
import signal
import time

import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosbags.rosbag2 import Reader
from std_msgs.msg import String

from xr_planner_ros.bag.storage import StorageFormat
from xr_planner_ros.bag.synthetic import SyntheticRun, write_bag

STARTUP_TIMEOUT_S = 60.0
PROCESS_TIMEOUT_S = 30.0
# Moments after the tool's handlers are in place [s]: before rclpy.init is
# through, while the node is created, while the topics are discovered.
SIGNAL_DELAYS_S = (0.0, 0.05, 0.15, 0.3, 0.6)
SIGNALS = {'SIGINT': signal.SIGINT, 'SIGTERM': signal.SIGTERM}
# Topics the talker offers, so that discovery creates many subscriptions.
TALKER_TOPICS = tuple(f'chatter_{index}' for index in range(8))
TALK_PERIOD_S = 0.01
POLL_S = 0.002
SIGTERM_MASK = 1 << (signal.SIGTERM - 1)


def catches_sigterm(pid):
    """Whether process ``pid`` has a handler for SIGTERM (its entry point's main has begun)."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except FileNotFoundError:
        return False
    fields = dict(line.split(':\t', 1) for line in status.splitlines() if ':\t' in line)
    return bool(int(fields.get('SigCgt', '0'), 16) & SIGTERM_MASK)


def signal_at(process, signum, delay_s):
    """Send ``signum`` ``delay_s`` after the process catches SIGTERM; return its output."""
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while not catches_sigterm(process.pid):
        assert process.poll() is None, 'the tool ended before the signal'
        assert time.monotonic() < deadline, 'the tool never installed its handlers'
        time.sleep(POLL_S)
    time.sleep(delay_s)
    process.send_signal(signum)
    return process.communicate(timeout=PROCESS_TIMEOUT_S)


# What the start-up race printed. (A log line made as the context goes down
# may still be followed by rcl's "Failed to publish log message to rosout".)
RACE_ERRORS = ('Traceback', 'RCLError', 'Failed to create', 'failed to initialize')


def assert_clean(process, err):
    """Exit code 0, nothing of a traceback or an rclpy error on stderr."""
    assert process.returncode == 0, err
    for text in RACE_ERRORS:
        assert text not in err, err


@pytest.fixture
def talker(ros_context):
    """Publish on :data:`TALKER_TOPICS` from a node and a thread while the test runs."""
    import threading
    node = Node('talker', context=ros_context)
    publishers = [node.create_publisher(String, topic, QoSProfile(depth=10))
                  for topic in TALKER_TOPICS]
    stop = threading.Event()

    def talk():
        count = 0
        while not stop.is_set():
            for publisher in publishers:
                publisher.publish(String(data=f'message {count}'))
            count += 1
            stop.wait(TALK_PERIOD_S)

    thread = threading.Thread(target=talk, daemon=True)
    thread.start()
    yield node
    stop.set()
    thread.join()
    node.destroy_node()


@pytest.mark.parametrize('signame', sorted(SIGNALS))
@pytest.mark.parametrize('delay_s', SIGNAL_DELAYS_S)
def test_record_stopped_during_start_up_exits_zero_with_a_complete_bag(
        tmp_path, talker, start_tool, signame, delay_s):
    """A signal before or while ``record`` discovers its topics: exit 0, bag complete or none."""
    path = tmp_path / 'bag'
    process = start_tool('record', '-o', path, '--topics', *TALKER_TOPICS)
    out, err = signal_at(process, SIGNALS[signame], delay_s)
    assert_clean(process, err)
    if not path.exists():
        assert 'Wrote' not in out
        return
    assert (path / 'metadata.yaml').exists(), f'{path} has no metadata: incomplete bag'
    with Reader(path) as reader:
        written = sum(1 for _ in reader.messages())
        assert written == reader.message_count
    assert f'Wrote {written} messages' in out


@pytest.fixture(scope='module')
def long_bag(tmp_path_factory):
    """Write a synthetic run of a few seconds once for the module; return its path."""
    path = tmp_path_factory.mktemp('signals') / 'run'
    write_bag(path, SyntheticRun(duration_s=5.0, hold_s=0.5), StorageFormat.MCAP)
    return path


@pytest.mark.parametrize('signame', sorted(SIGNALS))
@pytest.mark.parametrize('delay_s', SIGNAL_DELAYS_S)
def test_replay_stopped_during_start_up_exits_zero(long_bag, start_tool, signame, delay_s):
    """A signal before or while ``replay`` creates its publishers: exit 0, no traceback."""
    process = start_tool('replay', long_bag, '--delay', '0.2')
    _, err = signal_at(process, SIGNALS[signame], delay_s)
    assert_clean(process, err)
