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
Evaluate a recorded run of any chain from its bag, without ROS (``rosbags`` and numpy only).

The bag is read by :mod:`.run_data` (the robot, its joint names and
efforts, the states, references, commands and replanning events); this
module measures and prints, and ``--plot`` draws with :mod:`.run_figures`.

Metrics
-------
* Tracking: at each ``joint_states`` stamp the active ``reference`` (the latest
  one whose ``header.stamp`` is not later) is evaluated by Hermite
  interpolation of its points in joint space: quintic with velocities and
  accelerations (as the controller interpolates), cubic with velocities only,
  else linear. Before its start no error is counted, after its end the goal is
  held. Both are mapped to the passive axis by the robot's kinematics:
  position error is the distance of the passive axis ``(x, y)`` [m], angle
  error the wrapped link-angle ``theta`` difference [rad]; max and RMS.
* Final error: last ``joint_states`` sample against the last point (the goal)
  of the last reference, at the passive axis.
* Efforts: peaks of ``controller/commands`` (one effort per active joint)
  against a limit per joint.
* Controller loop: rate and period percentiles from the bag receive times of
  ``controller/commands`` (the message has no header).
* Replanning: splices and recoveries of ``planner/replan_events``, counted by kind.
* Message counts per topic.

Command line::

    report BAG [--json] [--plot DIR] [--force-limit N] [--namespace NS]
           [--urdf FILE | --config FILE]

