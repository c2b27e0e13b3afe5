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
Synthetic closed-loop-like runs with known errors, for tests and benchmarks.

:class:`SyntheticRun` is a PPR run: the reference is a quintic rest-to-rest
motion (so the quintic Hermite interpolation of its points is exact), the
"measured" joint states follow it with a constant known offset, the commands
run at an exact rate with known force peaks.

:class:`PlannedRun` is a run of any robot the core plans for (a URDF chain
of ``config/rrr.yaml``, ``prr``, ``rpr``, or the PPR): the reference is the
plan's table in the robot's joints plus ``xi`` (as the planner node sends
it), the measured passive-axis pose is the plan's plus a known offset, turned
into joint positions by the robot's inverse kinematics, the commands are the
plan's feed-forward efforts, one per active joint. It can carry the URDF on
``/robot_description``.

Both can carry replanning events (:class:`SyntheticEvent`) on
``planner/replan_events``. Messages are built from a type resolver, so the
same code makes rclpy messages (to publish) and rosbags messages (to write a
bag directly with :func:`write_bag`, no ROS needed).
"""

from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable, Iterator, List, Optional, Tuple

import numpy as np
from rosbags.interfaces import QosDurability

from ..core.model import PPRRobot
from ..core.reference import EXTENDED_NAMES
from ..core.replanning import EVENT_LEVELS, REPLAN_EVENTS_TOPIC, ReplanEvent

from .storage import (CDR, jazzy_typestore, NANOSECONDS_PER_SECOND, offered_qos_record,
                      open_writer, StorageFormat)

JOINT_STATE = 'sensor_msgs/msg/JointState'
TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
COMMANDS = 'std_msgs/msg/Float64MultiArray'
POSE2D = 'geometry_msgs/msg/Pose2D'
DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'
DIAGNOSTIC_STATUS = 'diagnostic_msgs/msg/DiagnosticStatus'
STRING = 'std_msgs/msg/String'
ROBOT_DESCRIPTION_TOPIC = 'robot_description'

TOPIC_TYPES = {
    'goal': POSE2D,
    'reference': TRAJECTORY,
    'joint_states': JOINT_STATE,
    'controller/commands': COMMANDS,
    'diagnostics': DIAGNOSTICS,
}
"""Relative topic names of a run and their types (diagnostics is absolute in a real run)."""

ABSOLUTE_TOPICS = ('diagnostics', ROBOT_DESCRIPTION_TOPIC)
"""Topics written at the root, not in the run's namespace."""
LATCHED_TOPICS = ('reference', ROBOT_DESCRIPTION_TOPIC)
"""Topics stored with a TRANSIENT_LOCAL offered QoS, as the recorder would."""

PPR_JOINTS = list(PPRRobot.joint_names)
"""Joints of the PPR run (:class:`SyntheticRun`)."""
COMPENSATOR_JOINT = EXTENDED_NAMES[-1]
"""The compensator state ``xi`` every reference carries after the robot's joints."""
DIAGNOSTICS_PERIOD_S = 1.0


def _time_fields(types, stamp_ns: int, msgtype: str = 'builtin_interfaces/msg/Time'):
    seconds, nanoseconds = divmod(int(stamp_ns), NANOSECONDS_PER_SECOND)
    return types(msgtype)(sec=seconds, nanosec=nanoseconds)


def _header(types, stamp_ns: int):
    return types('std_msgs/msg/Header')(stamp=_time_fields(types, stamp_ns), frame_id='')


@dataclass(frozen=True)
class SyntheticEvent:
    """
    A replanning event (the ``planner/replan_events`` contract).

    Attributes
    ----------
    offset_s : float
        When it is published and its switch instant ``stamp_ns`` [s from the start].
    kind : str
        ``splice``, ``splice_refused``, ``recovery`` or ``recovery_failed``.
    message : str
        The reason.
    goal : tuple of float
        ``goal_x, goal_y, goal_theta``.

    """

    offset_s: float
    kind: str
    message: str = 'synthetic'
    goal: Tuple[float, float, float] = (0.0, 0.0, 0.0)


