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
Closed loop in-process: planner, controller and plant nodes in lockstep.

The three nodes and a probe run on one executor with real DDS on loopback.
Once ``/clock`` reaches the planner, the probe publishes the paper's goal on
``goal``; the controller starts after the plan and takes the latched
reference. The loop must end within 1 mm and 0.1 deg of the goal after
T + 2 s of simulated time, with the plant's masses nominal or 1 % heavier
than the controller's model, for a paper-mode plan and for the fastest
(fast-mode, exact winding) plan. The controller must be holding the goal
and report the smallest |rho| it met (that of the plan: about 6e-3 m/s^2
in paper mode).
"""

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from test_nodes_harness import (assert_ros_isolated, clock_started, first_state_at_or_after,
                                GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M, goal_message,
                                LOCKSTEP_PARAMETERS, make_node, make_probe, PAPER_GOAL,
                                pose_error, StatusLog, TopicLog, unique_namespace,
                                wait_past_hold, wait_until)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.demo_processes import tracking_errors
from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.conversions import reference_from_message, state_from_joint_state
from xr_planner_ros.nodes.planner import PlannerNode
from xr_planner_ros.nodes.plant import PlantNode
from xr_planner_ros.nodes.qos import REFERENCE_QOS, STATE_QOS

MASS_MISMATCH = 1.01
STARTUP_TIMEOUT_S = 30.0
PLAN_TIMEOUT_S = 30.0
# Simulated T + 2 s takes about 10 s of wall time here; leave room for a loaded machine.
RUN_TIMEOUT_S = 150.0
DIAGNOSTICS_TIMEOUT_S = 30.0
# limits.rho_min of config/ppr.yaml: the plan keeps |rho| above it.
RHO_MIN_LIMIT = 1e-3
# The paper's plan passes within about 6e-3 m/s^2 of the singularity.
RHO_MIN_EXPECTED_BELOW = 1e-2
RHO_RELATIVE_TOL = 0.1


def lockstep_overrides(name, mass_scale, mode):
    """Parameter overrides of one node of the lockstep loop."""
    overrides = dict(LOCKSTEP_PARAMETERS[name])
    if name == 'plant':
        overrides['plant.mass_scale'] = mass_scale
    if name == 'planner':
        overrides['optimizer.mode'] = mode
    return overrides


def start_node(ros_context, spinning, factory, namespace, name, mass_scale, mode):
    """Start one node of the lockstep loop on the shared executor."""
    return spinning(make_node(ros_context, factory, namespace,
                              lockstep_overrides(name, mass_scale, mode)))


@pytest.mark.parametrize('mode', ['paper', 'fast'])
@pytest.mark.parametrize('mass_scale', [1.0, MASS_MISMATCH], ids=['nominal', 'mass+1%'])
def test_lockstep_loop_reaches_the_paper_goal(ros_isolation, ros_context, spinning, mass_scale,
                                              mode):
    """Track the paper task's plan in lockstep: 1 mm and 0.1 deg after T + 2 s, then holding."""
    assert_ros_isolated(ros_isolation)
    kind = 'nominal' if mass_scale == 1.0 else 'mismatch'
    namespace = unique_namespace(f'loop_{mode}_{kind}')
    probe = spinning(make_probe(ros_context, namespace))
    states = TopicLog(probe, JointState, 'joint_states', STATE_QOS)
    references = TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS)
    controller_status = StatusLog(probe, 'controller', 'controller')
    start_node(ros_context, spinning, PlantNode, namespace, 'plant', mass_scale, mode)
    planner = start_node(ros_context, spinning, PlannerNode, namespace, 'planner', mass_scale,
                         mode)

    wait_until(lambda: states.messages and probe.goal_pub.get_subscription_count(),
               STARTUP_TIMEOUT_S, 'joint_states and a planner on goal')
    # A goal that reaches the planner before /clock does gets a reference stamped from
    # time 0 (see test_nodes_planner.py::test_reference_does_not_start_before_the_sim_clock).
    wait_until(lambda: clock_started(planner), STARTUP_TIMEOUT_S, '/clock to reach the planner')
    probe.goal_pub.publish(goal_message(PAPER_GOAL))
    received = reference_from_message(references.wait_for_count(1, PLAN_TIMEOUT_S))
    # The controller joins late and takes the latched reference. (Started before the plan,
    # its lockstep ping-pong with the plant starves the planning thread of the GIL here.)
    start_node(ros_context, spinning, ControllerNode, namespace, 'controller', mass_scale,
               mode)
    T = received.reference.duration
    end_ns = wait_past_hold(states, received, RUN_TIMEOUT_S)
    seen_at_end = len(controller_status.entries)

    final = state_from_joint_state(first_state_at_or_after(states, end_ns))
    position_error, angle_error = pose_error(final, PAPER_GOAL)
    measured = [state_from_joint_state(msg) for msg in states.messages]
    max_tracking = float(np.max(tracking_errors(measured, received, T)))
    print(f'{mode} mode, mass_scale={mass_scale}: T={T:.6f} s, '
          f'final error {position_error:.3e} m, '
          f'{math.degrees(angle_error):.3e} deg, max tracking error {max_tracking:.3e} m')
    assert position_error <= GOAL_POSITION_TOL_M
    assert angle_error <= GOAL_ANGLE_TOL_RAD

    _, _, values = controller_status.wait_for_value('mode', 'holding', DIAGNOSTICS_TIMEOUT_S,
                                                    since=seen_at_end)
    min_abs_rho = float(values['min_abs_rho'])
    # With robot.g0 = 0, rho is the compensator state xi, the reference's fourth joint.
    planned_min_rho = float(np.min(np.abs(received.reference.value[:, 3])))
    print(f'controller min |rho| = {min_abs_rho:.4e} m/s^2 (plan {planned_min_rho:.4e})')
    assert RHO_MIN_LIMIT <= min_abs_rho
    if mode == 'paper':
        assert min_abs_rho <= RHO_MIN_EXPECTED_BELOW
    assert min_abs_rho == pytest.approx(planned_min_rho, rel=RHO_RELATIVE_TOL)
