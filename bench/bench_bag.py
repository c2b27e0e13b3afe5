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
Benchmark of the bag tools with sensor_msgs/JointState at 500 Hz.

Measures

* writer throughput without DDS (rosbags, mcap and sqlite3) [msg/s];
* ``record`` (subprocess) of a 500 Hz stream published here: messages kept and
  rate, and of a burst published as fast as possible [msg/s];
* ``replay`` (subprocess) of that recording to a subscriber here: messages
  received, rate, and timing fidelity, i.e. the deviation of each replayed
  inter-arrival time from the recorded one (p50/p99/max, ms);
* the player's own ceiling: publishing as fast as it can, nobody listening.

Prints a table, or one JSON object with ``--json``. Runs in about 30 s. ROS
stays on loopback in a domain of its own (100 + pid % 100 unless
``ROS_DOMAIN_ID`` is set).

Usage::

    python bench/bench_bag.py [--json] [--seconds S] [--rate HZ]
"""

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from xr_planner_ros.core.units import NS_PER_S

DOMAIN_BASE, DOMAIN_SPAN = 100, 100
DEFAULT_SECONDS = 4.0
DEFAULT_RATE_HZ = 500.0
BURST_MESSAGES = 5000
WRITER_MESSAGES = 20000
TOPIC = '/bench/joint_states'
BURST_TOPIC = '/bench/burst'
QUEUE_DEPTH = 10000
MATCH_TIMEOUT_S = 15.0
SETTLE_S = 1.0
PROCESS_TIMEOUT_S = 60.0
REPLAY_DELAY_S = 0.5
FAST_REPLAY_RATE = 1e6
NS_PER_MS = 1_000_000
POLL_S = 0.01
TOOL_MODULES = {'record': 'xr_planner_ros.bag.record', 'replay': 'xr_planner_ros.bag.replay'}


def isolate_ros() -> None:
    """Keep ROS on loopback, in this process's own domain (inherited by subprocesses)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_DOMAIN_ID', str(DOMAIN_BASE + os.getpid() % DOMAIN_SPAN))


@dataclass(frozen=True)
class WriterResult:
    """Messages per second written straight to a bag, per storage."""

    mcap_msgs_per_s: float
    sqlite3_msgs_per_s: float


@dataclass(frozen=True)
class RecordResult:
    """What ``record`` kept of a paced stream and of a burst."""

    published: int
    recorded: int
    recorded_rate_hz: float
    burst_published: int
    burst_recorded: int
    burst_msgs_per_s: float


@dataclass(frozen=True)
class ReplayResult:
    """What a subscriber received from ``replay`` and how faithful the timing was."""

    published: int
    received: int
    received_rate_hz: float
    interarrival_deviation_p50_ms: float
    interarrival_deviation_p99_ms: float
    interarrival_deviation_max_ms: float
    player_max_msgs_per_s: float


@dataclass(frozen=True)
class BenchResult:
    """All figures of one benchmark run."""

    rate_hz: float
    seconds: float
    writer: WriterResult
    record: RecordResult
    replay: ReplayResult


def tool_command(name: str) -> list:
    """Command for console script ``name`` (or its module's ``main`` if not installed)."""
    script = Path(sys.executable).with_name(name)
    if script.exists():
        return [str(script)]
    return [sys.executable, '-c',
            f'import sys; from {TOOL_MODULES[name]} import main; sys.exit(main())']


def joint_state(index: int, rate_hz: float):
    """Build a JointState like the plant's, stamped now."""
    from sensor_msgs.msg import JointState
    message = JointState(name=['x', 'y', 'theta'])
    phase = index / rate_hz
    message.position = [math.sin(phase), math.cos(phase), phase]
    message.velocity = [math.cos(phase), -math.sin(phase), 1.0]
    message.effort = [10.0, -5.0, 0.0]
    seconds, nanoseconds = divmod(time.time_ns(), NS_PER_S)
    message.header.stamp.sec, message.header.stamp.nanosec = seconds, nanoseconds
    return message