def event_message(types, start_ns: int, event: SyntheticEvent):
    """Build the ``DiagnosticStatus`` of ``event`` (``stamp_ns`` its switch instant)."""
    status_class = types(DIAGNOSTIC_STATUS)
    key_value = types('diagnostic_msgs/msg/KeyValue')
    stamp = start_ns + round(event.offset_s * NANOSECONDS_PER_SECOND)
    values = [key_value(key='stamp_ns', value=str(stamp))] + [
        key_value(key=key, value=repr(float(value)))
        for key, value in zip(('goal_x', 'goal_y', 'goal_theta'), event.goal)]
    return status_class(level=getattr(status_class, EVENT_LEVELS[ReplanEvent(event.kind)].upper()),
                        name=event.kind, message=event.message, hardware_id='',
                        values=values)


def _diagnostics_message(types, start_ns: int, offset_s: float):
    """Build a diagnostic array with one OK status."""
    status_class = types(DIAGNOSTIC_STATUS)
    status = status_class(level=status_class.OK, name='synthetic', message='ok',
                          hardware_id='', values=[])
    stamp = start_ns + round(offset_s * NANOSECONDS_PER_SECOND)
    return types(DIAGNOSTICS)(header=_header(types, stamp), status=[status])


def _trajectory_message(types, start_ns: int, names, times, value, rate, accel, effort):
    """Build a ``JointTrajectory`` of per-point rows, stamped ``start_ns``."""
    point_class = types('trajectory_msgs/msg/JointTrajectoryPoint')
    points = []
    for i, t in enumerate(times):
        duration = _time_fields(types, round(t * NANOSECONDS_PER_SECOND),
                                'builtin_interfaces/msg/Duration')
        points.append(point_class(
            positions=np.array(value[i], dtype=float), velocities=np.array(rate[i], dtype=float),
            accelerations=np.array(accel[i], dtype=float),
            effort=np.array(effort[i], dtype=float), time_from_start=duration))
    return types(TRAJECTORY)(header=_header(types, start_ns), joint_names=list(names),
                             points=points)


def _command_message(types, efforts):
    layout = types('std_msgs/msg/MultiArrayLayout')(dim=[], data_offset=0)
    return types(COMMANDS)(layout=layout, data=np.array(efforts, dtype=float))


class _Schedule:
    """The timing of a run: reference and goal first, states and commands at their rates."""

    def topic_types(self) -> dict:
        """Relative topic names of this run and their types."""
        types = dict(TOPIC_TYPES)
        if self.events:
            types[REPLAN_EVENTS_TOPIC] = DIAGNOSTIC_STATUS
        if self.robot_description:
            types[ROBOT_DESCRIPTION_TOPIC] = STRING
        return types

    def schedule(self) -> List['ScheduledMessage']:
        """Every message of the run in time order (reference and goal first)."""
        items = [ScheduledMessage(0.0, 'reference'), ScheduledMessage(0.0, 'goal')]
        if self.robot_description:
            items.insert(0, ScheduledMessage(0.0, ROBOT_DESCRIPTION_TOPIC))
        for rate, topic in ((self.state_rate_hz, 'joint_states'),
                            (self.command_rate_hz, 'controller/commands')):
            count = int(round(self.total_s * rate)) + 1
            items += [ScheduledMessage(index / rate, topic) for index in range(count)]
        count = int(self.total_s / DIAGNOSTICS_PERIOD_S) + 1
        items += [ScheduledMessage(index * DIAGNOSTICS_PERIOD_S, 'diagnostics')
                  for index in range(count)]
        items += [ScheduledMessage(event.offset_s, REPLAN_EVENTS_TOPIC, index)
                  for index, event in enumerate(self.events)]
        return sorted(items, key=lambda item: item.offset_s)

    def message(self, types: Callable[[str], type], topic: str, start_ns: int,
                offset_s: float, index: int = 0):
        """Build the message of ``topic`` at ``offset_s`` with the classes of ``types``."""
        if topic == REPLAN_EVENTS_TOPIC:
            return event_message(types, start_ns, self.events[index])
        if topic == ROBOT_DESCRIPTION_TOPIC:
            return types(STRING)(data=self.robot_description)
        if topic == 'diagnostics':
            return _diagnostics_message(types, start_ns, offset_s)
        builders = {'reference': self.reference_message, 'goal': self.goal_message,
                    'joint_states': self.joint_state_message,
                    'controller/commands': self.command_message}
        return builders[topic](types, start_ns, offset_s)


