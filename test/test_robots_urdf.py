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
Tests of the URDF reader: what it builds and what it rejects, with the reason.

The PPR robot read from ``urdf/ppr.urdf`` must equal today's
:class:`PPRRobot` of ``config/ppr.yaml``: the same model numbers, forces,
constraint names and plan (T* = 16.284870 s).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.core.constraints import ConstraintChecker
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.robots import ChainRobot, load_chain_description, UrdfError

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / 'urdf'
PPR_CONFIG = ROOT / 'config' / 'ppr.yaml'
RRR_TEXT = (URDF / 'rrr.urdf').read_text(encoding='utf-8')
PAPER_T = 16.284870
SEED = 1212
ATOL = 1e-12


def rrr_with(old, new, count=1):
    """Return the RRR URDF text with one edit (the edit must apply)."""
    assert old in RRR_TEXT, old
    return RRR_TEXT.replace(old, new, count)


def test_ppr_urdf_gives_the_numbers_of_the_ppr_model():
    """Check K, masses and inertia of urdf/ppr.urdf against PPRRobot of config/ppr.yaml."""
    config = load_planner_config(PPR_CONFIG)
    ppr = PPRRobot(config.robot)
    chain = ChainRobot(load_chain_description(URDF / 'ppr.urdf'))
    assert chain.K == ppr.K
    assert chain.description.kinds == 'PPR'
    bodies = chain.description.bodies
    assert sum(b.mass for b in bodies) == ppr.mx
    assert bodies[2].mass * chain.passive_offset == ppr.md
    assert bodies[2].inertia + bodies[2].mass * chain.passive_offset ** 2 == ppr.inertia
    assert chain.joint_names == ppr.joint_names
    assert chain.effort_labels == ('force', 'force')
    assert chain.extra_constraints == ()


def test_ppr_urdf_gives_the_forces_of_the_ppr_model():
    """Compare forces and passive residual on random states (to round-off)."""
    config = load_planner_config(PPR_CONFIG)
    ppr = PPRRobot(config.robot)
    chain = ChainRobot(load_chain_description(URDF / 'ppr.urdf'))
    rng = np.random.default_rng(SEED)
    q, qd, qdd = (rng.uniform(-2.0, 2.0, (3, 40)) for _ in range(3))
    ours, theirs = chain.inverse_dynamics(q, qd, qdd), ppr.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(ours.forces, theirs.forces, rtol=0.0, atol=ATOL)
    np.testing.assert_allclose(ours.passive_residual, theirs.passive_residual, atol=ATOL)


def test_ppr_urdf_plans_the_paper_task_as_today():
    """Plan the paper task from urdf/ppr.urdf: same T*, names, binding and margins."""
    today = load_planner_config(PPR_CONFIG)
    from_urdf = load_planner_config(PPR_CONFIG, ['robot.urdf_file=' + str(URDF / 'ppr.urdf')])
    assert isinstance(from_urdf.chain, ChainRobot)
    a = Planner(today).plan(today.start, today.goal).result
    b = Planner(from_urdf).plan(from_urdf.start, from_urdf.goal).result
    assert f'{a.T:.6f}' == f'{b.T:.6f}' == f'{PAPER_T:.6f}'
    assert a.binding_constraint == b.binding_constraint == 'force_x'
    assert list(a.margins) == list(b.margins)
    for name in a.margins:
        assert b.margins[name] == pytest.approx(a.margins[name], abs=1e-9), name


def test_ppr_urdf_limits_come_from_the_urdf_and_the_parameters():
    """Ranges, velocity and effort from <limit>, accelerations from limits.joint_acceleration."""
    config = load_planner_config(PPR_CONFIG, ['robot.urdf_file=' + str(URDF / 'ppr.urdf'),
                                              'limits.joint_acceleration=[12, 13]'])
    lim = config.limits
    assert lim.position_min == (-1.0, -1.0) and lim.position_max == (3.0, 3.0)
    assert lim.velocity == (4.0, 4.0) and lim.force == (60.0, 60.0)
    assert lim.acceleration == (12.0, 13.0)


def test_the_rrr_preset_is_the_issues_robot():
    """Check link lengths, masses, K and limits of urdf/rrr.urdf."""
    chain = load_chain_description(URDF / 'rrr.urdf')
    assert chain.kinds == 'RRR'
    j1, j2, j3 = chain.joints
    assert j1.origin == (0.0, 0.0, 0.0) and j2.origin[:2] == (1.0, 0.0)
    assert j3.origin[:2] == (1.0, 0.0) and not j3.active
    assert [b.mass for b in chain.bodies] == [2.0, 1.5, 1.0]
    assert chain.bodies[0].inertia == pytest.approx(2.0 / 12.0)
    assert chain.bodies[1].inertia == pytest.approx(1.5 / 12.0)
    assert chain.K == pytest.approx(2.0 / 3.0, abs=1e-15)
    assert (j1.effort, j2.effort, j1.velocity, j2.velocity) == (10.0, 5.0, 3.0, 3.0)
    assert (j2.lower, j2.upper) == pytest.approx((0.05, math.pi - 0.05))


def test_fixed_links_are_merged_into_their_body():
    """A tool fixed to the passive link moves its centre of mass and raises its inertia."""
    tool = ('<link name="tool"><inertial><origin xyz="0 0 0"/><mass value="0.5"/>'
            '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.01"/></inertial></link>'
            '<joint name="tool_mount" type="fixed"><parent link="passive_link"/>'
            '<child link="tool"/><origin xyz="1.0 0 0" rpy="0 0 0.3"/></joint>'
            '<link name="frame_only"/><joint name="marker" type="fixed">'
            '<parent link="link1"/><child link="frame_only"/></joint></robot>')
    chain = load_chain_description(rrr_with('</robot>', tool))
    body = chain.bodies[2]
    assert body.mass == pytest.approx(1.5)
    assert body.com == pytest.approx(((0.5 + 0.5) / 1.5, 0.0))
    d = 2.0 / 3.0
    expected = 1.0 / 12.0 + 1.0 * (0.5 - d) ** 2 + 0.01 + 0.5 * (1.0 - d) ** 2
    assert body.inertia == pytest.approx(expected, rel=1e-12)
    assert chain.K == pytest.approx((expected + 1.5 * d ** 2) / (1.5 * d), rel=1e-12)
    assert chain.bodies[0].mass == 2.0


