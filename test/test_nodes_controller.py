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
The controller node in-process on wall time: command rate, fault, reference checks.

A probe plays planner and plant: it publishes a reference built by the core
planner and a fake ``joint_states`` stream of the robot at rest, and
watches ``controller/commands`` and ``/diagnostics``. Only robust wall-time
facts are asserted (rates above half the nominal one, generous deadlines).
"""

from dataclasses import dataclass
import time

from diagnostic_msgs.msg import DiagnosticStatus
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_nodes_harness import (assert_ros_isolated, CONFIG_FILE, make_node, make_probe,
                                NS_PER_S, PAPER_GOAL, PAPER_START, rest_state_message,
                                StatusLog, TopicLog, unique_namespace, wait_until)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.core.flatness import Pose2D as CorePose
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.conversions import reference_message, time_msg
from xr_planner_ros.nodes.qos import COMMAND_QOS, REFERENCE_QOS, STATE_QOS

CONTROL_RATE_HZ = 200.0
MIN_RATE_FRACTION = 0.5
RATE_WINDOW_S = 1.0
DIAGNOSTICS_PERIOD_S = 0.1
STATE_PERIOD_S = 0.02
STATE_TIMEOUT_S = 0.25
# Generous: the rejection tests must not fault while the fake state flows.
RELAXED_STATE_TIMEOUT_S = 2.0
FAULT_DETECTION_MARGIN_S = 1.0
STARTUP_TIMEOUT_S = 20.0
MODE_TIMEOUT_S = 10.0
# Delivering the 883-point reference took up to 1.25 s under load here: start it later.
REFERENCE_LEAD_S = 2.0
PAST_START_S = 1.0
ZERO_COMMANDS_AFTER_FAULT = 20
FRAME_ID = 'world'
# Robot poses away from the reference start (tolerances 0.01 m, 0.02 rad).
AWAY_IN_POSITION = (PAPER_START[0] + 0.05, PAPER_START[1], PAPER_START[2])
AWAY_IN_ANGLE = (PAPER_START[0], PAPER_START[1], PAPER_START[2] + 0.1)
# Lockstep on simulated time: states from the simulation start (1 s), 5 ms apart.
SIM_START_NS = NS_PER_S
SIM_STEP_NS = 5_000_000
LOCKSTEP_STATES = 5
# What a planner whose clock has not started yet stamps: time 0 + start delay.
UNSTARTED_CLOCK_REFERENCE_NS = NS_PER_S // 2
LOCKSTEP_SIM_TIME = {'use_sim_time': True, 'controller.lockstep': True}
WALL_TIME = {'use_sim_time': False, 'controller.lockstep': False,
             'controller.diagnostics_period_s': DIAGNOSTICS_PERIOD_S}


@pytest.fixture(scope='module')
def paper_reference():
    """Return the paper's plan as the planner node publishes it (restamped per test)."""
    config = load_planner_config(CONFIG_FILE)
    plan = Planner(config).plan(CorePose(*PAPER_START), CorePose(*PAPER_GOAL))
    assert plan.result.feasible, plan.result.message
    return reference_message(plan.table(), 0, FRAME_ID)


@dataclass
class ControllerRig:
    """A wall-time controller and the probe that feeds and watches it."""

    node: ControllerNode
    probe: object
    commands: TopicLog
    status: StatusLog
    reference_pub: object
    state_pub: object
    robot_pose: tuple = None

    def now_ns(self):
        """Wall-clock time of the probe [ns]."""
        return self.probe.get_clock().now().nanoseconds

    def feed_states(self):
        """Publish the fake robot at rest at ``robot_pose`` (timer callback)."""
        if self.robot_pose is not None:
            self.state_pub.publish(rest_state_message(self.robot_pose, self.now_ns()))

    def send_reference(self, msg, start_ns):
        """Publish the reference message with its start stamped ``start_ns``."""
        msg.header.stamp = time_msg(start_ns)
        self.reference_pub.publish(msg)

    def send_reference_in(self, msg, offset_s):
        """Publish the reference starting ``offset_s`` from now (stamped just before)."""
        self.send_reference(msg, self.now_ns() + int(offset_s * NS_PER_S))

    def mode_entry(self, mode, since=0):
        """Wait for a controller status in ``mode``; return ``(level, message, values)``."""
        return self.status.wait_for_value('mode', mode, MODE_TIMEOUT_S, since)