@dataclass(frozen=True)
class ScheduledMessage:
    """A message of the run: when (seconds from start), on which relative topic."""

    offset_s: float
    topic: str
    index: int = 0


@dataclass(frozen=True)
class SyntheticRun(_Schedule):
    """
    Parameters of the synthetic run (units m, rad, s, N, Hz).

    The known answers: tracking and final position error ``hypot(*position_offset)``,
    angle error ``abs(angle_offset)``, controller rate ``command_rate_hz``,
    force peaks ``force_amplitude_n`` (f1) and half of it (f2). ``events``
    go on ``planner/replan_events``; ``robot_description`` (URDF text, e.g.
    ``urdf/ppr.urdf``), if given, on a latched ``/robot_description``.
    """

    start: Tuple[float, float, float] = (0.5, 1.0, 0.0)
    goal: Tuple[float, float, float] = (1.5, 2.0, np.pi / 4)
    duration_s: float = 2.0
    hold_s: float = 0.5
    state_rate_hz: float = 200.0
    command_rate_hz: float = 200.0
    reference_points: int = 21
    position_offset: Tuple[float, float] = (0.03, -0.04)
    angle_offset: float = 0.01
    force_amplitude_n: float = 70.0
    events: Tuple[SyntheticEvent, ...] = ()
    robot_description: Optional[str] = None

    @property
    def total_s(self) -> float:
        """Motion plus hold time [s]."""
        return self.duration_s + self.hold_s

    def _phase(self, t):
        return np.clip(np.asarray(t, dtype=float) / self.duration_s, 0.0, 1.0)

    def pose(self, t) -> np.ndarray:
        """Return the reference x, y, theta at ``t`` (quintic rest-to-rest), shape (..., 3)."""
        s = self._phase(t)[..., None]
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        start, goal = np.asarray(self.start), np.asarray(self.goal)
        return start + (goal - start) * blend

    def velocity(self, t) -> np.ndarray:
        """Return the reference x', y', theta' at time ``t``."""
        s = self._phase(t)[..., None]
        rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration_s
        return (np.asarray(self.goal) - np.asarray(self.start)) * rate

    def acceleration(self, t) -> np.ndarray:
        """Return the reference x'', y'', theta'' at time ``t`` (zero at both ends)."""
        s = self._phase(t)[..., None]
        rate = (60 * s - 180 * s**2 + 120 * s**3) / self.duration_s**2
        return (np.asarray(self.goal) - np.asarray(self.start)) * rate

    def forces(self, t) -> np.ndarray:
        """Return the commanded f1, f2 at ``t``: peaks A at T/2 and A/2 at T/4, zero after T."""
        t = np.asarray(t, dtype=float)
        inside = t <= self.duration_s
        f1 = self.force_amplitude_n * np.sin(np.pi * t / self.duration_s) * inside
        f2 = -0.5 * self.force_amplitude_n * np.sin(2 * np.pi * t / self.duration_s) * inside
        return np.stack((f1, f2), axis=-1)

    def measured(self, t) -> np.ndarray:
        """Return the 'measured' x, y, theta: reference plus the known offsets."""
        offset = np.array([*self.position_offset, self.angle_offset])
        return self.pose(t) + offset

    def reference_message(self, types, start_ns: int, offset_s: float = 0.0):
        """Build the planned trajectory, stamped at the start of the run."""
        times = np.linspace(0.0, self.duration_s, self.reference_points)
        zero = np.zeros((times.size, 1))
        forces = self.forces(times)
        return _trajectory_message(
            types, start_ns, PPR_JOINTS + [COMPENSATOR_JOINT], times,
            np.hstack([self.pose(times), zero]), np.hstack([self.velocity(times), zero]),
            np.hstack([self.acceleration(times), zero]), np.hstack([forces, zero, zero]))

    def goal_message(self, types, start_ns: int = 0, offset_s: float = 0.0):
        """Build the goal pose."""
        x, y, theta = (float(value) for value in self.goal)
        return types(POSE2D)(x=x, y=y, theta=theta)

    def joint_state_message(self, types, start_ns: int, offset_s: float):
        """Build the 'measured' state at ``offset_s``, stamped ``start_ns + offset_s``."""
        stamp = start_ns + round(offset_s * NANOSECONDS_PER_SECOND)
        forces = self.forces(offset_s)
        return types(JOINT_STATE)(
            header=_header(types, stamp), name=list(PPR_JOINTS),
            position=np.asarray(self.measured(offset_s), dtype=float),
            velocity=np.asarray(self.velocity(offset_s), dtype=float),
            effort=np.array([forces[0], forces[1], 0.0]))

    def command_message(self, types, start_ns: int, offset_s: float):
        """Build the commanded forces ``[f1, f2]`` at ``offset_s``."""
        return _command_message(types, self.forces(offset_s))


