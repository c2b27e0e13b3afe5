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
Plant node: the simulated robot closing the loop.

The robot is the URDF chain of ``robot_description`` or ``robot.urdf_file``,
else the PPR robot of ``robot.*``; the plant's masses are the model's times
``plant.mass_scale`` (mismatch), and ``plant.initial_state`` holds its joint
positions (URDF order, the passive joint last).

Subscribes ``controller/commands`` (one effort per active joint, in the
robot's active-joint order); publishes ``joint_states`` (every joint of the
robot by its URDF name, with the efforts held) and, with ``use_sim_time`` or
in lockstep mode, ``/clock``. A command with another number of efforts, or
a non-finite one, is refused with the reason (logged, counted on
``/diagnostics``); the plant then keeps the last valid command, which turns
into zero effort after ``plant.command_timeout_s``.

In wall mode with timed commands (``controller/effort_trajectory``, see
:mod:`xr_planner_ros.core.actuation`; the controller sends them with
``controller.actuation_lead_s > 0``) each effort acts from the instant its
command states, until the next one's, and zero effort follows
``plant.command_timeout_s`` after the last point; a steady timer integrates the
whole elapsed time (in steps of at most ``plant.max_step_s``: the robot
moves on while this process stalls) and publishes a state every period, its
``effort`` the one in effect. A command that arrives after its instant acts
from its arrival, and is counted on ``/diagnostics``. While timed commands
act the bare commands are not followed; once they stop (a controller that
sends bare commands only), the bare ones are followed again.

Otherwise, in wall mode a steady timer integrates the forward dynamics at
``plant.rate_hz`` under the latest command (zero effort once it is older
than ``plant.command_timeout_s``); a state is published whenever a new
command switches the effort and, when no command came, once per period.
``effort`` always reports the effort held since the previous publication,
which is what the controller's disturbance observer and latency estimate
rely on. In lockstep mode each step waits for the controller's answer to
the state just published (:mod:`xr_planner_ros.core.lockstep`), so a run
is the same on a loaded machine; the simulated clock starts at 1 s and
advances by one period per step.

