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
Replay a rosbag2 bag: republish the recorded bytes with their timing and QoS.

Reads sqlite3 and mcap bags, split bags and metadata versions 4 to 9 (through
:class:`~xr_planner_ros.bag.storage.BagSource`). Each topic is published
with its recorded QoS (a latched TRANSIENT_LOCAL topic stays latched) and the
raw CDR bytes are published unchanged. Topics whose message type is not
installed here are skipped with a warning.

Command line::

    replay BAG [--topics TOPIC ...] [--rate R] [--start-offset S] [--loop]
               [--clock [HZ]] [--delay S] [--wait-for-subscribers [S]] [--ros-args ...]

Every message to be replayed is decoded once before the first is published
(a pre-pass of about 40 us per message: 0.37 s for the 8827 messages of a
22 s synthetic run, 2 % of its playing time); a bag with a message that does not
decode as its type (corrupt CDR) is refused, with nothing published. A
corrupt byte inside a number cannot be seen this way: the CDR stays valid.

Exit codes: 0 replayed (also when interrupted, by Ctrl-C or SIGTERM at any
moment, or when every topic had to be skipped: the warnings say why), 1 the
bag cannot be read or holds a message that does not decode (one-line error
on stderr, nothing published), 2 bad arguments. Start-up and shutdown are
those of every entry point of the package
(:class:`xr_planner_ros.nodes.runner.RosSession`).
"""

import argparse
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence, Tuple

from rclpy.duration import Duration
from rclpy.exceptions import InvalidTopicNameException
from rclpy.qos import InvalidQoSProfileException, QoSProfile
from rclpy.serialization import deserialize_message

from .qos import publisher_qos
from .ros_support import (command_line, document_ros_args, EXIT_ERROR, EXIT_OK,
                          import_message_type, parse_without_ros_args, print_error)
from .storage import BagError, BagSource, CDR, jazzy_typestore, NANOSECONDS_PER_SECOND
from ..nodes.runner import RosSession

PROGRAM = 'replay'
NODE_NAME = 'bag_player'
CLOCK_TOPIC = '/clock'
CLOCK_MSGTYPE = 'rosgraph_msgs/msg/Clock'
DEFAULT_CLOCK_HZ = 40.0
"""Rate of /clock with a bare ``--clock`` (that of ``ros2 bag play --clock``)."""

DEFAULT_DELAY_S = 0.5
"""Pause between creating the publishers and the first message, for DDS discovery."""

DEFAULT_SUBSCRIBER_WAIT_S = 10.0
"""Longest wait for subscribers with a bare ``--wait-for-subscribers``."""

MAX_SLEEP_S = 0.05
"""Longest single sleep, so that a stop request or Ctrl-C is seen quickly."""

SPIN_MARGIN_NS = 200_000
"""The last part of each wait is busy-waited: sleep() alone overshoots by ~0.1 ms."""

ACK_TIMEOUT_S = 2.0
"""How long to wait at the end for reliable subscribers to acknowledge everything."""


@dataclass(frozen=True)
class ReplayOptions:
    """
    How to replay.

    Attributes
    ----------
    topics : tuple of str, optional
        Only these topics (names as in the bag; a leading ``/`` is optional).
    rate : float
        Playback speed factor (2.0 plays twice as fast).
    start_offset_s : float
        Skip this many seconds from the start of the bag.
    loop : bool
        Start again at the end, until stopped.
    clock_hz : float, optional
        Publish bag time as rosgraph_msgs/Clock on /clock at this rate.
    delay_s : float
        Pause before the first message.
    wait_for_subscribers_s : float, optional
        First wait up to this long until every replayed topic has a subscriber.

    """

    topics: Optional[Tuple[str, ...]] = None
    rate: float = 1.0
    start_offset_s: float = 0.0
    loop: bool = False
    clock_hz: Optional[float] = None
    delay_s: float = DEFAULT_DELAY_S
    wait_for_subscribers_s: Optional[float] = None

    def __post_init__(self):
        if not self.rate > 0:
            raise ValueError(f'rate must be positive, got {self.rate}')
        if min(self.start_offset_s, self.delay_s, self.wait_for_subscribers_s or 0.0) < 0:
            raise ValueError('start offset, delay and wait must not be negative')
        if self.clock_hz is not None and not self.clock_hz > 0:
            raise ValueError(f'clock rate must be positive, got {self.clock_hz}')


@dataclass(frozen=True)
class SkippedTopic:
    """A bag topic that is not replayed, and why."""

    name: str
    msgtype: str
    reason: str


@dataclass(frozen=True)
class ReplaySummary:
    """
    Outcome of :meth:`BagPlayer.play`.

    Attributes
    ----------
    published : dict
        Messages published per topic.
    passes : int
        Complete passes through the bag.
    interrupted : bool
        True if stopped (stop(), Ctrl-C or ROS shutdown) before the end.
    wall_time_s : float
        Time spent playing, delay included.

    """

    published: Dict[str, int]
    passes: int
    interrupted: bool
    wall_time_s: float

    @property
    def total(self) -> int:
        """Total number of messages published."""
        return sum(self.published.values())


@dataclass(frozen=True)
class PlaybackClock:
    """Map between bag time and monotonic wall time for one pass at a given rate."""

    bag_start_ns: int
    wall_start_ns: int
    rate: float

    def wall_ns(self, bag_ns: int) -> int:
        """Monotonic time at which the message stamped ``bag_ns`` is due."""
        return self.wall_start_ns + int((bag_ns - self.bag_start_ns) / self.rate)

    def bag_ns(self, wall_ns: int) -> int:
        """Bag time that corresponds to monotonic time ``wall_ns``."""
        return self.bag_start_ns + int((wall_ns - self.wall_start_ns) * self.rate)


def _canonical(name: str) -> str:
    return '/' + name.lstrip('/')


class BagPlayer:
    """
    Republish a bag's messages from an rclpy node, with recorded timing and QoS.

    Parameters
    ----------
    node : rclpy.node.Node
        Node that owns the publishers. Playing does not need it to be spun.
    bag : str, pathlib.Path or BagSource
        The bag; a path is opened (and closed by :meth:`close`), a BagSource is used as is.
    options : ReplayOptions
        What and how to play.

    Raises
    ------
    BagError
        If the bag cannot be read.

    """

    def __init__(self, node, bag, options: ReplayOptions = ReplayOptions()):
        self._node = node
        self._options = options
        self._owns_source = not isinstance(bag, BagSource)
        self._source = BagSource(bag) if self._owns_source else bag
        if self._owns_source:
            self._source.open()
        self._stop = threading.Event()
        self._publishers = {}
        self._message_classes = {}
        self._skipped = []
        self._clock_publisher = None
        self._next_clock_ns = 0
        try:
            self._create_publishers()
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> 'BagPlayer':
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        self.close()

    @property
    def topics(self) -> tuple:
        """Names of the topics that will be replayed."""
        return tuple(self._publishers)

    @property
    def unmatched_topics(self) -> tuple:
        """Replayed topics whose publisher has no matched subscriber yet."""
        return tuple(self._unmatched())

    @property
    def skipped(self) -> tuple:
        """Topics of the bag that are not replayed, as :class:`SkippedTopic`."""
        return tuple(self._skipped)

    def stop(self) -> None:
        """Ask :meth:`play` (possibly running in another thread) to return soon."""
        self._stop.set()

    def close(self) -> None:
        """Destroy the publishers and close the bag if this player opened it."""
        for publisher in self._publishers.values():
            self._node.destroy_publisher(publisher)
        self._publishers.clear()
        if self._clock_publisher is not None:
            self._node.destroy_publisher(self._clock_publisher)
            self._clock_publisher = None
        if self._owns_source:
            self._source.close()

    def play(self) -> ReplaySummary:
        """
        Play the bag (blocking) and return what was published.

        Raises
        ------
        BagError
            If a data file turns out to be corrupt while it is read, or a
            message to be replayed does not decode (see
            :meth:`check_messages`); nothing is published then.

        """
        began = time.monotonic()
        counts = {name: 0 for name in self._publishers}
        if not self._publishers:
            self._warn(f'nothing to replay: no topic of {self._source.path} can be published')
            return ReplaySummary(counts, 0, False, 0.0)
        start_ns = self._source.start_time_ns + int(
            self._options.start_offset_s * NANOSECONDS_PER_SECOND)
        self.check_messages()
        completed = (self._await_subscribers(start_ns)
                     and self._pause(self._options.delay_s, start_ns))
        passes = 0
        while completed and self._publishers:
            published_before = sum(counts.values())
            completed = self._play_pass(start_ns, counts)
            passes += int(completed)
            nothing_played = sum(counts.values()) == published_before
            if not self._options.loop or nothing_played:
                break
        if completed:
            self._wait_for_acknowledgements()
        return ReplaySummary(counts, passes, not completed, time.monotonic() - began)

    def check_messages(self) -> int:
        """
        Decode every message that :meth:`play` would publish; return how many.

        Raises
        ------
        BagError
            Naming the first message that does not decode as its type (its
            topic, index on the topic and bag time) and how many do not.

        """
        checked, bad, first = 0, 0, None
        index = dict.fromkeys(self._publishers, 0)
        for message in self._source.messages(self.topics, start_ns=self._skip_until()):
            index[message.topic] += 1
            checked += 1
            try:
                deserialize_message(message.data, self._message_classes[message.topic])
            except Exception:  # noqa: B902 - rclpy raises its own error types
                bad += 1
                first = first or (message, index[message.topic])
        if first is not None:
            message, number = first
            raise BagError(self._undecodable(message, number, bad, checked))
        return checked

    def _undecodable(self, message, number: int, bad: int, checked: int) -> str:
        """One line on an undecodable message, with the decoder's reason."""
        msgtype = self._source.topics[message.topic].msgtype
        try:
            jazzy_typestore().deserialize_cdr(message.data, msgtype)
            reason = 'rclpy cannot deserialize it'
        except Exception as error:  # noqa: B902 - any decoder error is the reason
            reason = ' '.join(str(error).split()) or type(error).__name__
        seconds = (message.timestamp_ns - self._source.start_time_ns) / NANOSECONDS_PER_SECOND
        return (f'corrupt data in bag {self._source.path}: message {number} on '
                f'{message.topic} (at {seconds:.6f} s) is not a valid {msgtype} ({reason}); '
                f'{bad} of {checked} messages do not decode; nothing was published')

    def _skip_until(self) -> Optional[int]:
        """Bag time of the first message to play, or None from the start."""
        if self._options.start_offset_s <= 0:
            return None
        return self._source.start_time_ns + int(
            self._options.start_offset_s * NANOSECONDS_PER_SECOND)

    def _create_publishers(self) -> None:
        wanted = (None if self._options.topics is None
                  else {_canonical(name) for name in self._options.topics})
        bag_topics = self._source.topics
        for topic in bag_topics.values():
            if wanted is None or _canonical(topic.name) in wanted:
                self._add_publisher(topic)
        if wanted:
            missing = wanted - {_canonical(name) for name in bag_topics}
            for name in sorted(missing):
                self._warn(f'topic {name} is not in the bag')
        for name in self._source.qos_mismatches:
            if name in self._publishers:
                self._warn(f'{name}: the QoS in metadata.yaml differs from the data file; '
                           'messages are read from the data file, metadata QoS is used')
        if self._options.clock_hz is not None:
            clock_class = import_message_type(CLOCK_MSGTYPE)
            self._clock_publisher = self._node.create_publisher(
                clock_class, CLOCK_TOPIC, QoSProfile(depth=1))

    def _skip(self, topic, reason: str) -> None:
        self._skipped.append(SkippedTopic(topic.name, topic.msgtype, reason))
        self._warn(f'skipping {topic.name}: {reason}')

    def _add_publisher(self, topic) -> None:
        if topic.serialization_format != CDR:
            return self._skip(topic, f'serialization format {topic.serialization_format!r}')
        msg_class = import_message_type(topic.msgtype)
        if msg_class is None:
            return self._skip(topic, f'message type {topic.msgtype} is not installed here')
        adapted = publisher_qos(topic.offered_qos_profiles)
        if not adapted.consistent:
            self._warn(f'{topic.name}: recorded publishers had different QoS; '
                       'replaying with RELIABLE/VOLATILE')
        try:
            self._publishers[topic.name] = self._node.create_publisher(
                msg_class, topic.name, adapted.profile)
            self._message_classes[topic.name] = msg_class
        except (InvalidTopicNameException, InvalidQoSProfileException) as error:
            self._skip(topic, f'cannot publish it here: {error}')

    def _warn(self, text: str) -> None:
        self._node.get_logger().warning(text)

    def _running(self) -> bool:
        return not self._stop.is_set() and self._node.context.ok()

    def _unmatched(self) -> list:
        return [name for name, publisher in self._publishers.items()
                if publisher.get_subscription_count() == 0]

    def _await_subscribers(self, bag_time_ns: int) -> bool:
        """Wait (if asked) until every topic has a subscriber; False if stopped."""
        if self._options.wait_for_subscribers_s is None:
            return True
        deadline = time.monotonic() + self._options.wait_for_subscribers_s
        while self._unmatched() and time.monotonic() < deadline:
            if not self._pause(MAX_SLEEP_S, bag_time_ns):
                return False
        if self._unmatched():
            self._warn(f'no subscriber after {self._options.wait_for_subscribers_s:g} s on '
                       f'{", ".join(self._unmatched())}; playing anyway')
        return True

    def _pause(self, seconds: float, bag_time_ns: int) -> bool:
        """Wait ``seconds`` with /clock held at ``bag_time_ns``; False if stopped."""
        target = time.monotonic_ns() + int(seconds * NANOSECONDS_PER_SECOND)
        return self._wait_until(target, lambda now_ns: bag_time_ns)

    def _play_pass(self, start_ns: int, counts: Dict[str, int]) -> bool:
        """Play the bag once from ``start_ns``; False if stopped before the end."""
        clock = PlaybackClock(start_ns, time.monotonic_ns(), self._options.rate)
        self._next_clock_ns = clock.wall_start_ns
        skip_until = start_ns if self._options.start_offset_s > 0 else None
        for message in self._source.messages(self.topics, start_ns=skip_until):
            if not self._wait_until(clock.wall_ns(message.timestamp_ns), clock.bag_ns):
                return False
            if not self._publish(message.topic, message.data):
                return False
            counts[message.topic] += 1
        return True

    def _publish(self, topic: str, data: bytes) -> bool:
        try:
            self._publishers[topic].publish(data)
        except Exception:
            if self._node.context.ok():
                raise
            return False
        return True

    def _wait_until(self, target_ns: int, bag_time_of: Callable[[int], int]) -> bool:
        """
        Sleep until monotonic ``target_ns``, ticking /clock; False if stopped.

        ``bag_time_of`` maps monotonic time to the bag time /clock shows.
        """
        while self._running():
            now = time.monotonic_ns()
            wake = target_ns
            if self._clock_publisher is not None:
                self._tick_clock(bag_time_of(now), now)
                wake = min(wake, self._next_clock_ns)
            if now >= target_ns:
                return True
            sleep_ns = wake - now - SPIN_MARGIN_NS
            if sleep_ns > 0:
                time.sleep(min(sleep_ns / NANOSECONDS_PER_SECOND, MAX_SLEEP_S))
        return False

    def _tick_clock(self, bag_ns: int, now_ns: int) -> None:
        if now_ns < self._next_clock_ns:
            return
        period_ns = int(NANOSECONDS_PER_SECOND / self._options.clock_hz)
        self._clock_publisher.publish(self._clock_message(max(bag_ns, 0)))
        self._next_clock_ns = max(self._next_clock_ns + period_ns, now_ns + period_ns // 2)

    def _clock_message(self, bag_ns: int):
        message = self._clock_publisher.msg_type()
        message.clock.sec, message.clock.nanosec = divmod(bag_ns, NANOSECONDS_PER_SECOND)
        return message

    def _wait_for_acknowledgements(self) -> None:
        deadline = time.monotonic() + ACK_TIMEOUT_S
        for publisher in self._publishers.values():
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not self._node.context.ok():
                return
            publisher.wait_for_all_acked(Duration(nanoseconds=int(
                remaining * NANOSECONDS_PER_SECOND)))


ROS_ARGS_EXAMPLE = ("'--ros-args -r __node:=player2' (another name for the player node) or "
                    "'--ros-args --log-level warn'")


def build_parser() -> argparse.ArgumentParser:
    """Command-line parser of ``replay``."""
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description='Replay a rosbag2 bag (sqlite3 or mcap, split or not) with '
        'its recorded timing and QoS.')
    parser.add_argument('bag', type=Path, help='bag folder, or a single .db3/.mcap file')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='skip the first S seconds of the bag')
    parser.add_argument('--loop', action='store_true', help='play again and again')
    parser.add_argument('--clock', type=float, nargs='?', const=DEFAULT_CLOCK_HZ, metavar='HZ',
                        help=f'publish bag time on /clock (default {DEFAULT_CLOCK_HZ:g} Hz)')
    parser.add_argument('--delay', type=float, default=DEFAULT_DELAY_S, metavar='S',
                        help='pause before the first message so that subscribers are matched '
                        f'(default {DEFAULT_DELAY_S:g} s)')
    parser.add_argument('--wait-for-subscribers', type=float, nargs='?',
                        const=DEFAULT_SUBSCRIBER_WAIT_S, metavar='S',
                        help='before the delay, wait up to S seconds (default '
                        f'{DEFAULT_SUBSCRIBER_WAIT_S:g}) until every replayed topic has a '
                        'subscriber')
    return document_ros_args(parser, ROS_ARGS_EXAMPLE)