@dataclass(frozen=True, eq=False)
class PlannedRun(_Schedule):
    """
    A run of a planned motion of any robot, with known errors at the passive axis.

    Parameters (units m, rad, s, Hz). The known answers: tracking and final
    position error of the passive axis ``hypot(*position_offset)``, link-angle
    error ``abs(angle_offset)`` (the tracking ones up to the reference's
    interpolation error), controller rate ``command_rate_hz``, effort peaks
    those of the plan.

    Attributes
    ----------
    plan : Plan
        A feasible plan (:meth:`~xr_planner_ros.core.planner.Planner.plan`).
    robot_description : str, optional
        URDF text written on ``/robot_description`` (latched), if given.

    """

    plan: object
    hold_s: float = 0.5
    state_rate_hz: float = 200.0
    command_rate_hz: float = 200.0
    position_offset: Tuple[float, float] = (0.003, -0.004)
    angle_offset: float = 0.002
    events: Tuple[SyntheticEvent, ...] = ()
    robot_description: Optional[str] = None
    table: object = field(default=None, repr=False)

    def __post_init__(self):
        if not self.plan.result.feasible:
            raise ValueError(f'the plan is not feasible: {self.plan.result.message}')
        if self.table is None:
            object.__setattr__(self, 'table', self.plan.table())

    @classmethod
    def from_config(cls, path, robot_description: Optional[str] = None, **options):
        """Plan the task of a parameter file (e.g. ``config/rrr.yaml``) and build the run."""
        from ..core.parameter_files import load_planner_config
        from ..core.planner import Planner
        planner = Planner(load_planner_config(str(path)))
        plan = planner.plan(planner.config.start, planner.config.goal)
        return cls(plan, robot_description=robot_description, **options)

    @property
    def robot(self):
        """Return the plan's robot model (PPRRobot or ChainRobot)."""
        return self.plan.robot

    @property
    def duration_s(self) -> float:
        """Return the plan's T [s]."""
        return float(self.plan.result.T)

    @property
    def total_s(self) -> float:
        """Motion plus hold time [s]."""
        return self.duration_s + self.hold_s

    @property
    def goal(self) -> tuple:
        """Return the goal pose of the passive axis."""
        return tuple(float(value) for value in self.table.q[-1])

    @cached_property
    def _states(self):
        """Measured joint positions and rates at every state instant, ``(N, J)`` each."""
        times = np.arange(int(round(self.total_s * self.state_rate_hz)) + 1) / self.state_rate_hz
        exact = self.plan.evaluate(times)
        offset = np.array([*self.position_offset, self.angle_offset])
        positions, rates, _ = self.robot.joint_states((exact.q + offset).T, exact.qd.T,
                                                      exact.qdd.T)
        return positions.T, rates.T, exact.forces

    @cached_property
    def _commands(self) -> np.ndarray:
        """Feed-forward efforts of the active joints at every command instant (zero after T)."""
        count = int(round(self.total_s * self.command_rate_hz)) + 1
        times = np.arange(count) / self.command_rate_hz
        return self.plan.evaluate(times).forces * (times <= self.duration_s)[:, None]

    def reference_message(self, types, start_ns: int, offset_s: float = 0.0):
        """Build the plan in the robot's joints plus ``xi``, as the planner node sends it."""
        table = self.table
        count = table.t.size
        effort = np.column_stack([table.forces, np.zeros((count, 2))])
        return _trajectory_message(
            types, start_ns, list(self.robot.joint_names) + [COMPENSATOR_JOINT], table.t,
            np.column_stack([table.joints, table.xi]),
            np.column_stack([table.joint_rates, table.eta]),
            np.column_stack([table.joint_accels, table.sigma1]), effort)

    def goal_message(self, types, start_ns: int = 0, offset_s: float = 0.0):
        """Build the goal pose of the passive axis."""
        x, y, theta = self.goal
        return types(POSE2D)(x=x, y=y, theta=theta)

    def _index(self, offset_s: float) -> int:
        return int(round(offset_s * self.state_rate_hz))

    def joint_state_message(self, types, start_ns: int, offset_s: float):
        """Build the measured joints at ``offset_s``: URDF names, active joints' efforts."""
        positions, rates, forces = self._states
        index = self._index(offset_s)
        efforts = np.zeros(len(self.robot.joint_names))
        if offset_s <= self.duration_s:
            efforts[:forces.shape[1]] = forces[index]
        stamp = start_ns + round(offset_s * NANOSECONDS_PER_SECOND)
        return types(JOINT_STATE)(
            header=_header(types, stamp), name=list(self.robot.joint_names),
            position=np.array(positions[index], dtype=float),
            velocity=np.array(rates[index], dtype=float), effort=efforts)

    def command_message(self, types, start_ns: int, offset_s: float):
        """One effort per active joint at ``offset_s``."""
        index = int(round(offset_s * self.command_rate_hz))
        return _command_message(types, self._commands[index])


