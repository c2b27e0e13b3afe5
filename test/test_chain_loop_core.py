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
The closed loop of the URDF chains without ROS: seam, plant, controller, simulation.

The plant integrates the same URDF as MuJoCo (accelerations to 1e-9 at
random states; an RK4 rollout matches MuJoCo's RK4 step for step); the
controller tracks each preset's plan at 200 Hz in lockstep and ends within
1 mm and 0.1 deg of the goal (at the passive axis and the link angle),
also with the plant's masses 1 % off. With 5 % the figures are printed
(docs/chain_loop.md lists them). Near a singularity the controller faults
with zero effort; the plant refuses efforts of the wrong length.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.controller import ControllerSettings, DFLController, Mode
from xr_planner_ros.core.model import PPRParameters, PPRRobot
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.plant import Plant, StopSide
from xr_planner_ros.core.reference import SampledReference
from xr_planner_ros.core.robots import ChainRobot, load_chain_description
from xr_planner_ros.core.simulate import simulate_closed_loop

ROOT = Path(__file__).resolve().parents[1]
CHAINS = ('rrr', 'prr', 'rpr')
SEED = 1313
STATES = 30
GRAVITY = 9.81 * 0.5
ACCEL_RTOL = 1e-9
ROLLOUT_DT = 1e-3
ROLLOUT_STEPS = 300
ROLLOUT_TOL = 1e-9
RATE_HZ = 200.0
DT = 1.0 / RATE_HZ
GOAL_TOL_M = 1e-3
GOAL_TOL_RAD = math.radians(0.1)
# +5 % mass: the loop must stay near the path (figures printed, not certified).
LARGE_MISMATCH = 1.05
LARGE_MISMATCH_BOUND_M = 0.05
OBSERVER_RTOL = 1e-3
UNBOUNDED = ((-math.inf, -math.inf), (math.inf, math.inf))


def chain_robot(name, g0=0.0):
    """Return the ChainRobot of ``urdf/<name>.urdf``."""
    return ChainRobot(load_chain_description(ROOT / 'urdf' / f'{name}.urdf'), g0=g0)


def preset_plan(name):
    """Plan the preset task of ``config/<name>.yaml`` (PSO, seed 0)."""
    config = load_planner_config(ROOT / 'config' / f'{name}.yaml')
    return Planner(config).plan(config.start, config.goal)


@pytest.fixture(scope='module')
def plans():
    """One plan per chain preset, made on first use."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = preset_plan(name)
        return cache[name]
    return get


@pytest.fixture(scope='module')
def loops(plans):
    """Closed-loop results per ``(chain, mass factor)``, simulated on first use."""
    cache = {}

    def get(name, factor):
        if (name, factor) not in cache:
            plan = plans(name)
            cache[name, factor] = simulate_closed_loop(
                plan, plan.robot.scaled(factor), ControllerSettings.defaults(), rate_hz=RATE_HZ)
        return cache[name, factor]
    return get


def mujoco_model(name, g0):
    """Return the preset's URDF in MuJoCo (see test_robots_dynamics.mujoco_model)."""
    pytest.importorskip('mujoco', reason='mujoco is a test dependency (pip install mujoco)')
    from test_robots_dynamics import mujoco_model as compile_urdf
    return compile_urdf(ROOT / 'urdf' / f'{name}.urdf', g0)


@pytest.mark.parametrize('name', CHAINS + ('ppr',))
def test_plant_accelerations_agree_with_mujoco(name):
    """The dynamics the plant integrates, one state at a time, agree with mj_forward."""
    import mujoco
    model = mujoco_model(name, GRAVITY)
    data = mujoco.MjData(model)
    robot = chain_robot(name, GRAVITY)
    rng = np.random.default_rng(SEED)
    for _ in range(STATES):
        q, qd = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2.0, 2.0, 3)
        effort = rng.uniform(-10.0, 10.0, 2)
        data.qpos[:], data.qvel[:] = q, qd
        data.qfrc_applied[:] = (effort[0], effort[1], 0.0)
        mujoco.mj_forward(model, data)
        ours = robot.forward_dynamics(q, qd, effort)
        np.testing.assert_allclose(ours, data.qacc, rtol=ACCEL_RTOL,
                                   atol=ACCEL_RTOL * np.abs(data.qacc).max())


