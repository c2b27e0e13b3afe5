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
Tests of the minimum-time search and of ``Planner.plan``.

The dense scan is the reference for the other methods; the scan itself is
checked against its own constraint checker at the interval ends and
against a brute-force evaluation (200k samples) of the trajectory at its
optimum. Seeded generators make every stochastic run reproducible.
"""

import dataclasses
import json
import math

import numpy as np
import pytest

from xr_planner_ros.core.constraints import Winding
from xr_planner_ros.core.flatness import FlatTrajectoryBatch, Pose2D
from xr_planner_ros.core.paper_mode import evaluate_fixed, minimum_time
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.parameter_table import default_values
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.result import Method, PlanResult, Status
from xr_planner_ros.core.search_settings import OptimizerSettings

PAPER_T = 16.3846
N_SEEDS = 20
OPTIMUM_TOL = 1e-3
# Structure of the feasible set of T on the paper's task. The centres are
# the scan's boundaries; the tolerance is loose on purpose (structure, not
# digits): see test_scan_optimum_is_feasible_on_a_fine_grid for the digits.
EXACT_INTERVAL = (16.2789, 16.4839)
ANY_INTERVAL_STARTS = (7.5334, 16.2789, 21.7166)
ANY_INTERVAL_TURNS = (-1, 0, 1)
STRUCTURE_TOL = 0.03
SQP_LOCAL_OPTIMUM = 21.7166
SCAN_RESOLUTION = 1e-6
OUTSIDE_STEP = 1e-5
BRUTE_FORCE_SAMPLES = 200001
BRUTE_PEAK_TOL = 1e-4
CERTIFIED_GAP = 1e-3
HOPELESS_FORCE = 1.0
GRAVITY_OVERRIDES = ('robot.g0=9.81', 'boundary.xi_s=5.0', 'boundary.xi_g=5.0',
                     'limits.force=200.0', 'limits.acceleration=100.0',
                     'limits.velocity=10.0', 'limits.position_min=[-5.0, -5.0]',
                     'limits.position_max=[5.0, 5.0]')
RESULT_FIELDS = ('T', 'feasible', 'status', 'method', 'winding', 'iterations', 'evaluations',
                 'wall_time_s', 'intervals', 'binding_constraint', 'margins', 'turns',
                 'message')
CONTINUOUS_PREFIXES = ('position', 'velocity', 'acceleration', 'force')


def settings_for(planner, method, **changes):
    """Return the configured optimiser settings with another method."""
    return dataclasses.replace(planner.config.optimizer, method=method, **changes)


def run(planner, task, method, winding, seed=0, **changes):
    """Run one minimum-time search on the paper's task with a seeded generator."""
    return minimum_time(planner.checker(task, winding), settings_for(planner, method, **changes),
                        rng=np.random.default_rng(seed))


@pytest.fixture(scope='module')
def scans(planner, task):
    """Return the scan result of each winding mode (computed once)."""
    return {winding: run(planner, task, Method.SCAN, winding) for winding in Winding}


def test_scan_exact_winding_lists_one_interval(planner, task, scans):
    """Find one feasible interval around [16.28, 16.48] s and return its start."""
    result = scans[Winding.EXACT]
    assert result.status is Status.OPTIMAL and result.feasible
    assert len(result.intervals) == 1
    start, end = result.intervals[0]
    np.testing.assert_allclose([start, end], EXACT_INTERVAL, atol=STRUCTURE_TOL)
    assert result.T == start
    assert result.turns == 0


def test_scan_any_winding_lists_three_intervals(scans):
    """Find three intervals starting near 7.53, 16.28 and 21.72 s, with -1, 0, +1 turns."""
    result = scans[Winding.ANY]
    assert result.status is Status.OPTIMAL and result.feasible
    starts = [a for a, _ in result.intervals]
    np.testing.assert_allclose(starts, ANY_INTERVAL_STARTS, atol=STRUCTURE_TOL)
    assert all(a < b for a, b in result.intervals)
    assert all(b1 < a2 for (_, b1), (a2, _) in zip(result.intervals, result.intervals[1:]))
    assert result.T == starts[0]
    assert result.turns == ANY_INTERVAL_TURNS[0]
    np.testing.assert_allclose(result.intervals[1], scans[Winding.EXACT].intervals[0],
                               atol=SCAN_RESOLUTION)


