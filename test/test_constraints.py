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
Tests of the constraint check: normalisation, margins, binding, peaks.

Independent checks: every normalised value is recomputed from the samples
by hand, and the sampled peaks are compared with a brute-force evaluation
of the same trajectory on a very fine uniform grid (200k samples), the
minimum of |rho| with a bounded scalar minimisation around the grid's
minimum.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from xr_planner_ros.core.constraints import (ConstraintChecker, Limits, SamplingSettings,
                                             Winding)
from xr_planner_ros.core.flatness import FlatTrajectoryBatch

PAPER_T = 16.3846
# T values near the paper's and at the optimum boundaries (from the scan), plus
# two T values close to a singular one, where the force peak is very narrow.
PEAK_CHECK_T = (7.5334, 16.2789, PAPER_T, 16.4839, 21.7166, 14.5549, 19.1190)
CHECK_T = (8.0, 12.0, PAPER_T, 20.0, 24.0, 35.0)
# Inside the third feasible interval of the 'any' winding scan: +1 turn.
ONE_TURN_T = 24.0
BRUTE_FORCE_SAMPLES = 200001
# The checker may under-estimate a peak by at most this fraction of it.
PEAK_RTOL = 1e-3
# The final check's peaks are exact to this fraction (a parabola through
# the wide early refinement brackets once over-estimated peaks by up to 7e-5).
EXACT_PEAK_RTOL = 1e-7
RHO_MIN_RTOL = 1e-6
REFINEMENT_HEADROOM = 0.02
DEFINITION_RTOL = 1e-12
TIGHT_VELOCITY = 0.5
CONTINUOUS_PREFIXES = ('position', 'velocity', 'acceleration', 'force')


@pytest.fixture
def checker(planner, task):
    """Return a fresh exact-winding checker of the paper's task."""
    return planner.checker(task, Winding.EXACT)


def hand_normalised_values(robot, limits, samples):
    """Return ``{name: (B,)}`` recomputed from sampled states, following the module doc."""
    lo, hi = np.array(limits.position_min), np.array(limits.position_max)
    forces = robot.inverse_dynamics(samples.q, samples.qd, samples.qdd).forces
    values = {}
    for j, joint in enumerate(robot.active_joint_names):
        centre, half = 0.5 * (lo[j] + hi[j]), 0.5 * (hi[j] - lo[j])
        values[f'position_{joint}'] = np.abs(samples.q[j] - centre).max(axis=1) / half
        values[f'velocity_{joint}'] = np.abs(samples.qd[j]).max(axis=1) / limits.velocity
        values[f'acceleration_{joint}'] = (np.abs(samples.qdd[j]).max(axis=1)
                                           / limits.acceleration)
        values[f'force_{joint}'] = np.abs(forces[j]).max(axis=1) / limits.force
    values['rho'] = limits.rho_min / np.abs(samples.rho).min(axis=1)
    return values


def test_values_and_margins_follow_their_definitions(planner, checker):
    """Check each value = peak / limit on the checker's samples and margin = 1 - value."""
    report = checker.check(CHECK_T)
    _, samples = checker.samples(CHECK_T)
    expected = hand_normalised_values(planner.robot, planner.config.limits, samples)
    assert set(report.names) == set(expected)
    for column, name in enumerate(report.names):
        value = report.values[:, column]
        if name == 'rho':
            np.testing.assert_allclose(value, expected[name], rtol=DEFINITION_RTOL)
            continue
        # Peaks are refined between samples: never below the sampled peak,
        # and close to it (the brute-force test bounds them from above).
        assert np.all(value >= expected[name] * (1.0 - DEFINITION_RTOL)), name
        assert np.all(value <= expected[name] * (1.0 + REFINEMENT_HEADROOM)), name
    for row in range(len(CHECK_T)):
        margins = report.margins(row)
        assert list(margins) == list(report.names)
        for column, name in enumerate(report.names):
            assert margins[name] == pytest.approx(1.0 - report.values[row, column],
                                                  rel=DEFINITION_RTOL)


def test_peak_feasible_and_violation_are_consistent(checker):
    """Check peak = max value, feasible = peak <= 1 and winding ok, violation 0 iff feasible."""
    report = checker.check(np.append(np.linspace(5.0, 40.0, 71), PAPER_T))
    np.testing.assert_array_equal(report.peak, report.values.max(axis=1))
    np.testing.assert_array_equal(report.feasible, (report.peak <= 1.0) & report.winding_ok)
    np.testing.assert_array_equal(report.violation == 0.0, report.feasible)
    assert report.feasible.any() and not report.feasible.all()


def test_binding_constraint_is_the_largest_value(checker):
    """Name the constraint with the largest value; force_x at the paper's T."""
    report = checker.check(CHECK_T)
    for row in range(len(CHECK_T)):
        if report.winding_ok[row]:
            assert report.binding(row) == report.names[int(np.argmax(report.values[row]))]
    assert report.binding(list(CHECK_T).index(PAPER_T)) == 'force_x'


