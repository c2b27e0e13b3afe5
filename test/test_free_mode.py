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
Fast mode: free boundary accelerations and path shape, checked independently.

Every fast plan is checked at a dense grid of its own (not the optimiser's
samples), its passive residual, an open-loop simulation of its
feed-forward, reproducibility, and against the paper-mode T; the closed
loop tracks the fastest plan in lockstep, nominal and with 1 % heavier
masses.
"""

from dataclasses import replace
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from xr_planner_ros.core.constraints import ConstraintChecker
from xr_planner_ros.core.controller import ControllerSettings
from xr_planner_ros.core.flatness import FlatTrajectoryBatch, Pose2D
from xr_planner_ros.core.free_mode import DecisionSpace, FastSettings, XiSign
from xr_planner_ros.core.model import PPRParameters, PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.parameter_table import default_values
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.result import PlannerMode, Status
from xr_planner_ros.core.simulate import simulate_closed_loop

DENSE_SAMPLES = 40001
RESIDUAL_TOL = 1e-9
# The dense check may find a peak a hair above the optimiser's refined one.
DENSE_TOL = 1e-6
GOAL_POSITION_TOL_M = 1e-7
GOAL_ANGLE_TOL_RAD = 1e-7
GOAL_VELOCITY_TOL = 1e-6
SIMULATION_RTOL = 1e-11
SIMULATION_ATOL = 1e-12
CLOSED_LOOP_POSITION_TOL_M = 1e-3
CLOSED_LOOP_ANGLE_TOL_RAD = math.radians(0.1)
MASS_MISMATCH = 1.01
WINDINGS = ('exact', 'any')
OTHER_GOALS = (Pose2D(2.0, 0.0, -1.0), Pose2D(0.0, 2.5, 2.5))


@pytest.fixture(scope='module')
def fast_planner():
    """Planner of config/ppr.yaml in fast mode."""
    config = load_planner_config()
    return Planner(replace(config, mode=PlannerMode.FAST))


@pytest.fixture(scope='module')
def fast_plans(fast_planner):
    """One fast plan of the paper's task per winding mode."""
    config = fast_planner.config
    return {w: fast_planner.plan(config.start, config.goal, winding=w) for w in WINDINGS}


def dense_values(plan):
    """Peak |quantity| / limit of every constraint on a dense uniform grid of the plan."""
    config_limits = load_planner_config().limits
    table = plan.evaluate(np.linspace(0.0, plan.result.T, DENSE_SAMPLES))
    lo, hi = np.array(config_limits.position_min), np.array(config_limits.position_max)
    centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    forces = plan.robot.inverse_dynamics(table.q.T, table.qd.T, table.qdd.T).forces
    return {
        'position': np.max(np.abs(table.q[:, :2] - centre) / half),
        'velocity': np.max(np.abs(table.qd[:, :2])) / config_limits.velocity,
        'acceleration': np.max(np.abs(table.qdd[:, :2])) / config_limits.acceleration,
        'force': np.max(np.abs(forces)) / config_limits.force,
        'rho': config_limits.rho_min / np.min(np.abs(table.rho)),
    }


@pytest.mark.parametrize('winding', WINDINGS)
def test_fast_plan_keeps_every_limit_with_its_margin_at_a_dense_check(fast_plans, winding):
    """Check every limit with the 3 % margin on 40001 samples of the plan's own."""
    plan = fast_plans[winding]
    result = plan.result
    assert result.status is Status.CONVERGED and result.feasible, result.message
    assert result.mode == 'fast' and result.safety_margin == pytest.approx(0.03)
    limit = 1.0 - result.safety_margin
    for name, value in dense_values(plan).items():
        assert value <= limit + DENSE_TOL, f'{name}: {value:.6f} > {limit}'
    assert min(result.margins.values()) == pytest.approx(result.safety_margin, abs=1e-6)


@pytest.mark.parametrize('winding', WINDINGS)
def test_fast_plan_has_a_zero_passive_residual(fast_plans, winding):
    """The passive joint's equation holds to round-off along the whole plan."""
    table = fast_plans[winding].table()
    assert np.max(np.abs(table.passive_residual)) <= RESIDUAL_TOL


@pytest.mark.parametrize('winding', WINDINGS)
def test_fast_plan_starts_and_ends_at_rest_on_the_poses(fast_plans, winding):
    """Start and goal poses at zero velocity, goal angle up to the reported turns."""
    plan = fast_plans[winding]
    table = plan.table()
    np.testing.assert_allclose(table.q[0], plan.task.start.as_array(), atol=1e-12)
    goal = plan.task.goal.as_array() + [0.0, 0.0, 2.0 * math.pi * plan.result.turns]
    np.testing.assert_allclose(table.q[-1], goal, atol=1e-9)
    np.testing.assert_allclose(table.qd[[0, -1]], 0.0, atol=1e-9)
    assert table.xi[0] == pytest.approx(plan.result.xi_s, rel=1e-9)
    assert table.xi[-1] == pytest.approx(plan.result.xi_g, rel=1e-9)
    if winding == 'exact':
        assert plan.result.turns == 0