Exit codes: 0 report written, 1 the bag cannot be read, lacks the
``joint_states`` or ``reference`` messages, or does not fit the robot
(one-line error on stderr), 2 bad arguments.
"""

import argparse
from dataclasses import asdict, dataclass
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .run_data import (CommandSeries, load_run, POSITION_AXES, ReplanKind, REPLAN_EVENTS_TOPIC,
                       RobotSource, robot_from_config, robot_from_urdf, RunData, RunRobot,
                       THETA_AXIS, wrap_angle)
from .storage import BagError, NANOSECONDS_PER_SECOND

PROGRAM = 'report'
EXIT_OK, EXIT_ERROR = 0, 1
DEFAULT_FORCE_LIMIT_N = 60.0
"""Effort limit of a robot that gives none (the PPR of the default parameters)."""
FORCE_LIMIT_RTOL = 1e-9
"""An effort at the limit up to rounding (a saturated command) does not exceed it."""
MS_PER_S = 1000.0
# Significant digits of a value too small for its fixed decimals, and of a force excess.
SMALL_VALUE_DIGITS = 3
EXCESS_DIGITS = 2
MEDIAN_PERCENT, TAIL_PERCENT = 50.0, 99.0
# Legacy keys of the first and second active joint's effort peak.
FIRST_PEAK_KEY, SECOND_PEAK_KEY = 'force_peak_f1_n', 'force_peak_f2_n'


@dataclass(frozen=True)
class TrackingMetrics:
    """Tracking and final errors at the passive axis."""

    tracking_samples: int
    max_tracking_error_m: float
    rms_tracking_error_m: float
    max_tracking_angle_error_rad: float
    rms_tracking_angle_error_rad: float
    final_position_error_m: float
    final_angle_error_rad: float
    goal: list
    final_state: list
    final_joints: list


@dataclass(frozen=True)
class ForceMetrics:
    """
    Effort peaks of the commands, one per active joint (peaks None without commands).

    ``force_limit_n`` is the limit when every active joint has the same one
    (else None); ``force_peak_n`` the largest peak over the joints, and
    ``force_peak_f1_n``, ``force_peak_f2_n`` the first and second joint's.
    """

    force_limit_n: Optional[float]
    effort_names: list
    effort_units: list
    effort_limits: list
    effort_peaks: Optional[list] = None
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
class ReplanMetrics:
    """
    Replanning events of ``planner/replan_events``.

    ``replan_events`` counts each kind (zero without the topic);
    ``replan_event_log`` lists them in time order (seconds from the first
    reference's start, kind, reason).
    """

    replan_topic_recorded: bool
    replan_events: dict
    replan_event_log: list


@dataclass(frozen=True)
class RobotInfo:
    """Which robot the report used and its joints."""

    robot: str
    robot_source: str
    joint_names: list
    active_joint_names: list


@dataclass(frozen=True)
class BagReport:
    """The report of one run; :meth:`as_dict` gives the flat JSON document."""

    bag: str
    duration_s: float
    message_counts: dict
    tracking: TrackingMetrics
    forces: ForceMetrics
    rate: RateMetrics
    replanning: ReplanMetrics
    robot: RobotInfo

    def as_dict(self) -> dict:
        """Flat dictionary (JSON-ready) of every metric."""
        return {'bag': self.bag, 'duration_s': self.duration_s,
                'message_counts': dict(self.message_counts), **asdict(self.robot),
                **asdict(self.tracking), **asdict(self.forces), **asdict(self.rate),
                **asdict(self.replanning)}


@dataclass(frozen=True)
class BagAnalysis:
    """The data read from a bag and the report computed from it."""

    run: RunData
    report: BagReport


def _max(values) -> float:
    return float(np.max(values)) if len(values) else 0.0


def _rms(values) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else 0.0


def _angle_difference(run: RunData, actual, goal):
    """
    Link angle minus goal angle.

    For the PPR robot ``theta`` is a joint and keeps its turns; a chain's
    link angle follows from its joints modulo a turn, so the difference is wrapped.
    """
    difference = actual - goal
    return difference if run.robot.geometry.chain is None else wrap_angle(difference)


def tracking_metrics(run: RunData) -> TrackingMetrics:
    """Tracking max/RMS and the final error against the goal of the last reference."""
    goal = run.goal
    final = run.final_state
    position_error = run.tracking.position_error_m
    angle_error = run.tracking.angle_error_rad
    return TrackingMetrics(
        tracking_samples=len(run.tracking.stamps_ns),
        max_tracking_error_m=_max(position_error), rms_tracking_error_m=_rms(position_error),
        max_tracking_angle_error_rad=_max(angle_error),
        rms_tracking_angle_error_rad=_rms(angle_error),
        final_position_error_m=float(np.linalg.norm(final[POSITION_AXES]
                                                    - goal[POSITION_AXES])),
        final_angle_error_rad=float(_angle_difference(run, final[THETA_AXIS],
                                                      goal[THETA_AXIS])),
        goal=[float(value) for value in goal], final_state=[float(value) for value in final],
        final_joints=[float(value) for value in run.states.positions[-1]])


def effort_limits(robot: RunRobot, limit: Optional[float] = None) -> tuple:
    """Limit per active joint: ``limit`` for all, else the robot's, else the default."""
    count = len(robot.active_joint_names)
    if limit is not None:
        return (float(limit),) * count
    if robot.effort_limits is not None:
        return tuple(robot.effort_limits)
    return (DEFAULT_FORCE_LIMIT_N,) * count


def force_metrics(run: RunData, limit: Optional[float] = None) -> ForceMetrics:
    """Effort peaks of the commands against the limits (see :func:`effort_limits`)."""
    limits = np.array(effort_limits(run.robot, limit))
    uniform = float(limits[0]) if np.all(limits == limits[0]) else None
    names = dict(effort_names=list(run.robot.active_joint_names),
                 effort_units=list(run.robot.effort_units),
                 effort_limits=[float(value) for value in limits])
    commands = run.commands
    if commands is None:
        return ForceMetrics(force_limit_n=uniform, **names)
    magnitude = np.abs(commands.forces)
    peaks = magnitude.max(axis=0)
    over = int(np.count_nonzero(np.any(magnitude > limits * (1 + FORCE_LIMIT_RTOL), axis=1)))
    legacy = {key: float(peaks[index]) for index, key in
              enumerate((FIRST_PEAK_KEY, SECOND_PEAK_KEY)) if index < len(peaks)}
    return ForceMetrics(force_limit_n=uniform, **names,
                        effort_peaks=[float(value) for value in peaks],
                        force_peak_n=float(peaks.max()), **legacy,
                        force_samples_over_limit=over, force_limit_exceeded=over > 0)


def replan_metrics(run: RunData) -> ReplanMetrics:
    """Count and list the replanning events."""
    counts = {kind.value: 0 for kind in ReplanKind}
    log = []
    for event in run.events:
        counts[event.kind.value] += 1
        log.append({'kind': event.kind.value, 'message': event.message,
                    'time_s': (event.stamp_ns - run.time_origin_ns) / NANOSECONDS_PER_SECOND})
    recorded = any(topic.lstrip('/') == REPLAN_EVENTS_TOPIC
                   or topic.endswith('/' + REPLAN_EVENTS_TOPIC) for topic in run.message_counts)
    return ReplanMetrics(recorded, counts, log)


def robot_info(robot: RunRobot) -> RobotInfo:
    """Name, source and joints of the report's robot."""
    return RobotInfo(robot.name, robot.source.value, list(robot.joint_names),
                     list(robot.active_joint_names))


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


def analyze_bag(bag_path, force_limit_n: Optional[float] = None,
                namespace: Optional[str] = None, robot: Optional[RunRobot] = None
                ) -> BagAnalysis:
    """
    Read a bag and compute its report, keeping the data for plots.

    ``force_limit_n`` is one limit for every active joint (default: the
    robot's, see :func:`effort_limits`); ``robot`` as in
    :func:`~.run_data.load_run`.
    """
    run = load_run(bag_path, namespace, robot)
    report = BagReport(run.bag_path, run.duration_s, run.message_counts, tracking_metrics(run),
                       force_metrics(run, force_limit_n), rate_metrics(run.commands),
                       replan_metrics(run), robot_info(run.robot))
    return BagAnalysis(run, report)


def compute_report(bag_path, force_limit_n: Optional[float] = None,
                   namespace: Optional[str] = None, robot: Optional[RunRobot] = None) -> dict:
    """
    Return the report of a bag as a flat, JSON-ready dictionary.

    Keys include ``final_position_error_m``, ``final_angle_error_rad``,
    ``max_tracking_error_m``, ``rms_tracking_error_m``, ``force_peak_n``,
    ``effort_peaks``, ``controller_rate_hz``,
    ``controller_period_p50_ms``/``p99_ms``/``max_ms``, ``replan_events``,
    ``joint_names`` and ``message_counts``.

    Raises
    ------
    BagError
        If the bag cannot be read, lacks joint_states or reference, or does
        not fit the robot.

    """
    return analyze_bag(bag_path, force_limit_n, namespace, robot).report.as_dict()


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
    if report['force_limit_n'] is not None:
        excess = [(report['force_peak_n'], report['force_limit_n'], report['effort_units'][0])]
        names = ['']
    else:
        pairs = zip(report['effort_names'], report['effort_peaks'], report['effort_limits'],
                    report['effort_units'])
        chosen = [(name, (peak, limit, unit)) for name, peak, limit, unit in pairs
                  if peak > limit * (1 + FORCE_LIMIT_RTOL)]
        names = [f'{name} ' for name, _ in chosen]
        excess = [item for _, item in chosen]
    parts = []
    for name, (peak, limit, unit) in zip(names, excess):
        excess_value = peak - limit
        percent = 100.0 * excess_value / limit
        parts.append(f'{name}by {excess_value:.{EXCESS_DIGITS}g} {unit} '
                     f'({percent:.{EXCESS_DIGITS}g} %)')
    return f'EXCEEDED {", ".join(parts)} in {report["force_samples_over_limit"]} samples'


def _effort_line(report: dict) -> str:
    """Peak and limit of each active joint's effort, and the verdict."""
    rows = zip(report['effort_names'], report['effort_peaks'] or
               [None] * len(report['effort_names']), report['effort_limits'],
               report['effort_units'])
    if report['force_limit_n'] is not None:
        peaks = ', '.join(f'{name} {_value(peak, unit, 2)}'
                          for name, peak, _, unit in rows)
        limit = f'limit {report["force_limit_n"]:g} {report["effort_units"][0]}'
    else:
        peaks = ', '.join(f'{name} {_value(peak, unit, 2)} (limit {bound:g} {unit})'
                          for name, peak, bound, unit in rows)
        limit = 'limits per joint'
    return f'efforts: peak {peaks}; {limit}: {_force_verdict(report)}'


def _replan_line(report: dict) -> str:
    """Return the line counting splices and recoveries."""
    counts = report['replan_events']
    text = ', '.join(f'{kind.replace("_", " ")} {counts[kind]}' for kind in counts)
    if not report['replan_topic_recorded']:
        text += f' (no {REPLAN_EVENTS_TOPIC} in the bag)'
    return f'replanning: {text}'


def format_report(report: dict) -> str:
    """Human-readable text of a report dictionary."""
    counts = ', '.join(f'{name} {count}' for name, count in report['message_counts'].items())
    lines = [
        f'bag: {report["bag"]} ({report["duration_s"]:.2f} s)',
        f'robot: {report["robot"]} (joints {", ".join(report["joint_names"])}; '
        f'from {report["robot_source"]})',
        f'messages: {counts}',
        f'tracking ({report["tracking_samples"]} samples, at the passive axis): '
        f'max {_value(report["max_tracking_error_m"], "m")}, '
        f'rms {_value(report["rms_tracking_error_m"], "m")}, '
        f'max angle {_value(report["max_tracking_angle_error_rad"], "rad")}',
        f'final error: position {_value(report["final_position_error_m"], "m")}, '
        f'angle {_value(report["final_angle_error_rad"], "rad")}',
        _effort_line(report),
        f'controller: {_value(report["controller_rate_hz"], "Hz", 1)}, period '
        f'p50 {_value(report["controller_period_p50_ms"], "ms", 2)}, '
        f'p99 {_value(report["controller_period_p99_ms"], "ms", 2)}, '
        f'max {_value(report["controller_period_max_ms"], "ms", 2)}',
        _replan_line(report),
    ]
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    """Command-line parser of ``report``."""
    parser = argparse.ArgumentParser(
        prog=PROGRAM, description='Tracking, final error, effort, controller-rate and '
        'replanning report of a recorded run of any chain (no ROS needed). The robot '
        '(joint names, efforts, kinematics for the errors at the passive axis and the arm '
        'drawing) is --urdf or --config if given, else the bag\'s /robot_description '
        '(std_msgs/String, as robot_state_publisher latches it), else the PPR robot of '
        'the default parameters when the bag\'s joints are x, y, theta.')
    parser.add_argument('bag', type=Path, help='bag folder, or a single .db3/.mcap file')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--plot', type=Path, metavar='DIR', help='write PNG figures to DIR')
    parser.add_argument('--force-limit', type=float, default=None, metavar='N',
                        help='one effort limit for every active joint [N or N m] (default: '
                        'the robot\'s: URDF <limit effort> or limits.force of --config; '
                        f'{DEFAULT_FORCE_LIMIT_N:g} for the default PPR)')
    parser.add_argument('--namespace', help='namespace of the run topics, if the bag has '
                        'several')
    robot = parser.add_mutually_exclusive_group()
    robot.add_argument('--urdf', type=Path, metavar='FILE',
                       help='the robot\'s URDF (overrides the bag\'s /robot_description)')
    robot.add_argument('--config', type=Path, metavar='FILE',
                       help='a ROS parameter file naming the robot (robot.urdf_file, or the '
                       'PPR\'s robot.*), e.g. config/rrr.yaml; its effort limits are used')
    return parser


def robot_option(options) -> Optional[RunRobot]:
    """Return the robot of ``--urdf`` or ``--config``, or None."""
    if options.urdf is not None:
        return robot_from_urdf(options.urdf, RobotSource.URDF)
    if options.config is not None:
        return robot_from_config(options.config)
    return None


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run ``report``; ``args`` are the command-line arguments without the program name."""
    options = build_parser().parse_args(args)
    try:
        analysis = analyze_bag(options.bag, options.force_limit, options.namespace,
                               robot_option(options))
    except BagError as error:
        print(f'{PROGRAM}: error: {error}', file=sys.stderr)
        return EXIT_ERROR
    report = analysis.report.as_dict()
    print(json.dumps(report, indent=2) if options.json else format_report(report))
    if options.plot is not None:
        from .run_figures import write_plots
        limits = effort_limits(analysis.run.robot, options.force_limit)
        for path in write_plots(analysis.run, options.plot, limits):
            print(f'wrote {path}', file=sys.stderr if options.json else sys.stdout)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
