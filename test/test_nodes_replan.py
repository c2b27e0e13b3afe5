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
Re-planning through the nodes: a splice in a lockstep loop, a repeated goal, a goal flood.

The splice test runs planner, controller and plant in lockstep on one
executor (real DDS on loopback): the paper's goal, the same goal again
(ignored with the reason on ``planner/replan_events``), then a second goal
mid-motion, spliced at its switch instant; the robot ends at the second
goal. The flood test sends 100 goals within 1 s to a planner alone: one
plan runs at a time and the last goal's reference is the one that stays.
"""

from dataclasses import dataclass
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from test_nodes_harness import (assert_ros_isolated, clock_started, first_state_at_or_after,
                                goal_message, GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M,
                                LOCKSTEP_PARAMETERS, make_node, make_probe, PAPER_GOAL,
                                pose_error, StatusLog, stamp_ns, TopicLog, unique_namespace,
                                wait_until)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.conversions import reference_from_message, state_from_joint_state
from xr_planner_ros.nodes.planner import PlannerNode, REPLAN_EVENTS_QOS
from xr_planner_ros.nodes.plant import PlantNode
from xr_planner_ros.nodes.qos import REFERENCE_QOS, STATE_QOS
from xr_planner_ros.nodes.replan_messages import COMPENSATOR_TOPIC, REPLAN_EVENTS_TOPIC

STARTUP_TIMEOUT_S = 30.0
PLAN_TIMEOUT_S = 60.0
RUN_TIMEOUT_S = 240.0
# Any winding: the paper's task takes 7.55 s. In lockstep simulated time runs
# faster than real time: the splice lead must cover planning and delivering
# the reference on a loaded machine (as planner.start_delay_s does).
PLANNER_OVERRIDES = {'optimizer.passive_winding': 'any', 'replan.plan_time_s': 3.0}
SECOND_GOAL = (2.0, 1.0, 0.0)
# The second goal is sent this long after the first motion's start [s].
SECOND_GOAL_AFTER_S = 1.0
HOLD_AFTER_S = 1.0
CONTINUITY_TOL = 1e-6
FLOOD_GOALS = 100
FLOOD_PERIOD_S = 0.01


def start(ros_context, spinning, factory, namespace, name, extra=None):
    """Start one lockstep node on the shared executor."""
    overrides = {**LOCKSTEP_PARAMETERS[name], **(extra or {})}
    return spinning(make_node(ros_context, factory, namespace, overrides))


def event_values(status):
    """Return ``{key: value}`` of a replan event."""
    return {kv.key: kv.value for kv in status.values}


@dataclass
class LockstepLoop:
    """A probe's view of a lockstep loop whose first motion (the paper's goal) has begun."""

    probe: object
    planner: PlannerNode
    states: TopicLog
    references: TopicLog
    events: TopicLog
    compensator: TopicLog
    controller_status: StatusLog
    planner_status: StatusLog
    first: object

    def final_state(self, received, what):
        """Wait past ``received``'s end plus the hold; return the first state then."""
        end_ns = received.start_ns + int((received.reference.duration + HOLD_AFTER_S)
                                         * NS_PER_S)
        wait_until(lambda: stamp_ns(self.states.last) >= end_ns, RUN_TIMEOUT_S, what)
        return state_from_joint_state(first_state_at_or_after(self.states, end_ns))