def messages(run, types, start_ns: int) -> Iterator[tuple]:
    """Yield ``(receive_time_ns, topic, message)`` for the whole run."""
    for item in run.schedule():
        yield (start_ns + round(item.offset_s * NANOSECONDS_PER_SECOND), item.topic,
               run.message(types, item.topic, start_ns, item.offset_s, item.index))


def write_bag(path, run=SyntheticRun(), storage=StorageFormat.MCAP,
              start_ns: int = 1_700_000_000 * NANOSECONDS_PER_SECOND,
              namespace: str = '') -> dict:
    """
    Write a :class:`SyntheticRun` or :class:`PlannedRun` as a bag; return the count per topic.

    Topics are ``<namespace>/<topic>`` except ``/diagnostics`` and
    ``/robot_description``; the reference and the robot description are
    stored with a TRANSIENT_LOCAL QoS as the recorder would. Only rosbags is used.
    """
    typestore = jazzy_typestore()
    prefix = '/' + namespace.strip('/') if namespace.strip('/') else ''
    topic_types = run.topic_types()
    names = {topic: (f'/{topic}' if topic in ABSOLUTE_TOPICS else f'{prefix}/{topic}')
             for topic in topic_types}
    writer = open_writer(path, storage)
    connections = {
        topic: writer.add_connection(
            names[topic], msgtype, typestore=typestore, serialization_format=CDR,
            offered_qos_profiles=[offered_qos_record(
                QosDurability.TRANSIENT_LOCAL if topic in LATCHED_TOPICS
                else QosDurability.VOLATILE)])
        for topic, msgtype in topic_types.items()}
    counts = dict.fromkeys(names.values(), 0)
    try:
        for stamp, topic, message in messages(run, typestore.types.__getitem__, start_ns):
            writer.write(connections[topic], stamp,
                         typestore.serialize_cdr(message, topic_types[topic]))
            counts[names[topic]] += 1
    finally:
        writer.close()
    return counts
