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
Planning for the URDF chains: the presets, the search methods, the outputs.

Certified values (scan, step 0.02 s, boundaries to 1e-6 s) are the presets'
minimum T; the 20-seed PSO figures are measured by bench/bench_chains.py
(a few seeds here). A MuJoCo open-loop replay of a plan's torques (the same
URDF, RK4 at 1 ms, each step holding the torque of its midpoint) ends at
the goal, and the passive residual of every plan stays at round-off.
"""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.cli import main
from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'
# Certified minimum T [s], its binding constraint and net turns, per preset.
CERTIFIED = {
    'rrr': (8.156111, 'torque_q1', -1),
    'prr': (20.255383, 'position_q2', 1),
    'rpr': (6.990214, 'torque_q1', -1),
}
SCAN_TOL = 1e-6
PSO_TOL = 1e-5
PSO_SEEDS = (0, 1, 2)
REPLAY_STEP = 1e-3
REPLAY_TOL = 1e-4
RESIDUAL_TOL = 1e-10


@pytest.fixture(scope='module')
def planners():
    """One planner per preset (config/<name>.yaml)."""
    return {name: Planner(load_planner_config(CONFIG / f'{name}.yaml')) for name in CERTIFIED}


@pytest.fixture(scope='module')
def pso_plans(planners):
    """Plan every preset with PSO (seed 0)."""
    return {name: p.plan(p.config.start, p.config.goal) for name, p in planners.items()}


@pytest.mark.parametrize('name', sorted(CERTIFIED))
def test_scan_certifies_the_preset_minimum(planners, name):
    """The dense scan's first feasible boundary, its binding constraint and turns."""
    planner = planners[name]
    result = planner.plan(planner.config.start, planner.config.goal, method='scan').result
    T, binding, turns = CERTIFIED[name]
    assert result.feasible
    assert result.T == pytest.approx(T, abs=SCAN_TOL)
    assert (result.binding_constraint, result.turns) == (binding, turns)


@pytest.mark.parametrize('name', sorted(CERTIFIED))
def test_pso_reaches_the_certified_minimum(planners, name):
    """PSO ends within 1e-5 s of the certified T for a few seeds."""
    planner = planners[name]
    for seed in PSO_SEEDS:
        result = planner.plan(planner.config.start, planner.config.goal,
                              rng=np.random.default_rng(seed)).result
        assert result.feasible, (seed, result.message)
        assert abs(result.T - CERTIFIED[name][0]) <= PSO_TOL, seed


def test_rrr_exact_winding_has_no_feasible_T_and_says_why(planners):
    """Without the whole turn of the passive link no T in [1, 60] s is feasible."""
    planner = planners['rrr']
    for method in ('pso', 'scan'):
        result = planner.plan(planner.config.start, planner.config.goal, method=method,
                              winding='exact').result
        assert not result.feasible and math.isnan(result.T)
        assert result.message.startswith(f'{method}: infeasible (closest attempt T=')
    assert 'exact winding requires 0' in planner.plan(
        planner.config.start, planner.config.goal, winding='exact').result.message


def test_other_paper_methods_and_fast_mode_plan_the_rrr(planners):
    """DE finds the certified T; SQP stops at a local optimum; fast mode is faster."""
    planner = planners['rrr']
    start, goal = planner.config.start, planner.config.goal
    de = planner.plan(start, goal, method='evolutionary').result
    assert de.feasible and abs(de.T - CERTIFIED['rrr'][0]) <= PSO_TOL
    sqp = planner.plan(start, goal, method='sqp').result
    assert sqp.feasible and sqp.T >= CERTIFIED['rrr'][0] - PSO_TOL
    fast = planner.plan(start, goal, mode='fast')
    assert fast.result.feasible and fast.result.T < CERTIFIED['rrr'][0]
    assert np.abs(fast.table().passive_residual).max() < RESIDUAL_TOL
    exact = planner.plan(start, goal, T=10.0).result
    assert exact.feasible and exact.binding_constraint in exact.margins


@pytest.mark.parametrize('name', sorted(CERTIFIED))
def test_the_passive_residual_stays_at_round_off(pso_plans, name):
    """The planned torques need no torque at the passive joint."""
    table = pso_plans[name].table()
    assert np.abs(table.passive_residual).max() < RESIDUAL_TOL
    assert np.all(np.isfinite(table.joints))


