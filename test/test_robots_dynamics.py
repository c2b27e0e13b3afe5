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
Tests of the chain kinematics and dynamics, against MuJoCo and by differences.

MuJoCo compiles the same URDF file (visual geometry discarded, joint limits
disabled so that random states feel no limit force, in-plane gravity along
-y): ``mj_inverse`` and the project's inverse dynamics agree to 1e-9 on
random states, and so do the forward dynamics. Kinematics are checked by
round trips (IK of FK on both branches) and finite differences.
"""

from pathlib import Path
import re

import numpy as np
import pytest

from xr_planner_ros.core.robots import ChainRobot, load_chain_description
from xr_planner_ros.core.robots.urdf import JointKind

mujoco = pytest.importorskip('mujoco', reason='mujoco is a test dependency (pip install mujoco)')

URDF = Path(__file__).resolve().parents[1] / 'urdf'
PRESETS = ('ppr', 'rrr', 'prr', 'rpr')
SEED = 1213
STATES = 30
GRAVITY = 9.81 * 0.5
DYNAMICS_TOL = 1e-9
STEP = 1e-6


def mujoco_model(path, g0=0.0):
    """Compile a URDF file in MuJoCo: no visuals, no joint limits, gravity (0, -g0)."""
    text = Path(path).read_text(encoding='utf-8')
    text = re.sub(r'(<robot [^>]*>)', r'\1<mujoco><compiler discardvisual="true"/></mujoco>',
                  text, count=1)
    model = mujoco.MjModel.from_xml_string(text)
    model.opt.gravity[:] = (0.0, -g0, 0.0)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_LIMIT
    return model


def random_states(rng, count=STATES):
    """Random joint positions, rates and accelerations, ``(3, count)`` each."""
    q = rng.uniform(-1.5, 1.5, (3, count))
    return q, rng.uniform(-2.0, 2.0, (3, count)), rng.uniform(-5.0, 5.0, (3, count))


@pytest.mark.parametrize('name', PRESETS)
@pytest.mark.parametrize('g0', [0.0, GRAVITY])
def test_inverse_dynamics_agrees_with_mujoco(name, g0):
    """Compare M q'' + h with mj_inverse's qfrc_inverse on random states."""
    model = mujoco_model(URDF / f'{name}.urdf', g0)
    data = mujoco.MjData(model)
    chain = ChainRobot(load_chain_description(URDF / f'{name}.urdf'), g0=g0).chain
    q, qd, qdd = random_states(np.random.default_rng(SEED))
    ours = chain.inverse_dynamics(q, qd, qdd)
    for k in range(q.shape[1]):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[:, k], qd[:, k], qdd[:, k]
        mujoco.mj_inverse(model, data)
        np.testing.assert_allclose(ours[:, k], data.qfrc_inverse, rtol=0.0,
                                   atol=DYNAMICS_TOL)


@pytest.mark.parametrize('name', PRESETS)
def test_forward_dynamics_agrees_with_mujoco(name):
    """Compare joint accelerations under random active efforts (passive joint free)."""
    model = mujoco_model(URDF / f'{name}.urdf', GRAVITY)
    data = mujoco.MjData(model)
    chain = ChainRobot(load_chain_description(URDF / f'{name}.urdf'), g0=GRAVITY).chain
    rng = np.random.default_rng(SEED + 1)
    q, qd, _ = random_states(rng)
    effort = rng.uniform(-10.0, 10.0, (2, q.shape[1]))
    ours = chain.forward_dynamics(q, qd, effort)
    for k in range(q.shape[1]):
        data.qpos[:], data.qvel[:] = q[:, k], qd[:, k]
        data.qfrc_applied[:] = (effort[0, k], effort[1, k], 0.0)
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(ours[:, k], data.qacc, rtol=0.0, atol=DYNAMICS_TOL)
    mass = chain.mass_matrix(q[:, 0])
    np.testing.assert_allclose(mass, mass.T, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(mass) > 0.0)


def on_branch(robot, rng, count=STATES):
    """Random active joint positions (any, ranges ignored) on the robot's branch."""
    q = np.where(np.array([[k == 'R'] for k in robot.kinds]),
                 rng.uniform(-np.pi, np.pi, (2, count)), rng.uniform(-2.0, 2.0, (2, count)))
    det = np.linalg.det(np.moveaxis(robot.chain.jacobian(q), (0, 1), (-2, -1)))
    keep = (np.sign(det) == robot.branch) & (np.abs(det) > 0.05)
    return q[:, keep]