def test_a_tight_velocity_limit_becomes_binding(planner, task):
    """Check a 0.5 m/s velocity limit makes velocity_x binding and infeasible."""
    limits = dataclasses.replace(planner.config.limits, velocity=TIGHT_VELOCITY)
    report = ConstraintChecker(planner.robot, task, limits).check([PAPER_T])
    assert report.binding(0) == 'velocity_x'
    assert report.margins(0)['velocity_x'] < 0.0
    assert not report.feasible[0]


def test_winding_binds_when_only_the_turns_are_wrong(planner, task):
    """Check +1 turn within every limit: infeasible for exact winding, feasible for any."""
    exact = planner.checker(task, Winding.EXACT).check([ONE_TURN_T])
    assert exact.turns[0] == 1
    assert exact.peak[0] <= 1.0
    assert not exact.feasible[0]
    assert exact.binding(0) == 'winding'
    assert exact.violation[0] > 0.0
    any_winding = planner.checker(task, 'any').check([ONE_TURN_T])
    assert any_winding.feasible[0]
    assert any_winding.binding(0) != 'winding'


def test_evaluations_count_every_checked_T(checker):
    """Count one evaluation per checked motion time."""
    checker.check(CHECK_T)
    checker.check([PAPER_T])
    assert checker.evaluations == len(CHECK_T) + 1


def brute_force_values(robot, task, limits, T):
    """Return ``{name: value}`` of the continuous limits on a 200k-point uniform grid."""
    batch = FlatTrajectoryBatch(robot.link, task, [T])
    samples = batch.state(np.linspace(0.0, 1.0, BRUTE_FORCE_SAMPLES))
    values = hand_normalised_values(robot, limits, samples)
    return {name: float(value[0]) for name, value in values.items()
            if name.startswith(CONTINUOUS_PREFIXES)}


@pytest.mark.parametrize('T', PEAK_CHECK_T)
def test_checker_does_not_underestimate_peaks(planner, task, checker, T):
    """Compare each sampled peak with the 200k-point brute force: at most 0.1 % below."""
    report = checker.check([T])
    brute = brute_force_values(planner.robot, task, planner.config.limits, T)
    short = {name: (float(report.values[0, report.names.index(name)]), value)
             for name, value in brute.items()
             if report.values[0, report.names.index(name)] < (1.0 - PEAK_RTOL) * value}
    assert not short, 'checker below brute force (checker, brute): ' + ', '.join(
        f'{name} {c:.6g} < {b:.6g} ({100.0 * (1.0 - c / b):.2f} % low)'
        for name, (c, b) in short.items())


def polished_peak(robot, task, limits, T, name):
    """Return a limit's peak: the 200k-grid maximum polished by bounded maximisation."""
    batch = FlatTrajectoryBatch(robot.link, task, [T])

    def value(si):
        samples = batch.state(np.concatenate([[0.0], np.atleast_1d(si)]))
        return hand_normalised_value_at(robot, limits, samples, name)[1:]

    s = np.linspace(0.0, 1.0, BRUTE_FORCE_SAMPLES)
    spacing = s[1] - s[0]
    sampled = value(s)
    best = int(np.argmax(sampled))
    bounds = (max(s[best] - spacing, 0.0), min(s[best] + spacing, 1.0))
    polished = minimize_scalar(lambda si: -float(value(si)[0]), bounds=bounds,
                               method='bounded', options={'xatol': 1e-14})
    return max(-polished.fun, float(sampled[best]))


