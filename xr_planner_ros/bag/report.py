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
Evaluate a recorded PPR run from its bag, without ROS (``rosbags`` and numpy only).

Metrics
-------
* Tracking: at each ``joint_states`` stamp the active ``reference`` (the latest
  one whose ``header.stamp`` is not later) is evaluated by Hermite
  interpolation of its points: quintic with velocities and accelerations (as
  the controller interpolates), cubic with velocities only, else linear.
  Before its start no error is counted, after its end the goal is held.
  Position error is the x-y distance [m], angle error the wrapped theta
  difference [rad]; max and RMS.
* Final error: last ``joint_states`` sample against the last point (the goal)
  of the last reference.
* Forces: peaks of ``controller/commands`` ``[f1, f2]`` against a limit.
* Controller loop: rate and period percentiles from the bag receive times of
  ``controller/commands`` (the message has no header).
* Message counts per topic.

Command line::

    report BAG [--json] [--plot DIR] [--force-limit N] [--namespace NS]

Exit codes: 0 report written, 1 the bag cannot be read or lacks the
``joint_states`` or ``reference`` messages (one-line error on stderr), 2 bad
arguments.
"""

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np

from .storage import BagError, BagSource, jazzy_typestore, NANOSECONDS_PER_SECOND

PROGRAM = 'report'
EXIT_OK, EXIT_ERROR = 0, 1
DEFAULT_FORCE_LIMIT_N = 60.0
JOINT_STATES_TOPIC = 'joint_states'
REFERENCE_TOPIC = 'reference'
COMMANDS_TOPIC = 'controller/commands'
POSE_JOINTS = ('x', 'y', 'theta')
POSITION_AXES = slice(0, 2)
THETA_AXIS = 2
FORCE_COUNT = 2
FORCE_LIMIT_RTOL = 1e-9
"""A force at the limit up to rounding (a saturated command) does not exceed it."""
MS_PER_S = 1000.0
# Significant digits of a value too small for its fixed decimals, and of a force excess.
SMALL_VALUE_DIGITS = 3
EXCESS_DIGITS = 2
MEDIAN_PERCENT, TAIL_PERCENT = 50.0, 99.0


class ReportError(BagError):
    """The bag cannot be evaluated (for instance it lacks joint_states)."""


def wrap_angle(angle):
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def stamp_ns(stamp) -> int:
    """Return a builtin_interfaces Time or Duration in nanoseconds."""
    return int(stamp.sec) * NANOSECONDS_PER_SECOND + int(stamp.nanosec)


def _cubic(s, step, positions, velocities, k):
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return (h00 * positions[k] + h10 * step * velocities[k]
            + h01 * positions[k + 1] + h11 * step * velocities[k + 1])


def _quintic(s, step, positions, velocities, accelerations, k):
    s3, s4, s5 = s**3, s**4, s**5
    value = (1 - 10 * s3 + 15 * s4 - 6 * s5) * positions[k] \
        + (10 * s3 - 15 * s4 + 6 * s5) * positions[k + 1]
    rate = (s - 6 * s3 + 8 * s4 - 3 * s5) * velocities[k] \
        + (-4 * s3 + 7 * s4 - 3 * s5) * velocities[k + 1]
    accel = (0.5 * s**2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5) * accelerations[k] \
        + (0.5 * s3 - s4 + 0.5 * s5) * accelerations[k + 1]
    return value + step * rate + step**2 * accel


def hermite(times, positions, velocities, query, accelerations=None):
    """
    Interpolate a piecewise Hermite curve through knots.

    Quintic with velocities and accelerations (as the controller does), cubic
    with velocities only, linear without velocities.

    Parameters
    ----------
    times : ndarray, shape (K,)
        Strictly increasing knot times.
    positions, velocities, accelerations : ndarray, shape (K, D)
        Values and derivatives at the knots (the derivatives may be None).
    query : ndarray, shape (N,)
        Times to evaluate; clamped to [times[0], times[-1]].

    Returns
    -------
    ndarray, shape (N, D)

    """
    query = np.clip(np.asarray(query, dtype=float), times[0], times[-1])
    if len(times) == 1:
        return np.repeat(positions[:1], len(query), axis=0)
    k = np.clip(np.searchsorted(times, query, side='right') - 1, 0, len(times) - 2)
    step = (times[k + 1] - times[k])[:, None]
    s = (query - times[k])[:, None] / step
    if velocities is None:
        return positions[k] + s * (positions[k + 1] - positions[k])
    if accelerations is None:
        return _cubic(s, step, positions, velocities, k)
    return _quintic(s, step, positions, velocities, accelerations, k)


@dataclass(frozen=True)
class ReferenceTrajectory:
    """
    One ``reference`` message: the planned x, y, theta over time.

    Attributes
    ----------
    start_ns : int
        ``header.stamp`` (or the receive time if the stamp is zero).
    times_s : ndarray, shape (K,)
        ``time_from_start`` of the points, strictly increasing.
    positions : ndarray, shape (K, 3)
    velocities : ndarray, shape (K, 3), or None
        None if some point lacks velocities (then interpolation is linear).
    accelerations : ndarray, shape (K, 3), or None
        None if some point lacks them (then interpolation is at most cubic).

    """

    start_ns: int
    times_s: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray]
    accelerations: Optional[np.ndarray] = None

    @property
    def goal(self) -> np.ndarray:
        """Return the last point (the goal): x, y, theta."""
        return self.positions[-1]

    def sample(self, stamps_ns) -> np.ndarray:
        """Evaluate x, y, theta at absolute times ``stamps_ns``; shape (N, 3)."""
        query = (np.asarray(stamps_ns, dtype=np.int64) - self.start_ns) / NANOSECONDS_PER_SECOND
        return hermite(self.times_s, self.positions, self.velocities, query,
                       self.accelerations if self.velocities is not None else None)


@dataclass(frozen=True)
class StateSeries:
    """
    ``joint_states`` samples in stamp order.

    Attributes
    ----------
    stamps_ns : ndarray, shape (N,)
        Header stamps (simulated time in a lockstep run).
    positions : ndarray, shape (N, 3)
        x, y, theta.
    received_ns : ndarray, shape (N,)
        Bag receive times (wall clock of the recorder).

    """

    stamps_ns: np.ndarray
    positions: np.ndarray
    received_ns: np.ndarray

    def on_stamp_clock(self, received_ns) -> np.ndarray:
        """
        Map bag receive times onto the clock of the header stamps.

        The offset between the two clocks is interpolated between joint_states
        samples (and held beyond them), so that messages without a header, such as
        the commands, can be drawn on the same time axis as the states, also when
        the stamps are simulated time running at another pace.
        """
        order = np.argsort(self.received_ns, kind='stable')
        offsets = (self.stamps_ns - self.received_ns)[order].astype(float)
        received = np.asarray(received_ns, dtype=np.int64)
        return received + np.interp(received, self.received_ns[order], offsets).astype(np.int64)


@dataclass(frozen=True)
class CommandSeries:
    """
    ``controller/commands`` in receive order.

    Attributes
    ----------
    received_ns : ndarray, shape (M,)
        Bag receive times (the message has no header).
    forces : ndarray, shape (M, 2)
        f1, f2.
    stamps_ns : ndarray, shape (M,)
        Receive times mapped onto the clock of the joint_states stamps.

    """

    received_ns: np.ndarray
    forces: np.ndarray
    stamps_ns: np.ndarray


@dataclass(frozen=True)
class TrackingSeries:
    """Actual against reference at each joint_states stamp inside a reference."""

    stamps_ns: np.ndarray
    actual: np.ndarray
    reference: np.ndarray

    @property
    def position_error_m(self) -> np.ndarray:
        """x-y distance to the reference [m]."""
        return np.linalg.norm(self.actual[:, POSITION_AXES] - self.reference[:, POSITION_AXES],
                              axis=1)

    @property
    def angle_error_rad(self) -> np.ndarray:
        """Absolute wrapped theta error [rad]."""
        return np.abs(wrap_angle(self.actual[:, THETA_AXIS] - self.reference[:, THETA_AXIS]))


@dataclass(frozen=True)
class RunData:
    """Everything the report and the plots read from a bag."""

    bag_path: str
    duration_s: float
    message_counts: dict
    references: tuple
    states: StateSeries
    commands: Optional[CommandSeries]
    tracking: TrackingSeries

    @property
    def time_origin_ns(self) -> int:
        """Start of the first reference: time zero of the plots."""
        return self.references[0].start_ns


@dataclass(frozen=True)
class TrackingMetrics:
    """Tracking and final errors."""

    tracking_samples: int
    max_tracking_error_m: float
    rms_tracking_error_m: float
    max_tracking_angle_error_rad: float
    rms_tracking_angle_error_rad: float
    final_position_error_m: float
    final_angle_error_rad: float
    goal: list
    final_state: list


@dataclass(frozen=True)
class ForceMetrics:
    """Force peaks of the commands (None without commands)."""

    force_limit_n: float
    force_peak_n: Optional[float] = None
    force_peak_f1_n: Optional[float] = None
    force_peak_f2_n: Optional[float] = None
    force_samples_over_limit: Optional[int] = None
    force_limit_exceeded: Optional[bool] = None


@dataclass(frozen=True)
class RateMetrics:
    """Controller loop rate and jitter from command receive times (None if < 2 commands)."""

    controller_samples: int = 0
    controller_rate_hz: Optional[float] = None
    controller_period_p50_ms: Optional[float] = None
    controller_period_p99_ms: Optional[float] = None
    controller_period_max_ms: Optional[float] = None


@dataclass(frozen=True)
class BagReport:
    """The report of one run; :meth:`as_dict` gives the flat JSON document."""

    bag: str
    duration_s: float
    message_counts: dict
    tracking: TrackingMetrics
    forces: ForceMetrics
    rate: RateMetrics

    def as_dict(self) -> dict:
        """Flat dictionary (JSON-ready) of every metric."""
        return {'bag': self.bag, 'duration_s': self.duration_s,
                'message_counts': dict(self.message_counts), **asdict(self.tracking),
                **asdict(self.forces), **asdict(self.rate)}


@dataclass(frozen=True)
class BagAnalysis:
    """The data read from a bag and the report computed from it."""

    run: RunData
    report: BagReport


def find_topic(names: Iterable[str], name: str, namespace: Optional[str] = None):
    """
    Return the bag topic for relative ``name`` (``'joint_states'``), or None.

    With ``namespace`` the topic must be ``<namespace>/<name>``; without it, any
    single topic named ``name`` in any namespace matches.

    Raises
    ------
    ReportError
        If several namespaces have the topic and none was chosen.

    """
    names = list(names)
    if namespace is not None:
        wanted = '/' + '/'.join(part for part in (namespace.strip('/'), name) if part)
        return next((item for item in names if '/' + item.lstrip('/') == wanted), None)
    found = [item for item in names if item.lstrip('/') == name or item.endswith('/' + name)]
    if len(found) > 1:
        raise ReportError(f'several {name} topics {found}: choose one with --namespace')
    return found[0] if found else None


def _joint_indices(names: Sequence[str], what: str) -> list:
    if not len(names):
        return list(range(len(POSE_JOINTS)))
    missing = [joint for joint in POSE_JOINTS if joint not in names]
    if missing:
        raise ReportError(f'{what} has no joint {missing[0]!r} (joints: {list(names)})')
    return [list(names).index(joint) for joint in POSE_JOINTS]


def _reference_from(message, received_ns: int) -> Optional[ReferenceTrajectory]:
    if not message.points:
        return None
    index = _joint_indices(message.joint_names, 'reference')
    times = np.array([stamp_ns(point.time_from_start) for point in message.points],
                     dtype=float) / NANOSECONDS_PER_SECOND
    keep = np.concatenate(([True], times[1:] > np.maximum.accumulate(times)[:-1]))
    positions, velocities, accelerations = (
        _point_field(message.points, field, index)
        for field in ('positions', 'velocities', 'accelerations'))
    if positions is None:
        raise ReportError('a reference point lacks x, y or theta positions')
    start = stamp_ns(message.header.stamp) or received_ns
    return ReferenceTrajectory(start, times[keep], positions[keep],
                               None if velocities is None else velocities[keep],
                               None if accelerations is None else accelerations[keep])


def _point_field(points, field: str, index: list) -> Optional[np.ndarray]:
    """Stack ``field`` of every point at ``index``; None if some point lacks it."""
    if not all(len(getattr(point, field)) > max(index) for point in points):
        return None
    return np.array([np.asarray(getattr(point, field))[index] for point in points])


def _read_topic(bag: BagSource, topic: Optional[str], typestore):
    """Yield (receive time, decoded message) of ``topic`` (nothing if None)."""
    if topic is None:
        return
    msgtype = bag.topics[topic].msgtype
    for message in bag.messages([topic]):
        try:
            decoded = typestore.deserialize_cdr(message.data, msgtype)
        except Exception as error:
            raise ReportError(f'cannot decode a {msgtype} message on {topic}: {error}') from None
        yield message.timestamp_ns, decoded


def _read_states(bag, topic, typestore) -> StateSeries:
    stamps, positions, received = [], [], []
    for received_ns, message in _read_topic(bag, topic, typestore):
        index = _joint_indices(message.name, topic)
        stamps.append(stamp_ns(message.header.stamp) or received_ns)
        positions.append(np.asarray(message.position)[index])
        received.append(received_ns)
    if not stamps:
        raise ReportError(f'bag {bag.path} has no {JOINT_STATES_TOPIC} messages')
    order = np.argsort(np.array(stamps, dtype=np.int64), kind='stable')
    return StateSeries(np.array(stamps, dtype=np.int64)[order], np.array(positions)[order],
                       np.array(received, dtype=np.int64)[order])


def _read_references(bag, topic, typestore) -> tuple:
    messages = list(_read_topic(bag, topic, typestore))
    references = [reference for received_ns, message in messages
                  if (reference := _reference_from(message, received_ns)) is not None]
    if not messages:
        raise ReportError(f'bag {bag.path} has no {REFERENCE_TOPIC} messages')
    if not references:
        raise ReportError(f'bag {bag.path} has no {REFERENCE_TOPIC} message with points')
    return tuple(sorted(references, key=lambda item: item.start_ns))


def _read_commands(bag, topic, typestore, states: StateSeries) -> Optional[CommandSeries]:
    times, forces = [], []
    for received_ns, message in _read_topic(bag, topic, typestore):
        data = np.zeros(FORCE_COUNT)
        values = np.asarray(message.data, dtype=float)[:FORCE_COUNT]
        data[:len(values)] = values
        times.append(received_ns)
        forces.append(data)
    if not times:
        return None
    received = np.array(times, dtype=np.int64)
    return CommandSeries(received, np.array(forces), states.on_stamp_clock(received))


def track(references: Sequence[ReferenceTrajectory], states: StateSeries) -> TrackingSeries:
    """Pair each state sample with the reference active at its stamp."""
    starts = np.array([reference.start_ns for reference in references], dtype=np.int64)
    active = np.searchsorted(starts, states.stamps_ns, side='right') - 1
    inside = active >= 0
    reference = np.full((int(inside.sum()), len(POSE_JOINTS)), np.nan)
    stamps = states.stamps_ns[inside]
    for index, trajectory in enumerate(references):
        chosen = active[inside] == index
        if chosen.any():
            reference[chosen] = trajectory.sample(stamps[chosen])
    return TrackingSeries(stamps, states.positions[inside], reference)


def load_run(bag_path, namespace: Optional[str] = None) -> RunData:
    """
    Read what the report needs from a bag.

    Raises
    ------
    BagError
        If the bag cannot be read (ReportError if it lacks joint_states or reference).

    """
    typestore = jazzy_typestore()
    with BagSource(bag_path) as bag:
        topics = bag.topics
        state_topic = find_topic(topics, JOINT_STATES_TOPIC, namespace)
        reference_topic = find_topic(topics, REFERENCE_TOPIC, namespace)
        if state_topic is None or reference_topic is None:
            missing = JOINT_STATES_TOPIC if state_topic is None else REFERENCE_TOPIC
            raise ReportError(f'bag {bag_path} has no {missing} topic '
                              f'(topics: {", ".join(topics) or "none"})')
        states = _read_states(bag, state_topic, typestore)
        references = _read_references(bag, reference_topic, typestore)
        commands = _read_commands(bag, find_topic(topics, COMMANDS_TOPIC, namespace),
                                  typestore, states)
        counts = bag.count_messages()
        duration_s = bag.duration_ns / NANOSECONDS_PER_SECOND
    return RunData(str(bag_path), duration_s, counts, references, states, commands,
                   track(references, states))


def _max(values) -> float:
    return float(np.max(values)) if len(values) else 0.0


def _rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else 0.0


def tracking_metrics(run: RunData) -> TrackingMetrics:
    """Tracking max/RMS and the final error against the goal of the last reference."""
    goal = run.references[-1].goal
    final = run.states.positions[-1]
    position_error = run.tracking.position_error_m
    angle_error = run.tracking.angle_error_rad
    return TrackingMetrics(
        tracking_samples=len(run.tracking.stamps_ns),
        max_tracking_error_m=_max(position_error), rms_tracking_error_m=_rms(position_error),
        max_tracking_angle_error_rad=_max(angle_error),
        rms_tracking_angle_error_rad=_rms(angle_error),
        final_position_error_m=float(np.linalg.norm(final[POSITION_AXES]
                                                    - goal[POSITION_AXES])),
        final_angle_error_rad=float(final[THETA_AXIS] - goal[THETA_AXIS]),
        goal=[float(value) for value in goal], final_state=[float(value) for value in final])


def force_metrics(commands: Optional[CommandSeries], limit_n: float) -> ForceMetrics:
    """Force peaks of the commands against ``limit_n``."""
    if commands is None:
        return ForceMetrics(force_limit_n=limit_n)
    magnitude = np.abs(commands.forces)
    over = int(np.count_nonzero(np.any(magnitude > limit_n * (1 + FORCE_LIMIT_RTOL), axis=1)))
    return ForceMetrics(force_limit_n=limit_n, force_peak_n=float(magnitude.max()),
                        force_peak_f1_n=float(magnitude[:, 0].max()),
                        force_peak_f2_n=float(magnitude[:, 1].max()),
                        force_samples_over_limit=over, force_limit_exceeded=over > 0)


def rate_metrics(commands: Optional[CommandSeries]) -> RateMetrics:
    """Loop rate and period percentiles from the command receive times."""
    if commands is None or len(commands.received_ns) < 2:
        return RateMetrics(0 if commands is None else len(commands.received_ns))
    times = np.sort(commands.received_ns)
    periods_ms = np.diff(times) / NANOSECONDS_PER_SECOND * MS_PER_S
    span_s = (times[-1] - times[0]) / NANOSECONDS_PER_SECOND
    return RateMetrics(
        controller_samples=len(times),
        controller_rate_hz=float((len(times) - 1) / span_s) if span_s > 0 else None,
        controller_period_p50_ms=float(np.percentile(periods_ms, MEDIAN_PERCENT)),
        controller_period_p99_ms=float(np.percentile(periods_ms, TAIL_PERCENT)),
        controller_period_max_ms=float(periods_ms.max()))


def analyze_bag(bag_path, force_limit_n: float = DEFAULT_FORCE_LIMIT_N,
                namespace: Optional[str] = None) -> BagAnalysis:
    """Read a bag and compute its report, keeping the data for plots."""
    run = load_run(bag_path, namespace)
    report = BagReport(run.bag_path, run.duration_s, run.message_counts, tracking_metrics(run),
                       force_metrics(run.commands, force_limit_n), rate_metrics(run.commands))
    return BagAnalysis(run, report)


def compute_report(bag_path, force_limit_n: float = DEFAULT_FORCE_LIMIT_N,
                   namespace: Optional[str] = None) -> dict:
    """
    Return the report of a bag as a flat, JSON-ready dictionary.

    Keys include ``final_position_error_m``, ``final_angle_error_rad``,
    ``max_tracking_error_m``, ``rms_tracking_error_m``, ``force_peak_n``,
    ``controller_rate_hz``, ``controller_period_p50_ms``/``p99_ms``/``max_ms``
    and ``message_counts``.

    Raises
    ------
    BagError
        If the bag cannot be read or lacks joint_states or reference.

    """
    return analyze_bag(bag_path, force_limit_n, namespace).report.as_dict()


def _value(value, unit: str, digits: int = 4) -> str:
    """
    ``value`` with ``digits`` decimals, or significant digits when it is smaller.

    A value that would show fewer than two significant digits with ``digits``
    decimals (a final error of 6.4e-08 m printed as 0.0000 m) is printed with
    ``SMALL_VALUE_DIGITS`` significant digits instead.
    """
    if value is None:
        return 'n/a'
    if value != 0 and abs(value) < 10.0 ** (1 - digits):
        return f'{value:.{SMALL_VALUE_DIGITS}g} {unit}'
    return f'{value:.{digits}f} {unit}'


def _force_verdict(report: dict) -> str:
    """``within limit``, or by how much and in how many samples the limit is exceeded."""
    exceeded = report['force_limit_exceeded']
    if exceeded is None:
        return 'n/a'
    if not exceeded:
        return 'within limit'
    excess_n = report['force_peak_n'] - report['force_limit_n']
    percent = 100.0 * excess_n / report['force_limit_n']
    return (f'EXCEEDED by {excess_n:.{EXCESS_DIGITS}g} N ({percent:.{EXCESS_DIGITS}g} %) '
            f'in {report["force_samples_over_limit"]} samples')


def format_report(report: dict) -> str:
    """Human-readable text of a report dictionary."""
    counts = ', '.join(f'{name} {count}' for name, count in report['message_counts'].items())
    verdict = _force_verdict(report)
    lines = [
        f'bag: {report["bag"]} ({report["duration_s"]:.2f} s)',
        f'messages: {counts}',
        f'tracking ({report["tracking_samples"]} samples): '
        f'max {_value(report["max_tracking_error_m"], "m")}, '
        f'rms {_value(report["rms_tracking_error_m"], "m")}, '
        f'max angle {_value(report["max_tracking_angle_error_rad"], "rad")}',
        f'final error: position {_value(report["final_position_error_m"], "m")}, '
        f'angle {_value(report["final_angle_error_rad"], "rad")}',
        f'forces: peak {_value(report["force_peak_n"], "N", 2)} '
        f'(f1 {_value(report["force_peak_f1_n"], "N", 2)}, '
        f'f2 {_value(report["force_peak_f2_n"], "N", 2)}), '
        f'limit {report["force_limit_n"]:g} N: {verdict}',
        f'controller: {_value(report["controller_rate_hz"], "Hz", 1)}, period '
        f'p50 {_value(report["controller_period_p50_ms"], "ms", 2)}, '
        f'p99 {_value(report["controller_period_p99_ms"], "ms", 2)}, '
        f'max {_value(report["controller_period_max_ms"], "ms", 2)}',
    ]
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    """Command-line parser of ``report``."""
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description='Tracking, final error, force and controller-rate report '
        'of a recorded PPR run (no ROS needed).')
    parser.add_argument('bag', type=Path, help='bag folder, or a single .db3/.mcap file')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--plot', type=Path, metavar='DIR', help='write PNG figures to DIR')
    parser.add_argument('--force-limit', type=float, default=DEFAULT_FORCE_LIMIT_N,
                        metavar='N', help=f'force limit [N] (default {DEFAULT_FORCE_LIMIT_N:g})')
    parser.add_argument('--namespace', help='namespace of the run topics, if the bag has '
                        'several')
    return parser


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run ``report``; ``args`` are the command-line arguments without the program name."""
    options = build_parser().parse_args(args)
    try:
        analysis = analyze_bag(options.bag, options.force_limit, options.namespace)
    except BagError as error:
        print(f'{PROGRAM}: error: {error}', file=sys.stderr)
        return EXIT_ERROR
    report = analysis.report.as_dict()
    print(json.dumps(report, indent=2) if options.json else format_report(report))
    if options.plot is not None:
        from .plots import write_plots
        for path in write_plots(analysis.run, options.plot, options.force_limit):
            print(f'wrote {path}', file=sys.stderr if options.json else sys.stdout)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