@pytest.mark.parametrize('name', CHAINS)
def test_plant_rollout_agrees_with_mujoco_rk4(name):
    """A 0.3 s rollout under varying held efforts matches mj_step with MuJoCo's RK4."""
    import mujoco
    model = mujoco_model(name, GRAVITY)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = ROLLOUT_DT
    data = mujoco.MjData(model)
    robot = chain_robot(name, GRAVITY)
    rng = np.random.default_rng(SEED + 1)
    q0, qd0 = rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3)
    plant = Plant(robot, q0, qd0, substeps=1, position_min=UNBOUNDED[0],
                  position_max=UNBOUNDED[1])
    data.qpos[:], data.qvel[:] = q0, qd0
    for k in range(ROLLOUT_STEPS):
        effort = 5.0 * np.array([math.sin(0.03 * k), math.cos(0.05 * k)])
        plant.step(effort, ROLLOUT_DT)
        data.qfrc_applied[:] = (effort[0], effort[1], 0.0)
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(plant.q, data.qpos, atol=ROLLOUT_TOL)
    np.testing.assert_allclose(plant.qd, data.qvel, atol=ROLLOUT_TOL)


@pytest.mark.parametrize('name', CHAINS)
def test_to_axis_gives_back_the_planned_axis_motion(plans, name):
    """The plan's joint-space table, mapped by to_axis, is its (x, y, theta) table."""
    plan = plans(name)
    table = plan.table()
    axis = plan.robot.to_axis(table.joints.T, table.joint_rates.T, table.joint_accels.T)
    np.testing.assert_allclose(axis.q, table.q.T, atol=1e-9)
    np.testing.assert_allclose(axis.qd, table.qd.T, atol=1e-8)
    np.testing.assert_allclose(axis.qdd, table.qdd.T, atol=1e-7)
    assert np.all(np.sign(axis.det) == plan.robot.branch)
    single = plan.robot.to_axis(table.joints[-1], table.joint_rates[-1])
    np.testing.assert_allclose(single.q, table.q[-1], atol=1e-9)
    start = plan.task.start.as_array()
    turned = start + np.array([0.0, 0.0, 4.0 * math.pi])
    assert plan.robot.to_axis(plan.robot.joint_positions(turned), np.zeros(3)).q[2] == \
        pytest.approx(turned[2], abs=1e-12)


def test_ppr_seam_is_the_identity():
    """For the PPR robot joints are axis coordinates; scaled() scales its parameters."""
    robot = PPRRobot(PPRParameters.uniform_bar(m1=2.0, m2=1.5, m3=1.0, l3=1.0))
    q, qd, qdd = np.array([0.3, 0.4, 1.1]), np.array([0.1, -0.2, 0.5]), np.ones(3)
    axis = robot.to_axis(q, qd, qdd)
    assert np.array_equal(axis.q, q) and np.array_equal(axis.qd, qd)
    assert np.array_equal(axis.qdd, qdd) and axis.det == 1.0
    assert np.array_equal(robot.joint_accelerations(q, qd, qdd), qdd)
    assert robot.scaled(1.1).params == robot.params.scaled(1.1)
    assert robot.active_count == 2 and robot.active_revolute == (False, False)


@pytest.mark.parametrize('name', CHAINS)
def test_scaled_chain_scales_every_link(name):
    """scaled() multiplies each body's mass and inertia; kinematics and K are kept."""
    robot = chain_robot(name)
    scaled = robot.scaled(1.05)
    for body, heavier in zip(robot.description.bodies, scaled.description.bodies):
        assert heavier.mass == pytest.approx(1.05 * body.mass)
        assert heavier.inertia == pytest.approx(1.05 * body.inertia)
        assert heavier.com == body.com
    assert scaled.K == pytest.approx(robot.K)
    q = np.array([0.2, 0.7, -0.4])
    np.testing.assert_allclose(scaled.joint_mass_matrix(q), 1.05 * robot.joint_mass_matrix(q))


@pytest.mark.parametrize('name', CHAINS)
@pytest.mark.parametrize('factor', [1.0, 1.01], ids=['nominal', 'mass+1%'])
def test_closed_loop_ends_at_the_goal(loops, name, factor):
    """Track the preset's plan at 200 Hz: within 1 mm and 0.1 deg after the hold."""
    result = loops(name, factor)
    print(f'{name} x{factor}: {result}')
    assert not result.diverged and result.fault_reason == ''
    assert result.final_position_error_m <= GOAL_TOL_M
    assert abs(result.final_angle_error_rad) <= GOAL_TOL_RAD


@pytest.mark.parametrize('name', CHAINS)
def test_closed_loop_with_five_percent_mass_error_stays_bounded(loops, name):
    """With 5 % heavier links: report the errors; the loop stays near the path."""
    result = loops(name, LARGE_MISMATCH)
    print(f'{name} mass+5%: max tracking {result.max_tracking_error_m * 1e3:.3f} mm, '
          f'{math.degrees(result.max_tracking_angle_rad):.3f} deg; final '
          f'{result.final_position_error_m * 1e3:.3f} mm, '
          f'{math.degrees(result.final_angle_error_rad):.3f} deg')
    assert not result.diverged and result.fault_reason == ''
    assert np.isfinite(result.max_tracking_error_m)
    assert result.max_tracking_error_m < LARGE_MISMATCH_BOUND_M