@pytest.fixture
def lockstep_loop(ros_isolation, ros_context, spinning):
    """
    Return ``start(label, planner_overrides, plant_overrides, controller_overrides)`` -> loop.

    It starts plant and planner, sends the paper's goal, waits for its
    reference, then starts the controller (the first motion begins).
    """
    def start_loop(label, planner_overrides, plant_overrides=None, controller_overrides=None):
        assert_ros_isolated(ros_isolation)
        namespace = unique_namespace(label)
        probe = spinning(make_probe(ros_context, namespace))
        states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
        references = TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS)
        events = TopicLog(probe, DiagnosticStatus, REPLAN_EVENTS_TOPIC, REPLAN_EVENTS_QOS)
        compensator = TopicLog(probe, JointState, COMPENSATOR_TOPIC, STATE_QOS)
        controller_status = StatusLog(probe, 'controller', 'controller')
        planner_status = StatusLog(probe, 'planner', 'planner')
        start(ros_context, spinning, PlantNode, namespace, 'plant', plant_overrides)
        planner = start(ros_context, spinning, PlannerNode, namespace, 'planner',
                        planner_overrides)
        wait_until(lambda: states.messages and probe.goal_pub.get_subscription_count(),
                   STARTUP_TIMEOUT_S, 'joint_states and a planner on goal')
        wait_until(lambda: clock_started(planner), STARTUP_TIMEOUT_S,
                   '/clock to reach the planner')
        probe.goal_pub.publish(goal_message(PAPER_GOAL))
        first = reference_from_message(references.wait_for_count(1, PLAN_TIMEOUT_S))
        start(ros_context, spinning, ControllerNode, namespace, 'controller',
              controller_overrides)
        return LockstepLoop(probe, planner, states, references, events, compensator,
                            controller_status, planner_status, first)
    return start_loop


def test_a_goal_mid_motion_is_spliced_and_a_repeated_goal_ignored(lockstep_loop):
    """Same goal again: splice_refused; a new goal mid-motion: one splice, no jump, at the goal."""
    loop = lockstep_loop('replan_splice', PLANNER_OVERRIDES)
    probe, states, references, events = loop.probe, loop.states, loop.references, loop.events
    first = loop.first
    probe.goal_pub.publish(goal_message(PAPER_GOAL))
    repeated = events.wait_for_count(1, PLAN_TIMEOUT_S)
    assert repeated.name == 'splice_refused' and repeated.level == DiagnosticStatus.WARN
    assert 'equals the current target' in repeated.message

    second_at_ns = first.start_ns + int(SECOND_GOAL_AFTER_S * NS_PER_S)
    wait_until(lambda: stamp_ns(states.last) >= second_at_ns, RUN_TIMEOUT_S,
               'the first motion to be under way')
    probe.goal_pub.publish(goal_message(SECOND_GOAL))
    spliced = events.wait_for_count(2, PLAN_TIMEOUT_S)
    assert spliced.name == 'splice', spliced.message
    assert spliced.level == DiagnosticStatus.OK
    values = event_values(spliced)
    assert (float(values['goal_x']), float(values['goal_y'])) == SECOND_GOAL[:2]
    second = reference_from_message(references.wait_for_count(2, PLAN_TIMEOUT_S))
    assert second.start_ns == int(values['stamp_ns'])
    switch_s = (second.start_ns - first.start_ns) / NS_PER_S
    old, new = first.reference.at(switch_s), second.reference.at(0.0)
    assert np.max(np.abs(new.value - old.value)) <= CONTINUITY_TOL
    assert np.max(np.abs(new.rate - old.rate)) <= CONTINUITY_TOL

    final = loop.final_state(second, 'the spliced motion to end')
    goal_angle = second.reference.at(second.reference.duration).value[2]
    position, angle = pose_error(final, (*SECOND_GOAL[:2], goal_angle))
    print(f'spliced at {switch_s:.3f} s into the motion; final error {position:.3e} m, '
          f'{math.degrees(angle):.3e} deg')
    assert position <= GOAL_POSITION_TOL_M and angle <= GOAL_ANGLE_TOL_RAD
    _, _, status = loop.controller_status.wait_for_value('mode', 'holding', STARTUP_TIMEOUT_S)
    assert status['splices'] == '1' and status['rejected_reference'] == ''


