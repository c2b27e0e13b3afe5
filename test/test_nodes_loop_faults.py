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
Loop faults across processes: a dead or stalled plant, and the plant's end stops.

- Lockstep, plant SIGSTOPped past the wall timeout, then SIGCONT: the
  controller faults, then resumes the motion (simulated time stood still),
  which ends at the goal.
- Lockstep, plant SIGKILLed mid-motion: simulated time stops, yet the
  controller faults within its wall-clock timeout with the reason on
  ``/diagnostics``, commands no more effort, and the controller's and
  planner's ``/diagnostics`` go on (steady-clock timers).
- Wall time, plant SIGSTOPped while tracking until the controller faults,
  then SIGCONT: the controller recovers (holding), reports ready at rest,
  and a new goal is planned and tracked.
- The plant node in-process, pushed into a stop: ``joint_states`` never
  pass it and the contact is published on ``/diagnostics``.
"""

import signal
import time

from diagnostic_msgs.msg import DiagnosticStatus
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from test_nodes_harness import (assert_ros_isolated, first_state_at_or_after,
                                GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M, goal_message, interrupt,
                                LOCKSTEP_PARAMETERS, make_node, make_probe, node_process_command,
                                PAPER_GOAL, pose_error, stamp_ns, start_process, StatusLog,
                                TopicLog, unique_namespace, wait_past_hold, wait_until,
                                write_override_file)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.core.lockstep import LOCKSTEP_NODES
from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.nodes.conversions import (command_message, reference_from_message,
                                              state_from_joint_state)
from xr_planner_ros.nodes.plant import PlantNode
from xr_planner_ros.nodes.qos import COMMAND_QOS, REFERENCE_QOS, STATE_QOS

NODES = LOCKSTEP_NODES
DISCOVERY_TIMEOUT_S = 60.0
PLAN_TIMEOUT_S = 60.0
RUN_TIMEOUT_S = 120.0
# The configured controller.wall_state_timeout_s, and what a busy machine may add.
WALL_STATE_TIMEOUT_S = 2.0
FAULT_MARGIN_S = 3.0
# Statuses from each node after the fault that show /diagnostics goes on.
STATUSES_AFTER_FAULT = 2
DIAGNOSTICS_PERIOD_S = 1.0
STATUS_TIMEOUT_S = 20.0
# Simulated time of tracking before the plant is killed.
TRACKED_BEFORE_KILL_S = 1.0
# Wall time: a start delay that survives a busy machine (plans start in the future).
WALL_START_DELAY_S = 3.0
WALL_DIAGNOSTICS_PERIOD_S = 0.1
WALL_PARAMETERS = {
    'plant': {'plant.lockstep': False},
    'controller': {'controller.lockstep': False,
                   'controller.diagnostics_period_s': WALL_DIAGNOSTICS_PERIOD_S},
    'planner': {'planner.start_delay_s': WALL_START_DELAY_S},
}
POSITION_MIN = (-1.0, -1.0)
POSITION_MAX = (3.0, 3.0)
NEAR_UPPER_STOP = (2.9, 1.0, 0.0)
PUSH_N = (20.0, 0.0)
PUSH_PERIOD_S = 0.02
PLANT_DIAGNOSTICS_PERIOD_S = 0.2


def start_nodes(folder, namespace, overrides):
    """Start the three entry points under ``namespace`` with ``overrides``; return them."""
    override_file = write_override_file(folder / 'overrides.yaml', overrides)
    return {name: start_process(node_process_command(name, namespace, override_file),
                                folder / f'{name}.log') for name in NODES}


@pytest.fixture
def node_processes(ros_isolation, tmp_path):
    """Return a function that starts the three node processes; all are stopped at the end."""
    assert_ros_isolated(ros_isolation)
    started = []

    def start(label, overrides):
        namespace = unique_namespace(label)
        processes = start_nodes(tmp_path, namespace, overrides)
        started.append(processes)
        return namespace, processes

    yield start
    for processes in started:
        for process in processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGCONT)
            interrupt(process)


class Watch:
    """What the test sees of one namespace: states, commands, references and statuses."""

    def __init__(self, probe):
        self.probe = probe
        self.states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
        self.commands = TopicLog(probe, Float64MultiArray, 'controller/commands', COMMAND_QOS)
        self.references = TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS)
        self.controller = StatusLog(probe, 'controller', 'controller')
        self.planner = StatusLog(probe, 'planner', 'planner')

    def wait_for_the_loop(self, namespace):
        """Wait for joint_states, the planner on goal, and both statuses."""
        wait_until(lambda: self.states.messages and self.probe.get_subscriptions_info_by_topic(
            f'{namespace}/goal'), DISCOVERY_TIMEOUT_S, 'joint_states and the planner on goal')
        wait_until(lambda: self.planner.clock_started() and self.controller.clock_started(),
                   DISCOVERY_TIMEOUT_S, 'planner and controller statuses with a clock')

    def paper_motion_under_way(self, namespace):
        """Send the paper's goal and wait until the motion has run a while; return it."""
        self.wait_for_the_loop(namespace)
        received = self.send_goal(PAPER_GOAL)
        tracked_ns = received.start_ns + int(TRACKED_BEFORE_KILL_S * NS_PER_S)
        wait_until(lambda: stamp_ns(self.states.last) >= tracked_ns, RUN_TIMEOUT_S,
                   'the motion to be under way')
        return received

    def send_goal(self, pose):
        """Publish a goal; return the reference it produces (a new one)."""
        count = len(self.references.messages)
        self.probe.goal_pub.publish(goal_message(pose))
        return reference_from_message(self.references.wait_for_count(count + 1,
                                                                     PLAN_TIMEOUT_S))


