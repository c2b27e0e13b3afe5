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
Tests of the centre-of-percussion flatness: boundary values, maps, derivatives.

Every derived quantity is checked against something computed another way:
finite differences in time, the identities of method.md, the flat-output
map of ``reference.py``, a brute-force grid for the near-singular instants,
and an open-loop forward simulation of the feed-forward forces with SciPy.
Two cases run through the same checks: the paper's task (g0 = 0) and a
task under in-plane gravity (g0 = 9.81 m/s^2).
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from xr_planner_ros.core.flatness import (FlatTrajectoryBatch, Pose2D, regularity_sign,
                                          RestToRestTask)
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.reference import (ExtendedState, flat_from_compensated_state,
                                           flat_reference)

SEED = 7
PAPER_T = 16.3846
GRAVITY = 9.81
# rho = xi + g0 sin(theta) is 5 at the start (theta = 0) and 5 + 9.81 sin(45 deg)
# at the goal: one sign at both ends, and T = 2.5 s keeps it positive throughout.
GRAVITY_XI = 5.0
GRAVITY_T = 2.5
DENSE_UNIFORM = 4001
DENSE_LOCAL = 41
# The checker's default sampling (an odd n_local puts a sample at each minimum).
CHECK_UNIFORM = 200
CHECK_LOCAL = 21
BRUTE_FORCE_SAMPLES = 200001
END_EXCLUSION = 1e-6
N_RANDOM_INSTANTS = 40
INTERIOR = (0.01, 0.99)
FD_STEP_FRACTION = 1e-5
# Central differences with the step above are accurate to ~4e-7 of the
# derivative's range on these trajectories; the tolerance leaves 25x margin.
FD_RTOL = 1e-5
BOUNDARY_ATOL = 1e-9
RESIDUAL_ATOL = 1e-9
IDENTITY_RTOL = 1e-11
POLYNOMIAL_RTOL = 1e-8
# Every how many dense samples the controller's maps are compared.
CONTROLLER_MAP_STRIDE = 41
SIMULATION_RTOL = 1e-10
SIMULATION_ATOL = 1e-12
GOAL_POSITION_TOL = 1e-5
GOAL_ANGLE_TOL = 1e-5
GOAL_VELOCITY_TOL = 1e-5
BATCH_T_FACTORS = (0.5, 0.8, 1.0, 1.3, 2.0)
SINGULAR_T = (7.5334, 14.5549, PAPER_T, 19.1190, 21.7166, 40.0)
PAPER_ROTATION_TIMES = (3.0, 11.0)
ROTATION_TIME_TOL = 0.5
ROTATION_WINDOW = 1.0
FAST_ROTATION_MIN_ANGLE = math.pi / 2.0


@dataclasses.dataclass(frozen=True)
class Case:
    """A robot, a task and a motion time checked together."""

    robot: PPRRobot
    task: RestToRestTask
    T: float

    @property
    def batch(self):
        """Return the one-row trajectory batch at ``T``."""
        return FlatTrajectoryBatch(self.robot.link, self.task, [self.T])


def paper_case():
    """Return the paper's task with the configuration defaults, at T = 16.3846 s."""
    config = load_planner_config()
    planner = Planner(config)
    return Case(planner.robot, planner.task(config.start, config.goal), PAPER_T)


def gravity_case():
    """Return the paper's task under gravity, with rho > 0 at both ends."""
    paper = paper_case()
    robot = PPRRobot(dataclasses.replace(paper.robot.params, g0=GRAVITY))
    task = dataclasses.replace(paper.task, xi_s=GRAVITY_XI, xi_g=GRAVITY_XI)
    return Case(robot, task, GRAVITY_T)


@pytest.fixture(params=['paper', 'gravity'])
def case(request):
    """Return each checked case in turn."""
    return {'paper': paper_case, 'gravity': gravity_case}[request.param]()


