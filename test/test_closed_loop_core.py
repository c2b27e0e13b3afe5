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
Closed loop without ROS: DFL controller and simulated plant in lockstep.

The plan at the paper's T = 16.3846 s is sampled, interpolated by the
quintic-Hermite reference and tracked at 200 Hz by the dynamic feedback
linearisation controller, with the plant either equal to the model or
with 1 % heavier masses. After the motion the controller holds the goal.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from xr_planner_ros.core.controller import ControllerSettings, DFLController, Mode
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.plant import PPRPlant
from xr_planner_ros.core.reference import SampledReference

PAPER_T = 16.3846
CONTROL_RATE_HZ = 200.0
HOLD_TIME_S = 2.0
MASS_MISMATCH = 1.01
GOAL_POSITION_TOL_M = 1e-3
GOAL_ANGLE_TOL_RAD = math.radians(0.1)
SEED = 11
N_RANDOM_INSTANTS = 30
INTERPOLATION_ATOL = 1e-8
PLANT_TEST_DURATION_S = 0.5
PLANT_STEPS = 50
PLANT_ATOL = 1e-8
PLANT_TEST_FORCES = (3.0, -2.0)
REFERENCE_RTOL = 1e-11
REFERENCE_ATOL = 1e-13
POLE = -2.0
# (s + 2)^4 = s^4 + 8 s^3 + 24 s^2 + 32 s + 16, as (k0, k1, k2, k3).
POLE_GAINS = (16.0, 32.0, 24.0, 8.0)


@pytest.fixture(scope='module')
def plan():
    """Return the paper's plan evaluated at T = 16.3846 s."""
    config = load_planner_config()
    return Planner(config).plan(config.start, config.goal, T=PAPER_T)


@pytest.fixture(scope='module')
def reference(plan):
    """Return the sampled reference the controller node would receive."""
    return SampledReference.from_table(plan.table())


def run_closed_loop(plan, reference, mass_factor):
    """
    Track the reference for T + 2 s at 200 Hz; return the plant and the last output.

    The controller uses the nominal model; the plant's masses are scaled.
    """
    nominal = plan.robot
    controller = DFLController(nominal, ControllerSettings.defaults())
    plant = PPRPlant(PPRRobot(nominal.params.scaled(mass_factor)),
                     q0=plan.task.start.as_array())
    controller.start(reference)
    dt = 1.0 / CONTROL_RATE_HZ
    output = None
    for k in range(int(round((reference.duration + HOLD_TIME_S) * CONTROL_RATE_HZ))):
        measured = plant.measure()
        controller.observe(k * dt, measured.q, measured.qd, measured.forces)
        output = controller.step(k * dt, measured.q, measured.qd, dt)
        assert np.all(np.isfinite(output.forces)), f'non-finite force at t={k * dt:.3f} s'
        plant.step(output.forces, dt)
    return plant, output


@pytest.mark.parametrize('mass_factor', [1.0, MASS_MISMATCH], ids=['nominal', 'mass+1%'])
def test_closed_loop_ends_at_the_goal(plan, reference, mass_factor):
    """Track the paper's plan: within 1 mm and 0.1 deg of the goal after 2 s of hold."""
    plant, output = run_closed_loop(plan, reference, mass_factor)
    goal = plan.task.goal.as_array()
    assert output.mode is Mode.HOLDING
    assert np.hypot(*(plant.q[:2] - goal[:2])) <= GOAL_POSITION_TOL_M
    assert abs(plant.q[2] - goal[2]) <= GOAL_ANGLE_TOL_RAD


def test_reference_interpolates_the_exact_plan(plan, reference):
    """Check the quintic-Hermite reference equals Plan.evaluate between samples."""
    times = np.sort(np.random.default_rng(SEED).uniform(0.0, PAPER_T, N_RANDOM_INSTANTS))
    exact = plan.evaluate(times)
    for i, t in enumerate(times):
        state = reference.at(t)
        np.testing.assert_allclose(state.value, np.append(exact.q[i], exact.xi[i]),
                                   atol=INTERPOLATION_ATOL)
    assert reference.duration == pytest.approx(PAPER_T, rel=1e-15)