With ``plant.end_stops`` the active joints stop at their ranges (the URDF's
limits of a chain, ``limits.position_min`` and ``limits.position_max`` of
the PPR robot; see :mod:`xr_planner_ros.core.plant`); each contact is
published on ``/diagnostics`` at once (WARN), and a status with the joints
at a stop and the number of contacts follows every
``plant.diagnostics_period_s`` on the steady clock.
"""

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
import numpy as np

from .conversions import (diagnostic_array, efforts_from_command, joint_state_message,
                          time_msg, timed_efforts_from_message)
from .declared_parameters import DeclaredParameters
from .qos import CLOCK_QOS, DIAGNOSTICS_QOS, loop_qos, STATE_QOS
from .runner import exit_with, spin_node
from .scheduling import loop_thread_priority
from ..core.actuation import EffortSchedule, TIMED_COMMAND_TOPIC
from ..core.lockstep import HANDSHAKE_PERIOD_S, PlantLockstep, SIM_START_NS
from ..core.loop_settings import (configured_robot, end_stops, joint_units, plant_robot,
                                  PlantNodeSettings)
from ..core.parameter_table import NODE_PARAMS
from ..core.plant import Plant
from ..core.units import NS_PER_S

NODE_NAME = 'plant'
# The timer publishes only if nothing was published for this many periods (a
# state just published on a bare command makes the timer's redundant). Half
# a period: a timer tick that comes early after a late one still publishes.
PUBLISH_SLACK = 0.5
# Refused commands and stale-command warnings are logged at most this often [s].
WARN_PERIOD_S = 5.0


class PlantNode(Node):
    """Thin adapter around :class:`~xr_planner_ros.core.plant.Plant`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.params = DeclaredParameters(self, NODE_PARAMS[NODE_NAME],
                                         check=PlantNodeSettings.from_values)
        self.settings = p = PlantNodeSettings.from_values(self.params.values)
        model = configured_robot(self.params.values)
        self.joint_names = tuple(model.joint_names)
        self.active_joints = tuple(model.active_joint_names)
        self.units = joint_units(model)
        stops = end_stops(model, self.params.values)
        self.plant = Plant(plant_robot(model, self.params.values), p.initial_state,
                           substeps=p.substeps, position_noise=p.position_noise,
                           velocity_noise=p.velocity_noise,
                           rng=np.random.default_rng(p.noise_seed), force_limit=p.force_limit,
                           position_min=stops[0], position_max=stops[1])
        self.zero_effort = np.zeros(len(self.active_joints))
        self.contacts = 0
        self.last_contact = ''
        self.refused_commands = 0
        self.command_refusal = ''
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.lockstep = PlantLockstep() if p.lockstep else None
        self.publish_clock = self.lockstep is not None or \
            self.get_parameter('use_sim_time').value
        self.period_ns = int(round(NS_PER_S / p.rate_hz))
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.sim_ns = SIM_START_NS
        self.command = self.zero_effort
        self.command_received_ns = None
        self.last_step_ns = None
        self.last_publish_ns = None
        self.state_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     DIAGNOSTICS_QOS)
        self.create_timer(p.diagnostics_period_s, self._publish_status,
                          clock=self.steady)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', CLOCK_QOS) \
            if self.publish_clock else None
        self.create_subscription(Float64MultiArray, 'controller/commands', self._on_command,
                                 loop_qos(p.lockstep))
        self.schedule = EffortSchedule(len(self.active_joints), hold_s=p.command_timeout_s)
        self.timed = False
        self.late_timed_commands = 0
        # Subscribed in every mode (one interface); followed in wall mode only.
        self.create_subscription(JointTrajectory, TIMED_COMMAND_TOPIC, self._on_timed_command,
                                 loop_qos(p.lockstep))
        if self.lockstep is not None:
            self.create_timer(HANDSHAKE_PERIOD_S, self._handshake, clock=self.steady)
        else:
            self.create_timer(self.period_ns / NS_PER_S, self._on_timer, clock=self.steady)
        self._publish_state()

    @property
    def thread_priority(self):
        """``SCHED_FIFO`` priority for this node's process (0 in lockstep: simulated time)."""
        return loop_thread_priority(self.settings)

    def _on_parameters_set(self, parameters):
        if self.params.refresh(parameters):
            self.settings = PlantNodeSettings.from_values(self.params.values)
            self.schedule.hold_s = self.settings.command_timeout_s

    def _on_command(self, msg):
        try:
            efforts = efforts_from_command(msg, self.active_joints)
        except ValueError as exc:
            self._refuse_command(str(exc))
            return
        if self.lockstep is not None:
            self.lockstep.commanded()
            self._advance(efforts, self.period_ns)
            self._publish_state()
            return
        now, stamp = self._wall_now()
        if self._timed_fresh(now):
            return
        if self.timed:
            self._integrate_timed(now)
            self.timed = False
            self.get_logger().info('timed commands stopped: following controller/commands')
        self._integrate_until(now)
        self._publish_state(stamp)
        self.command, self.command_received_ns = efforts, now

    def _on_timed_command(self, msg):
        """
        Wall mode: schedule a timed command's efforts, each point from its instant.

        The time up to now is integrated first, under the efforts then in
        effect; a command whose first instant has passed is counted as late,
        and its points due already act from now. While timed commands act,
        the bare commands (which repeat them) are not followed.
        """
        if self.lockstep is not None:
            return
        try:
            points = timed_efforts_from_message(msg, self.active_joints)
        except ValueError as exc:
            self._refuse_command(str(exc))
            return
        now, stamp = self._wall_now()
        if not self.timed:
            self._follow_timed_commands(now)
        self._integrate_timed(now)
        offset_ns = now - self._stamp_at(stamp)
        if points[0].effect_ns + offset_ns < now:
            self.late_timed_commands += 1
        for point in points:
            self.schedule.add(max(point.effect_ns + offset_ns, now) / NS_PER_S, point.efforts)

    def _follow_timed_commands(self, now_ns):
        """Follow the timed commands from now on; the bare command in effect acts until then."""
        self._integrate_until(now_ns)
        self.schedule = EffortSchedule(len(self.active_joints),
                                       hold_s=self.settings.command_timeout_s)
        self.schedule.add(now_ns / NS_PER_S, self._current_command(now_ns))
        self.timed = True
        self.get_logger().info(f'following the timed commands of {TIMED_COMMAND_TOPIC}')

    def _timed_fresh(self, now_ns):
        """Whether timed commands are followed and the latest still acts (a bare one is not)."""
        last = self.schedule.last_time
        return self.timed and last is not None and \
            now_ns / NS_PER_S <= last + self.settings.command_timeout_s

    def _stamp_at(self, stamp_ns):
        """Return the stamp-clock time of the instant whose node-clock time is ``stamp_ns``."""
        return self.sim_ns if self.publish_clock else stamp_ns

    def _refuse_command(self, reason):
        """Count a refused command; log it (throttled) and report a new reason at once."""
        self.refused_commands += 1
        new = reason != self.command_refusal
        self.command_refusal = reason
        self.get_logger().warn(f'ignoring command: {reason}', throttle_duration_sec=WARN_PERIOD_S)
        if new:
            self._publish_status(f'refused command: {reason}')

    def _on_timer(self):
        """Wall mode: keep joint_states flowing when no command switched the effort."""
        now, stamp = self._wall_now()
        if self.last_publish_ns is not None and \
                now - self.last_publish_ns < PUBLISH_SLACK * self.period_ns:
            return
        if self.timed:
            self._integrate_timed(now)
        else:
            self._integrate_until(now)
        self._publish_state(stamp)

    def _wall_now(self):
        """Wall mode: the steady time to integrate to, and the node-clock stamp of that instant."""
        return self.steady.now().nanoseconds, self.get_clock().now().nanoseconds

    def _integrate_until(self, now_ns):
        """Wall mode: integrate from the last step to ``now_ns`` under the held effort."""
        if self.last_step_ns is None:
            self.last_step_ns = now_ns
            return
        step_ns = min(now_ns - self.last_step_ns, int(self.settings.max_step_s * NS_PER_S))
        self.last_step_ns = now_ns
        if step_ns > 0:
            self._advance(self._current_command(now_ns), step_ns)

    def _integrate_timed(self, now_ns):
        """
        Wall mode, timed commands: integrate to ``now_ns`` (steady) along the schedule.

        The whole elapsed time is integrated, in steps of at most
        ``plant.max_step_s``: the robot moves on while this process stalls.
        """
        if self.last_step_ns is None:
            self.last_step_ns = now_ns
            return
        start_s, end_s = self.last_step_ns / NS_PER_S, now_ns / NS_PER_S
        self.last_step_ns = now_ns
        for segment in self.schedule.segments(start_s, end_s):
            remaining_ns = int(round(segment.duration * NS_PER_S))
            max_step_ns = int(self.settings.max_step_s * NS_PER_S)
            while remaining_ns > 0:
                step_ns = min(remaining_ns, max_step_ns)
                self._advance(segment.efforts, step_ns)
                remaining_ns -= step_ns
        self.schedule.forget_before(end_s)

    def _current_command(self, now_ns):
        """Return the latest command, or zero effort when it is stale."""
        if self.command_received_ns is None:
            return self.zero_effort
        age_s = (now_ns - self.command_received_ns) / NS_PER_S
        if age_s > self.settings.command_timeout_s:
            self.get_logger().warn('commands are stale: applying zero effort',
                                   throttle_duration_sec=WARN_PERIOD_S)
            return self.zero_effort
        return self.command

    def _advance(self, efforts, step_ns):
        """Integrate one step under constant efforts (zero-order hold); report end stops."""
        events = self.plant.step(efforts, step_ns / NS_PER_S)
        self.sim_ns += step_ns
        for event in events:
            self._report_contact(event)

    def _report_contact(self, event):
        """Log an end-stop contact and publish it on /diagnostics at once."""
        self.contacts += 1
        unit = self.units[event.joint]
        self.last_contact = (f'{self.active_joints[event.joint]} reached its '
                             f'{event.side.value} end stop at {event.position:g} {unit} '
                             f'({abs(event.velocity):.3g} {unit}/s stopped)')
        self.get_logger().warn(self.last_contact, throttle_duration_sec=1.0)
        self._publish_status(self.last_contact)

    def _publish_status(self, event=''):
        """Publish the end-stop status; ``event``, if given, is the message (WARN)."""
        at_stop = ' '.join(f'{self.active_joints[joint]}:{side.value}'
                           for joint, side in sorted(self.plant.at_stop.items()))
        level = 'warn' if event or at_stop else 'ok'
        message = event or (f'at end stop: {at_stop}' if at_stop else 'ok')
        values = {'at_end_stop': at_stop, 'end_stop_contacts': self.contacts,
                  'last_contact': self.last_contact,
                  'end_stops': 'on' if self.settings.end_stops else 'off',
                  'refused_commands': self.refused_commands,
                  'actuation': 'timed' if self.timed else 'on arrival',
                  'late_timed_commands': self.late_timed_commands,
                  'command_refusal': self.command_refusal,
                  'joints': ' '.join(self.joint_names)}
        stamp = self.sim_ns if self.publish_clock else self.get_clock().now().nanoseconds
        self.diagnostics_pub.publish(diagnostic_array(
            stamp, f'{self.get_name()}: plant', self.get_namespace(), level, message, values))

    def _handshake(self):
        """Lockstep: repeat the first state until the controller answers."""
        if self.lockstep.handshaking:
            self._publish_state()

    def _publish_state(self, stamp=None):
        """
        Publish the state; ``effort`` is the effort held since the last publication.

        The stamp is the simulated time when the plant publishes the clock,
        else ``stamp`` (the node-clock time the state was integrated to) or,
        without it, the clock's time now.
        """
        self.last_publish_ns = self.steady.now().nanoseconds
        if self.publish_clock:
            stamp = self.sim_ns
        elif stamp is None:
            stamp = self.get_clock().now().nanoseconds
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=time_msg(stamp)))
        m = self.plant.measure()
        self.state_pub.publish(joint_state_message(m.q, m.qd, m.forces, stamp,
                                                   self.joint_names))


def main(args=None):
    """Entry point: ``ros2 run xr_planner_ros plant``."""
    exit_with(spin_node(NODE_NAME, PlantNode, args=args))


if __name__ == '__main__':
    main()