def bench_writer(workdir: Path) -> WriterResult:
    """Write WRITER_MESSAGES JointStates with rosbags alone, for both storages."""
    from rclpy.serialization import serialize_message
    from xr_planner_ros.bag.storage import jazzy_typestore, open_writer, StorageFormat
    data = serialize_message(joint_state(0, DEFAULT_RATE_HZ))
    rates = {}
    for storage in StorageFormat:
        writer = open_writer(workdir / f'writer_{storage.value}', storage)
        connection = writer.add_connection(TOPIC, 'sensor_msgs/msg/JointState',
                                           typestore=jazzy_typestore())
        began = time.perf_counter()
        for index in range(WRITER_MESSAGES):
            writer.write(connection, index, data)
        writer.close()
        rates[storage.value] = WRITER_MESSAGES / (time.perf_counter() - began)
    return WriterResult(rates['mcap'], rates['sqlite3'])


def wait_until(predicate, timeout_s: float) -> bool:
    """Poll ``predicate`` until true or timed out."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_S)
    return True


def publish_paced(publisher, count: int, rate_hz: float) -> None:
    """Publish ``count`` JointStates on an absolute schedule at ``rate_hz``."""
    began = time.perf_counter()
    for index in range(count):
        delay = began + index / rate_hz - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        publisher.publish(joint_state(index, rate_hz))


def stop_process(process: subprocess.Popen) -> None:
    """Interrupt a tool, then kill it if it does not exit."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        process.communicate(timeout=PROCESS_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()


def bag_times(path: Path, topic: str) -> np.ndarray:
    """Receive timestamps (ns) of ``topic`` in a bag."""
    from xr_planner_ros.bag.storage import BagSource
    with BagSource(path) as bag:
        return np.array([message.timestamp_ns for message in bag.messages([topic])],
                        dtype=np.int64)


def span_rate(times_ns: np.ndarray) -> float:
    """Messages per second over the span of ``times_ns``."""
    if len(times_ns) < 2 or times_ns[-1] == times_ns[0]:
        return 0.0
    return (len(times_ns) - 1) * NS_PER_S / float(times_ns[-1] - times_ns[0])