@pytest.fixture
def start_controller(ros_isolation, ros_context, spinning):
    """Return a function ``(label, overrides)`` that starts a controller rig."""
    def start(label, overrides=None):
        assert_ros_isolated(ros_isolation)
        namespace = unique_namespace(label)
        probe = spinning(make_probe(ros_context, namespace))
        rig = ControllerRig(
            node=None, probe=probe,
            commands=TopicLog(probe, Float64MultiArray, 'controller/commands', COMMAND_QOS),
            status=StatusLog(probe, 'controller', 'controller'),
            reference_pub=probe.create_publisher(JointTrajectory, 'reference', REFERENCE_QOS),
            state_pub=probe.create_publisher(JointState, 'joint_states', STATE_QOS))
        probe.create_timer(STATE_PERIOD_S, rig.feed_states)
        rig.node = spinning(make_node(ros_context, ControllerNode, namespace,
                                      {**WALL_TIME, **(overrides or {})}))
        wait_until(lambda: rig.reference_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
                   'the controller to subscribe to reference')
        return rig
    return start


def feed_robot_at(rig, pose):
    """Start (or move) the fake joint_states and wait until the controller has one."""
    rig.robot_pose = pose
    wait_until(lambda: rig.node.state is not None and
               tuple(rig.node.state.q) == pytest.approx(pose), STARTUP_TIMEOUT_S,
               f'the controller to see the robot at {pose}')


def is_zero(command):
    """Whether a command message holds two zero forces."""
    return list(command.data) == [0.0, 0.0]


def test_commands_are_published_at_about_the_configured_rate(start_controller):
    """Wall time: commands at more than half of controller.rate_hz; diagnostics agree."""
    rig = start_controller('command_rate')
    rig.commands.wait_for_count(1, STARTUP_TIMEOUT_S)
    first = len(rig.commands.messages)
    started = time.monotonic()
    time.sleep(RATE_WINDOW_S)
    rate_hz = (len(rig.commands.messages) - first) / (time.monotonic() - started)
    _, _, values = rig.status.wait_for(lambda *entry: True, MODE_TIMEOUT_S, 'any status',
                                       since=len(rig.status.entries))
    reported_hz = float(values['loop_rate_hz'])
    print(f'commands {rate_hz:.1f} Hz received, controller reports {reported_hz:.1f} Hz')
    assert rate_hz > MIN_RATE_FRACTION * CONTROL_RATE_HZ
    assert reported_hz > MIN_RATE_FRACTION * CONTROL_RATE_HZ
    assert all(is_zero(msg) for msg in rig.commands.messages), 'no state: zero force'


def test_stale_joint_states_send_the_controller_to_fault(start_controller, paper_reference):
    """
    joint_states stop while tracking: fault (ERROR, with the reason), zero force.

    When they return the old motion does not resume: the controller
    recovers (WARN), holding where the robot is (zero force for a robot at
    rest there), reports READY at rest, and then tracks a new reference.
    """
    rig = start_controller('stale_state', {'controller.state_timeout_s': STATE_TIMEOUT_S})
    feed_robot_at(rig, PAPER_START)
    rig.send_reference_in(paper_reference, REFERENCE_LEAD_S)
    rig.mode_entry('tracking')
    tracking_from = len(rig.commands.messages)
    wait_until(lambda: any(not is_zero(msg) for msg in rig.commands.messages[tracking_from:]),
               MODE_TIMEOUT_S, 'a non-zero tracking command')

    rig.robot_pose = None
    stopped = time.monotonic()
    level, message, values = rig.mode_entry('fault', since=len(rig.status.entries))
    detected_s = time.monotonic() - stopped
    print(f'fault reported {detected_s:.3f} s after joint_states stopped '
          f'(timeout {STATE_TIMEOUT_S} s)')
    assert level == DiagnosticStatus.ERROR
    assert 'joint_states are stale' in values['fault_reason']
    assert 'joint_states are stale' in message
    assert detected_s <= STATE_TIMEOUT_S + DIAGNOSTICS_PERIOD_S + FAULT_DETECTION_MARGIN_S
    after_fault = len(rig.commands.messages)
    rig.commands.wait_for_count(after_fault + ZERO_COMMANDS_AFTER_FAULT, MODE_TIMEOUT_S)
    assert all(is_zero(msg) for msg in rig.commands.messages[after_fault:])

    seen = len(rig.status.entries)
    rig.robot_pose = PAPER_START
    level, _, _ = rig.mode_entry('recovering', since=seen)
    assert level == DiagnosticStatus.WARN
    level, message, values = rig.mode_entry('ready', since=seen)
    assert level == DiagnosticStatus.OK and 'ready for a new goal' in message
    assert values['hold_point'] == f'{PAPER_START[0]:.6g} {PAPER_START[1]:.6g}'
    modes = [values['mode'] for _, _, values in rig.status.entries[seen:]]
    assert 'tracking' not in modes, 'states coming back must not resume the old motion'
    assert all(is_zero(msg) for msg in rig.commands.messages[after_fault:]), \
        'the hold of a robot at rest at its hold point commands zero force'

    rig.send_reference_in(paper_reference, REFERENCE_LEAD_S)
    _, _, values = rig.mode_entry('tracking', since=len(rig.status.entries))
    assert values['rejected_reference'] == ''