@pytest.mark.parametrize('name', PRESETS)
@pytest.mark.parametrize('branch', [1, -1])
def test_inverse_kinematics_inverts_forward_kinematics(name, branch):
    """IK of FK gives the joints back on their branch (revolute angles modulo a turn)."""
    robot = ChainRobot(load_chain_description(URDF / f'{name}.urdf'), branch=branch)
    q = on_branch(robot, np.random.default_rng(SEED + 2), 200)
    if name == 'ppr':
        q = np.random.default_rng(SEED).uniform(-1.0, 3.0, (2, 50))
    assert q.shape[1] > 20
    k = robot.chain.axis_position(q)
    solved = robot.inverse_kinematics(k[0], k[1])
    assert np.all(solved.reach <= 1.0 + 1e-12)
    error = solved.position - q
    for i, kind in enumerate(robot.kinds):
        if kind == 'R':
            error[i] = np.remainder(error[i] + np.pi, 2.0 * np.pi) - np.pi
    np.testing.assert_allclose(error, 0.0, atol=1e-9)


def test_out_of_reach_gives_nan_and_a_reach_above_one():
    """An axis position beyond the arm's length has no joints."""
    robot = ChainRobot(load_chain_description(URDF / 'rrr.urdf'))
    solved = robot.inverse_kinematics(np.array([2.5, 0.5]), np.array([0.0, 0.0]))
    assert np.isnan(solved.position[:, 0]).all() and solved.reach[0] > 1.0
    assert np.isfinite(solved.position[:, 1]).all() and solved.reach[1] <= 1.0


@pytest.mark.parametrize('name', PRESETS)
def test_jacobian_and_jdot_qdot_match_finite_differences(name):
    """Central differences of k(q) and of J(q) q' along q'."""
    robot = ChainRobot(load_chain_description(URDF / f'{name}.urdf'))
    chain = robot.chain
    rng = np.random.default_rng(SEED + 3)
    q, qd = rng.uniform(-1.0, 1.0, (2, 10)) + 0.5, rng.uniform(-2.0, 2.0, (2, 10))
    jac = chain.jacobian(q)
    for j in range(2):
        step = np.zeros_like(q)
        step[j] = STEP
        diff = (chain.axis_position(q + step) - chain.axis_position(q - step)) / (2 * STEP)
        np.testing.assert_allclose(jac[:, j], diff, atol=1e-8)

    def rate(qq):
        return np.einsum('ij...,j...->i...', chain.jacobian(qq), qd)
    diff = (rate(q + STEP * qd) - rate(q - STEP * qd)) / (2 * STEP)
    np.testing.assert_allclose(chain.jdot_qdot(q, qd), diff, atol=1e-7)


@pytest.mark.parametrize('name', PRESETS)
def test_axis_coordinates_give_the_joint_space_motion_and_torques(name):
    """From (x, y, theta) and derivatives: joint rates, accelerations, efforts, residual."""
    robot = ChainRobot(load_chain_description(URDF / f'{name}.urdf'), g0=GRAVITY)
    chain = robot.chain
    rng = np.random.default_rng(SEED + 4)
    qa = on_branch(robot, rng, 100)
    count = qa.shape[1]
    q = np.concatenate([qa, rng.uniform(-3.0, 3.0, (1, count))])
    qd, qdd = rng.uniform(-2.0, 2.0, (3, count)), rng.uniform(-5.0, 5.0, (3, count))
    jac = chain.jacobian(qa)
    k = chain.axis_position(qa)
    kd = np.einsum('ij...,j...->i...', jac, qd[:2])
    kdd = np.einsum('ij...,j...->i...', jac, qdd[:2]) + chain.jdot_qdot(qa, qd[:2])
    revolute = [i for i, j in enumerate(chain.joints) if j.kind is JointKind.REVOLUTE]
    theta_d = sum(chain.joints[i].sign * qd[i] for i in revolute)
    theta_dd = sum(chain.joints[i].sign * qdd[i] for i in revolute)
    axis = (np.stack([k[0], k[1], chain.passive_angle(q)]), np.stack([kd[0], kd[1], theta_d]),
            np.stack([kdd[0], kdd[1], theta_dd]))
    motion = robot.motion(*axis)
    np.testing.assert_allclose(motion.velocity, qd[:2], atol=1e-9)
    np.testing.assert_allclose(motion.acceleration, qdd[:2], atol=1e-8)
    reference = chain.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(motion.effort, reference[:2], atol=1e-8)
    np.testing.assert_allclose(motion.passive_residual, reference[2], atol=1e-9)
    positions, rates, _ = robot.joint_states(*axis)
    wrapped = np.remainder(positions[2] - q[2] + np.pi, 2 * np.pi) - np.pi
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)
    np.testing.assert_allclose(rates, qd, atol=1e-9)
