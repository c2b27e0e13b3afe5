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
A recorded run read from its bag: what ``report`` measures and draws (no rclpy).

The robot comes first: its joint names (URDF order, the passive joint last),
its active joints (one effort each in ``controller/commands``), units,
effort limits and the geometry that maps joint positions to the passive
axis and draws the arm. It is, by precedence: the one given to
:func:`load_run` (``report --urdf`` or ``--config``), the bag's own
``/robot_description`` (``std_msgs/String``, the URDF text), or, for a bag
whose joints are the PPR's ``x, y, theta``, the PPR robot of the default
parameters. A bag of other joints without a robot is refused with the reason.

Joint positions are taken by name; the reference's joints are the robot's
plus ``xi``. The reference is interpolated in joint space like the
controller interpolates it (:class:`~xr_planner_ros.core.reference.SampledReference`,
quintic with velocities and accelerations; cubic with velocities only, else
linear), then mapped to the passive axis with the actual positions, so the
errors are measured at the passive axis ``(x, y)`` and on the link angle
``theta`` for every chain.
"""

from dataclasses import dataclass
import enum
from typing import Iterable, Optional, Sequence

import numpy as np

from ..core.model import PPRRobot
from ..core.reference import EXTENDED_NAMES, SampledReference
from ..core.replanning import REPLAN_EVENTS_TOPIC, ReplanEvent as ReplanKind
from ..core.robots import ChainRobot, load_chain_description, UrdfError
from ..core.visual import RobotGeometry
from .storage import BagError, BagSource, jazzy_typestore, NANOSECONDS_PER_SECOND

JOINT_STATES_TOPIC = 'joint_states'
REFERENCE_TOPIC = 'reference'
COMMANDS_TOPIC = 'controller/commands'
ROBOT_DESCRIPTION_TOPIC = 'robot_description'
COMPENSATOR_JOINT = EXTENDED_NAMES[-1]
POSITION_AXES = slice(0, 2)
THETA_AXIS = 2
PASSIVE_UNIT = 'rad'
UNIT_OF_KIND = {'P': 'm', 'R': 'rad'}
EFFORT_UNIT_OF_KIND = {'P': 'N', 'R': 'N m'}
PPR_UNITS = ('m', 'm', 'rad')
PPR_EFFORT_UNITS = ('N', 'N')
STAMP_KEY = 'stamp_ns'
GOAL_KEYS = ('goal_x', 'goal_y', 'goal_theta')


class ReportError(BagError):
    """The bag cannot be evaluated (for instance it lacks joint_states)."""


class RobotSource(enum.Enum):
    """Where the robot of a report comes from."""

    BAG = 'the bag\'s /robot_description'
    URDF = '--urdf'
    CONFIG = '--config'
    PPR_DEFAULT = 'the PPR robot of the default parameters (joints x, y, theta)'


@dataclass(frozen=True)
class RunRobot:
    """
    The robot of a run, as the report needs it.

    Attributes
    ----------
    name : str
        URDF robot name, or ``ppr``.
    source : RobotSource
        Where it was found.
    geometry : RobotGeometry
        Joint positions to the passive axis, and the arm drawing.
    joint_names : tuple of str
        Every joint, URDF order, the passive one last.
    active_joint_names : tuple of str
        The joints with an effort in the commands.
    joint_units, effort_units : tuple of str
        ``m`` or ``rad`` per joint; ``N`` or ``N m`` per active joint.
    effort_limits : tuple of float or None
        Effort bound per active joint, None when the robot gives none.

    """

    name: str
    source: RobotSource
    geometry: RobotGeometry
    joint_names: tuple
    active_joint_names: tuple
    joint_units: tuple
    effort_units: tuple
    effort_limits: Optional[tuple] = None


def chain_run_robot(chain: ChainRobot, source: RobotSource, effort_limits=None) -> RunRobot:
    """:class:`RunRobot` of a URDF chain (effort limits default to the URDF's)."""
    kinds = chain.kinds
    limits = (tuple(j.effort for j in chain.description.joints[:len(kinds)])
              if effort_limits is None else tuple(float(v) for v in effort_limits))
    return RunRobot(name=chain.description.name, source=source,
                    geometry=RobotGeometry.of(chain), joint_names=tuple(chain.joint_names),
                    active_joint_names=tuple(chain.active_joint_names),
                    joint_units=tuple(UNIT_OF_KIND[k] for k in kinds) + (PASSIVE_UNIT,),
                    effort_units=tuple(EFFORT_UNIT_OF_KIND[k] for k in kinds),
                    effort_limits=limits)


def ppr_run_robot(robot: PPRRobot, source: RobotSource, effort_limits=None) -> RunRobot:
    """:class:`RunRobot` of the PPR robot of ``robot.*`` parameters."""
    active = tuple(robot.active_joint_names)
    limits = None if effort_limits is None else tuple(
        float(v) for v in np.broadcast_to(effort_limits, (len(active),)))
    return RunRobot(name='ppr', source=source, geometry=RobotGeometry.of(robot),
                    joint_names=tuple(robot.joint_names), active_joint_names=active,
                    joint_units=PPR_UNITS, effort_units=PPR_EFFORT_UNITS,
                    effort_limits=limits)


def robot_from_urdf(source, origin: RobotSource = RobotSource.URDF) -> RunRobot:
    """
    Return the robot of a URDF (a file path, or the text itself).

    Raises
    ------
    ReportError
        If the URDF cannot be read or is not a supported chain.

    """
    try:
        return chain_run_robot(ChainRobot(load_chain_description(source)), origin)
    except (UrdfError, ValueError, OSError) as error:
        raise ReportError(f'robot from {origin.value}: {error}') from None


def robot_from_config(path) -> RunRobot:
    """
    Return the robot of a ROS parameter file (``robot.urdf_file``, or the PPR's ``robot.*``).

    Its effort limits are the configuration's (``limits.force`` or the URDF's).

    Raises
    ------
    ReportError
        If the file cannot be read or names no valid robot.

    """
    from ..core.parameter_files import load_planner_config
    try:
        config = load_planner_config(str(path))
    except (UrdfError, ValueError, OSError, KeyError) as error:
        raise ReportError(f'robot from --config {path}: {error}') from None
    if config.chain is not None:
        return chain_run_robot(config.chain, RobotSource.CONFIG, config.limits.force)
    return ppr_run_robot(PPRRobot(config.robot), RobotSource.CONFIG, config.limits.force)


def default_ppr_robot() -> RunRobot:
    """Return the PPR robot of the default parameters (no effort limits: the report's)."""
    from ..core.parameter_files import load_planner_config
    return ppr_run_robot(PPRRobot(load_planner_config().robot), RobotSource.PPR_DEFAULT)


def wrap_angle(angle):
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def stamp_ns(stamp) -> int:
    """Return a builtin_interfaces Time or Duration in nanoseconds."""
    return int(stamp.sec) * NANOSECONDS_PER_SECOND + int(stamp.nanosec)


def hermite(times, positions, velocities, query):
    """
    Interpolate knots without accelerations: cubic Hermite with velocities, else linear.

    A reference with accelerations is interpolated by
    :class:`~xr_planner_ros.core.reference.SampledReference` instead.

    Parameters
    ----------
    times : ndarray, shape (K,)
        Strictly increasing knot times.
    positions, velocities : ndarray, shape (K, D)
        Values and rates at the knots (the rates may be None).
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
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return (h00 * positions[k] + h10 * step * velocities[k]
            + h01 * positions[k + 1] + h11 * step * velocities[k + 1])


@dataclass(frozen=True)
class ReferenceTrajectory:
    """
    One ``reference`` message: the planned joint positions over time.

    Attributes
    ----------
    start_ns : int
        ``header.stamp`` (or the receive time if the stamp is zero).
    times_s : ndarray, shape (K,)
        ``time_from_start`` of the points, strictly increasing.
    positions : ndarray, shape (K, J)
        The robot's joints (URDF order).
    velocities : ndarray, shape (K, J), or None
        None if some point lacks velocities (then interpolation is linear).
    accelerations : ndarray, shape (K, J), or None
        None if some point lacks them (then interpolation is at most cubic).
    compensator : ndarray, shape (K, 3), or None
        ``xi`` and its two derivatives (zeros if the reference has no ``xi``).

    """

    start_ns: int
    times_s: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray]
    accelerations: Optional[np.ndarray] = None
    compensator: Optional[np.ndarray] = None

    @property
    def goal(self) -> np.ndarray:
        """Return the last point (the goal) in joint positions."""
        return self.positions[-1]

    def _sampled(self) -> Optional[SampledReference]:
        """Return the controller's quintic interpolation (joints and ``xi``), if it applies."""
        if self.velocities is None or self.accelerations is None or len(self.times_s) < 2:
            return None
        joints = self.positions.shape[1]
        extra = np.zeros((len(self.times_s), 3)) if self.compensator is None \
            else self.compensator
        if joints + 1 != len(EXTENDED_NAMES):
            return None
        return SampledReference(
            self.times_s, np.column_stack([self.positions, extra[:, 0]]),
            np.column_stack([self.velocities, extra[:, 1]]),
            np.column_stack([self.accelerations, extra[:, 2]]))

    def sample(self, stamps_ns) -> np.ndarray:
        """
        Evaluate the joints at absolute times ``stamps_ns``; shape (N, J).

        Raises
        ------
        ReportError
            If the points cannot be interpolated (a value is not finite).

        """
        query = (np.asarray(stamps_ns, dtype=np.int64) - self.start_ns) / NANOSECONDS_PER_SECOND
        try:
            sampled = self._sampled()
        except ValueError as error:
            raise ReportError(f'a reference cannot be interpolated: {error}') from None
        if sampled is None:
            return hermite(self.times_s, self.positions, self.velocities, query)
        joints = self.positions.shape[1]
        return np.array([sampled.at(t).value[:joints] for t in query]).reshape(-1, joints)


@dataclass(frozen=True)
class StateSeries:
    """
    ``joint_states`` samples in stamp order.

    Attributes
    ----------
    stamps_ns : ndarray, shape (N,)
        Header stamps (simulated time in a lockstep run).
    positions : ndarray, shape (N, J)
        Joint positions in the robot's joint order.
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
    forces : ndarray, shape (M, A)
        One effort per active joint, in the robot's active-joint order.
    stamps_ns : ndarray, shape (M,)
        Receive times mapped onto the clock of the joint_states stamps.

    """

    received_ns: np.ndarray
    forces: np.ndarray
    stamps_ns: np.ndarray


@dataclass(frozen=True)
class TrackingSeries:
    """
    Actual against reference at each joint_states stamp inside a reference.

    ``actual`` and ``reference`` are passive-axis poses ``(x, y, theta)``;
    ``actual_joints`` and ``reference_joints`` the joint positions they come from.
    """

    stamps_ns: np.ndarray
    actual: np.ndarray
    reference: np.ndarray
    actual_joints: Optional[np.ndarray] = None
    reference_joints: Optional[np.ndarray] = None

    @property
    def position_error_m(self) -> np.ndarray:
        """Distance of the passive axis to the reference [m]."""
        return np.linalg.norm(self.actual[:, POSITION_AXES] - self.reference[:, POSITION_AXES],
                              axis=1)

    @property
    def angle_error_rad(self) -> np.ndarray:
        """Absolute wrapped link-angle error [rad]."""
        return np.abs(wrap_angle(self.actual[:, THETA_AXIS] - self.reference[:, THETA_AXIS]))


@dataclass(frozen=True)
class ReplanEvent:
    """
    One ``planner/replan_events`` status.

    Attributes
    ----------
    kind : ReplanKind
    stamp_ns : int
        The switch instant (``stamp_ns`` value, else the receive time on the stamp clock).
    message : str
        The reason.
    goal : tuple of float or None
        ``goal_x, goal_y, goal_theta`` when given.

    """

    kind: ReplanKind
    stamp_ns: int
    message: str
    goal: Optional[tuple] = None


@dataclass(frozen=True)
class RunData:
    """Everything the report and the figures read from a bag."""

    bag_path: str
    duration_s: float
    message_counts: dict
    references: tuple
    states: StateSeries
    commands: Optional[CommandSeries]
    tracking: TrackingSeries
    robot: RunRobot
    events: tuple = ()

    @property
    def time_origin_ns(self) -> int:
        """Start of the first reference: time zero of the plots."""
        return self.references[0].start_ns

    @property
    def goal(self) -> np.ndarray:
        """Passive-axis pose of the last reference's last point."""
        return self.robot.geometry.axis_poses(self.references[-1].goal)

    @property
    def final_state(self) -> np.ndarray:
        """Passive-axis pose of the last joint_states sample."""
        return self.robot.geometry.axis_poses(self.states.positions[-1])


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


def _joint_indices(names: Sequence[str], wanted: Sequence[str], what: str) -> list:
    """Columns of ``wanted`` joints in ``names`` (all of them in order if ``names`` is empty)."""
    if not len(names):
        return list(range(len(wanted)))
    missing = [joint for joint in wanted if joint not in names]
    if missing:
        raise ReportError(f'{what} has no joint {missing[0]!r} (joints: {list(names)}; '
                          f'the robot\'s: {list(wanted)})')
    return [list(names).index(joint) for joint in wanted]


def _point_field(points, field: str, index: list) -> Optional[np.ndarray]:
    """Stack ``field`` of every point at ``index``; None if some point lacks it."""
    if not all(len(getattr(point, field)) > max(index) for point in points):
        return None
    return np.array([np.asarray(getattr(point, field))[index] for point in points])


def _reference_from(message, received_ns: int, joints) -> Optional[ReferenceTrajectory]:
    if not message.points:
        return None
    names = list(message.joint_names)
    index = _joint_indices(names, joints, 'reference')
    times = np.array([stamp_ns(point.time_from_start) for point in message.points],
                     dtype=float) / NANOSECONDS_PER_SECOND
    keep = np.concatenate(([True], times[1:] > np.maximum.accumulate(times)[:-1]))
    fields = [_point_field(message.points, field, index)
              for field in ('positions', 'velocities', 'accelerations')]
    if fields[0] is None:
        raise ReportError(f'a reference point lacks positions of {", ".join(joints)}')
    compensator = None
    if COMPENSATOR_JOINT in names:
        column = [names.index(COMPENSATOR_JOINT)]
        values = [_point_field(message.points, field, column)
                  for field in ('positions', 'velocities', 'accelerations')]
        if all(value is not None for value in values):
            compensator = np.column_stack(values)[keep]
    positions, velocities, accelerations = (None if field is None else field[keep]
                                            for field in fields)
    start = stamp_ns(message.header.stamp) or received_ns
    return ReferenceTrajectory(start, times[keep], positions, velocities, accelerations,
                               compensator)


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


def _read_states(bag, topic, typestore, joints) -> StateSeries:
    stamps, positions, received = [], [], []
    for received_ns, message in _read_topic(bag, topic, typestore):
        index = _joint_indices(message.name, joints, topic)
        values = np.asarray(message.position, dtype=float)
        if len(values) <= max(index):
            raise ReportError(f'a {topic} message has {len(values)} positions for the '
                              f'joints {list(message.name) or list(joints)}')
        stamps.append(stamp_ns(message.header.stamp) or received_ns)
        positions.append(values[index])
        received.append(received_ns)
    if not stamps:
        raise ReportError(f'bag {bag.path} has no {JOINT_STATES_TOPIC} messages')
    order = np.argsort(np.array(stamps, dtype=np.int64), kind='stable')
    return StateSeries(np.array(stamps, dtype=np.int64)[order], np.array(positions)[order],
                       np.array(received, dtype=np.int64)[order])


def _read_references(bag, topic, typestore, joints) -> tuple:
    messages = list(_read_topic(bag, topic, typestore))
    references = [reference for received_ns, message in messages
                  if (reference := _reference_from(message, received_ns, joints)) is not None]
    if not messages:
        raise ReportError(f'bag {bag.path} has no {REFERENCE_TOPIC} messages')
    if not references:
        raise ReportError(f'bag {bag.path} has no {REFERENCE_TOPIC} message with points')
    return tuple(sorted(references, key=lambda item: item.start_ns))


def _read_commands(bag, topic, typestore, states: StateSeries,
                   robot: RunRobot) -> Optional[CommandSeries]:
    times, forces = [], []
    count = len(robot.active_joint_names)
    for received_ns, message in _read_topic(bag, topic, typestore):
        values = np.asarray(message.data, dtype=float)
        if values.shape != (count,):
            raise ReportError(
                f'a {topic} message carries {values.size} efforts; the robot '
                f'{robot.name} has {count} active joints ({", ".join(robot.active_joint_names)})')
        times.append(received_ns)
        forces.append(values)
    if not times:
        return None
    received = np.array(times, dtype=np.int64)
    return CommandSeries(received, np.array(forces), states.on_stamp_clock(received))


def _event_from(message, received_ns: int, states: StateSeries) -> Optional[ReplanEvent]:
    try:
        kind = ReplanKind(message.name)
    except ValueError:
        return None
    values = {item.key: item.value for item in message.values}
    try:
        stamp = int(values[STAMP_KEY])
    except (KeyError, ValueError):
        stamp = int(states.on_stamp_clock([received_ns])[0])
    try:
        goal = tuple(float(values[key]) for key in GOAL_KEYS)
    except (KeyError, ValueError):
        goal = None
    return ReplanEvent(kind, stamp, str(message.message), goal)


def _read_events(bag, topic, typestore, states: StateSeries) -> tuple:
    events = [event for received_ns, message in _read_topic(bag, topic, typestore)
              if (event := _event_from(message, received_ns, states)) is not None]
    return tuple(sorted(events, key=lambda event: event.stamp_ns))


def _robot_of_bag(bag, topic, typestore) -> Optional[RunRobot]:
    """Return the robot of the bag's last ``robot_description`` message, or None."""
    texts = [message.data for _, message in _read_topic(bag, topic, typestore)]
    if not texts:
        return None
    return robot_from_urdf(texts[-1], RobotSource.BAG)


def _state_joint_names(bag, topic, typestore) -> tuple:
    """Joint names of the first joint_states message (empty if it names none)."""
    for _, message in _read_topic(bag, topic, typestore):
        return tuple(message.name)
    return ()


def resolve_robot(bag, topics, namespace, typestore, state_topic,
                  robot: Optional[RunRobot]) -> RunRobot:
    """
    Return the robot of the run: ``robot`` if given, else the bag's, else the PPR for its joints.

    Raises
    ------
    ReportError
        If neither is available and the joints are not the PPR's ``x, y, theta``.

    """
    if robot is not None:
        return robot
    description_topic = find_topic(topics, ROBOT_DESCRIPTION_TOPIC, namespace)
    if description_topic is None and namespace is not None:
        description_topic = find_topic(topics, ROBOT_DESCRIPTION_TOPIC, '/')
    found = _robot_of_bag(bag, description_topic, typestore)
    if found is not None:
        return found
    names = _state_joint_names(bag, state_topic, typestore)
    if not names or tuple(names) == PPRRobot.joint_names:
        return default_ppr_robot()
    raise ReportError(f'the joints {list(names)} are not the PPR\'s {list(PPRRobot.joint_names)} '
                      'and the bag has no /robot_description: give the robot with --urdf FILE '
                      'or --config FILE')


def track(references: Sequence[ReferenceTrajectory], states: StateSeries,
          geometry: Optional[RobotGeometry] = None) -> TrackingSeries:
    """
    Pair each state sample with the reference active at its stamp.

    ``geometry`` maps joint positions to passive-axis poses (None: they are
    the same, as for the PPR robot).
    """
    starts = np.array([reference.start_ns for reference in references], dtype=np.int64)
    active = np.searchsorted(starts, states.stamps_ns, side='right') - 1
    inside = active >= 0
    reference = np.full((int(inside.sum()), states.positions.shape[1]), np.nan)
    stamps = states.stamps_ns[inside]
    for index, trajectory in enumerate(references):
        chosen = active[inside] == index
        if chosen.any():
            reference[chosen] = trajectory.sample(stamps[chosen])
    actual = states.positions[inside]
    if geometry is None:
        return TrackingSeries(stamps, actual, reference, actual, reference)
    return TrackingSeries(stamps, geometry.axis_poses(actual).reshape(-1, 3),
                          geometry.axis_poses(reference).reshape(-1, 3), actual, reference)


def load_run(bag_path, namespace: Optional[str] = None,
             robot: Optional[RunRobot] = None) -> RunData:
    """
    Read what the report needs from a bag.

    Parameters
    ----------
    bag_path : path
        Bag folder or single data file.
    namespace : str, optional
        Namespace of the run topics, if the bag has several.
    robot : RunRobot, optional
        The robot (``report --urdf``/``--config``); default the bag's
        ``/robot_description``, else the PPR for joints ``x, y, theta``.

    Raises
    ------
    BagError
        If the bag cannot be read (ReportError if it lacks joint_states or
        reference, or its joints or efforts do not fit the robot).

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
        robot = resolve_robot(bag, topics, namespace, typestore, state_topic, robot)
        states = _read_states(bag, state_topic, typestore, robot.joint_names)
        references = _read_references(bag, reference_topic, typestore, robot.joint_names)
        commands = _read_commands(bag, find_topic(topics, COMMANDS_TOPIC, namespace),
                                  typestore, states, robot)
        events = _read_events(bag, find_topic(topics, REPLAN_EVENTS_TOPIC, namespace),
                              typestore, states)
        counts = bag.count_messages()
        duration_s = bag.duration_ns / NANOSECONDS_PER_SECOND
    return RunData(str(bag_path), duration_s, counts, references, states, commands,
                   track(references, states, robot.geometry), robot, events)
