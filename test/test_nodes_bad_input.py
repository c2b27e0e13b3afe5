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
Bad input at the loop's nodes: joint names, joint counts and effort counts.

In-process nodes on wall time, fed by a probe:

- a controller whose robot is the RRR URDF refuses ``joint_states`` and a
  reference naming the PPR robot's joints (the nodes were given different
  robots), with the reason, and counts the refused states on ``/diagnostics``;
- a controller refuses ``joint_states`` with a joint missing or an extra one;
- the plant refuses commands with the wrong number of efforts (logged and
  counted on ``/diagnostics``), and holds zero effort once the last valid
  command is older than ``plant.command_timeout_s``.
"""

from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_nodes_harness import (assert_ros_isolated, make_node, make_probe, PAPER_START,
                                rest_state_message, StatusLog, TopicLog, unique_namespace,
                                wait_until)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.conversions import command_message, reference_message, time_msg
from xr_planner_ros.nodes.plant import PlantNode
from xr_planner_ros.nodes.qos import COMMAND_QOS, REFERENCE_QOS, STATE_QOS

ROOT = Path(__file__).resolve().parents[1]
RRR_URDF = ROOT / 'urdf' / 'rrr.urdf'
STARTUP_TIMEOUT_S = 20.0
STATUS_TIMEOUT_S = 10.0
DIAGNOSTICS_PERIOD_S = 0.1
STATE_PERIOD_S = 0.02
# The rejection tests must not fault while the fake state flows.
RELAXED_STATE_TIMEOUT_S = 2.0
CONTROLLER_WALL_TIME = {'use_sim_time': False, 'controller.lockstep': False,
                        'controller.state_timeout_s': RELAXED_STATE_TIMEOUT_S,
                        'controller.diagnostics_period_s': DIAGNOSTICS_PERIOD_S}
COMMAND_TIMEOUT_S = 0.1
PLANT_WALL_TIME = {'use_sim_time': False, 'plant.lockstep': False,
                   'plant.command_timeout_s': COMMAND_TIMEOUT_S,
                   'plant.diagnostics_period_s': DIAGNOSTICS_PERIOD_S}
VALID_EFFORT = (1.0, -1.0)
WRONG_LENGTH_EFFORT = (1.0, -1.0, 0.5)
# A state at rest with one joint missing and one with an extra joint.
MISSING_JOINT = (['x', 'y'], [0.5, 1.0])
EXTRA_JOINT = (['x', 'y', 'theta', 'z'], [0.5, 1.0, 0.0, 0.0])
# A two-point reference at rest is enough to check its joint names.
REFERENCE_POINTS = 2


def named_state(names, positions, stamp_ns):
    """``JointState`` at rest with the given joint names."""
    msg = JointState(name=list(names), position=[float(v) for v in positions],
                     velocity=[0.0] * len(names))
    msg.header.stamp = time_msg(stamp_ns)
    return msg


class RestTable:
    """Two samples of the PPR robot at rest at the paper's start (a reference table)."""

    def __init__(self, pose):
        self.t = np.array([0.0, 1.0])
        self.q = np.tile(pose, (REFERENCE_POINTS, 1))
        self.qd = np.zeros((REFERENCE_POINTS, 3))
        self.qdd = np.zeros((REFERENCE_POINTS, 3))
        self.xi = np.full(REFERENCE_POINTS, -0.1)
        self.eta = np.zeros(REFERENCE_POINTS)
        self.sigma1 = np.zeros(REFERENCE_POINTS)
        self.forces = np.zeros((REFERENCE_POINTS, 2))


@pytest.fixture
def probe_for(ros_isolation, ros_context, spinning):
    """Return a function ``(label) -> probe node`` in a namespace of its own."""
    def make(label):
        assert_ros_isolated(ros_isolation)
        return spinning(make_probe(ros_context, unique_namespace(label)))
    return make


def start_controller(ros_context, spinning, probe, overrides):
    """Start a wall-time controller in the probe's namespace."""
    return spinning(make_node(ros_context, ControllerNode, probe.get_namespace(),
                              {**CONTROLLER_WALL_TIME, **overrides}))


def keep_publishing(probe, publisher, make_message):
    """Publish ``make_message(now_ns)`` every STATE_PERIOD_S from the probe."""
    return probe.create_timer(STATE_PERIOD_S, lambda: publisher.publish(
        make_message(probe.get_clock().now().nanoseconds)))