def state_at(batch, times):
    """
    State and compensator of a one-row batch at arbitrary times.

    The times are merged into a dense grid that starts at 0, so theta is on
    the branch followed from the start angle (as ``Plan.evaluate`` does).

    Returns
    -------
    tuple
        ``(state, compensator, index)``: sample ``index[k]`` is ``times[k]``.

    """
    T = batch.T[0]
    dense = batch.sample_grid(DENSE_UNIFORM, DENSE_LOCAL)[0]
    grid, inverse = np.unique(np.concatenate([dense, np.asarray(times) / T]),
                              return_inverse=True)
    state = batch.state(grid)
    return state, batch.compensator(state), inverse[dense.size:]


def dense_state(batch):
    """Return the state and compensator on the dense grid of a one-row batch."""
    state = batch.state(batch.sample_grid(DENSE_UNIFORM, DENSE_LOCAL))
    return state, batch.compensator(state)


def rest_flat_values(link, pose, xi, eta):
    """Return Y, Y', Y'', Y''' at rest, written out from method.md sec. 3."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    rho = xi + link.g0 * s
    return np.array([[pose.x + link.K * c, pose.y + link.K * s], [0.0, 0.0],
                     [rho * c, rho * s - link.g0], [eta * c, eta * s]])


def test_boundary_conditions_at_rest(case):
    """Check Y, Y' = 0, Y'' = rho (c, s) - (0, g0) and Y''' = eta (c, s) at both ends."""
    flat = case.batch.flat_outputs(np.array([0.0, 1.0]), max_order=3)[:, :, 0, :]
    task, link = case.task, case.robot.link
    expected_start = rest_flat_values(link, task.start, task.xi_s, task.eta_s)
    expected_goal = rest_flat_values(link, task.goal, task.xi_g, task.eta_g)
    np.testing.assert_allclose(flat[..., 0], expected_start, atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(flat[..., 1], expected_goal, atol=BOUNDARY_ATOL)


def test_trajectory_starts_and_ends_at_rest_on_the_poses(case):
    """Check q(0) = start, q(T) = goal (0 turns) and q'(0) = q'(T) = 0."""
    state, _, index = state_at(case.batch, [0.0, case.T])
    q, qd = state.q[:, 0, index], state.qd[:, 0, index]
    np.testing.assert_allclose(q[:, 0], case.task.start.as_array(), atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(q[:, 1], case.task.goal.as_array(), atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(qd, 0.0, atol=BOUNDARY_ATOL)
    assert state.turns[0] == 0


def test_passive_residual_vanishes_on_a_dense_grid(case):
    """Check the passive joint needs no torque anywhere (the constraint holds exactly)."""
    state, _ = dense_state(case.batch)
    residual = case.robot.inverse_dynamics(state.q, state.qd, state.qdd).passive_residual
    assert np.abs(residual).max() <= RESIDUAL_ATOL


def test_flat_outputs_are_the_centre_of_percussion(case):
    """Map the state to Y = (x + K cos, y + K sin) and back; theta from atan2."""
    state, _ = dense_state(case.batch)
    K, g0 = case.robot.K, case.robot.link.g0
    x, y, theta = state.q[:, 0]
    Y = state.flat[0, :, 0]
    np.testing.assert_allclose(Y[0], x + K * np.cos(theta), atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(Y[1], y + K * np.sin(theta), atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(x, Y[0] - K * np.cos(theta), atol=BOUNDARY_ATOL)
    sign = regularity_sign(case.robot.link, case.task)
    u1, u2 = state.flat[2, 0, 0], state.flat[2, 1, 0] + g0
    from_atan2 = np.arctan2(sign * u2, sign * u1)
    wrapped = np.angle(np.exp(1j * (theta - from_atan2)))
    np.testing.assert_allclose(wrapped, 0.0, atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(np.abs(state.rho[0]), np.hypot(u1, u2), rtol=IDENTITY_RTOL)


def test_flat_outputs_match_the_controllers_state_maps(case):
    """Rebuild Y..Y''' (Eq. 12-14) and Y'''' (Eq. 19) from the extended state."""
    state, comp = dense_state(case.batch)
    link = case.robot.link
    scale = np.abs(state.flat[:, :, 0]).max(axis=(1, 2))
    for n in range(0, state.q.shape[2], CONTROLLER_MAP_STRIDE):
        extended = ExtendedState(
            value=np.append(state.q[:, 0, n], comp.xi[0, n]),
            rate=np.append(state.qd[:, 0, n], comp.eta[0, n]),
            accel=np.append(state.qdd[:, 0, n], comp.sigma1[0, n]))
        rebuilt = flat_reference(link, extended)
        low = flat_from_compensated_state(link, extended.value[:3], extended.rate[:3],
                                          extended.value[3], extended.rate[3])
        np.testing.assert_allclose(low, rebuilt[:4], atol=0.0)
        for order in range(rebuilt.shape[0]):
            np.testing.assert_allclose(rebuilt[order], state.flat[order, :, 0, n],
                                       atol=FD_RTOL * scale[order])