def test_lockstep_controller_faults_when_the_plant_dies(node_processes, ros_context, spinning):
    """SIGKILL of the lockstep plant: fault within the wall timeout; diagnostics go on."""
    namespace, processes = node_processes('dead_plant', LOCKSTEP_PARAMETERS)
    watch = Watch(spinning(make_probe(ros_context, namespace)))
    watch.paper_motion_under_way(namespace)
    processes['plant'].kill()
    killed = time.monotonic()
    processes['plant'].wait()

    level, message, values = watch.controller.wait_for_value(
        'mode', 'fault', WALL_STATE_TIMEOUT_S + FAULT_MARGIN_S + DIAGNOSTICS_PERIOD_S)
    detected_s = time.monotonic() - killed
    fault_index = next(i for i, entry in enumerate(watch.controller.entries)
                       if entry[2]['mode'] == 'fault')
    commands_at_fault = len(watch.commands.messages)
    print(f'fault {detected_s:.2f} s after SIGKILL: {message}')
    assert level == DiagnosticStatus.ERROR
    assert 'no joint_states for' in values['fault_reason']
    assert 'wall-clock' in message
    assert detected_s <= WALL_STATE_TIMEOUT_S + FAULT_MARGIN_S
    assert watch.controller.entries[fault_index - 1][2]['mode'] == 'tracking'

    planner_seen = len(watch.planner.entries)
    watch.controller.wait_for(lambda *entry: len(watch.controller.entries) >
                              fault_index + STATUSES_AFTER_FAULT, STATUS_TIMEOUT_S,
                              'controller statuses after the fault')
    watch.planner.wait_for(lambda *entry: len(watch.planner.entries) >=
                           planner_seen + STATUSES_AFTER_FAULT, STATUS_TIMEOUT_S,
                           'planner statuses after the fault')
    after = watch.controller.entries[fault_index:]
    assert all(values['mode'] == 'fault' and 'no joint_states' in values['fault_reason']
               for _, _, values in after)
    assert all(list(msg.data) == [0.0, 0.0]
               for msg in watch.commands.messages[commands_at_fault:])
    assert processes['controller'].poll() is None and processes['planner'].poll() is None


def test_lockstep_plant_paused_past_the_wall_timeout_resumes_and_reaches_the_goal(
        node_processes, ros_context, spinning):
    """
    SIGSTOP of the lockstep plant until fault, SIGCONT: the motion resumes and ends at the goal.

    Simulated time stood still with the plant, so the robot did not move:
    the controller resumes (a busy machine that starves the loop for longer
    than the wall timeout must not spoil a deterministic run).
    """
    namespace, processes = node_processes('paused_plant', LOCKSTEP_PARAMETERS)
    watch = Watch(spinning(make_probe(ros_context, namespace)))
    received = watch.paper_motion_under_way(namespace)
    seen = len(watch.controller.entries)
    processes['plant'].send_signal(signal.SIGSTOP)
    try:
        watch.controller.wait_for_value('mode', 'fault', WALL_STATE_TIMEOUT_S + FAULT_MARGIN_S
                                        + DIAGNOSTICS_PERIOD_S, since=seen)
    finally:
        processes['plant'].send_signal(signal.SIGCONT)
    fault_index = next(i for i, entry in enumerate(watch.controller.entries)
                       if entry[2]['mode'] == 'fault')
    _, message, values = watch.controller.wait_for_value('mode', 'tracking', STATUS_TIMEOUT_S,
                                                         since=fault_index)
    assert int(values['faults']) == 1 and 'no joint_states for' in values['fault_reason']
    end_ns = wait_past_hold(watch.states, received, RUN_TIMEOUT_S)
    final = state_from_joint_state(first_state_at_or_after(watch.states, end_ns))
    position_error, angle_error = pose_error(final, PAPER_GOAL)
    print(f'after the pause: final error {position_error:.3e} m, {angle_error:.3e} rad')
    assert position_error <= GOAL_POSITION_TOL_M
    assert angle_error <= GOAL_ANGLE_TOL_RAD