def test_idle_and_fault_give_zero_force(plan, reference):
    """Command zero force before a reference starts and after a fault."""
    controller = DFLController(plan.robot, ControllerSettings.defaults())
    q0, rest = plan.task.start.as_array(), np.zeros(3)
    idle = controller.step(0.0, q0, rest, 1.0 / CONTROL_RATE_HZ)
    assert idle.mode is Mode.IDLE
    np.testing.assert_array_equal(idle.forces, 0.0)
    controller.start(reference)
    tracking = controller.step(0.0, q0, rest, 1.0 / CONTROL_RATE_HZ)
    assert tracking.mode is Mode.TRACKING and np.any(tracking.forces != 0.0)
    controller.fault()
    faulted = controller.step(1.0, q0, rest, 1.0 / CONTROL_RATE_HZ)
    assert faulted.mode is Mode.FAULT
    np.testing.assert_array_equal(faulted.forces, 0.0)


def test_fault_holds_until_a_new_reference_starts(plan, reference):
    """Stay at zero force in fault, step after step; track again after ``start``."""
    controller = DFLController(plan.robot, ControllerSettings.defaults())
    q0, rest, dt = plan.task.start.as_array(), np.zeros(3), 1.0 / CONTROL_RATE_HZ
    controller.start(reference)
    controller.fault()
    for k in range(int(CONTROL_RATE_HZ)):
        output = controller.step(k * dt, q0, rest, dt)
        assert output.mode is Mode.FAULT and not np.any(output.forces)
    controller.start(reference)
    assert controller.step(0.0, q0, rest, dt).mode is Mode.TRACKING


def test_controller_rejects_a_non_positive_period(plan):
    """Reject dt <= 0 with a message."""
    controller = DFLController(plan.robot, ControllerSettings.defaults())
    with pytest.raises(ValueError, match='control period must be positive'):
        controller.step(0.0, np.zeros(3), np.zeros(3), 0.0)


@pytest.mark.parametrize('poles', [
    (0.0, -1.0, -1.0, -1.0),
    (1.0, -2.0, -2.0, -2.0),
    (-1.0, -1.0, -1.0),
    (math.nan, -1.0, -1.0, -1.0),
], ids=['zero', 'positive', 'three', 'nan'])
def test_controller_settings_reject_unstable_poles(poles):
    """Reject poles that are not four negative numbers."""
    with pytest.raises(ValueError, match='poles must be four negative numbers'):
        ControllerSettings.defaults(poles=poles)


def test_gains_are_the_characteristic_polynomial_of_the_poles():
    """Check four poles at -2 give (k0, k1, k2, k3) = (16, 32, 24, 8)."""
    gains = ControllerSettings.defaults(poles=(POLE,) * 4).gains
    np.testing.assert_allclose(gains, POLE_GAINS, rtol=1e-12)


def test_plant_matches_an_accurate_integration_of_the_model(plan):
    """Check the RK4 plant against SciPy under a constant force, with g0 = 0."""
    robot = plan.robot
    q0, forces = plan.task.start.as_array(), np.array(PLANT_TEST_FORCES)
    plant = PPRPlant(robot, q0=q0)
    for _ in range(PLANT_STEPS):
        plant.step(forces, PLANT_TEST_DURATION_S / PLANT_STEPS)

    def rhs(_, y):
        return np.concatenate([y[3:], robot.forward_dynamics(y[:3], y[3:], forces)])

    exact = solve_ivp(rhs, (0.0, PLANT_TEST_DURATION_S), np.append(q0, np.zeros(3)),
                      method='DOP853', rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL).y[:, -1]
    np.testing.assert_allclose(np.append(plant.q, plant.qd), exact, atol=PLANT_ATOL)