def finite_difference_instants(case):
    """Return seeded random interior instants plus every near-singular instant."""
    rng = np.random.default_rng(SEED)
    lo, hi = INTERIOR
    singular = case.batch.near_singular_instants()[0] * case.T
    return np.concatenate([rng.uniform(lo * case.T, hi * case.T, N_RANDOM_INSTANTS),
                           singular[np.isfinite(singular)]])


def test_derivatives_match_finite_differences_in_time(case):
    """Check theta', x', y', theta'', x'', eta, sigma1 and Y^(k+1) by central differences."""
    instants = finite_difference_instants(case)
    step = FD_STEP_FRACTION * case.T
    state, comp, index = state_at(case.batch, np.concatenate(
        [instants - step, instants, instants + step]))
    before, at, after = np.split(index, 3)
    pairs = {
        'theta_dot': (state.q[2, 0], state.qd[2, 0]),
        'x_dot': (state.q[0, 0], state.qd[0, 0]),
        'y_dot': (state.q[1, 0], state.qd[1, 0]),
        'theta_ddot': (state.qd[2, 0], state.qdd[2, 0]),
        'x_ddot': (state.qd[0, 0], state.qdd[0, 0]),
        'y_ddot': (state.qd[1, 0], state.qdd[1, 0]),
        'eta': (comp.xi[0], comp.eta[0]),
        'sigma1': (comp.eta[0], comp.sigma1[0]),
    }
    for order in range(state.flat.shape[0] - 1):
        for axis in range(2):
            name = f'Y{axis + 1}^({order + 1})'
            pairs[name] = (state.flat[order, axis, 0], state.flat[order + 1, axis, 0])
    for name, (value, derivative) in pairs.items():
        numerical = (value[after] - value[before]) / (2.0 * step)
        tolerance = FD_RTOL * np.abs(derivative).max()
        error = np.abs(numerical - derivative[at]).max()
        assert error <= tolerance, f'{name}: finite-difference error {error:.3g} > {tolerance:.3g}'


def test_compensator_identities(case):
    """Check sigma2 = -K theta'' - g0 cos(theta), (x'', y'') = R (xi + K theta'^2, sigma2)."""
    state, comp = dense_state(case.batch)
    K, g0 = case.robot.K, case.robot.link.g0
    theta, theta_d, theta_dd = state.q[2, 0], state.qd[2, 0], state.qdd[2, 0]
    sigma2 = comp.sigma2[0]
    scale = np.abs(sigma2).max()
    np.testing.assert_allclose(sigma2, -K * theta_dd - g0 * np.cos(theta),
                               atol=IDENTITY_RTOL * scale)
    along = comp.xi[0] + K * theta_d ** 2
    c, s = np.cos(theta), np.sin(theta)
    np.testing.assert_allclose(state.qdd[0, 0], c * along - s * sigma2,
                               atol=IDENTITY_RTOL * scale)
    np.testing.assert_allclose(state.qdd[1, 0], s * along + c * sigma2,
                               atol=IDENTITY_RTOL * scale)
    np.testing.assert_allclose(state.rho[0], comp.xi[0] + g0 * s, atol=IDENTITY_RTOL * scale)


