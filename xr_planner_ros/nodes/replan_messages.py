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
Messages of re-planning: the controller's compensator and the replan events.

``controller/compensator`` (sensor_msgs/JointState): the measurement the
planner checks tracking on and re-plans from, sent by the controller at
``controller.measurement_rate_hz``: the robot's joints as the controller
measured them (``position`` and ``velocity`` of every joint, by name), and
the compensator of the dynamic feedback linearisation as one more, virtual,
joint ``xi``: ``position`` is ``xi`` [m/s^2], ``velocity`` its rate ``eta``
[m/s^3]. The stamp is that of the joint state, and the compensator is
carried to it: state and compensator are of one instant.

``planner/replan_events`` (diagnostic_msgs/DiagnosticStatus): ``name`` one of
``splice``, ``splice_refused``, ``recovery``, ``recovery_failed``; ``level``
OK, WARN or ERROR; ``message`` the reason; ``values`` ``stamp_ns`` (the switch
instant, ROS time in integer ns), ``goal_x``, ``goal_y``, ``goal_theta``.

The controller's mode reaches the planner on ``/diagnostics``: the status
named ``<node>: controller`` of the planner's namespace, value ``mode``.
"""

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
import numpy as np
from sensor_msgs.msg import JointState

from .conversions import LEVELS, MeasuredState, state_from_joint_state, time_msg
from ..core.controller import Compensator, Mode
from ..core.replanning import REPLAN_EVENTS_TOPIC  # noqa: F401 (the nodes import it here)

COMPENSATOR_JOINT = 'xi'
COMPENSATOR_TOPIC = 'controller/compensator'
CONTROLLER_STATUS_SUFFIX = ': controller'


@dataclass(frozen=True)
class ControllerMeasurement:
    """The robot's state and the controller's compensator at one instant."""

    state: MeasuredState
    compensator: Compensator


def measurement_message(state, compensator, joint_names):
    """
    Return the ``JointState`` of a measurement: the joints, then ``xi``.

    Parameters
    ----------
    state : MeasuredState
        The joint state the controller measured (its stamp is the message's).
    compensator : Compensator
        The compensator at the state's instant.
    joint_names : sequence of str
        The robot's joint names, in the order of ``state.q``.

    """
    msg = JointState()
    msg.header.stamp = time_msg(state.stamp_ns)
    msg.name = [*joint_names, COMPENSATOR_JOINT]
    msg.position = [*map(float, state.q), float(compensator.xi)]
    msg.velocity = [*map(float, state.qd), float(compensator.eta)]
    return msg


def measurement_from_message(msg, robot):
    """
    Take a :class:`ControllerMeasurement` from its ``JointState``.

    Raises
    ------
    ValueError
        If the joint ``xi`` or its velocity is missing, a joint of the robot
        is missing or extra, or a value is not finite.

    """
    names = list(msg.name)
    if COMPENSATOR_JOINT not in names:
        raise ValueError(f'the compensator message must name {COMPENSATOR_JOINT!r}, got {names}')
    i = names.index(COMPENSATOR_JOINT)
    if len(msg.position) != len(names) or len(msg.velocity) != len(names):
        raise ValueError('the compensator message needs a position and a velocity for every '
                         'joint and for xi (eta)')
    xi, eta = float(msg.position[i]), float(msg.velocity[i])
    if not (np.isfinite(xi) and np.isfinite(eta)):
        raise ValueError('the compensator message holds non-finite values')
    joints = JointState(header=msg.header, name=names[:i] + names[i + 1:],
                        position=list(msg.position[:i]) + list(msg.position[i + 1:]),
                        velocity=list(msg.velocity[:i]) + list(msg.velocity[i + 1:]))
    state = state_from_joint_state(joints, robot)
    return ControllerMeasurement(state=state, compensator=Compensator(xi=xi, eta=eta))


def replan_event_status(report, stamp_ns, hardware_id=''):
    """Return the ``DiagnosticStatus`` of a :class:`~xr_planner_ros.core.replanning.Report`."""
    values = {'stamp_ns': str(int(stamp_ns)), 'goal_x': repr(float(report.goal.x)),
              'goal_y': repr(float(report.goal.y)), 'goal_theta': repr(float(report.goal.theta))}
    status = DiagnosticStatus(level=LEVELS[report.level], name=report.event.value,
                              message=report.reason, hardware_id=hardware_id)
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return status


def controller_mode_of(msg, namespace):
    """
    Return the controller's :class:`Mode` in a ``/diagnostics`` array (None if absent).

    Only the controller status of ``namespace`` counts; an unknown mode
    is absent.
    """
    for status in msg.status:
        if status.hardware_id != namespace or not status.name.endswith(CONTROLLER_STATUS_SUFFIX):
            continue
        for item in status.values:
            if item.key == 'mode':
                try:
                    return Mode(item.value)
                except ValueError:
                    return None
    return None