def simulate_feed_forward(plan):
    """Integrate the forward dynamics from rest with the plan's feed-forward forces."""
    robot, T = plan.robot, plan.result.T
    batch = plan.trajectory

    def rhs(t, y):
        planned = batch.state(np.array([[min(max(t / T, 0.0), 1.0)]]))
        forces = robot.inverse_dynamics(planned.q[:, 0, 0], planned.qd[:, 0, 0],
                                        planned.qdd[:, 0, 0]).forces
        return np.concatenate([y[3:], robot.forward_dynamics(y[:3], y[3:], forces)])

    y0 = np.concatenate([plan.task.start.as_array(), np.zeros(3)])
    return solve_ivp(rhs, (0.0, T), y0, method='DOP853', rtol=SIMULATION_RTOL,
                     atol=SIMULATION_ATOL)


@pytest.mark.parametrize('winding', WINDINGS)
def test_open_loop_feed_forward_ends_at_the_goal(fast_plans, winding):
    """The feed-forward alone brings the simulated robot to the goal, at rest."""
    plan = fast_plans[winding]
    solution = simulate_feed_forward(plan)
    assert solution.success, solution.message
    end = solution.y[:, -1]
    goal = plan.task.goal.as_array()
    np.testing.assert_allclose(end[:2], goal[:2], atol=GOAL_POSITION_TOL_M)
    turns = 2.0 * math.pi * plan.result.turns
    assert end[2] == pytest.approx(goal[2] + turns, abs=GOAL_ANGLE_TOL_RAD)
    np.testing.assert_allclose(end[3:], 0.0, atol=GOAL_VELOCITY_TOL)


def test_seeded_fast_runs_are_reproducible(fast_planner, fast_plans):
    """The same seed gives the same plan, bit for bit."""
    config = fast_planner.config
    again = fast_planner.plan(config.start, config.goal, winding='exact').result
    first = fast_plans['exact'].result
    assert again.T == first.T and again.xi_s == first.xi_s and again.shape == first.shape


@pytest.mark.parametrize('goal', [None] + list(OTHER_GOALS), ids=['paper', 'goal1', 'goal2'])
def test_fast_is_never_slower_than_paper(fast_planner, goal):
    """Fast mode's T is at most paper mode's on the same task (when paper finds one)."""
    config = fast_planner.config
    goal = goal or config.goal
    paper = fast_planner.plan(config.start, goal, mode='paper').result
    fast = fast_planner.plan(config.start, goal).result
    assert fast.feasible, fast.message
    if paper.feasible:
        assert fast.T <= paper.T


@pytest.mark.parametrize('mass_factor', [1.0, MASS_MISMATCH], ids=['nominal', 'mass+1%'])
def test_closed_loop_tracks_the_fastest_plan(fast_plans, mass_factor):
    """Lockstep DFL closed loop on the fastest plan ends at the goal."""
    plan = min(fast_plans.values(), key=lambda p: p.result.T)
    plant_robot = PPRRobot(plan.robot.params.scaled(mass_factor))
    outcome = simulate_closed_loop(plan, plant_robot, ControllerSettings.defaults())
    assert not outcome.diverged
    assert outcome.final_position_error_m <= CLOSED_LOOP_POSITION_TOL_M
    assert abs(outcome.final_angle_error_rad) <= CLOSED_LOOP_ANGLE_TOL_RAD


def test_decision_space_round_trip_and_common_sign():
    """Encode/decode are inverse; the sign coordinate flips both xi together."""
    settings = replace(FastSettings.from_values(default_values()), shape_coefficients=3)
    for time_scaled in (False, True):
        space = DecisionSpace(settings, 1.0, 60.0, time_scaled)
        shape = np.arange(6.0).reshape(3, 2) / 10.0
        x = space.encode(2.0, -0.3, -0.7, shape)
        decoded = space.decode(x)
        T = 2.0 if not time_scaled else 1.0
        scale = 1.0 if not time_scaled else 4.0
        assert decoded.T[0] == pytest.approx(T)
        assert decoded.xi_s[0] == pytest.approx(-0.3 * scale)
        assert decoded.xi_g[0] == pytest.approx(-0.7 * scale)
        np.testing.assert_allclose(decoded.shape[0], shape)
        x[space.sign_index] = 0.5
        flipped = space.decode(x)
        assert flipped.xi_s[0] > 0.0 and flipped.xi_g[0] > 0.0
    fixed = DecisionSpace(replace(settings, xi_sign=XiSign.NEGATIVE), 1.0, 60.0, True)
    assert fixed.sign_index is None
    assert np.all(fixed.decode(fixed.lower).xi_s < 0.0)