def test_batch_over_several_T_equals_one_by_one(case):
    """Evaluate five T values in one batch and one at a time: same numbers."""
    link, task = case.robot.link, case.task
    times = case.T * np.array(BATCH_T_FACTORS)
    batch = FlatTrajectoryBatch(link, task, times)
    s = np.linspace(0.0, 1.0, DENSE_UNIFORM)
    together = batch.state(s)
    minima = batch.near_singular_instants()
    for row, T in enumerate(times):
        single = FlatTrajectoryBatch(link, task, [T])
        alone = single.state(s)
        np.testing.assert_allclose(batch.coeffs[row], single.coeffs[0], rtol=IDENTITY_RTOL)
        for name in ('flat', 'q', 'qd', 'qdd'):
            np.testing.assert_allclose(getattr(together, name)[..., row, :],
                                       getattr(alone, name)[..., 0, :], rtol=IDENTITY_RTOL,
                                       atol=IDENTITY_RTOL)
        np.testing.assert_allclose(together.rho[row], alone.rho[0], rtol=IDENTITY_RTOL)
        assert together.turns[row] == alone.turns[0]
        own = single.near_singular_instants()[0]
        np.testing.assert_allclose(minima[row][np.isfinite(minima[row])], own,
                                   rtol=IDENTITY_RTOL)


def squared_regularity(batch, s):
    """Return |u|^2 = Y1''^2 + (Y2'' + g0)^2 from the flat outputs, ``(B, N)``."""
    second = batch.flat_outputs(s, max_order=2)[2]
    return second[0] ** 2 + (second[1] + batch.link.g0) ** 2


@pytest.mark.parametrize('T', SINGULAR_T)
def test_near_singular_instants_are_the_local_minima_of_rho(T):
    """Compare the exact interior minima of |rho|^2 with a 200k-point brute-force grid."""
    case = paper_case()
    batch = FlatTrajectoryBatch(case.robot.link, case.task, [T])
    exact = batch.near_singular_instants()[0]
    s = np.linspace(0.0, 1.0, BRUTE_FORCE_SAMPLES)
    spacing = s[1] - s[0]
    exact = exact[np.isfinite(exact) & (exact > 2.0 * spacing) & (exact < 1.0 - 2.0 * spacing)]
    value = squared_regularity(batch, s)[0]
    interior = np.flatnonzero((value[1:-1] < value[:-2]) & (value[1:-1] <= value[2:])) + 1
    np.testing.assert_allclose(exact, s[interior], atol=2.0 * spacing)
    around = squared_regularity(batch, np.concatenate([exact - spacing, exact + spacing]))[0]
    at = squared_regularity(batch, exact)[0]
    assert np.all(at <= np.minimum(*np.split(around, 2)))


@pytest.mark.parametrize('T', SINGULAR_T)
def test_near_singular_instants_exclude_the_rest_ends(T):
    """
    Check no instant is reported at the rest ends s = 0 or s = 1.

    With eta = 0 at rest, d|rho|^2/ds = 2 T rho eta vanishes at both ends,
    so the derivative always has roots there; rounding must not decide
    whether an end is reported as a near-singular instant (it is where
    rho = xi, set by the task, and lies outside the documented (0, 1)).
    """
    case = paper_case()
    batch = FlatTrajectoryBatch(case.robot.link, case.task, [T])
    exact = batch.near_singular_instants()[0]
    exact = exact[np.isfinite(exact)]
    assert np.all((exact > END_EXCLUSION) & (exact < 1.0 - END_EXCLUSION)), exact