@pytest.mark.parametrize('winding', list(Winding), ids=lambda w: w.value)
def test_scan_intervals_agree_with_the_checker(planner, task, scans, winding):
    """Check feasible inside each interval and infeasible just outside (own checker)."""
    checker = planner.checker(task, winding)
    for start, end in scans[winding].intervals:
        inside = checker.check([start, 0.5 * (start + end), end])
        assert inside.feasible.all()
        outside = checker.check([start - OUTSIDE_STEP, end + OUTSIDE_STEP])
        assert not outside.feasible.any()
    turns = checker.check([0.5 * (a + b) for a, b in scans[winding].intervals]).turns
    expected = ANY_INTERVAL_TURNS if winding is Winding.ANY else (0,)
    assert tuple(turns) == expected


def brute_force_peak(planner, task, T):
    """Return the largest normalised continuous limit value and the turns on a 200k grid."""
    limits, robot = planner.config.limits, planner.robot
    samples = FlatTrajectoryBatch(robot.link, task, [T]).state(
        np.linspace(0.0, 1.0, BRUTE_FORCE_SAMPLES))
    forces = robot.inverse_dynamics(samples.q, samples.qd, samples.qdd).forces
    lo, hi = np.array(limits.position_min), np.array(limits.position_max)
    peaks = []
    for j in range(2):
        half, centre = 0.5 * (hi[j] - lo[j]), 0.5 * (hi[j] + lo[j])
        peaks += [np.abs(samples.q[j] - centre).max() / half,
                  np.abs(samples.qd[j]).max() / limits.velocity,
                  np.abs(samples.qdd[j]).max() / limits.acceleration,
                  np.abs(forces[j]).max() / limits.force]
    return max(peaks), int(samples.turns[0])


@pytest.mark.parametrize('winding', list(Winding), ids=lambda w: w.value)
def test_scan_optimum_is_feasible_on_a_fine_grid(planner, task, scans, winding):
    """
    Check the certified optimum against a brute-force check of its trajectory.

    At the optimum every limit must hold on a 200k-point grid (to 1e-4),
    and 1 ms earlier some limit must fail: the optimum is then certified
    to 1e-3 s by a check independent of the checker's sampling.
    """
    T = scans[winding].T
    peak, turns = brute_force_peak(planner, task, T)
    assert peak <= 1.0 + BRUTE_PEAK_TOL, f'T={T:.6f} s violates a limit by {peak - 1.0:.3%}'
    earlier, _ = brute_force_peak(planner, task, T - CERTIFIED_GAP)
    assert earlier > 1.0
    assert turns == scans[winding].turns


@pytest.mark.parametrize('winding', list(Winding), ids=lambda w: w.value)
def test_pso_reaches_the_scan_optimum_for_every_seed(planner, task, scans, winding):
    """Run the default PSO with 20 seeds: each ends within 1 ms of the scan optimum."""
    for seed in range(N_SEEDS):
        result = run(planner, task, Method.PSO, winding, seed=seed)
        assert result.status is Status.CONVERGED and result.feasible, (seed, result.message)
        assert abs(result.T - scans[winding].T) <= OPTIMUM_TOL, (seed, result.T)


@pytest.mark.parametrize('winding', list(Winding), ids=lambda w: w.value)
def test_evolutionary_reaches_the_scan_optimum(planner, task, scans, winding):
    """Run differential evolution: it ends within 1 ms of the scan optimum."""
    result = run(planner, task, Method.EVOLUTIONARY, winding, seed=1)
    assert result.status is Status.CONVERGED and result.feasible, result.message
    assert abs(result.T - scans[winding].T) <= OPTIMUM_TOL