def replay_end(plan, urdf_path, step=REPLAY_STEP):
    """Replay a plan's torques open loop in MuJoCo; return the passive axis at T."""
    mujoco = pytest.importorskip('mujoco', reason='mujoco is a test dependency')
    from test_robots_dynamics import mujoco_model
    model = mujoco_model(urdf_path, plan.robot.g0)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    steps = int(math.ceil(plan.result.T / step))
    model.opt.timestep = plan.result.T / steps
    data = mujoco.MjData(model)
    data.qpos[:] = plan.robot.joint_positions(plan.task.start.as_array()[:, None])[:, 0]
    efforts = plan.evaluate((np.arange(steps) + 0.5) * model.opt.timestep).forces
    for effort in efforts:
        data.qfrc_applied[:] = (effort[0], effort[1], 0.0)
        mujoco.mj_step(model, data)
    mujoco.mj_kinematics(model, data)
    return data.xpos[model.body(plan.robot.description.bodies[2].name).id][:2]


@pytest.mark.parametrize('name', sorted(CERTIFIED))
def test_mujoco_replay_of_the_torques_ends_at_the_goal(pso_plans, name):
    """Open loop, the planned torques bring MuJoCo's arm to the goal within 1e-4 m."""
    plan = pso_plans[name]
    end = replay_end(plan, ROOT / 'urdf' / f'{name}.urdf')
    goal = plan.task.goal
    assert math.hypot(end[0] - goal.x, end[1] - goal.y) < REPLAY_TOL


# Someone else's RRR: other lengths, masses and limits; its own names; a world
# link and a tool fixed to the last link; link frames turned by a yaw; the
# elbow axis along -z.
OTHER_RRR = '''<?xml version="1.0"?>
<robot name="other_arm">
  <link name="world"/>
  <link name="pedestal"/>
  <joint name="world_to_pedestal" type="fixed">
    <parent link="world"/><child link="pedestal"/>
    <origin xyz="0.1 -0.05 0.3" rpy="0 0 0.4"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.6 0 0"/><mass value="2.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/></inertial>
  </link>
  <link name="forearm">
    <inertial><origin xyz="0.35 0.02 0"/><mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.07" iyz="0" izz="0.07"/></inertial>
  </link>
  <link name="pendulum">
    <inertial><origin xyz="0.3 0 0"/><mass value="0.7"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <link name="tip_mass">
    <inertial><origin xyz="0 0 0"/><mass value="0.2"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="pedestal"/><child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 -0.4"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" velocity="2.5" effort="15.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="1.2 0 0" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-3.0" upper="-0.1" velocity="2.5" effort="8.0"/>
  </joint>
  <joint name="free_joint" type="continuous">
    <parent link="forearm"/><child link="pendulum"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="0" velocity="100"/>
  </joint>
  <joint name="tip_mount" type="fixed">
    <parent link="pendulum"/><child link="tip_mass"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
  </joint>
</robot>
'''


def test_someone_elses_urdf_plans_without_code_changes(tmp_path, capsys):
    """Plan with xr-plan on a URDF file of other geometry, check torques in MuJoCo."""
    path = tmp_path / 'other_arm.urdf'
    path.write_text(OTHER_RRR, encoding='utf-8')
    csv_path = tmp_path / 'plan.csv'
    # The elbow turns about -z with a negative range: its branch has det J < 0.
    overrides = [f'robot.urdf_file={path}', 'robot.branch=-1']
    code = main(['--config', str(CONFIG / 'rrr.yaml'), '--set', overrides[0], '--set',
                 overrides[1], '--start', '1.3', '0.4', '0', '--goal', '0.5', '1.3', '30',
                 '--json', '--csv', str(csv_path)])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0, doc['message']
    assert doc['robot']['type'] == 'RRR'
    assert doc['robot']['joints'] == ['shoulder', 'elbow', 'free_joint']
    assert {'torque_shoulder', 'torque_elbow', 'reachability'} <= set(doc['margins'])
    planner = Planner(load_planner_config(CONFIG / 'rrr.yaml', overrides))
    with open(csv_path, encoding='utf-8') as stream:
        rows = list(csv.DictReader(stream))
    for row in rows[::50]:
        q = np.array([float(row['joint_shoulder']), float(row['joint_elbow'])])
        axis = planner.robot.chain.axis_position(q)
        assert axis == pytest.approx([float(row['x']), float(row['y'])], abs=1e-9)
        assert -3.0 <= q[1] <= -0.1
    plan = planner.plan(Pose2D(1.3, 0.4, 0.0), Pose2D(0.5, 1.3, math.radians(30.0)))
    assert plan.result.feasible and plan.result.T == pytest.approx(doc['T'], abs=1e-12)
    assert np.abs(plan.table().passive_residual).max() < RESIDUAL_TOL
    end = replay_end(plan, path)
    assert math.hypot(end[0] - 0.5, end[1] - 1.3) < REPLAY_TOL