@pytest.mark.parametrize('case_builder', [paper_case, gravity_case], ids=['paper', 'gravity'])
def test_regularity_polynomial_is_rho_squared(case_builder):
    """Evaluate the degree-10 coefficients and compare with |u|^2 from the outputs."""
    case = case_builder()
    batch = FlatTrajectoryBatch(case.robot.link, case.task, [case.T, 2.0 * case.T])
    s = np.random.default_rng(SEED).uniform(0.0, 1.0, N_RANDOM_INSTANTS)
    poly = batch.regularity_polynomial()
    assert poly.shape == (2, 11)
    direct = squared_regularity(batch, s)
    for row in range(2):
        np.testing.assert_allclose(np.polynomial.polynomial.polyval(s, poly[row]), direct[row],
                                   rtol=POLYNOMIAL_RTOL)


def test_sample_grid_hits_every_near_singular_instant():
    """Check the check grid is sorted, spans [0, 1] and samples each minimum exactly."""
    case = paper_case()
    batch = FlatTrajectoryBatch(case.robot.link, case.task, SINGULAR_T)
    grid = batch.sample_grid(CHECK_UNIFORM, CHECK_LOCAL)
    minima = batch.near_singular_instants()
    assert np.all(np.diff(grid, axis=1) >= 0.0)
    np.testing.assert_array_equal(grid[:, 0], 0.0)
    np.testing.assert_array_equal(grid[:, -1], 1.0)
    for row, row_minima in zip(grid, minima):
        for instant in row_minima[np.isfinite(row_minima)]:
            assert np.abs(row - instant).min() <= np.finfo(float).eps


def local_peak_times(t, values):
    """Return the times of the interior local maxima of ``values``, largest first."""
    peaks = np.flatnonzero((values[1:-1] > values[:-2]) & (values[1:-1] >= values[2:])) + 1
    return t[peaks[np.argsort(values[peaks])[::-1]]]


def test_paper_features_at_the_published_T():
    """Check two fast link rotations near 3 s and 11 s, theta 0 -> 45 deg, 0 turns."""
    case = paper_case()
    state, _ = dense_state(case.batch)
    t, theta, theta_d = state.t[0], state.q[2, 0], state.qd[2, 0]
    peaks = np.sort(local_peak_times(t, np.abs(theta_d))[:2])
    np.testing.assert_allclose(peaks, PAPER_ROTATION_TIMES, atol=ROTATION_TIME_TOL)
    for peak in peaks:
        window = np.abs(t - peak) <= ROTATION_WINDOW
        assert np.ptp(theta[window]) >= FAST_ROTATION_MIN_ANGLE
    assert theta[0] == pytest.approx(0.0, abs=BOUNDARY_ATOL)
    assert math.degrees(theta[-1]) == pytest.approx(45.0, abs=BOUNDARY_ATOL)
    assert state.turns[0] == 0


def simulate_open_loop(case):
    """
    Integrate M(q) q'' = rhs(q, q', f(t)) from rest with the planned forces.

    The forces are evaluated exactly at each t from the flat outputs: they
    depend on theta only through cos and sin, so the single-sample angle
    branch of ``state`` does not matter.
    """
    batch, robot, T = case.batch, case.robot, case.T

    def rhs(t, y):
        s = np.array([[min(max(t / T, 0.0), 1.0)]])
        planned = batch.state(s)
        forces = robot.inverse_dynamics(planned.q[:, 0, 0], planned.qd[:, 0, 0],
                                        planned.qdd[:, 0, 0]).forces
        return np.concatenate([y[3:], robot.forward_dynamics(y[:3], y[3:], forces)])

    y0 = np.concatenate([case.task.start.as_array(), np.zeros(3)])
    return solve_ivp(rhs, (0.0, T), y0, method='DOP853', rtol=SIMULATION_RTOL,
                     atol=SIMULATION_ATOL)