def test_a_goal_flood_runs_one_plan_at_a_time_and_the_last_goal_wins(ros_isolation,
                                                                     ros_context, spinning):
    """100 goals within 1 s: older plans are cancelled; the last reference ends at the last."""
    assert_ros_isolated(ros_isolation)
    namespace = unique_namespace('replan_flood')
    probe = spinning(make_probe(ros_context, namespace))
    references = TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS)
    planner = spinning(make_node(ros_context, PlannerNode, namespace))
    wait_until(lambda: probe.goal_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               'a planner on goal')
    # Distinct goals; the last one is the paper's (feasible).
    goals = [(PAPER_GOAL[0] + 0.002 * k, PAPER_GOAL[1], PAPER_GOAL[2])
             for k in reversed(range(FLOOD_GOALS))]
    for goal in goals:
        probe.goal_pub.publish(goal_message(goal))
        time.sleep(FLOOD_PERIOD_S)  # the goals' pace, not a wait for a condition
    last = goals[-1]

    def last_goal_published():
        if not references.messages:
            return False
        end = reference_from_message(references.last).reference
        return np.allclose(end.at(end.duration).value[:2], last[:2], atol=1e-9)

    wait_until(last_goal_published, PLAN_TIMEOUT_S, 'the last goal\'s reference')
    wait_until(lambda: not planner.worker.busy, PLAN_TIMEOUT_S, 'the planner to be idle')
    print(f'{FLOOD_GOALS} goals: {len(references.messages)} references published')
    assert len(references.messages) < FLOOD_GOALS
    assert last_goal_published(), 'the last goal wins'


# The plant 5 % heavier than the model: tracking errors of a few mm, above this bound.
RECOVERY_MASS_SCALE = 1.05
# Paper-mode recoveries plan in milliseconds: the plan is adopted well within
# controller.replan_max_age_s also on a loaded machine.
RECOVERY_OVERRIDES = {'optimizer.passive_winding': 'any', 'replan.tracking_error_m': 0.003,
                      'replan.max_recoveries': 1, 'replan.recovery_mode': 'paper'}
# Lockstep runs faster than real time: a plan that takes 0.5 s of wall time on a
# loaded machine is seconds of simulated time old when it arrives.
RECOVERY_CONTROLLER = {'controller.replan_max_age_s': 30.0}


def test_lost_tracking_is_recovered_from_the_measured_state(lockstep_loop):
    """Error above the bound: a plan from joint_states + compensator, adopted by the controller."""
    loop = lockstep_loop('replan_recovery', RECOVERY_OVERRIDES,
                         {'plant.mass_scale': RECOVERY_MASS_SCALE}, RECOVERY_CONTROLLER)
    references, first = loop.references, loop.first
    event = loop.events.wait_for_count(1, RUN_TIMEOUT_S)
    values = event_values(event)
    print(f'{event.name}: {event.message}')
    assert event.name in ('recovery', 'recovery_failed')
    assert 'tracking error' in event.message
    assert loop.compensator.messages, 'the controller publishes its compensator'
    assert int(values['stamp_ns']) > first.start_ns
    counter = 'recoveries' if event.name == 'recovery' else 'recoveries_failed'
    loop.planner_status.wait_for(lambda level, message, values: values.get(counter) == '1'
                                 and event.name in message, RUN_TIMEOUT_S, f'{counter} == 1')
    if event.name == 'recovery':
        recovery = reference_from_message(references.wait_for_count(2, PLAN_TIMEOUT_S))
        assert recovery.start_ns == int(values['stamp_ns']), 'stamped at the measurement'
        loop.controller_status.wait_for_value('replans_adopted', '1', RUN_TIMEOUT_S)
    last = reference_from_message(references.last)
    final = loop.final_state(last, 'the motion to end')
    position, angle = pose_error(final, last.reference.at(last.reference.duration).value[:3])
    print(f'final error {position:.3e} m, {math.degrees(angle):.3e} deg')
    assert np.all(np.isfinite(final.q))
    assert position <= GOAL_POSITION_TOL_M
