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
The real entry points as processes, all three under one ``-r __ns:=`` namespace.

One module-scoped set of ``plant``, ``controller`` and ``planner`` processes
in lockstep (parameter file plus an override file) serves the tests in
order: the graph has the nodes and relative topics in the namespace, the
loop takes the goal published from the test to within 1 mm and 0.1 deg,
and Ctrl-C (SIGINT) ends every node with exit code 0.
"""

import math

import pytest
from sensor_msgs.msg import JointState
from test_nodes_harness import (assert_ros_isolated, first_state_at_or_after,
                                GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M, goal_message, interrupt,
                                LOCKSTEP_PARAMETERS, make_probe, node_process_command, PAPER_GOAL,
                                pose_error, seconds, stamp_ns, start_process, StatusLog, TopicLog,
                                unique_namespace, wait_past_hold, wait_until, write_override_file)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.nodes.conversions import reference_from_message, state_from_joint_state
from xr_planner_ros.nodes.qos import REFERENCE_QOS, STATE_QOS

NODES = ('plant', 'controller', 'planner')
DISCOVERY_TIMEOUT_S = 60.0
PLAN_TIMEOUT_S = 60.0
RUN_TIMEOUT_S = 180.0
DIAGNOSTICS_TIMEOUT_S = 30.0
SIGINT_TIMEOUT_S = 15.0


@pytest.fixture(scope='module')
def namespace():
    """Namespace of the three processes (an ``/arm1`` unique to this session)."""
    return unique_namespace('arm1')


@pytest.fixture(scope='module')
def processes(ros_isolation, tmp_path_factory, namespace):
    """Start the three entry points in lockstep under ``namespace``; stop them at the end."""
    assert_ros_isolated(ros_isolation)
    folder = tmp_path_factory.mktemp('node_processes')
    override_file = write_override_file(folder / 'lockstep.yaml', LOCKSTEP_PARAMETERS)
    started = {}
    try:
        for name in NODES:
            started[name] = start_process(node_process_command(name, namespace, override_file),
                                          folder / f'{name}.log')
        yield started
    finally:
        for process in started.values():
            interrupt(process)


def assert_alive(processes):
    """Fail with the exit codes if a node process has ended."""
    codes = {name: process.poll() for name, process in processes.items()}
    assert all(code is None for code in codes.values()), f'node exited: {codes}'


def endpoint_nodes(probe, topic, publishers):
    """``(namespace, name)`` of the nodes publishing (or subscribing to) ``topic``."""
    infos = probe.get_publishers_info_by_topic(topic) if publishers else \
        probe.get_subscriptions_info_by_topic(topic)
    return {(info.node_namespace, info.node_name) for info in infos}


def wait_for_nodes(probe, names, namespace):
    """Wait until the graph has the nodes ``names`` in ``namespace``."""
    expected = {(name, namespace) for name in names}
    wait_until(lambda: expected <= set(probe.get_node_names_and_namespaces()),
               DISCOVERY_TIMEOUT_S, f'the nodes {names} in {namespace}')


def test_nodes_and_topics_live_in_the_namespace(processes, namespace, ros_context, spinning):
    """Nodes are /ns/plant, /ns/controller, /ns/planner; topics and services are relative."""
    probe = spinning(make_probe(ros_context, namespace))
    wait_for_nodes(probe, NODES, namespace)

    def node(name):
        return {(namespace, name)}

    edges = [
        (f'{namespace}/goal', False, node('planner')),
        (f'{namespace}/joint_states', True, node('plant')),
        (f'{namespace}/joint_states', False, node('controller') | node('planner')),
        (f'{namespace}/reference', True, node('planner')),
        (f'{namespace}/reference', False, node('controller')),
        (f'{namespace}/controller/commands', True, node('controller')),
        (f'{namespace}/controller/commands', False, node('plant')),
        ('/clock', True, node('plant')),
    ]
    for topic, publishers, nodes in edges:
        wait_until(lambda: nodes <= endpoint_nodes(probe, topic, publishers),
                   DISCOVERY_TIMEOUT_S, f'{nodes} on {topic}')
    services = {(f'{namespace}/plan', 'nav_msgs/srv/GetPlan'),
                (f'{namespace}/cancel', 'std_srvs/srv/Trigger')}
    wait_until(lambda: services <= {(name, kind) for name, kinds in
                                    probe.get_service_names_and_types() for kind in kinds},
               DISCOVERY_TIMEOUT_S, f'the planner services {services}')
    assert_alive(processes)


def test_processes_reach_the_published_goal(processes, namespace, ros_context, spinning):
    """Lockstep across processes: 1 mm and 0.1 deg from the goal after T + 2 s, holding."""
    probe = spinning(make_probe(ros_context, namespace))
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    references = TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS)
    controller_status = StatusLog(probe, 'controller', 'controller')
    planner_status = StatusLog(probe, 'planner', 'planner')
    wait_until(lambda: states.messages and (namespace, 'planner') in endpoint_nodes(
        probe, f'{namespace}/goal', publishers=False), DISCOVERY_TIMEOUT_S,
        'joint_states and the planner on goal')
    # A goal that reaches the planner before /clock does gets a reference stamped from
    # time 0 (see test_nodes_planner.py::test_reference_does_not_start_before_the_sim_clock).
    wait_until(lambda: planner_status.clock_started() and controller_status.clock_started(),
               DISCOVERY_TIMEOUT_S, 'planner and controller statuses on simulated time')

    probe.goal_pub.publish(goal_message(PAPER_GOAL))
    received = reference_from_message(references.wait_for_count(1, PLAN_TIMEOUT_S))
    lead_s = seconds(received.start_ns - stamp_ns(states.last))
    print(f'reference arrived {lead_s:.3f} s of simulated time before its start')
    T = received.reference.duration
    end_ns = wait_past_hold(states, received, RUN_TIMEOUT_S)
    seen_at_end = len(controller_status.entries)
    final = state_from_joint_state(first_state_at_or_after(states, end_ns))
    position_error, angle_error = pose_error(final, PAPER_GOAL)
    print(f'processes: T={T:.6f} s, final error {position_error:.3e} m, '
          f'{math.degrees(angle_error):.3e} deg')
    assert position_error <= GOAL_POSITION_TOL_M
    assert angle_error <= GOAL_ANGLE_TOL_RAD
    controller_status.wait_for_value('mode', 'holding', DIAGNOSTICS_TIMEOUT_S,
                                     since=seen_at_end)
    assert_alive(processes)


@pytest.mark.parametrize('name', NODES)
def test_ctrl_c_exits_with_code_zero(processes, namespace, ros_context, spinning, name):
    """SIGINT (Ctrl-C) ends each running node process cleanly with exit code 0."""
    wait_for_nodes(spinning(make_probe(ros_context, namespace)), [name], namespace)
    assert processes[name].poll() is None, f'{name} ended before Ctrl-C'
    assert interrupt(processes[name], SIGINT_TIMEOUT_S) == 0