def test_shape_terms_keep_the_boundary_conditions():
    """Shape coefficients change the path but not Y..Y''' at either end."""
    config = load_planner_config()
    robot = PPRRobot(config.robot)
    task = Planner(config).task(config.start, config.goal)
    shape = np.random.default_rng(3).uniform(-1.0, 1.0, (1, 5, 2))
    plain = FlatTrajectoryBatch(robot.link, task, [3.0])
    shaped = FlatTrajectoryBatch(robot.link, task, [3.0], shape=shape)
    ends = np.array([[0.0, 1.0]])
    # Round-off of the degree-12 monomial expansion at s = 1 is ~1e-10.
    np.testing.assert_allclose(shaped.flat_outputs(ends)[:4], plain.flat_outputs(ends)[:4],
                               atol=1e-9)
    middle = np.array([[0.5]])
    assert not np.allclose(shaped.flat_outputs(middle)[0], plain.flat_outputs(middle)[0])
    assert shaped.degree == 7 + 5


def test_opposite_xi_signs_are_invalid_rows_not_errors():
    """A row whose xi_s and xi_g differ in sign is reported infeasible, not raised."""
    config = load_planner_config()
    planner = Planner(config)
    checker = planner.checker(planner.task(config.start, config.goal))
    report = checker.check([5.0, 5.0], xi_s=[-0.5, -0.5], xi_g=[-0.5, 0.5])
    assert not report.feasible[1]
    assert report.values[1].max() >= 1e12


def test_fast_mode_with_gravity_searches_T_as_a_coordinate():
    """With g0 != 0 there is no exact time-scaling; the penalised swarm still plans."""
    config = load_planner_config()
    params = PPRParameters(**{**config.robot.__dict__, 'g0': 0.5})
    small = replace(config.fast, swarm=replace(config.fast.swarm, particles=16, iterations=30),
                    polish_rounds=20)
    planner = Planner(replace(config, robot=params, mode=PlannerMode.FAST, fast=small))
    plan = planner.plan(config.start, config.goal, winding='any')
    assert plan.result.feasible, plan.result.message
    assert np.max(np.abs(plan.table().passive_residual)) <= RESIDUAL_TOL
    assert isinstance(planner.checker(plan.task), ConstraintChecker)


@pytest.mark.parametrize('seed', [7, 13, 17])
def test_fast_mode_under_gravity_plans_with_the_default_swarm(seed):
    """Seeds where every shortlisted candidate once failed the exact check now plan."""
    config = load_planner_config()
    params = PPRParameters(**{**config.robot.__dict__, 'g0': 0.5})
    planner = Planner(replace(config, robot=params, mode=PlannerMode.FAST))
    plan = planner.plan(config.start, config.goal, winding='any',
                        rng=np.random.default_rng(seed))
    assert plan.result.feasible, plan.result.message
    assert min(plan.result.margins.values()) >= config.fast.safety_margin - 1e-9


def test_fast_mode_refuses_a_given_T_or_another_method(fast_planner):
    """A given T or a paper-mode method in fast mode is a clear error."""
    config = fast_planner.config
    with pytest.raises(ValueError, match='paper mode'):
        fast_planner.plan(config.start, config.goal, T=3.0)
    with pytest.raises(ValueError, match='paper mode'):
        fast_planner.plan(config.start, config.goal, method='scan')


def test_controller_speeds_up_its_poles_for_short_motions():
    """Poles scale so that |slowest pole| T >= pole_time_product; long motions keep them."""
    settings = ControllerSettings.defaults(poles=(-1.0, -1.0, -2.0, -2.0), pole_time_product=10.0)
    assert settings.poles_for(20.0) == settings.poles
    short = settings.poles_for(2.5)
    assert min(abs(p) for p in short) * 2.5 == pytest.approx(10.0)
    assert short[2] / short[0] == pytest.approx(2.0)
    off = replace(settings, pole_time_product=0.0)
    assert off.poles_for(0.1) == off.poles


def test_fast_mode_with_a_nonzero_eta_plans_without_time_scaling(fast_planner):
    """A non-zero eta at the ends breaks the time-scaling; the penalised search still plans."""
    config = fast_planner.config
    boundary = replace(config.boundary, eta_s=0.05, eta_g=0.05)
    planner = Planner(replace(config, boundary=boundary))
    plan = planner.plan(config.start, config.goal)
    assert plan.result.feasible, plan.result.message
    for name, value in dense_values(plan).items():
        assert value <= 1.0 - plan.result.safety_margin + DENSE_TOL, name


def test_a_goal_inside_the_safety_margin_is_refused_with_the_reason(fast_planner):
    """A goal between the shrunk and the full joint range gets a clear message."""
    config = fast_planner.config
    result = fast_planner.plan(config.start, Pose2D(1.5, 2.95, 0.5)).result
    assert not result.feasible and result.binding_constraint == 'position_y'
    assert 'safety margin' in result.message and result.method == 'pso+compass'