def test_open_loop_simulation_reaches_the_goal(case):
    """Check the feed-forward forces alone bring the simulated robot to the goal, at rest."""
    solution = simulate_open_loop(case)
    assert solution.success, solution.message
    end = solution.y[:, -1]
    goal = case.task.goal.as_array()
    np.testing.assert_allclose(end[:2], goal[:2], atol=GOAL_POSITION_TOL)
    assert end[2] == pytest.approx(goal[2], abs=GOAL_ANGLE_TOL)
    np.testing.assert_allclose(end[3:], 0.0, atol=GOAL_VELOCITY_TOL)


def test_plan_evaluate_matches_the_flat_batch():
    """Check ``Plan.evaluate`` at random times: same state, forces and branch as the batch."""
    case = paper_case()
    config = load_planner_config()
    plan = Planner(config).plan(config.start, config.goal, T=case.T)
    times = np.sort(np.random.default_rng(SEED).uniform(0.0, case.T, N_RANDOM_INSTANTS))
    table = plan.evaluate(times)
    state, comp, index = state_at(case.batch, times)
    forces = case.robot.inverse_dynamics(state.q, state.qd, state.qdd).forces
    np.testing.assert_allclose(table.t, times, rtol=IDENTITY_RTOL)
    np.testing.assert_allclose(table.q, state.q[:, 0, index].T, atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(table.qd, state.qd[:, 0, index].T, atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(table.forces, forces[:, 0, index].T, atol=BOUNDARY_ATOL)
    np.testing.assert_allclose(table.sigma1, comp.sigma1[0, index], atol=BOUNDARY_ATOL)


def test_regularity_sign_follows_xi_and_gravity():
    """Check rho < 0 on the paper's branch and rho > 0 on the gravity case's."""
    paper, gravity = paper_case(), gravity_case()
    assert regularity_sign(paper.robot.link, paper.task) == -1.0
    assert regularity_sign(gravity.robot.link, gravity.task) == 1.0
    state, _ = dense_state(gravity.batch)
    assert np.all(state.rho > 0.0)


def test_opposite_rho_signs_at_the_ends_are_rejected():
    """Reject xi_s = -5, xi_g = +5 under gravity: rho changes sign, the link would flip."""
    gravity = gravity_case()
    task = dataclasses.replace(gravity.task, xi_s=-GRAVITY_XI)
    with pytest.raises(ValueError, match='same sign at start and goal'):
        FlatTrajectoryBatch(gravity.robot.link, task, [GRAVITY_T])


def test_zero_rho_at_an_end_is_rejected():
    """Reject xi_s = 0 at theta_s = 0: the angle is undefined at rho = 0."""
    paper = paper_case()
    task = dataclasses.replace(paper.task, xi_s=0.0)
    with pytest.raises(ValueError, match='must be non-zero at start and goal'):
        FlatTrajectoryBatch(paper.robot.link, task, [PAPER_T])


@pytest.mark.parametrize('T', [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_T_is_rejected(T):
    """Reject T <= 0, NaN and infinity."""
    paper = paper_case()
    with pytest.raises(ValueError, match='finite and positive'):
        FlatTrajectoryBatch(paper.robot.link, paper.task, [PAPER_T, T])


@pytest.mark.parametrize('coordinates, name', [((math.nan, 1.0, 0.0), 'pose.x'),
                                               ((0.0, math.inf, 0.0), 'pose.y'),
                                               ((0.0, 1.0, math.nan), 'pose.theta')])
def test_pose_rejects_non_finite_coordinates(coordinates, name):
    """Reject NaN and infinite pose coordinates, naming the coordinate."""
    with pytest.raises(ValueError, match=name):
        Pose2D(*coordinates)


def test_task_rejects_non_finite_compensator_values():
    """Reject a NaN xi at the goal, naming it."""
    with pytest.raises(ValueError, match='boundary.xi_g'):
        RestToRestTask(Pose2D(0.0, 0.0, 0.0), Pose2D(1.0, 0.0, 0.0), xi_s=-0.1, xi_g=math.nan,
                       eta_s=0.0, eta_g=0.0)
