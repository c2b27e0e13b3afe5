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

"""Plans from a moving state: boundary conditions, residual, open-loop replay, refusals."""

from dataclasses import replace
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.planner import MovingStart, Planner
from xr_planner_ros.core.result import Method, PlannerMode, Status

# Instants of the paper plan (T* = 16.28 s) used as moving starts [s]: before,
# between and after its two near-singular passages.
SWITCH_TIMES = (2.0, 7.0, 13.0)
BOUNDARY_TOL = 1e-9
RESIDUAL_TOL = 1e-9
REPLAY_TOL_M = 1e-4
REPLAY_TOL_RAD = 1e-4


@pytest.fixture(scope='module')
def paper_plan(planner):
    """Return the paper's plan from rest (PSO, default seed)."""
    config = planner.config
    return planner.plan(config.start, config.goal)


def moving_state(plan, t):
    """Return the pose and MovingStart of a plan at time ``t``."""
    row = plan.evaluate([t])
    pose = Pose2D(*row.q[0])
    return pose, MovingStart(rates=tuple(row.qd[0]), xi=float(row.xi[0]),
                             eta=float(row.eta[0]))


@pytest.fixture(scope='module')
def replans(planner, paper_plan):
    """Return paper-mode plans (scan) from the paper plan's state at each switch time."""
    goal = planner.config.goal
    plans = {}
    for t in SWITCH_TIMES:
        pose, moving = moving_state(paper_plan, t)
        plans[t] = (pose, moving, planner.plan(pose, goal, method=Method.SCAN, moving=moving,
                                               winding='any'))
    return plans


def test_a_start_at_rest_given_as_moving_plans_exactly_as_before(planner, paper_plan):
    """Zero rates with the configured xi, eta: the same T to the last bit."""
    config = planner.config
    boundary = config.boundary
    moving = MovingStart(rates=(0.0, 0.0, 0.0), xi=boundary.xi_s, eta=boundary.eta_s)
    again = planner.plan(config.start, config.goal, moving=moving)
    assert again.result.T == paper_plan.result.T
    assert again.result.evaluations == paper_plan.result.evaluations


@pytest.mark.parametrize('t_switch', SWITCH_TIMES)
def test_plan_from_a_moving_state_meets_its_start_state(replans, t_switch):
    """Position, rates, xi and eta at t = 0 equal the moving state's to 1e-9."""
    pose, moving, plan = replans[t_switch]
    assert plan.result.feasible, plan.result.message
    start = plan.evaluate([0.0])
    np.testing.assert_allclose(start.q[0], [pose.x, pose.y, pose.theta], atol=BOUNDARY_TOL)
    np.testing.assert_allclose(start.qd[0], moving.rates, atol=BOUNDARY_TOL)
    assert start.xi[0] == pytest.approx(moving.xi, abs=BOUNDARY_TOL)
    assert start.eta[0] == pytest.approx(moving.eta, abs=BOUNDARY_TOL)


@pytest.mark.parametrize('t_switch', SWITCH_TIMES)
def test_plan_from_a_moving_state_continues_the_flat_outputs_to_order_three(
        paper_plan, replans, t_switch):
    """The CP and its derivatives 0..3 continue the running plan at the switch."""
    _, _, plan = replans[t_switch]
    before = paper_plan.evaluate([t_switch]).flat[0, :4]
    after = plan.evaluate([0.0]).flat[0, :4]
    np.testing.assert_allclose(after, before, atol=BOUNDARY_TOL)


@pytest.mark.parametrize('t_switch', SWITCH_TIMES)
def test_plan_from_a_moving_state_ends_at_rest_with_zero_residual(planner, replans, t_switch):
    """Rest at the goal, and the passive joint's residual at round-off throughout."""
    _, _, plan = replans[t_switch]
    table = plan.table()
    assert np.max(np.abs(table.passive_residual)) < RESIDUAL_TOL
    goal = planner.config.goal
    end = plan.evaluate([plan.result.T])
    np.testing.assert_allclose(end.q[0, :2], [goal.x, goal.y], atol=BOUNDARY_TOL)
    assert math.remainder(end.q[0, 2] - goal.theta, 2 * math.pi) == pytest.approx(
        0.0, abs=BOUNDARY_TOL)
    np.testing.assert_allclose(end.qd[0], 0.0, atol=BOUNDARY_TOL)


def open_loop_end(plan):
    """Integrate the robot's forward dynamics under the plan's feed-forward forces."""
    robot = plan.robot

    def rates(t, state):
        forces = plan.evaluate([t]).forces[0]
        return np.concatenate([state[3:], robot.forward_dynamics(state[:3], state[3:],
                                                                 forces)])

    start = plan.evaluate([0.0])
    solution = solve_ivp(rates, (0.0, plan.result.T), np.concatenate([start.q[0],
                                                                      start.qd[0]]),
                         method='DOP853', rtol=1e-11, atol=1e-12)
    return solution.y[:, -1]


def test_open_loop_replay_from_a_moving_start_ends_at_the_goal(planner, replans):
    """The plan's forces alone take the robot from the moving start to the goal."""
    _, _, plan = replans[SWITCH_TIMES[-1]]
    goal = planner.config.goal
    end = open_loop_end(plan)
    np.testing.assert_allclose(end[:2], [goal.x, goal.y], atol=REPLAY_TOL_M)
    assert math.remainder(end[2] - goal.theta, 2 * math.pi) == pytest.approx(
        0.0, abs=REPLAY_TOL_RAD)


