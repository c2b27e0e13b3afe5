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
Plant node: a simulated PPR robot closing the loop.

Subscribes ``controller/commands``; publishes ``joint_states`` and, with
``use_sim_time`` or in lockstep mode, ``/clock``. In wall mode a steady
timer integrates the forward dynamics at ``plant.rate_hz`` under the latest
command (zero force once it is older than ``plant.command_timeout_s``); a
state is published whenever a new command switches the force and, when no
command came, once per period. ``effort`` always reports the force held
since the previous publication, which is what the controller's disturbance
observer and latency estimate rely on. In
lockstep mode each step waits for the controller's answer to the state just
published, so a run is the same on a loaded machine; the simulated clock
starts at 1 s and advances by one period per step.

With ``plant.end_stops`` the carriages stop at ``limits.position_min`` and
``limits.position_max`` (see :mod:`xr_planner_ros.core.plant`); each
contact is published on ``/diagnostics`` at once (WARN), and a status with
the joints at a stop and the number of contacts follows every
``plant.diagnostics_period_s`` on the steady clock.
"""

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
import numpy as np

from .conversions import diagnostic_array, forces_from_command, joint_state_message, time_msg
from .declared_parameters import DeclaredParameters
from .qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, STATE_QOS
from .runner import exit_with, spin_node
from ..core.model import PPRRobot
from ..core.parameter_files import robot_parameters
from ..core.parameter_table import NODE_PARAMS
from ..core.plant import PPRPlant

NODE_NAME = 'plant'
NS_PER_S = 1_000_000_000
ACTIVE_JOINTS = 2
HANDSHAKE_PERIOD_S = 0.2
# The timer publishes only if nothing was published for this many periods.
PUBLISH_SLACK = 0.99
# Simulated time starts at 1 s: some ROS tools treat time 0 as "no clock yet".
SIM_START_NS = NS_PER_S
JOINT_NAMES = ('x', 'y')


class PlantNode(Node):
    """Thin adapter around :class:`~xr_planner_ros.core.plant.PPRPlant`."""

    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        self.params = DeclaredParameters(self, NODE_PARAMS[NODE_NAME])
        p = self.params
        robot = PPRRobot(robot_parameters(p.values).scaled(p['plant.mass_scale']))
        stops = p['plant.end_stops']
        self.plant = PPRPlant(robot, p['plant.initial_state'], substeps=p['plant.substeps'],
                              position_noise=p['plant.position_noise'],
                              velocity_noise=p['plant.velocity_noise'],
                              rng=np.random.default_rng(p['plant.noise_seed']),
                              force_limit=p['plant.force_limit'],
                              position_min=p['limits.position_min'] if stops else None,
                              position_max=p['limits.position_max'] if stops else None)
        self.contacts = 0
        self.last_contact = ''
        self.add_post_set_parameters_callback(self.params.refresh)
        self.lockstep = p['plant.lockstep']
        self.publish_clock = self.lockstep or self.get_parameter('use_sim_time').value
        self.period_ns = int(round(NS_PER_S / p['plant.rate_hz']))
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.sim_ns = SIM_START_NS
        self.command = np.zeros(ACTIVE_JOINTS)
        self.command_received_ns = None
        self.last_step_ns = None
        self.last_publish_ns = None
        self.commands_seen = 0
        self.state_pub = self.create_publisher(JointState, 'joint_states', STATE_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     DIAGNOSTICS_QOS)
        self.create_timer(p['plant.diagnostics_period_s'], self._publish_status,
                          clock=self.steady)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', CLOCK_QOS) \
            if self.publish_clock else None
        self.create_subscription(Float64MultiArray, 'controller/commands', self._on_command,
                                 COMMAND_QOS)
        if self.lockstep:
            self.create_timer(HANDSHAKE_PERIOD_S, self._handshake, clock=self.steady)
        else:
            self.create_timer(self.period_ns / NS_PER_S, self._on_timer, clock=self.steady)
        self._publish_state()

    def _on_command(self, msg):
        try:
            forces = forces_from_command(msg, ACTIVE_JOINTS)
        except ValueError as exc:
            self.get_logger().warn(f'ignoring command: {exc}', throttle_duration_sec=5.0)
            return
        self.commands_seen += 1
        if self.lockstep:
            self._advance(forces, self.period_ns)
            self._publish_state()
            return
        now = self.steady.now().nanoseconds
        self._integrate_until(now)
        self._publish_state()
        self.command, self.command_received_ns = forces, now

    def _on_timer(self):
        """Wall mode: keep joint_states flowing when no command switched the force."""
        now = self.steady.now().nanoseconds
        if self.last_publish_ns is not None and \
                now - self.last_publish_ns < PUBLISH_SLACK * self.period_ns:
            return
        self._integrate_until(now)
        self._publish_state()

    def _integrate_until(self, now_ns):
        """Wall mode: integrate from the last step to ``now_ns`` under the held force."""
        if self.last_step_ns is None:
            self.last_step_ns = now_ns
            return
        step_ns = min(now_ns - self.last_step_ns, int(self.params['plant.max_step_s'] * NS_PER_S))
        self.last_step_ns = now_ns
        if step_ns > 0:
            self._advance(self._current_command(now_ns), step_ns)

    def _current_command(self, now_ns):
        """Return the latest command, or zero force when it is stale."""
        if self.command_received_ns is None:
            return np.zeros(ACTIVE_JOINTS)
        age_s = (now_ns - self.command_received_ns) / NS_PER_S
        if age_s > self.params['plant.command_timeout_s']:
            self.get_logger().warn('commands are stale: applying zero force',
                                   throttle_duration_sec=5.0)
            return np.zeros(ACTIVE_JOINTS)
        return self.command

    def _advance(self, forces, step_ns):
        """Integrate one step under constant forces (zero-order hold); report end stops."""
        events = self.plant.step(forces, step_ns / NS_PER_S)
        self.sim_ns += step_ns
        for event in events:
            self._report_contact(event)

    def _report_contact(self, event):
        """Log an end-stop contact and publish it on /diagnostics at once."""
        self.contacts += 1
        self.last_contact = (f'{JOINT_NAMES[event.joint]} reached its {event.side.value} '
                             f'end stop at {event.position:g} m '
                             f'({abs(event.velocity):.3g} m/s stopped)')
        self.get_logger().warn(self.last_contact, throttle_duration_sec=1.0)
        self._publish_status(self.last_contact)

    def _publish_status(self, event=''):
        """Publish the end-stop status; ``event``, if given, is the message (WARN)."""
        at_stop = ' '.join(f'{JOINT_NAMES[joint]}:{side.value}'
                           for joint, side in sorted(self.plant.at_stop.items()))
        level = 'warn' if event or at_stop else 'ok'
        message = event or (f'at end stop: {at_stop}' if at_stop else 'ok')
        values = {'at_end_stop': at_stop, 'end_stop_contacts': self.contacts,
                  'last_contact': self.last_contact,
                  'end_stops': 'on' if self.params['plant.end_stops'] else 'off'}
        stamp = self.sim_ns if self.publish_clock else self.get_clock().now().nanoseconds
        self.diagnostics_pub.publish(diagnostic_array(
            stamp, f'{self.get_name()}: plant', self.get_namespace(), level, message, values))

    def _handshake(self):
        """Lockstep: repeat the first state until the controller answers."""
        if self.commands_seen == 0:
            self._publish_state()

    def _publish_state(self):
        """Publish the state; ``effort`` is the force held since the last publication."""
        self.last_publish_ns = self.steady.now().nanoseconds
        stamp = self.sim_ns if self.publish_clock else self.get_clock().now().nanoseconds
        if self.clock_pub is not None:
            self.clock_pub.publish(ClockMsg(clock=time_msg(stamp)))
        m = self.plant.measure()
        self.state_pub.publish(joint_state_message(m.q, m.qd, m.forces, stamp))


def main(args=None):
    """Entry point: ``ros2 run xr_planner_ros plant``."""
    exit_with(spin_node(NODE_NAME, PlantNode, args=args))


if __name__ == '__main__':
    main()