def test_wall_time_stall_of_the_plant_is_recovered_and_a_new_goal_accepted(
        node_processes, ros_context, spinning):
    """
    SIGSTOP of the plant until fault, SIGCONT: recovering, ready, then the same goal tracks.

    Without recovery plans (``replan.max_recoveries: 0``) the controller
    holds until ready; the planner knows from its /diagnostics that the old
    motion is void, so the same goal is planned again, from rest.
    """
    parameters = {**WALL_PARAMETERS,
                  'planner': {**WALL_PARAMETERS['planner'], 'replan.max_recoveries': 0}}
    namespace, processes = node_processes('stalled_plant', parameters)
    watch = Watch(spinning(make_probe(ros_context, namespace)))
    watch.wait_for_the_loop(namespace)
    watch.send_goal(PAPER_GOAL)
    seen = len(watch.controller.entries)
    watch.controller.wait_for_value('mode', 'tracking', RUN_TIMEOUT_S, since=seen)

    processes['plant'].send_signal(signal.SIGSTOP)
    try:
        level, message, _ = watch.controller.wait_for_value('mode', 'fault', STATUS_TIMEOUT_S,
                                                            since=seen)
    finally:
        processes['plant'].send_signal(signal.SIGCONT)
    assert level == DiagnosticStatus.ERROR and 'joint_states are stale' in message
    _, message, values = watch.controller.wait_for_value('mode', 'ready', STATUS_TIMEOUT_S,
                                                         since=seen)
    print(f'after SIGCONT: {message}; holding at {values["hold_point"]}')
    modes = [values['mode'] for _, _, values in watch.controller.entries[seen:]]
    assert modes.index('fault') < modes.index('recovering') < modes.index('ready')
    state = state_from_joint_state(watch.states.last)
    assert all(low <= q <= high for low, q, high in zip(POSITION_MIN, state.q, POSITION_MAX))

    seen = len(watch.controller.entries)
    planner_seen = len(watch.planner.entries)
    received = watch.send_goal(PAPER_GOAL)
    assert received.reference.duration > 0.0
    watch.planner.wait_for_value('state', 'planned', STATUS_TIMEOUT_S, since=planner_seen)
    _, _, values = watch.controller.wait_for_value('mode', 'tracking', RUN_TIMEOUT_S,
                                                   since=seen)
    assert values['rejected_reference'] == ''
    assert all(process.poll() is None for process in processes.values())


def test_plant_node_stops_at_its_end_stop_and_reports_it(ros_isolation, ros_context, spinning):
    """Pushed into x's upper stop: joint_states never pass 3 m; the contact is a WARN status."""
    assert_ros_isolated(ros_isolation)
    namespace = unique_namespace('end_stop')
    probe = spinning(make_probe(ros_context, namespace))
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    status = StatusLog(probe, 'plant', 'plant')
    command_pub = probe.create_publisher(Float64MultiArray, 'controller/commands', COMMAND_QOS)
    probe.create_timer(PUSH_PERIOD_S,
                       lambda: command_pub.publish(command_message(PUSH_N, ('x', 'y'))))
    spinning(make_node(ros_context, PlantNode, namespace,
                       {'plant.initial_state': list(NEAR_UPPER_STOP),
                        'plant.diagnostics_period_s': PLANT_DIAGNOSTICS_PERIOD_S}))
    level, message, values = status.wait_for(
        lambda level, message, values: 'reached its upper end stop' in message,
        STATUS_TIMEOUT_S, 'an end-stop contact')
    print(message)
    assert level == DiagnosticStatus.WARN
    assert message.startswith('x reached its upper end stop at 3 m')
    assert int(values['end_stop_contacts']) >= 1
    status.wait_for(lambda level, message, values: values['at_end_stop'] == 'x:upper',
                    STATUS_TIMEOUT_S, 'x resting at its upper stop')
    count = len(states.messages)
    states.wait_for_count(count + 10, STATUS_TIMEOUT_S)
    positions = [state_from_joint_state(msg).q[0] for msg in states.messages]
    assert max(positions) == POSITION_MAX[0]
    assert state_from_joint_state(states.last).qd[0] == 0.0
