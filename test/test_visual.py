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

"""Geometry the visualizer draws (core, no ROS): parts, CP, paths, rate gate, trace."""

import math
from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.model import PPRParameters, PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.visual import (axis_and_cp_paths, cp_positions, planned_paths,
                                        RateGate, RobotGeometry, Shape, Trace)

CONFIG_FILE = Path(__file__).resolve().parents[1] / 'config' / 'ppr.yaml'

UNIFORM_BAR_K = 2.0 / 3.0
TOL = 1e-12
NS = 1_000_000_000
PAPER_START = Pose2D(0.5, 1.0, 0.0)
PAPER_GOAL = Pose2D(1.5, 2.0, math.pi / 4.0)


@pytest.fixture(scope='module')
def geometry():
    """Geometry of the uniform-bar robot of config/ppr.yaml (K = 2/3 m, l3 = 1 m)."""
    return RobotGeometry.of(PPRRobot(PPRParameters.uniform_bar(2.0, 1.5, 1.0, 1.0)))


def test_geometry_takes_K_and_the_link_length_from_the_robot(geometry):
    """K = I / (m d) + d of a uniform bar, l3 as given."""
    assert geometry.K == pytest.approx(UNIFORM_BAR_K, abs=TOL)
    assert geometry.l3 == 1.0


def test_parts_at_a_pose(geometry):
    """Carriages at (x, 0) and (x, y), link centred half-way along theta, CP at K."""
    x, y, theta = 1.5, 2.0, math.pi / 3.0
    parts = {part.name: part for part in geometry.parts((x, y, theta))}
    assert list(parts) == ['x_carriage', 'y_carriage', 'passive_link', 'cp']
    assert parts['x_carriage'].position == pytest.approx((x, 0.0, 0.0))
    assert parts['y_carriage'].position == pytest.approx((x, y, 0.0))
    link = parts['passive_link']
    assert link.position == pytest.approx((x + 0.5 * math.cos(theta),
                                           y + 0.5 * math.sin(theta), 0.0))
    assert link.yaw == theta and link.size[0] == 1.0 and link.shape is Shape.BOX
    cp = parts['cp']
    assert cp.shape is Shape.SPHERE
    assert cp.position == pytest.approx((x + UNIFORM_BAR_K * math.cos(theta),
                                         y + UNIFORM_BAR_K * math.sin(theta), 0.0))
    for part in parts.values():
        assert all(0.0 <= c <= 1.0 for c in part.colour) and len(part.colour) == 4


def test_cp_lies_on_the_link_at_distance_K(geometry):
    """The CP is K from the axis along the link, for any angle."""
    for theta in np.linspace(-math.pi, math.pi, 9):
        q = np.array([0.3, -0.2, theta])
        cp = cp_positions(geometry.K, q)
        offset = cp - q[:2]
        assert np.hypot(*offset) == pytest.approx(geometry.K, abs=TOL)
        assert math.atan2(offset[1], offset[0]) == pytest.approx(
            math.atan2(math.sin(theta), math.cos(theta)), abs=1e-12)


def test_cp_positions_of_many_states_equal_one_at_a_time():
    """(N, 3) in, (N, 2) out, row by row as for one state."""
    q = np.random.default_rng(0).normal(size=(7, 3))
    many = cp_positions(0.4, q)
    assert many.shape == (7, 2)
    for row, cp in zip(q, many):
        assert cp == pytest.approx(cp_positions(0.4, row), abs=TOL)


def test_planned_paths_of_a_real_plan_start_and_end_at_the_task():
    """Axis path from start to goal; CP path is the flat output; stamps start + t."""
    config = load_planner_config(CONFIG_FILE)
    robot = PPRRobot(config.robot)
    table = Planner(config).plan(PAPER_START, PAPER_GOAL).table()
    start_ns = 5 * NS
    paths = planned_paths(robot.K, start_ns, table.t, table.q)
    assert paths.axis.xy[0] == pytest.approx([PAPER_START.x, PAPER_START.y], abs=1e-9)
    assert paths.axis.xy[-1] == pytest.approx([PAPER_GOAL.x, PAPER_GOAL.y], abs=1e-9)
    assert paths.axis.yaw[-1] == pytest.approx(PAPER_GOAL.theta, abs=1e-9)
    assert paths.cp.xy == pytest.approx(cp_positions(robot.K, table.q), abs=TOL)
    assert paths.axis.stamps_ns[0] == start_ns
    assert paths.axis.stamps_ns[-1] == start_ns + round(table.t[-1] * NS)
    assert np.all(np.diff(paths.cp.stamps_ns) > 0)


def test_paths_refuse_a_stamp_count_that_does_not_match():
    """One stamp per state."""
    with pytest.raises(ValueError, match='2 stamps for 3 positions'):
        axis_and_cp_paths(0.5, [0, 1], np.zeros((3, 3)))


def test_rate_gate_lets_one_stamp_per_period_through():
    """20 Hz on 200 Hz stamps: every tenth; a jump back in time starts afresh."""
    gate = RateGate(20.0)
    stamps = [i * 5_000_000 for i in range(41)]
    passed = [s for s in stamps if gate.due(s)]
    assert passed == [0, 50_000_000, 100_000_000, 150_000_000, 200_000_000]
    assert gate.due(10_000_000), 'a stamp before the last one passed is let through'
    assert not gate.due(20_000_000)


def test_rate_gate_refuses_a_non_positive_rate():
    """A rate must be positive."""
    with pytest.raises(ValueError, match='positive'):
        RateGate(0.0)


