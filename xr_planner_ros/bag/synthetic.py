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
A synthetic closed-loop-like PPR run with known errors, for tests and benchmarks.

The reference is a quintic rest-to-rest motion (so the quintic Hermite
interpolation of its points is exact), the "measured" joint states follow it
with a constant known offset, the commands run at an exact rate with known
force peaks. Messages are built from a type resolver, so the same code makes
rclpy messages (to publish) and rosbags messages (to write a bag directly with
:func:`write_bag`, no ROS needed).
"""

from dataclasses import dataclass
from typing import Callable, Iterator, List, Tuple

import numpy as np
from rosbags.interfaces import QosDurability

from .storage import (CDR, jazzy_typestore, NANOSECONDS_PER_SECOND, offered_qos_record,
                      open_writer, StorageFormat)

JOINT_STATE = 'sensor_msgs/msg/JointState'
TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
COMMANDS = 'std_msgs/msg/Float64MultiArray'
POSE2D = 'geometry_msgs/msg/Pose2D'
DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'

TOPIC_TYPES = {
    'goal': POSE2D,
    'reference': TRAJECTORY,
    'joint_states': JOINT_STATE,
    'controller/commands': COMMANDS,
    'diagnostics': DIAGNOSTICS,
}
"""Relative topic names of a run and their types (diagnostics is absolute in a real run)."""

STATE_JOINTS = ['x', 'y', 'theta']
REFERENCE_JOINTS = ['x', 'y', 'theta', 'xi']
DIAGNOSTICS_PERIOD_S = 1.0


def _time_fields(types, stamp_ns: int, msgtype: str = 'builtin_interfaces/msg/Time'):
    seconds, nanoseconds = divmod(int(stamp_ns), NANOSECONDS_PER_SECOND)
    return types(msgtype)(sec=seconds, nanosec=nanoseconds)


def _header(types, stamp_ns: int):
    return types('std_msgs/msg/Header')(stamp=_time_fields(types, stamp_ns), frame_id='')


@dataclass(frozen=True)
class ScheduledMessage:
    """A message of the run: when (seconds from start), on which relative topic."""

    offset_s: float
    topic: str


@dataclass(frozen=True)
class SyntheticRun:
    """
    Parameters of the synthetic run (units m, rad, s, N, Hz).

    The known answers: tracking and final position error ``hypot(*position_offset)``,
    angle error ``abs(angle_offset)``, controller rate ``command_rate_hz``,
    force peaks ``force_amplitude_n`` (f1) and half of it (f2).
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

    def schedule(self) -> List[ScheduledMessage]:
        """Every message of the run in time order (reference and goal first)."""
        items = [ScheduledMessage(0.0, 'reference'), ScheduledMessage(0.0, 'goal')]
        for rate, topic in ((self.state_rate_hz, 'joint_states'),
                            (self.command_rate_hz, 'controller/commands')):
            count = int(round(self.total_s * rate)) + 1
            items += [ScheduledMessage(index / rate, topic) for index in range(count)]
        count = int(self.total_s / DIAGNOSTICS_PERIOD_S) + 1
        items += [ScheduledMessage(index * DIAGNOSTICS_PERIOD_S, 'diagnostics')
                  for index in range(count)]
        return sorted(items, key=lambda item: item.offset_s)

    def message(self, types: Callable[[str], type], topic: str, start_ns: int,
                offset_s: float):
        """Build the message of ``topic`` at ``offset_s`` with the classes of ``types``."""
        builders = {'reference': self.reference_message, 'goal': self.goal_message,
                    'joint_states': self.joint_state_message,
                    'controller/commands': self.command_message,
                    'diagnostics': self.diagnostics_message}
        return builders[topic](types, start_ns, offset_s)

    def reference_message(self, types, start_ns: int, offset_s: float = 0.0):
        """Build the planned trajectory, stamped at the start of the run."""
        times = np.linspace(0.0, self.duration_s, self.reference_points)
        point_class = types('trajectory_msgs/msg/JointTrajectoryPoint')
        points = []
        for t in times:
            forces = self.forces(t)
            points.append(point_class(
                positions=np.array([*self.pose(t), 0.0]),
                velocities=np.array([*self.velocity(t), 0.0]),
                accelerations=np.array([*self.acceleration(t), 0.0]),
                effort=np.array([forces[0], forces[1], 0.0, 0.0]),
                time_from_start=_time_fields(types, round(t * NANOSECONDS_PER_SECOND),
                                             'builtin_interfaces/msg/Duration')))
        return types(TRAJECTORY)(header=_header(types, start_ns),
                                 joint_names=list(REFERENCE_JOINTS), points=points)

    def goal_message(self, types, start_ns: int = 0, offset_s: float = 0.0):
        """Build the goal pose."""
        x, y, theta = (float(value) for value in self.goal)
        return types(POSE2D)(x=x, y=y, theta=theta)

    def joint_state_message(self, types, start_ns: int, offset_s: float):
        """Build the 'measured' state at ``offset_s``, stamped ``start_ns + offset_s``."""
        stamp = start_ns + round(offset_s * NANOSECONDS_PER_SECOND)
        forces = self.forces(offset_s)
        return types(JOINT_STATE)(
            header=_header(types, stamp), name=list(STATE_JOINTS),
            position=np.asarray(self.measured(offset_s), dtype=float),
            velocity=np.asarray(self.velocity(offset_s), dtype=float),
            effort=np.array([forces[0], forces[1], 0.0]))

    def command_message(self, types, start_ns: int, offset_s: float):
        """Build the commanded forces ``[f1, f2]`` at ``offset_s``."""
        layout = types('std_msgs/msg/MultiArrayLayout')(dim=[], data_offset=0)
        return types(COMMANDS)(layout=layout, data=np.asarray(self.forces(offset_s)))

    def diagnostics_message(self, types, start_ns: int, offset_s: float):
        """Build a diagnostic array with one OK status."""
        status_class = types('diagnostic_msgs/msg/DiagnosticStatus')
        status = status_class(level=status_class.OK, name='synthetic', message='ok',
                              hardware_id='', values=[])
        stamp = start_ns + round(offset_s * NANOSECONDS_PER_SECOND)
        return types(DIAGNOSTICS)(header=_header(types, stamp), status=[status])