def hand_normalised_value_at(robot, limits, samples, name):
    """Return one continuous limit's normalised magnitude at every sample, ``(N,)``."""
    kind, joint = name.split('_')
    j = robot.active_joint_names.index(joint)
    if kind == 'position':
        lo, hi = limits.position_min[j], limits.position_max[j]
        return np.abs(samples.q[j, 0] - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
    if kind == 'velocity':
        return np.abs(samples.qd[j, 0]) / limits.velocity
    if kind == 'acceleration':
        return np.abs(samples.qdd[j, 0]) / limits.acceleration
    forces = robot.inverse_dynamics(samples.q, samples.qd, samples.qdd).forces
    return np.abs(forces[j, 0]) / limits.force


@pytest.mark.parametrize('T', PEAK_CHECK_T)
def test_final_check_peaks_are_exact(planner, task, checker, T):
    """Compare every final peak with the polished brute-force peak, both ways."""
    report = checker.check([T])
    for name in report.names:
        if not name.startswith(CONTINUOUS_PREFIXES):
            continue
        expected = polished_peak(planner.robot, task, planner.config.limits, T, name)
        value = float(report.values[0, report.names.index(name)])
        assert value == pytest.approx(expected, rel=EXACT_PEAK_RTOL), name


def true_min_rho(batch):
    """Return min |rho| from a 200k grid polished by bounded minimisation of |rho|^2."""
    s = np.linspace(0.0, 1.0, BRUTE_FORCE_SAMPLES)
    spacing = s[1] - s[0]

    def squared(si):
        second = batch.flat_outputs(np.atleast_1d(si), max_order=2)[2, :, 0]
        return second[0] ** 2 + (second[1] + batch.link.g0) ** 2

    best = int(np.argmin(squared(s)))
    bounds = (max(s[best] - spacing, 0.0), min(s[best] + spacing, 1.0))
    polished = minimize_scalar(lambda si: float(squared(si)[0]), bounds=bounds,
                               method='bounded', options={'xatol': 1e-14})
    return math.sqrt(min(polished.fun, float(squared(s[best])[0])))


@pytest.mark.parametrize('T', PEAK_CHECK_T)
def test_checker_rho_min_matches_the_true_minimum(planner, task, checker, T):
    """Check the checker's min |rho| equals the polished brute-force minimum."""
    value = checker.check([T]).values[0, checker.names.index('rho')]
    checker_min = planner.config.limits.rho_min / value
    expected = true_min_rho(FlatTrajectoryBatch(planner.robot.link, task, [T]))
    assert checker_min == pytest.approx(expected, rel=RHO_MIN_RTOL)


def test_sampling_settings_set_the_sample_count(planner, task):
    """Check the sampling settings set the number of samples per trajectory."""
    sampling = SamplingSettings(n_uniform=50, n_local=5)
    checker = ConstraintChecker(planner.robot, task, planner.config.limits, sampling=sampling)
    batch, samples = checker.samples([PAPER_T])
    minima = np.isfinite(batch.near_singular_instants()[0]).sum()
    assert samples.q.shape[-1] == sampling.n_uniform + sampling.n_local * minima


@pytest.mark.parametrize('changes, message', [
    ({'velocity': 0.0}, 'limits.velocity'),
    ({'acceleration': -1.0}, 'limits.acceleration'),
    ({'force': math.nan}, 'limits.force'),
    ({'rho_min': -0.1}, 'limits.rho_min'),
    ({'position_min': (3.0, -1.0)}, 'joint range'),
    ({'position_max': (math.inf, 3.0)}, 'joint range'),
])
def test_limits_reject_nonsense(planner, changes, message):
    """Reject non-positive or non-finite limits and empty joint ranges, naming them."""
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(planner.config.limits, **changes)


def test_limits_accept_a_disabled_rho_bound(planner):
    """Accept rho_min = 0, which disables the regularity check."""
    limits = dataclasses.replace(planner.config.limits, rho_min=0.0)
    assert isinstance(limits, Limits)


def test_winding_modes_from_strings():
    """Build the winding modes from their names; reject an unknown one."""
    assert Winding('exact') is Winding.EXACT
    assert Winding('any') is Winding.ANY
    with pytest.raises(ValueError):
        Winding('sometimes')


@pytest.mark.parametrize('name', ['GLOBAL_SEARCH_PRECISION', 'REFINED_SEARCH_PRECISION'])
def test_search_precision_never_judges_more_harshly_than_the_final_check(planner, task, name):
    """Over T across the range and near the boundaries, search values stay below the final ones."""
    from xr_planner_ros.core import constraints
    FINAL_PRECISION, search_precision = constraints.FINAL_PRECISION, getattr(constraints, name)
    rng = np.random.default_rng(0)
    T = np.concatenate([np.linspace(1.0, 60.0, 300)] + [
        edge + rng.uniform(-1e-3, 1e-3, 100) for edge in PEAK_CHECK_T])
    for winding in Winding:
        checker = planner.checker(task, winding)
        with checker.at_precision(search_precision):
            search = checker.check(T)
        with checker.at_precision(FINAL_PRECISION):
            final = checker.check(T)
        assert np.all(search.values <= final.values * (1.0 + EXACT_PEAK_RTOL))
        assert not np.any(final.feasible & ~search.feasible)


@pytest.mark.parametrize('fraction, expected', [(1.0, 21), (0.43, 9), (0.1, 5), (0.0, 5)])
def test_local_fraction_keeps_an_odd_count_with_a_sample_on_each_instant(
        planner, task, fraction, expected):
    """Fewer local samples stay odd (one on the instant) and at least two per side."""
    from xr_planner_ros.core.constraints import FINAL_PRECISION
    checker = planner.checker(task)
    precision = dataclasses.replace(FINAL_PRECISION, local_fraction=fraction)
    with checker.at_precision(precision):
        n_uniform, n_local = checker._sample_counts()
    assert n_uniform == planner.config.sampling.n_uniform
    assert n_local == expected


def test_repeated_samples_count_as_one_hump():
    """Samples repeated at one instant (local ones clipped to s = 1) do not hide a second hump."""
    from xr_planner_ros.core.constraints import _highest_local_maxima
    values = np.array([[0.1, 0.96, 0.2, 0.3, 0.97, 0.97, 0.97]])
    humps = _highest_local_maxima(values, 3)[0]
    assert set(humps) == {1, 6}