def test_fast_mode_plans_from_a_moving_state(planner, paper_plan):
    """Fast mode keeps the start's xi and meets the moving state at t = 0."""
    pose, moving = moving_state(paper_plan, SWITCH_TIMES[1])
    plan = planner.plan(pose, planner.config.goal, mode=PlannerMode.FAST, moving=moving,
                        winding='any', rng=np.random.default_rng(1))
    assert plan.result.feasible, plan.result.message
    assert plan.result.xi_s == moving.xi
    start = plan.evaluate([0.0])
    np.testing.assert_allclose(start.q[0], [pose.x, pose.y, pose.theta], atol=BOUNDARY_TOL)
    np.testing.assert_allclose(start.qd[0], moving.rates, atol=BOUNDARY_TOL)
    assert start.eta[0] == pytest.approx(moving.eta, abs=BOUNDARY_TOL)
    assert np.max(np.abs(plan.table().passive_residual)) < RESIDUAL_TOL


def test_a_moving_start_too_near_the_singularity_is_refused(planner, paper_plan):
    """|rho| below rho_min at the start: infeasible, binding 'rho', with the reason."""
    pose, moving = moving_state(paper_plan, SWITCH_TIMES[0])
    singular = MovingStart(rates=moving.rates, xi=0.0, eta=moving.eta)
    plan = planner.plan(pose, planner.config.goal, moving=singular)
    assert not plan.result.feasible
    assert plan.result.binding_constraint == 'rho'
    assert 'rho_min' in plan.result.message


def test_fast_mode_keeps_the_measured_xi_of_a_start_at_rest(planner):
    """A measured state with zero rates: fast mode keeps its xi (the controller's), not its own."""
    config = planner.config
    measured = MovingStart(rates=(0.0, 0.0, 0.0), xi=-0.3, eta=0.0)
    plan = planner.plan(config.start, config.goal, mode=PlannerMode.FAST, moving=measured,
                        winding='any', rng=np.random.default_rng(2))
    assert plan.result.feasible, plan.result.message
    assert plan.result.xi_s == measured.xi
    assert plan.evaluate([0.0]).xi[0] == pytest.approx(measured.xi, abs=BOUNDARY_TOL)


class TickingClock:
    """A clock that advances one second at every reading (a planning budget in ticks)."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        """Return the time, one second later than at the previous reading."""
        self.now += 1.0
        return self.now


BUDGET_TICKS = 10


def test_a_time_budget_ends_the_fast_search_with_a_plan_that_keeps_its_guarantees(
        planner, paper_plan):
    """A spent budget stops swarm and polish; the plan meets its start, with no residual."""
    pose, moving = moving_state(paper_plan, SWITCH_TIMES[1])
    config = replace(planner.config, fast=replace(planner.config.fast,
                                                  time_budget_s=float(BUDGET_TICKS)))
    plan = Planner(config).plan(pose, config.goal, mode=PlannerMode.FAST, moving=moving,
                                winding='any', rng=np.random.default_rng(1),
                                clock=TickingClock())
    result = plan.result
    assert result.feasible and result.status is Status.TIME_BUDGET, result.message
    # One reading sets the deadline; the swarm asks before each iteration.
    assert result.iterations == BUDGET_TICKS - 1
    assert 'time budget ran out' in result.message and '0 polish rounds' in result.message
    start = plan.evaluate([0.0])
    np.testing.assert_allclose(start.q[0], [pose.x, pose.y, pose.theta], atol=BOUNDARY_TOL)
    np.testing.assert_allclose(start.qd[0], moving.rates, atol=BOUNDARY_TOL)
    assert start.eta[0] == pytest.approx(moving.eta, abs=BOUNDARY_TOL)
    assert np.max(np.abs(plan.table().passive_residual)) < RESIDUAL_TOL
    np.testing.assert_allclose(plan.evaluate([result.T]).qd[0], 0.0, atol=BOUNDARY_TOL)


def test_no_budget_and_an_unspent_budget_plan_alike(planner, paper_plan):
    """A budget that does not run out changes nothing: the same T and evaluations."""
    pose, moving = moving_state(paper_plan, SWITCH_TIMES[1])
    plans = []
    for budget in (0.0, 1e9):
        config = replace(planner.config, fast=replace(planner.config.fast, time_budget_s=budget))
        plans.append(Planner(config).plan(pose, config.goal, mode=PlannerMode.FAST,
                                          moving=moving, winding='any',
                                          rng=np.random.default_rng(1)).result)
    assert plans[0].status is plans[1].status is Status.CONVERGED
    assert plans[0].T == plans[1].T and plans[0].evaluations == plans[1].evaluations


def test_a_correction_of_a_held_robot_keeps_its_rho_away_from_zero(planner):
    """With ``replan.held_rho_min`` the correction's |rho| stays above it (dense samples)."""
    from xr_planner_ros.core.replanning import (held_start, Measured, PlanKind, PlanJob,
                                                ReplanPolicy, ReplanSettings)
    goal = planner.config.goal
    settings = ReplanSettings.defaults()
    policy = ReplanPolicy(settings, planner.robot.link)
    held = Measured(t=0.0, q=np.array([goal.x, goal.y, goal.theta + math.radians(0.5)]),
                    qd=np.array([0.0, 0.0, math.radians(0.1)]), xi=0.0, eta=0.0)
    pose, moving = held_start(planner.robot.link, held, 1.0)
    job = PlanJob(PlanKind.FROM_HOLD, goal, pose, moving, start_t=1.0, submitted_t=0.0)
    plan = Planner(policy.job_config(job, planner.config)).plan(
        pose, goal, moving=moving, rng=np.random.default_rng(0))
    assert plan.result.feasible and plan.result.mode == 'fast', plan.result.message
    rho = plan.evaluate(np.linspace(0.0, plan.result.T, 20001)).rho
    assert np.min(np.abs(rho)) >= settings.held_rho_min * (1.0 - 1e-6)