def test_sqp_any_winding_stops_at_a_local_optimum(planner, task, scans):
    """Start SLSQP at T0 = 30 s: it stops at ~21.72 s, far above the global 7.53 s."""
    result = run(planner, task, Method.SQP, Winding.ANY)
    assert result.status is Status.CONVERGED and result.feasible, result.message
    assert result.T == pytest.approx(SQP_LOCAL_OPTIMUM, abs=OPTIMUM_TOL)
    assert result.T > scans[Winding.ANY].T + 1.0
    assert result.T == pytest.approx(scans[Winding.ANY].intervals[2][0], abs=OPTIMUM_TOL)


def test_sqp_exact_winding_reports_infeasible_honestly(planner, task):
    """Start SLSQP at T0 = 30 s with exact winding: infeasible, binding 'winding', no T."""
    result = run(planner, task, Method.SQP, Winding.EXACT)
    assert result.status is Status.INFEASIBLE
    assert not result.feasible
    assert math.isnan(result.T)
    assert result.binding_constraint == 'winding'
    assert 'turn' in result.message and 'infeasible' in result.message


@pytest.mark.parametrize('method', list(Method), ids=lambda m: m.value)
def test_every_method_returns_the_complete_named_result(planner, task, method):
    """Check every field of PlanResult, its types, and its JSON form."""
    result = run(planner, task, method, Winding.ANY)
    assert isinstance(result, PlanResult)
    names = {f.name for f in dataclasses.fields(result)}
    assert set(RESULT_FIELDS) <= names
    assert isinstance(result.status, Status)
    assert result.method == method.value
    assert result.winding == Winding.ANY.value
    assert isinstance(result.iterations, int) and result.iterations >= 1
    assert isinstance(result.evaluations, int) and result.evaluations >= 1
    assert result.wall_time_s >= 0.0
    assert isinstance(result.intervals, list)
    assert bool(result.intervals) == (method is Method.SCAN)
    assert isinstance(result.turns, int)
    assert isinstance(result.binding_constraint, str) and result.binding_constraint
    assert result.binding_constraint in result.message
    assert set(result.margins) == set(planner.checker(task).names)
    document = json.loads(json.dumps(result.as_dict()))
    assert set(RESULT_FIELDS) <= set(document)
    assert document['status'] == result.status.value


@pytest.mark.parametrize('method', list(Method), ids=lambda m: m.value)
def test_feasible_flag_is_a_python_bool(planner, task, method):
    """
    Check ``PlanResult.feasible`` is a ``bool``, as documented, not ``numpy.bool_``.

    A ``numpy.bool_`` is not JSON serialisable (``json.dumps`` of the field
    raises ``TypeError``) and ``result.feasible is True`` is false.
    """
    result = run(planner, task, method, Winding.ANY)
    assert type(result.feasible) is bool, type(result.feasible)


@pytest.mark.parametrize('method', [Method.PSO, Method.EVOLUTIONARY], ids=lambda m: m.value)
def test_seeded_runs_are_reproducible(planner, task, method):
    """Repeat a seeded run: same T, iterations and evaluations."""
    first = run(planner, task, method, Winding.EXACT, seed=3)
    again = run(planner, task, method, Winding.EXACT, seed=3)
    assert (first.T, first.iterations, first.evaluations) == (
        again.T, again.iterations, again.evaluations)


def test_planner_plan_defaults_to_the_configured_seed(planner):
    """Plan twice without a generator: the configured seed makes both runs equal."""
    config = planner.config
    first = planner.plan(config.start, config.goal).result
    again = planner.plan(config.start, config.goal).result
    assert first.T == again.T and first.evaluations == again.evaluations
    assert first.method == Method.PSO.value


def test_planner_plan_overrides_method_and_winding(planner, scans):
    """Override method and winding per call: the scan's 'any' optimum with -1 turn."""
    config = planner.config
    plan = planner.plan(config.start, config.goal, method='scan', winding='any')
    assert plan.result.T == pytest.approx(scans[Winding.ANY].T, abs=SCAN_RESOLUTION)
    assert plan.result.turns == ANY_INTERVAL_TURNS[0]