def _options_from(arguments, parser: argparse.ArgumentParser) -> ReplayOptions:
    try:
        return ReplayOptions(
            topics=tuple(arguments.topics) if arguments.topics else None, rate=arguments.rate,
            start_offset_s=arguments.start_offset, loop=arguments.loop,
            clock_hz=arguments.clock, delay_s=arguments.delay,
            wait_for_subscribers_s=arguments.wait_for_subscribers)
    except ValueError as error:
        parser.error(str(error))


def _report(player: BagPlayer, summary: ReplaySummary, bag: Path) -> None:
    state = 'interrupted after' if summary.interrupted else 'replayed'
    print(f'{state} {summary.total} messages on {len(summary.published)} topics from {bag} '
          f'in {summary.wall_time_s:.2f} s ({len(player.skipped)} topics skipped)', flush=True)


def run(player: BagPlayer, bag: Path) -> ReplaySummary:
    """Play with ``player``, print a one-line summary and return it."""
    summary = player.play()
    _report(player, summary, bag)
    return summary


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run ``replay``; ``args`` are the command-line arguments without the program name."""
    argv = command_line(args)
    parser = build_parser()
    arguments = parse_without_ros_args(parser, argv)
    options = _options_from(arguments, parser)
    source = BagSource(arguments.bag)
    try:
        source.open()
    except BagError as error:
        print_error(PROGRAM, str(error))
        return EXIT_ERROR
    try:
        with RosSession(argv) as session:
            if session.stopping:
                return EXIT_OK
            return _replay(session, source, options, arguments.bag)
    finally:
        source.close()
    return EXIT_OK


def _replay(session: RosSession, source: BagSource, options: ReplayOptions, bag: Path) -> int:
    """Replay ``source`` from a node of ``session``; return the exit code."""
    node = session.create_node(NODE_NAME)
    player = None
    try:
        player = BagPlayer(node, source, options)
        run(player, bag)
    except BagError as error:
        print_error(PROGRAM, str(error))
        return EXIT_ERROR
    finally:
        if player is not None:
            player.close()
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