def messages(run: SyntheticRun, types, start_ns: int) -> Iterator[tuple]:
    """Yield ``(receive_time_ns, topic, message)`` for the whole run."""
    for item in run.schedule():
        yield (start_ns + round(item.offset_s * NANOSECONDS_PER_SECOND), item.topic,
               run.message(types, item.topic, start_ns, item.offset_s))


def write_bag(path, run: SyntheticRun = SyntheticRun(), storage=StorageFormat.MCAP,
              start_ns: int = 1_700_000_000 * NANOSECONDS_PER_SECOND,
              namespace: str = '') -> dict:
    """
    Write the run as a bag with rosbags only; return the message count per topic.

    Topics are ``<namespace>/<topic>`` except ``/diagnostics``; the reference is
    stored with a TRANSIENT_LOCAL QoS as the recorder would.
    """
    typestore = jazzy_typestore()
    prefix = '/' + namespace.strip('/') if namespace.strip('/') else ''
    names = {topic: ('/diagnostics' if topic == 'diagnostics' else f'{prefix}/{topic}')
             for topic in TOPIC_TYPES}
    writer = open_writer(path, storage)
    connections = {
        topic: writer.add_connection(
            names[topic], msgtype, typestore=typestore, serialization_format=CDR,
            offered_qos_profiles=[offered_qos_record(
                QosDurability.TRANSIENT_LOCAL if topic == 'reference'
                else QosDurability.VOLATILE)])
        for topic, msgtype in TOPIC_TYPES.items()}
    counts = dict.fromkeys(names.values(), 0)
    try:
        for stamp, topic, message in messages(run, typestore.types.__getitem__, start_ns):
            writer.write(connections[topic], stamp,
                         typestore.serialize_cdr(message, TOPIC_TYPES[topic]))
            counts[names[topic]] += 1
    finally:
        writer.close()
    return counts