def test_planner_plan_at_a_given_T_evaluates_without_search(planner):
    """Evaluate T = 16.3846 s: feasible, method 'fixed', one evaluation."""
    config = planner.config
    result = planner.plan(config.start, config.goal, T=PAPER_T).result
    assert result.status is Status.FEASIBLE and result.feasible
    assert result.method == 'fixed'
    assert result.T == PAPER_T
    assert result.evaluations == 1


def test_gravity_plan_is_feasible_and_certified():
    """Plan the task under g0 = 9.81 with xi = 5 by scan: an optimal, feasible T."""
    config = load_planner_config(overrides=GRAVITY_OVERRIDES + ('optimizer.method=scan',))
    planner = Planner(config)
    result = planner.plan(config.start, config.goal).result
    assert result.status is Status.OPTIMAL and result.feasible
    assert result.turns == 0
    assert result.intervals and result.T == result.intervals[0][0]


def hopeless_planner(method):
    """Return a planner whose 1 N force limit no T can satisfy."""
    return Planner(load_planner_config(overrides=(f'limits.force={HOPELESS_FORCE}',
                                                  f'optimizer.method={method}')))


@pytest.mark.parametrize('method', ['pso', 'scan'])
def test_limits_no_T_satisfies_give_an_infeasible_result_with_the_reason(method):
    """Check a 1 N force limit: infeasible, no T, message naming the binding constraint."""
    planner = hopeless_planner(method)
    config = planner.config
    result = planner.plan(config.start, config.goal).result
    assert result.status is Status.INFEASIBLE and not result.feasible
    assert math.isnan(result.T)
    assert result.binding_constraint in planner.checker(planner.task(config.start,
                                                                     config.goal)).names
    assert f'binding constraint {result.binding_constraint}' in result.message
    if method == 'scan':
        assert result.binding_constraint == 'force_x'


def test_a_given_T_that_violates_a_limit_is_reported_infeasible():
    """Evaluate T = 16.3846 s under a 1 N force limit: infeasible at that T, force named."""
    planner = hopeless_planner('pso')
    config = planner.config
    result = planner.plan(config.start, config.goal, T=PAPER_T).result
    assert result.status is Status.INFEASIBLE
    assert result.T == PAPER_T
    assert result.binding_constraint == 'force_x'
    assert 'at the given T' in result.message


def test_goal_outside_the_joint_range_is_infeasible_with_the_reason(planner):
    """Plan to x = 5 m (range [-1, 3] m): infeasible, the message says which joint."""
    goal = Pose2D(5.0, 2.0, math.pi / 4.0)
    result = planner.plan(planner.config.start, goal).result
    assert result.status is Status.INFEASIBLE and math.isnan(result.T)
    assert 'goal x=5 m is outside the joint range' in result.message


def test_start_equal_to_goal_is_rejected(planner):
    """Reject a task with no motion, also when the angles differ by a whole turn."""
    start = planner.config.start
    same = Pose2D(start.x, start.y, start.theta + 2.0 * math.pi)
    with pytest.raises(ValueError, match='start equals goal'):
        planner.plan(start, same)


def test_nan_in_a_pose_is_rejected():
    """Reject NaN in the goal before anything is planned."""
    with pytest.raises(ValueError, match='pose.y must be finite'):
        Pose2D(1.5, math.nan, 0.0)


@pytest.mark.parametrize('which', ['start', 'goal'])
@pytest.mark.parametrize('theta', [1e300, -1e17, 2.0 * math.pi * 1e6 + 1.0])
def test_an_angle_whose_turns_cannot_be_represented_is_rejected(planner, which, theta):
    """An angle beyond a million turns: ValueError with the reason (was IndexError at 1e300)."""
    poses = {'start': planner.config.start, 'goal': planner.config.goal}
    poses[which] = Pose2D(poses[which].x, poses[which].y, theta)
    with pytest.raises(ValueError, match=f'{which} theta=.* turns cannot be represented'):
        planner.plan(poses['start'], poses['goal'])