def test_a_controller_with_another_robot_refuses_its_states_and_reference(
        probe_for, ros_context, spinning):
    """RRR controller, PPR joint_states and reference: refused, with the reason, counted."""
    probe = probe_for('other_robot')
    status = StatusLog(probe, 'controller', 'controller')
    state_pub = probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    reference_pub = probe.create_publisher(JointTrajectory, 'reference', REFERENCE_QOS)
    node = start_controller(ros_context, spinning, probe, {'robot.urdf_file': str(RRR_URDF)})
    assert node.robot.joint_names == ('q1', 'q2', 'theta')
    keep_publishing(probe, state_pub, lambda ns: rest_state_message(PAPER_START, ns))
    _, _, values = status.wait_for(
        lambda level, message, values: int(values.get('refused_joint_states', 0)) >= 2,
        STATUS_TIMEOUT_S, 'refused joint_states counted')
    reason = values['joint_states_refusal']
    assert "missing ['q1', 'q2']" in reason and "extra ['x', 'y']" in reason, reason
    assert values['joints'] == 'q1 q2 theta'
    assert node.state is None, 'a state naming other joints was taken'
    wait_until(lambda: reference_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               'the controller to subscribe to reference')
    msg = reference_message(RestTable(PAPER_START), probe.get_clock().now().nanoseconds,
                            'world')
    reference_pub.publish(msg)
    level, message, values = status.wait_for(
        lambda level, message, values: values.get('rejected_reference'), STATUS_TIMEOUT_S,
        'the reference refused')
    assert level == DiagnosticStatus.WARN
    assert "must name the joints ['q1', 'q2', 'theta', 'xi']" in values['rejected_reference']
    assert values['rejected_reference'] in message
    assert node.pending is None


@pytest.mark.parametrize('label, names_positions, wanted', [
    ('missing_joint', MISSING_JOINT, "missing ['theta']"),
    ('extra_joint', EXTRA_JOINT, "extra ['z']")])
def test_joint_states_with_missing_or_extra_joints_are_refused_and_counted(
        probe_for, ros_context, spinning, label, names_positions, wanted):
    """The PPR controller refuses them with the reason; /diagnostics counts them."""
    probe = probe_for(label)
    status = StatusLog(probe, 'controller', 'controller')
    state_pub = probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    node = start_controller(ros_context, spinning, probe, {})
    names, positions = names_positions
    keep_publishing(probe, state_pub, lambda ns: named_state(names, positions, ns))
    _, _, values = status.wait_for(
        lambda level, message, values: int(values.get('refused_joint_states', 0)) >= 3,
        STATUS_TIMEOUT_S, 'three refused joint_states counted')
    assert wanted in values['joint_states_refusal']
    assert node.state is None
    assert node.controller.mode.value == 'idle'


def test_the_plant_refuses_efforts_of_the_wrong_length_and_holds_zero(
        probe_for, ros_context, spinning):
    """A 3-effort command for the 2 active joints: refused, counted; zero effort after timeout."""
    probe = probe_for('wrong_effort_length')
    status = StatusLog(probe, 'plant', 'plant')
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    command_pub = probe.create_publisher(Float64MultiArray, 'controller/commands', COMMAND_QOS)
    node = spinning(make_node(ros_context, PlantNode, probe.get_namespace(), PLANT_WALL_TIME))
    wait_until(lambda: command_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               'the plant to subscribe to controller/commands')
    command_pub.publish(command_message(VALID_EFFORT, ('x', 'y')))
    wait_until(lambda: states.last is not None and
               tuple(states.last.effort[:2]) == VALID_EFFORT, STATUS_TIMEOUT_S,
               'the plant to apply the valid command')
    wrong = Float64MultiArray(data=list(WRONG_LENGTH_EFFORT))
    probe.create_timer(STATE_PERIOD_S, lambda: command_pub.publish(wrong))
    _, _, values = status.wait_for(
        lambda level, message, values: int(values.get('refused_commands', 0)) >= 1,
        STATUS_TIMEOUT_S, 'the refused command reported')
    assert 'must hold 2 finite efforts (for x, y)' in values['command_refusal']
    since = len(states.messages)
    wait_until(lambda: any(list(msg.effort) == [0.0, 0.0, 0.0]
                           for msg in states.messages[since:]), STATUS_TIMEOUT_S,
               'the plant to hold zero effort after plant.command_timeout_s')
    _, _, values = status.wait_for(
        lambda level, message, values: int(values.get('refused_commands', 0)) >= 3,
        STATUS_TIMEOUT_S, 'refused commands counted')
    assert node.refused_commands >= 3
