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
The reference of a URDF chain: the chain's own joints plus ``xi``.

The conversion is checked without a node (the PPR message is unchanged
when its joint names are passed), then the planner node, given
``robot.urdf_file``, plans the RRR preset's task and publishes a
``JointTrajectory`` with the URDF's joint names.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from test_nodes_planner import PLAN_TIMEOUT_S, start_planner  # noqa: F401 (fixture)

from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.nodes.conversions import duration_s, reference_message

ROOT = Path(__file__).resolve().parents[1]
RRR_CONFIG = ROOT / 'config' / 'rrr.yaml'
RRR_T = 8.156111
T_TOL_S = 1e-5


def table_of(config_path):
    """Plan a preset's task; return its robot and sampled table."""
    config = load_planner_config(config_path)
    plan = Planner(config).plan(config.start, config.goal)
    return plan.robot, plan.table()


def test_the_ppr_reference_is_unchanged_by_its_joint_names():
    """Passing x, y, theta gives the message of today's PPR reference."""
    robot, table = table_of(ROOT / 'config' / 'ppr.yaml')
    plain = reference_message(table, 0, 'world')
    named = reference_message(table, 0, 'world', robot.joint_names)
    assert list(named.joint_names) == list(plain.joint_names) == ['x', 'y', 'theta', 'xi']
    assert [list(p.positions) for p in named.points] == [list(p.positions) for p in plain.points]
    assert [list(p.effort) for p in named.points] == [list(p.effort) for p in plain.points]


def test_a_chain_reference_carries_its_joints_and_xi():
    """Joints q1, q2, theta (passive, relative) and xi; efforts of the active joints."""
    robot, table = table_of(RRR_CONFIG)
    msg = reference_message(table, 0, 'world', robot.joint_names)
    assert list(msg.joint_names) == ['q1', 'q2', 'theta', 'xi']
    positions = np.array([p.positions for p in msg.points])
    np.testing.assert_allclose(positions[:, :3], table.joints)
    np.testing.assert_allclose(positions[:, 3], table.xi)
    axis = robot.chain.axis_position(positions[:, :2].T)
    np.testing.assert_allclose(axis.T, table.q[:, :2], atol=1e-9)
    efforts = np.array([p.effort for p in msg.points])
    np.testing.assert_allclose(efforts[:, :2], table.forces)
    assert np.all(efforts[:, 2:] == 0.0)
    rates = np.array([p.velocities for p in msg.points])
    np.testing.assert_allclose(rates[:, :3], table.joint_rates)


def test_the_planner_node_publishes_the_chains_reference(start_planner):  # noqa: F811
    """The node plans the RRR task from robot.urdf_file; the reference uses its joints."""
    config = load_planner_config(RRR_CONFIG)
    rig = start_planner('chain_reference', {
        'robot.urdf_file': str(ROOT / 'urdf' / 'rrr.urdf'),
        'optimizer.passive_winding': 'any',
        'task.start': [config.start.x, config.start.y, config.start.theta]})
    rig.send_goal((config.goal.x, config.goal.y, config.goal.theta))
    msg = rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    assert list(msg.joint_names) == ['q1', 'q2', 'theta', 'xi']
    assert duration_s(msg.points[-1].time_from_start) == pytest.approx(RRR_T, abs=T_TOL_S)
    robot = Planner(config).robot
    end = robot.chain.axis_position(np.array(msg.points[-1].positions[:2]))
    assert math.hypot(end[0] - config.goal.x, end[1] - config.goal.y) < 1e-9


def test_reference_times_increase_at_nanosecond_resolution():
    """Two samples of the RPR plan 5e-14 s apart: the message keeps one of them."""
    _, table = table_of(ROOT / 'config' / 'rpr.yaml')
    msg = reference_message(table, 0, 'world', ('q1', 'q2', 'theta'))
    stamps = [p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
              for p in msg.points]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert table.t.size - len(msg.points) == int(np.sum(np.diff(table.t) < 1e-9))


def test_the_ppr_reference_keeps_every_sample():
    """The paper's plan has no samples closer than a nanosecond: all of them are sent."""
    _, table = table_of(ROOT / 'config' / 'ppr.yaml')
    assert len(reference_message(table, 0, 'world').points) == table.t.size


def test_the_planner_node_refuses_a_goal_out_of_the_arms_reach(start_planner):  # noqa: F811
    """A goal the RRR arm cannot reach gets the reason on /diagnostics and no reference."""
    config = load_planner_config(RRR_CONFIG)
    rig = start_planner('chain_out_of_reach', {
        'robot.urdf_file': str(ROOT / 'urdf' / 'rrr.urdf'),
        'optimizer.passive_winding': 'any',
        'task.start': [config.start.x, config.start.y, config.start.theta]})
    rig.send_goal((5.0, 5.0, 0.0))
    level, message, values = rig.status.wait_for(
        lambda level, message, values: values.get('state') in ('refused', 'failed'),
        PLAN_TIMEOUT_S, 'the out-of-reach goal to be refused')
    assert "out of the arm's reach" in message, message
    assert rig.references.messages == []