@pytest.mark.parametrize('robot_pose, start_offset_s, reason', [
    (PAPER_START, -PAST_START_S, 'in the past'),
    (AWAY_IN_POSITION, REFERENCE_LEAD_S, 'does not start where the robot is'),
    (AWAY_IN_ANGLE, REFERENCE_LEAD_S, 'does not start where the robot is'),
], ids=['starts_in_the_past', 'away_in_position', 'away_in_angle'])
def test_bad_reference_is_rejected_and_a_good_one_tracked(start_controller, paper_reference,
                                                          robot_pose, start_offset_s, reason):
    """A reference in the past or away from the robot: WARN, no tracking; a good one tracks."""
    rig = start_controller('bad_reference',
                           {'controller.state_timeout_s': RELAXED_STATE_TIMEOUT_S})
    feed_robot_at(rig, robot_pose)
    rig.send_reference_in(paper_reference, start_offset_s)
    level, message, values = rig.status.wait_for(
        lambda level, message, values: reason in values['rejected_reference'],
        MODE_TIMEOUT_S, f'rejected_reference: {reason}')
    assert level == DiagnosticStatus.WARN
    assert reason in message
    assert values['mode'] == 'idle'
    assert rig.node.pending is None
    assert all(is_zero(msg) for msg in rig.commands.messages), 'no tracking: zero force'

    feed_robot_at(rig, PAPER_START)
    rig.send_reference_in(paper_reference, REFERENCE_LEAD_S)
    _, _, values = rig.mode_entry('tracking', since=len(rig.status.entries))
    assert values['rejected_reference'] == ''


def publish_lockstep_states(rig, first_index, count):
    """Publish ``count`` rest states at the start pose, stamped on the simulation's grid."""
    stamps = [SIM_START_NS + index * SIM_STEP_NS
              for index in range(first_index, first_index + count)]
    for stamp in stamps:
        rig.state_pub.publish(rest_state_message(PAPER_START, stamp))
    wait_until(lambda: rig.node.lockstep.last_stamp_ns == stamps[-1], STARTUP_TIMEOUT_S,
               f'the controller to answer the state stamped {stamps[-1]} ns')


def test_lockstep_controller_rejects_a_reference_older_than_its_states(start_controller,
                                                                       paper_reference):
    """Lockstep before /clock reaches it: a reference starting before the states is refused."""
    rig = start_controller('lockstep_past_reference', LOCKSTEP_SIM_TIME)
    publish_lockstep_states(rig, 0, LOCKSTEP_STATES)
    rig.send_reference(paper_reference, UNSTARTED_CLOCK_REFERENCE_NS)
    wait_until(lambda: rig.node.pending is not None or rig.node.rejection, MODE_TIMEOUT_S,
               'the controller to take or reject the reference')
    publish_lockstep_states(rig, LOCKSTEP_STATES, LOCKSTEP_STATES)
    late_s = (SIM_START_NS - UNSTARTED_CLOCK_REFERENCE_NS) / NS_PER_S
    assert 'in the past' in rig.node.rejection, \
        f'accepted a reference starting {late_s:.1f} s before the first joint_states ' \
        f'(mode {rig.node.controller.mode.value})'
    assert rig.node.controller.mode.value == 'idle'