def test_an_angle_of_a_million_turns_is_planned_honestly(planner):
    """At the bound the angle is still planned: infeasible for the exact winding, by turns."""
    goal = Pose2D(1.5, 2.0, 2.0 * math.pi * 1e6)
    result = planner.plan(planner.config.start, goal).result
    assert result.status is Status.INFEASIBLE and result.binding_constraint == 'winding'


def test_a_global_search_with_no_feasible_sample_is_infeasible_not_an_error(planner, task):
    """A swarm 'found' with no feasible T seen gives NaN and the reason, never IndexError."""
    from xr_planner_ros.core import paper_mode
    checker = planner.checker(task, Winding.EXACT)
    seen = paper_mode._SeenChecks()
    seen.record(checker.check([2.0, 3.0]))
    outcome = paper_mode._best_after_polish(checker, planner.config.optimizer, 2.0, True, seen)
    assert math.isnan(outcome.T)
    assert outcome.note == 'no sampled T satisfied every constraint'
    T_all, ok_all, excess = seen.arrays()
    assert not ok_all.any()
    assert paper_mode._confirm_and_polish(checker, planner.config.optimizer, T_all, ok_all,
                                          excess) is None


def test_negative_mass_is_rejected():
    """Reject a negative mass given as an override, naming it."""
    with pytest.raises(ValueError, match='robot.m3'):
        load_planner_config(overrides=('robot.m3=-1.0',))


@pytest.mark.parametrize('T_min, T_max', [(10.0, 10.0), (20.0, 10.0), (0.0, 10.0),
                                          (1.0, math.inf)])
def test_an_empty_T_range_is_rejected(T_min, T_max):
    """Reject T_min >= T_max, T_min <= 0 and infinite bounds, naming both bounds."""
    with pytest.raises(ValueError, match='optimizer.T_m'):
        dataclasses.replace(OptimizerSettings.from_values(default_values()), T_min=T_min,
                            T_max=T_max)


def test_a_non_positive_given_T_is_rejected(planner):
    """Reject T = -1 s as input, not as an infeasible plan."""
    config = planner.config
    with pytest.raises(ValueError, match='T must be positive'):
        planner.plan(config.start, config.goal, T=-1.0)


def test_evaluate_fixed_counts_one_evaluation(planner, task):
    """Check a fixed T costs one trajectory evaluation."""
    result = evaluate_fixed(planner.checker(task), PAPER_T)
    assert result.evaluations == 1 and result.iterations == 0


@pytest.mark.parametrize('method', [Method.SCAN, Method.PSO, Method.EVOLUTIONARY])
def test_a_T_min_just_below_the_boundary_is_judged_at_the_final_verdict(planner, task, scans,
                                                                        method):
    """With T_min in the sliver where coarse samples pass, the plan is still feasible."""
    boundary = scans[Winding.EXACT].T
    result = run(planner, task, method, Winding.EXACT, T_min=boundary - 1e-6)
    assert result.feasible, result.message
    assert result.T == pytest.approx(boundary, abs=2e-6)
    for start, _ in result.intervals:
        assert planner.checker(task, Winding.EXACT).check([start]).feasible[0]


def test_swarm_converges_on_a_smooth_bowl():
    """The generic swarm reaches the minimum of a 4-D bowl (the stall rule sees real gains)."""
    from xr_planner_ros.core.search_settings import PSOSettings
    from xr_planner_ros.core.swarm import particle_swarm
    settings = dataclasses.replace(PSOSettings.from_values(default_values()), particles=24,
                                   iterations=200, stall_iterations=10, tolerance=1e-12)
    for seed in range(3):
        swarm = particle_swarm(lambda x: np.sum((x - 0.3) ** 2, axis=1), -np.ones(4),
                               np.ones(4), settings, np.random.default_rng(seed))
        assert swarm.value < 1e-5
        assert swarm.personal_value[0] == swarm.value
        assert np.all(np.diff(swarm.personal_value) >= 0.0)