def test_a_revolute_axis_along_minus_z_flips_the_joint_sign():
    """An axis 0 0 -1 is accepted; the planning angle stays the link's direction."""
    chain = load_chain_description(rrr_with('<axis xyz="0 0 1"/>', '<axis xyz="0 0 -1"/>'))
    assert chain.joints[0].sign == -1.0


@pytest.mark.parametrize('old, new, reason', [
    ('<limit effort="0.0" velocity="1000.0"/>', '<limit effort="2.0" velocity="1000.0"/>',
     'a third active joint: theta'),
    ('<limit lower="0.05" upper="3.091592653589793" velocity="3.0" effort="5.0"/>',
     '<limit lower="0.05" upper="3.091592653589793" velocity="3.0" effort="0.0"/>',
     'passive joint q2 is not the last joint'),
    ('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', 'revolute joint q1: axis'),
    ('<axis xyz="0 0 1"/>', '<axis xyz="0 0.6 0.8"/>', 'is not along z'),
    ('<origin xyz="1.0 0 0" rpy="0 0 0"/>', '<origin xyz="1.0 0 0" rpy="0.2 0 0"/>',
     'joint q2 origin rotates out of the x-y plane'),
    ('<mass value="1.5"/>', '<mass value="0.0"/>', 'link link2 has no mass'),
    ('<limit effort="0.0" velocity="1000.0"/>', '', 'joint theta has no <limit effort'),
])
def test_not_a_planar_chain_is_rejected_with_the_reason(old, new, reason):
    """Reject a URDF that is not two active joints and a passive revolute one."""
    with pytest.raises(UrdfError, match=reason.replace('(', r'\(')):
        load_chain_description(rrr_with(old, new))


def test_a_missing_inertial_block_is_rejected():
    """A link moved by a joint needs its <inertial>."""
    start = RRR_TEXT.index('<link name="link2">')
    end = RRR_TEXT.index('</link>', start) + len('</link>')
    text = RRR_TEXT[:start] + '<link name="link2"/>' + RRR_TEXT[end:]
    with pytest.raises(UrdfError, match='link link2 .* has no <inertial> block'):
        load_chain_description(text)


def test_a_prismatic_axis_out_of_the_plane_is_rejected():
    """A prismatic axis with a z component leaves the plane."""
    text = (URDF / 'ppr.urdf').read_text(encoding='utf-8').replace(
        '<axis xyz="0 1 0"/>', '<axis xyz="0 1 1"/>')
    with pytest.raises(UrdfError, match='prismatic joint y: axis .* out of the x-y plane'):
        load_chain_description(text)


def test_a_passive_link_without_offset_is_rejected():
    """K needs the passive link's centre of mass off its axis."""
    text = RRR_TEXT.replace('<origin xyz="0.5 0 0" rpy="0 0 0"/>\n      <mass value="1.0"/>',
                            '<origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="1.0"/>')
    with pytest.raises(UrdfError, match='no centre of percussion'):
        load_chain_description(text)


def test_a_revolute_joint_on_the_passive_axis_is_rejected():
    """An active joint that cannot move the axis makes det J = 0 everywhere."""
    text = rrr_with('<origin xyz="1.0 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>\n'
                    '    <limit effort="0.0"',
                    '<origin xyz="0 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>\n'
                    '    <limit effort="0.0"')
    with pytest.raises(ValueError, match='cannot move the passive axis'):
        ChainRobot(load_chain_description(text))


def test_unreadable_input_is_rejected_with_the_reason(tmp_path):
    """A missing file, broken XML and a missing urdf_file say what is wrong."""
    with pytest.raises(UrdfError, match='cannot read URDF'):
        load_chain_description(tmp_path / 'missing.urdf')
    with pytest.raises(UrdfError, match='cannot be parsed'):
        load_chain_description('<robot name="x"><link name="a">')
    with pytest.raises(ValueError, match="robot.urdf_file 'nowhere.urdf' not found"):
        load_planner_config(None, ['robot.urdf_file=nowhere.urdf'])


def test_robot_description_text_wins_over_the_file():
    """The ROS robot_description string is used when set."""
    config = load_planner_config(PPR_CONFIG, ['robot.urdf_file=urdf/ppr.urdf',
                                              'robot_description=' + RRR_TEXT])
    assert config.chain.description.kinds == 'RRR'


def test_chain_constraints_are_named_after_the_urdf_joints():
    """Positions, rates, efforts by joint name and kind; then reachability, singularity, rho."""
    config = load_planner_config(ROOT / 'config' / 'rrr.yaml')
    planner = Planner(config)
    checker = ConstraintChecker(planner.robot, planner.task(config.start, config.goal),
                                config.limits)
    assert checker.names == (
        'position_q1', 'position_q2', 'velocity_q1', 'velocity_q2', 'acceleration_q1',
        'acceleration_q2', 'torque_q1', 'torque_q2', 'reachability', 'singularity', 'rho')
    prr = load_planner_config(ROOT / 'config' / 'prr.yaml')
    assert Planner(prr).checker(Planner(prr).task(prr.start, prr.goal)).names[6:8] == (
        'force_q1', 'torque_q2')
