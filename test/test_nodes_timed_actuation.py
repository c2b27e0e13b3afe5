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
Timed commands between the wall-time controller and plant nodes.

The plant applies a timed command's efforts from the instant it states,
each preview point from its own; from then on it ignores the bare
commands; a command that comes after its instant is counted as late; one
naming other joints is refused. The controller stamps its timed commands
one actuation lead after the control instant.
"""

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_nodes_harness import (assert_ros_isolated, make_node, make_probe, PAPER_START,
                                rest_state_message, StatusLog, TopicLog, unique_namespace,
                                wait_until)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.core.actuation import PreviewPoint, START_AHEAD_S, TIMED_COMMAND_TOPIC
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.conversions import (command_message, reference_message,
                                              timed_effort_message, to_ns)
from xr_planner_ros.nodes.plant import PlantNode
from xr_planner_ros.nodes.qos import COMMAND_QOS, REFERENCE_QOS, STATE_QOS

ACTIVE = ('x', 'y')
STARTUP_TIMEOUT_S = 20.0
STATUS_TIMEOUT_S = 10.0
DIAGNOSTICS_PERIOD_S = 0.1
STATE_PERIOD_S = 0.02
# Long enough that the command is on time also on a loaded machine [s].
AHEAD_S = 0.5
FIRST, SECOND, BARE = (2.0, -1.0), (-3.0, 0.5), (9.0, 9.0)
# Long enough that a state shows the first effort also when the plant stalls [s]
# (below COMMAND_TIMEOUT_S, so that the preview point acts before release).
PREVIEW_PERIOD_S = 0.5
COMMAND_TIMEOUT_S = 1.0
SHORT_TIMEOUT_S = 0.2
PLANT_WALL_TIME = {'use_sim_time': False, 'plant.lockstep': False,
                   'plant.command_timeout_s': COMMAND_TIMEOUT_S,
                   'plant.diagnostics_period_s': DIAGNOSTICS_PERIOD_S}
LEAD_S = 0.03
CONTROLLER_WALL_TIME = {'use_sim_time': False, 'controller.lockstep': False,
                        'controller.actuation_lead_s': LEAD_S,
                        'controller.state_timeout_s': 2.0,
                        'controller.diagnostics_period_s': DIAGNOSTICS_PERIOD_S}


@pytest.fixture
def probe(ros_isolation, ros_context, spinning, request):
    """Return a probe node in a namespace of its own."""
    assert_ros_isolated(ros_isolation)
    return spinning(make_probe(ros_context, unique_namespace(request.node.name[:20])))


def efforts_of(msg):
    """Return the active efforts a joint_states message reports."""
    return tuple(msg.effort[:len(ACTIVE)])


def first_stamp_with(states, efforts):
    """Return the stamp of the first state reporting ``efforts`` (None if none)."""
    for msg in states.messages:
        if efforts_of(msg) == efforts:
            return to_ns(msg.header.stamp)
    return None


def test_the_plant_applies_each_point_from_its_instant_then_ignores_bare_commands(
        probe, ros_context, spinning):
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    timed_pub = probe.create_publisher(JointTrajectory, TIMED_COMMAND_TOPIC, COMMAND_QOS)
    bare_pub = probe.create_publisher(Float64MultiArray, 'controller/commands', COMMAND_QOS)
    node = spinning(make_node(ros_context, PlantNode, probe.get_namespace(), PLANT_WALL_TIME))
    wait_until(lambda: timed_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               f'the plant to subscribe to {TIMED_COMMAND_TOPIC}')
    effect_ns = probe.get_clock().now().nanoseconds + int(AHEAD_S * NS_PER_S)
    timed_pub.publish(timed_effort_message(
        FIRST, ACTIVE, effect_ns, preview=[PreviewPoint(PREVIEW_PERIOD_S, np.array(SECOND))]))
    wait_until(lambda: first_stamp_with(states, SECOND) is not None, STATUS_TIMEOUT_S,
               'the preview point applied')
    first, second = first_stamp_with(states, FIRST), first_stamp_with(states, SECOND)
    assert first >= effect_ns, 'an effort acted before its instant'
    assert second >= effect_ns + int(PREVIEW_PERIOD_S * NS_PER_S)
    assert node.timed and node.late_timed_commands == 0
    since = len(states.messages)
    bare_pub.publish(command_message(BARE, ACTIVE))
    wait_until(lambda: len(states.messages) >= since + 10, STATUS_TIMEOUT_S, 'ten more states')
    assert tuple(node.command) != BARE, 'the plant took a bare command while timed ones act'
    assert all(efforts_of(msg) != BARE for msg in states.messages[since:])


def test_once_timed_commands_stop_the_plant_follows_bare_ones_again(
        probe, ros_context, spinning):
    """A controller restarted without timed commands still drives the plant."""
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    timed_pub = probe.create_publisher(JointTrajectory, TIMED_COMMAND_TOPIC, COMMAND_QOS)
    bare_pub = probe.create_publisher(Float64MultiArray, 'controller/commands', COMMAND_QOS)
    node = spinning(make_node(ros_context, PlantNode, probe.get_namespace(),
                              {**PLANT_WALL_TIME, 'plant.command_timeout_s': SHORT_TIMEOUT_S}))
    wait_until(lambda: timed_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               f'the plant to subscribe to {TIMED_COMMAND_TOPIC}')
    timed_pub.publish(timed_effort_message(FIRST, ACTIVE, probe.get_clock().now().nanoseconds))
    wait_until(lambda: first_stamp_with(states, FIRST) is not None, STATUS_TIMEOUT_S,
               'the timed command applied')
    probe.create_timer(STATE_PERIOD_S, lambda: bare_pub.publish(command_message(BARE, ACTIVE)))
    wait_until(lambda: first_stamp_with(states, BARE) is not None, STATUS_TIMEOUT_S,
               'the bare commands followed once the timed one is over')
    assert not node.timed


def test_a_timed_command_after_its_instant_acts_at_once_and_is_counted_late(
        probe, ros_context, spinning):
    status = StatusLog(probe, 'plant', 'plant')
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    timed_pub = probe.create_publisher(JointTrajectory, TIMED_COMMAND_TOPIC, COMMAND_QOS)
    spinning(make_node(ros_context, PlantNode, probe.get_namespace(), PLANT_WALL_TIME))
    wait_until(lambda: timed_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               f'the plant to subscribe to {TIMED_COMMAND_TOPIC}')
    past_ns = probe.get_clock().now().nanoseconds - int(AHEAD_S * NS_PER_S)
    timed_pub.publish(timed_effort_message(FIRST, ACTIVE, past_ns))
    wait_until(lambda: first_stamp_with(states, FIRST) is not None, STATUS_TIMEOUT_S,
               'the late command applied')
    _, _, values = status.wait_for(
        lambda level, message, values: int(values.get('late_timed_commands', 0)) == 1,
        STATUS_TIMEOUT_S, 'the late command counted')
    assert values['actuation'] == 'timed'


def test_a_timed_command_for_other_joints_is_refused_and_counted(
        probe, ros_context, spinning):
    status = StatusLog(probe, 'plant', 'plant')
    timed_pub = probe.create_publisher(JointTrajectory, TIMED_COMMAND_TOPIC, COMMAND_QOS)
    node = spinning(make_node(ros_context, PlantNode, probe.get_namespace(), PLANT_WALL_TIME))
    wait_until(lambda: timed_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               f'the plant to subscribe to {TIMED_COMMAND_TOPIC}')
    now_ns = probe.get_clock().now().nanoseconds
    timed_pub.publish(timed_effort_message(FIRST, ('q1', 'q2'), now_ns))
    _, _, values = status.wait_for(
        lambda level, message, values: int(values.get('refused_commands', 0)) >= 1,
        STATUS_TIMEOUT_S, 'the refused timed command counted')
    assert "must name the active joints ['x', 'y']" in values['command_refusal']
    assert not node.timed and values['actuation'] == 'on arrival'


def test_the_controller_stamps_its_timed_commands_one_lead_ahead(probe, ros_context, spinning):
    commands = TopicLog(probe, JointTrajectory, TIMED_COMMAND_TOPIC, COMMAND_QOS)
    state_pub = probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    node = spinning(make_node(ros_context, ControllerNode, probe.get_namespace(),
                              CONTROLLER_WALL_TIME))
    assert node.settings.timed_actuation
    probe.create_timer(STATE_PERIOD_S, lambda: state_pub.publish(
        rest_state_message(PAPER_START, probe.get_clock().now().nanoseconds)))
    commands.wait_for_count(20, STARTUP_TIMEOUT_S)
    leads = [(to_ns(msg.header.stamp) - arrival) / NS_PER_S
             for msg, arrival in zip(commands.messages, commands.arrivals_ns)]
    assert max(leads) <= LEAD_S, 'a command stamped more than one lead after its arrival'
    assert np.median(leads) > 0.0, 'the commands are not stamped ahead of their arrival'
    msg = commands.last
    assert list(msg.joint_names) == list(ACTIVE)
    assert len(msg.points) == 1 and list(msg.points[0].effort) == [0.0, 0.0], \
        'an idle controller sends zero effort and no preview'


# The reference starts this long after it is published [s].
REFERENCE_AHEAD_S = 1.0
# Commands kept after the first effort of the motion.
MOTION_COMMANDS = 20


@pytest.fixture(scope='module')
def paper_table():
    """Return the sampled paper plan (the controller's reference)."""
    planner = Planner(load_planner_config())
    plan = planner.plan(planner.config.start, planner.config.goal)
    assert plan.result.feasible
    return plan.table()


def test_a_motion_s_first_effort_acts_at_its_start_and_the_steps_before_send_nothing(
        probe, ros_context, spinning, paper_table):
    """The first effort of a motion is stamped at its start exactly; every other on the grid."""
    commands = TopicLog(probe, JointTrajectory, TIMED_COMMAND_TOPIC, COMMAND_QOS)
    state_pub = probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    reference_pub = probe.create_publisher(JointTrajectory, 'reference', REFERENCE_QOS)
    node = spinning(make_node(ros_context, ControllerNode, probe.get_namespace(),
                              CONTROLLER_WALL_TIME))
    probe.create_timer(STATE_PERIOD_S, lambda: state_pub.publish(
        rest_state_message(PAPER_START, probe.get_clock().now().nanoseconds)))
    commands.wait_for_count(1, STARTUP_TIMEOUT_S)
    wait_until(lambda: reference_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               'the controller to subscribe to reference')
    start_ns = probe.get_clock().now().nanoseconds + int(REFERENCE_AHEAD_S * NS_PER_S)
    reference_pub.publish(reference_message(paper_table, start_ns, 'base_link'))

    def stamps():
        return [to_ns(msg.header.stamp) for msg in list(commands.messages)]

    wait_until(lambda: sum(stamp > start_ns for stamp in stamps()) >= MOTION_COMMANDS,
               STARTUP_TIMEOUT_S + REFERENCE_AHEAD_S, 'the motion\'s commands')
    stamped = stamps()
    period_ns = node.effect_grid.period_ns
    first = stamped.index(start_ns)
    ahead_ns = max(int(START_AHEAD_S * NS_PER_S), period_ns)
    assert stamped[first - 1] <= start_ns - ahead_ns, 'a step between sent an effort'
    before, after = stamped[:first], stamped[first + 1:]
    assert all((stamp - before[0]) % period_ns == 0 for stamp in before + after), \
        'an effort off the timer grid'
    assert np.all(np.diff(stamped) > 0), 'two efforts for one instant'
    efforts = [np.array(msg.points[0].effort) for msg in list(commands.messages)]
    assert not any(effort.any() for effort in efforts[:first]), 'an effort before the start'
    assert np.linalg.norm(efforts[first]) > 0.0, 'the motion did not start with this effort'