def started_controller(plans, name='rrr', **settings):
    """Return a controller of the preset's robot tracking its plan, and the plan."""
    plan = plans(name)
    controller = DFLController(plan.robot, ControllerSettings.defaults(**settings))
    controller.start(SampledReference.from_table(plan.table()))
    return controller, plan


@pytest.mark.parametrize('q2', [0.0, 1e-4], ids=['stretched', 'nearly'])
def test_singularity_faults_with_zero_effort_and_the_reason(plans, q2):
    """An RRR arm (almost) stretched: |det J| < singularity_min is a fault, not a division."""
    controller, _ = started_controller(plans)
    output = controller.step(0.0, np.array([0.3, q2, 0.0]), np.zeros(3), DT)
    assert output.mode is Mode.FAULT and controller.mode is Mode.FAULT
    assert np.array_equal(output.forces, np.zeros(2))
    assert 'kinematic singularity' in controller.fault_reason
    assert 'controller.singularity_min' in controller.fault_reason
    later = controller.step(DT, np.array([0.3, 1.0, 0.0]), np.zeros(3), DT)
    assert later.mode is Mode.FAULT and np.array_equal(later.forces, np.zeros(2))


@pytest.mark.parametrize('effort', [[1.0], [1.0, 2.0, 0.0], [1.0, math.nan]],
                         ids=['one', 'three', 'nan'])
def test_plant_refuses_efforts_of_the_wrong_length(effort):
    """An RRR plant takes two finite efforts; anything else raises and leaves the state."""
    robot = chain_robot('rrr')
    plant = Plant(robot, [0.3, 1.0, 0.0])
    with pytest.raises(ValueError, match='must be 2 finite numbers, one per active joint'):
        plant.step(effort, DT)
    assert np.array_equal(plant.q, [0.3, 1.0, 0.0]) and np.array_equal(plant.qd, np.zeros(3))


def test_plant_stops_a_revolute_joint_at_its_urdf_limit():
    """The RRR elbow moving towards its lower URDF limit stops there, reported once."""
    robot = chain_robot('rrr')
    lower = robot.description.joints[1].lower
    plant = Plant(robot, [0.3, lower + 0.02, 0.0], [0.0, -1.0, 0.0], substeps=2)
    events = [e for _ in range(20) for e in plant.step(np.zeros(2), DT)]
    assert len(events) == 1 and events[0].joint == 1 and events[0].side is StopSide.LOWER
    assert plant.q[1] == lower and plant.qd[1] == 0.0
    with pytest.raises(ValueError, match='outside the end stops'):
        Plant(robot, [0.3, lower - 0.01, 0.0])


def test_stale_measurement_is_carried_forward_in_joint_space(plans):
    """A measurement ``lag`` old gives the same effort as the nominal state ``lag`` later."""
    lag = 0.003
    plan = plans('rrr')
    carried, _ = started_controller(plans)
    fresh, _ = started_controller(plans)
    q0 = plan.robot.joint_positions(plan.task.start.as_array())
    first = carried.step(0.0, q0, np.zeros(3), DT)
    fresh.step(0.0, q0, np.zeros(3), DT)
    plant = Plant(plan.robot, q0, substeps=1)
    plant.step(first.forces, lag)
    late = carried.step(lag, q0, np.zeros(3), DT, measured_t=0.0)
    now = fresh.step(lag, plant.q, plant.qd, DT)
    np.testing.assert_allclose(late.forces, now.forces, rtol=1e-12, atol=1e-12)


def test_observer_estimates_the_missing_joint_effort(plans):
    """Links 5 % heavier: one interval's estimate is (1 - 1/1.05) of the held effort."""
    controller, plan = started_controller(plans)
    q0 = plan.robot.joint_positions(plan.task.start.as_array())
    plant = Plant(plan.robot.scaled(LARGE_MISMATCH), q0)
    effort = np.array([2.0, -1.0])
    controller.observe(0.0, plant.q, plant.qd)
    plant.step(effort, DT)
    controller.observe(DT, plant.q, plant.qd, effort)
    np.testing.assert_allclose(controller.correction, (1.0 - 1.0 / LARGE_MISMATCH) * effort,
                               rtol=OBSERVER_RTOL)


def test_recovery_hold_works_in_joint_space(plans):
    """After a fault the RRR arm at rest is held where it is and reported ready."""
    controller, plan = started_controller(plans, recovery_ramp_s=0.1, rest_time_s=0.1)
    q0 = plan.robot.joint_positions(plan.task.start.as_array())
    plant = Plant(plan.robot, q0, substeps=2)
    controller.fault('test')
    assert controller.states_returned()
    for k in range(100):
        measured = plant.measure()
        output = controller.step(k * DT, measured.q, measured.qd, DT)
        assert output.forces.shape == (2,)
        plant.step(output.forces, DT)
    assert controller.mode is Mode.READY
    np.testing.assert_allclose(plant.q, q0, atol=1e-9)