def bench_record(context, bag: Path, seconds: float, rate_hz: float) -> RecordResult:
    """Record a paced stream and a burst with the ``record`` subprocess."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState
    node = Node('bench_publisher', context=context)
    process = subprocess.Popen(tool_command('record') + ['-o', str(bag), '--topics', TOPIC,
                                                         BURST_TOPIC],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        paced = node.create_publisher(JointState, TOPIC, QoSProfile(depth=10))
        burst = node.create_publisher(JointState, BURST_TOPIC, QoSProfile(depth=BURST_MESSAGES))
        if not wait_until(lambda: paced.get_subscription_count() > 0
                          and burst.get_subscription_count() > 0, MATCH_TIMEOUT_S):
            raise RuntimeError('record did not subscribe in time')
        count = int(seconds * rate_hz)
        publish_paced(paced, count, rate_hz)
        for index in range(BURST_MESSAGES):
            burst.publish(joint_state(index, rate_hz))
        time.sleep(SETTLE_S)
    finally:
        stop_process(process)
        node.destroy_node()
    paced_times, burst_times = bag_times(bag, TOPIC), bag_times(bag, BURST_TOPIC)
    return RecordResult(count, len(paced_times), span_rate(paced_times), BURST_MESSAGES,
                        len(burst_times), span_rate(burst_times))


class ArrivalLog:
    """Receive times of a subscription, spun in a background thread."""

    def __init__(self, context, topic: str):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState
        self.received_ns = []
        self.node = Node('bench_subscriber', context=context)
        self.subscription = self.node.create_subscription(
            JointState, topic, self._on_message, QoSProfile(depth=QUEUE_DEPTH))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _on_message(self, message, info) -> None:
        self.received_ns.append(info['received_timestamp'])

    def close(self) -> None:
        """Stop spinning and destroy the node."""
        self.executor.shutdown()
        self.thread.join()
        self.node.destroy_node()


def deviation_ms(recorded_ns: np.ndarray, received_ns: np.ndarray) -> np.ndarray:
    """|replayed inter-arrival - recorded inter-arrival| per message, in ms."""
    count = min(len(recorded_ns), len(received_ns))
    return np.abs(np.diff(received_ns[:count]) - np.diff(recorded_ns[:count])) / NS_PER_MS


def player_ceiling(context, bag: Path) -> float:
    """Messages per second BagPlayer publishes when told to go as fast as possible."""
    from rclpy.node import Node
    from xr_planner_ros.bag.replay import BagPlayer, ReplayOptions
    node = Node('bench_player', context=context)
    try:
        options = ReplayOptions(topics=(TOPIC,), rate=FAST_REPLAY_RATE, delay_s=0.0)
        with BagPlayer(node, bag, options) as player:
            began = time.perf_counter()
            summary = player.play()
            return summary.total / (time.perf_counter() - began)
    finally:
        node.destroy_node()


def bench_replay(context, bag: Path) -> ReplayResult:
    """Replay the paced stream with the ``replay`` subprocess and time the arrivals."""
    recorded = bag_times(bag, TOPIC)
    log = ArrivalLog(context, TOPIC)
    process = subprocess.Popen(
        tool_command('replay') + [str(bag), '--topics', TOPIC, '--wait-for-subscribers',
                                  str(MATCH_TIMEOUT_S), '--delay', str(REPLAY_DELAY_S)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        process.wait(timeout=PROCESS_TIMEOUT_S)
        wait_until(lambda: len(log.received_ns) >= len(recorded), SETTLE_S)
    finally:
        stop_process(process)
        log.close()
    received = np.array(log.received_ns, dtype=np.int64)
    deviation = deviation_ms(recorded, received)
    percentile = (lambda q: float(np.percentile(deviation, q)) if len(deviation) else math.nan)
    return ReplayResult(len(recorded), len(received), span_rate(received), percentile(50),
                        percentile(99), float(deviation.max()) if len(deviation) else math.nan,
                        player_ceiling(context, bag))


def run(seconds: float, rate_hz: float) -> BenchResult:
    """Run every measurement in a temporary folder."""
    isolate_ros()
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with tempfile.TemporaryDirectory(prefix='bench_bag_') as workdir:
            writer = bench_writer(Path(workdir))
            bag = Path(workdir) / 'recorded'
            record = bench_record(context, bag, seconds, rate_hz)
            replay = bench_replay(context, bag)
    finally:
        rclpy.try_shutdown(context=context)
    return BenchResult(rate_hz, seconds, writer, record, replay)


def table(result: BenchResult) -> str:
    """Human-readable table of a result."""
    record, replay, writer = result.record, result.replay, result.writer
    rows = [
        ('writer, no DDS, mcap [msg/s]', f'{writer.mcap_msgs_per_s:,.0f}'),
        ('writer, no DDS, sqlite3 [msg/s]', f'{writer.sqlite3_msgs_per_s:,.0f}'),
        (f'record {result.rate_hz:g} Hz: recorded / published',
         f'{record.recorded} / {record.published}'),
        ('record: recorded rate [msg/s]', f'{record.recorded_rate_hz:.1f}'),
        ('record burst: recorded / published',
         f'{record.burst_recorded} / {record.burst_published}'),
        ('record burst: throughput [msg/s]', f'{record.burst_msgs_per_s:,.0f}'),
        ('replay: received / recorded', f'{replay.received} / {replay.published}'),
        ('replay: received rate [msg/s]', f'{replay.received_rate_hz:.1f}'),
        ('replay: inter-arrival deviation p50 [ms]',
         f'{replay.interarrival_deviation_p50_ms:.3f}'),
        ('replay: inter-arrival deviation p99 [ms]',
         f'{replay.interarrival_deviation_p99_ms:.3f}'),
        ('replay: inter-arrival deviation max [ms]',
         f'{replay.interarrival_deviation_max_ms:.3f}'),
        ('player ceiling, no subscriber [msg/s]', f'{replay.player_max_msgs_per_s:,.0f}'),
    ]
    width = max(len(name) for name, _ in rows)
    title = f'bag tools benchmark: JointState, {result.rate_hz:g} Hz for {result.seconds:g} s'
    return '\n'.join([title] + [f'{name:<{width}}  {value:>15}' for name, value in rows])


def main(args=None) -> int:
    """Run the benchmark and print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--seconds', type=float, default=DEFAULT_SECONDS,
                        help=f'length of the paced stream (default {DEFAULT_SECONDS:g})')
    parser.add_argument('--rate', type=float, default=DEFAULT_RATE_HZ,
                        help=f'rate of the paced stream (default {DEFAULT_RATE_HZ:g})')
    options = parser.parse_args(args)
    result = run(options.seconds, options.rate)
    print(json.dumps(asdict(result)) if options.json else table(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