def test_trace_keeps_the_last_states_and_clears():
    """A bounded history; its paths are those of the kept states."""
    trace = Trace(3)
    for i in range(5):
        trace.append(i * NS, (float(i), 0.0, 0.0))
    paths = trace.paths(0.5)
    assert paths.axis.stamps_ns.tolist() == [2 * NS, 3 * NS, 4 * NS]
    assert paths.axis.xy[:, 0].tolist() == [2.0, 3.0, 4.0]
    assert paths.cp.xy[:, 0].tolist() == [2.5, 3.5, 4.5]
    trace.clear()
    assert trace.paths(0.5).axis.xy.shape == (0, 2)


def test_trace_of_length_zero_keeps_nothing():
    """Length 0 disables the executed paths."""
    trace = Trace(0)
    trace.append(0, (1.0, 2.0, 0.0))
    assert not trace.enabled and trace.paths(0.5).axis.stamps_ns.size == 0


CHAIN_POSES = np.array([[1.0, 0.5, 0.3], [0.6, 0.9, -1.0], [0.8, 0.6, 2.5]])
CHAIN_LINKS = {'rrr': ['link1', 'link2'], 'prr': ['cart', 'arm'], 'rpr': ['turret', 'boom']}


@pytest.fixture(scope='module', params=sorted(CHAIN_LINKS))
def chain(request):
    """Return the name of a preset (config/<name>.yaml) and its ChainRobot."""
    config_file = CONFIG_FILE.parent / f'{request.param}.yaml'
    return request.param, load_planner_config(config_file).chain


def test_chain_geometry_maps_joints_to_the_passive_axis(chain):
    """Joint positions of axis poses (the robot's IK) map back to the same poses."""
    _, robot = chain
    geometry = RobotGeometry.of(robot)
    q = robot.joint_positions(CHAIN_POSES.T).T
    assert geometry.axis_poses(q) == pytest.approx(CHAIN_POSES, abs=1e-12)
    assert geometry.axis_poses(q[0]) == pytest.approx(CHAIN_POSES[0], abs=1e-12)
    assert geometry.K == pytest.approx(robot.K)
    assert geometry.l3 == pytest.approx(2.0 * robot.passive_offset)


def test_chain_arm_runs_from_the_base_through_the_axis_to_the_link_tip(chain):
    """Arm polyline: the joints from the chain's frames, the axis, the tip along theta."""
    _, robot = chain
    geometry = RobotGeometry.of(robot)
    q = robot.joint_positions(CHAIN_POSES.T).T
    points = geometry.arm_points(q)
    assert points.shape == (len(CHAIN_POSES), 4, 2)
    base = robot.description.joints[0].origin[:2]
    assert points[:, 0] == pytest.approx(np.tile(base, (len(CHAIN_POSES), 1)), abs=1e-12)
    assert points[:, 2] == pytest.approx(CHAIN_POSES[:, :2], abs=1e-12)
    direction = np.column_stack([np.cos(CHAIN_POSES[:, 2]), np.sin(CHAIN_POSES[:, 2])])
    assert points[:, 3] == pytest.approx(CHAIN_POSES[:, :2] + geometry.l3 * direction)
    assert geometry.arm_points(q[1]) == pytest.approx(points[1])


def test_chain_parts_are_its_links_the_passive_link_and_the_cp(chain):
    """Parts: one bar per active body, named after its URDF link, then passive link and CP."""
    name, robot = chain
    geometry = RobotGeometry.of(robot)
    q = robot.joint_positions(CHAIN_POSES[0])
    parts = {part.name: part for part in geometry.parts(q)}
    assert list(parts) == CHAIN_LINKS[name] + ['passive_link', 'cp']
    points = geometry.arm_points(q)
    first = parts[CHAIN_LINKS[name][0]]
    assert first.position[:2] == pytest.approx((points[0] + points[1]) / 2.0)
    x, y, theta = CHAIN_POSES[0]
    assert parts['cp'].position == pytest.approx(
        (x + geometry.K * math.cos(theta), y + geometry.K * math.sin(theta), 0.0))
    assert parts['passive_link'].yaw == pytest.approx(theta)


def test_ppr_arm_is_the_x_carriage_the_axis_and_the_link_tip(geometry):
    """The PPR's arm: (x, 0), (x, y), the tip l3 along theta; its axis pose is q itself."""
    q = np.array([1.5, 2.0, math.pi / 3.0])
    points = geometry.arm_points(q)
    assert points == pytest.approx(np.array([[1.5, 0.0], [1.5, 2.0],
                                             [1.5 + 0.5, 2.0 + math.sqrt(3.0) / 2.0]]))
    assert geometry.axis_poses(q) == pytest.approx(q)


def test_chain_paths_come_from_joint_positions(chain):
    """Paths of joint positions: the passive axis and the CP K along the link angle."""
    _, robot = chain
    geometry = RobotGeometry.of(robot)
    q = robot.joint_positions(CHAIN_POSES.T).T
    stamps = np.arange(len(CHAIN_POSES), dtype=np.int64) * NS
    paths = geometry.paths(stamps, q)
    assert paths.axis.xy == pytest.approx(CHAIN_POSES[:, :2], abs=1e-12)
    assert paths.cp.xy == pytest.approx(cp_positions(geometry.K, CHAIN_POSES), abs=1e-12)
    trace = Trace(10)
    for stamp, row in zip(stamps, q):
        trace.append(stamp, row)
    assert trace.paths(geometry.K, geometry).axis.xy == pytest.approx(paths.axis.xy)