def test_swarm_lower_bound_skips_particles_without_changing_the_run():
    """A particle that cannot beat its personal best is not evaluated; the run is the same."""
    from xr_planner_ros.core.search_settings import PSOSettings
    from xr_planner_ros.core.swarm import particle_swarm
    feasible = [(0.3, 0.35), (0.6, 0.9)]

    def objective(x, rows):
        rows.append(x.shape[0])
        t = x[:, 0]
        inside = np.zeros(t.size, bool)
        for low, high in feasible:
            inside |= (t >= low) & (t <= high)
        distance = np.min([np.abs(t - (low + high) / 2) for low, high in feasible], axis=0)
        return np.where(inside, t, 2.0 + distance)

    settings = dataclasses.replace(PSOSettings.from_values(default_values()), particles=16,
                                   iterations=30, stall_iterations=30)
    for seed in range(5):
        plain_rows, bounded_rows = [], []
        plain = particle_swarm(lambda x: objective(x, plain_rows), [0.0], [1.0], settings,
                               np.random.default_rng(seed))
        bounded = particle_swarm(lambda x: objective(x, bounded_rows), [0.0], [1.0], settings,
                                 np.random.default_rng(seed), lower_bound=lambda x: x[:, 0])
        assert bounded.value == plain.value and bounded.iterations == plain.iterations
        np.testing.assert_array_equal(bounded.personal_x, plain.personal_x)
        assert sum(bounded_rows) < sum(plain_rows)


def test_swarm_stop_ends_the_run_before_an_iteration_and_says_so():
    """``stop`` is asked before every iteration; True ends the run with the best so far."""
    from xr_planner_ros.core.search_settings import PSOSettings
    from xr_planner_ros.core.swarm import particle_swarm
    settings = dataclasses.replace(PSOSettings.from_values(default_values()), particles=8,
                                   iterations=50, stall_iterations=50, tolerance=0.0)
    asked = []

    def stop_after_three():
        asked.append(True)
        return len(asked) > 3

    def bowl(x):
        return np.sum(x ** 2, axis=1)

    stopped = particle_swarm(bowl, -np.ones(2), np.ones(2), settings,
                             np.random.default_rng(0), stop=stop_after_three)
    assert stopped.iterations == 3 and stopped.stopped
    free = particle_swarm(bowl, -np.ones(2), np.ones(2), settings, np.random.default_rng(0))
    assert free.iterations == 50 and not free.stopped
    assert free.value <= stopped.value


@pytest.mark.parametrize('lowest_offset, runner_up_offsets', [
    (-1e-4, [1e-3, 2e-3]),        # the lowest fails, the first runner-up passes
    (-1e-4, [-5e-5, 3e-3]),       # the first runner-up fails too, the second passes
    (2e-3, [4e-3, 6e-3])])        # the lowest passes: bisect below it
def test_confirmation_finds_the_boundary_when_the_search_was_too_lenient(
        planner, task, scans, lowest_offset, runner_up_offsets):
    """A search's lowest 'feasible' T may fail the final verdict: the boundary is still found."""
    from xr_planner_ros.core import paper_mode
    from xr_planner_ros.core.boundary import bisection_excess
    from xr_planner_ros.core.constraints import GLOBAL_SEARCH_PRECISION
    boundary = scans[Winding.EXACT].T
    checker = planner.checker(task, Winding.EXACT)
    T_all = boundary + np.array([-0.05, lowest_offset] + runner_up_offsets)
    ok_all = np.array([False, True, True, True])
    with checker.at_precision(GLOBAL_SEARCH_PRECISION):
        excess = bisection_excess(checker.check(T_all))
    settings = planner.config.optimizer
    outcome = paper_mode._confirm_and_polish(checker, settings, T_all, ok_all, excess)
    found = outcome.T
    assert found == pytest.approx(boundary, abs=2 * settings.boundary_resolution)
    assert found >= boundary - settings.boundary_resolution
    assert checker.check([found]).feasible[0]
    assert outcome.final_report.T[0] == found and outcome.final_report.feasible[0]