def test_xr_plan_writes_the_chains_joint_columns(tmp_path, capsys):
    """CSV: joint columns of the URDF names; they map to the passive-axis columns."""
    csv_path = tmp_path / 'rrr.csv'
    assert main(['--config', str(CONFIG / 'rrr.yaml'), '--csv', str(csv_path)]) == 0
    assert 'binding: torque_q1' in capsys.readouterr().out
    with open(csv_path, encoding='utf-8') as stream:
        reader = csv.reader(stream)
        header = next(reader)
        rows = np.array([[float(v) for v in row] for row in reader])
    joints = [f'joint_{n}{s}' for s in ('', '_dot', '_ddot') for n in ('q1', 'q2', 'theta')]
    assert header[-9:] == joints
    column = {name: rows[:, i] for i, name in enumerate(header)}
    assert np.all(np.diff(column['joint_q1']) < 0.1)
    q2 = column['joint_q2']
    assert np.all((q2 >= 0.05 - 1e-9) & (q2 <= math.pi - 0.05 + 1e-9))
    theta = column['joint_q1'] + q2 + column['joint_theta']
    np.testing.assert_allclose(theta, column['theta'], atol=1e-9)
    assert np.abs(column['f1']).max() <= 10.0 + 1e-6


def test_a_goal_out_of_reach_is_rejected_by_name(capsys):
    """An end pose the arm cannot reach is infeasible with binding 'reachability'."""
    code = main(['--config', str(CONFIG / 'rrr.yaml'), '--goal', '2.5', '0', '0', '--json'])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1
    assert doc['binding_constraint'] == 'reachability'
    assert 'out of the arm\'s reach' in doc['message']


def test_xr_plan_draws_the_chains_figures(tmp_path, capsys):
    """--plot writes every figure for a chain: joints, efforts with limits, arm path."""
    pytest.importorskip('matplotlib', reason='the figures need matplotlib')
    assert main(['--config', str(CONFIG / 'rpr.yaml'), '--plot', str(tmp_path)]) == 0
    capsys.readouterr()
    names = {'positions.png', 'velocities.png', 'accelerations.png', 'forces.png',
             'passive_link_path.png', 'compare_forces.png', 'compare_link_path.png'}
    assert names <= {p.name for p in tmp_path.iterdir()}
    for name in names:
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_the_singularity_margin_is_a_constraint(planners):
    """|det J| >= singularity_min raises the minimum T, reported as 'singularity'."""
    config = load_planner_config(CONFIG / 'rrr.yaml', ['limits.singularity_min=0.5'])
    planner = Planner(config)
    result = planner.plan(config.start, config.goal).result
    assert result.feasible and result.binding_constraint == 'singularity'
    assert result.T > CERTIFIED['rrr'][0] + 0.1
    assert result.margins['singularity'] == pytest.approx(0.0, abs=1e-5)
    assert planners['rrr'].plan(config.start, config.goal).result.margins['singularity'] == 1.0


def test_an_end_pose_off_the_branch_says_which_branch(capsys):
    """The other branch puts the RRR's elbow outside its range, and the reply says so."""
    code = main(['--config', str(CONFIG / 'rrr.yaml'), '--set', 'robot.branch=-1'])
    assert code == 1
    assert ('outside the joint range [0.05, 3.09159] rad on the inverse-kinematics branch '
            'robot.branch=-1') in capsys.readouterr().out
