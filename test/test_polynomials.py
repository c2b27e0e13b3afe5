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
Tests of the batched polynomial root finding used for near-singular instants.

Polynomials are built from known roots, so every root is checked against
its construction; close root pairs exercise the eigenvalue fallback.
"""

import numpy as np
from numpy.polynomial import polynomial as P
import pytest

from xr_planner_ros.core.polynomials import (bernstein_on_subintervals, polyval_rows,
                                             rising_roots, ROOT_SUBINTERVALS)

SEED = 3
ROOT_TOL = 1e-10
# A root is known to within the rounding of p(s) (about eps * sum |c_k| for
# s in [0, 1]) over the slope there; this many times that is allowed.
CONDITIONING_FACTOR = 100.0
CASES = 200
END_GAP = 1e-9


def from_roots(roots, scale=1.0):
    """Low-to-high coefficients of ``scale * prod (s - r)``."""
    return scale * P.polyfromroots(roots)


def rising(roots, scale):
    """Return the roots in (0, 1) where ``scale * prod (s - r)`` goes from - to +, sorted."""
    coeffs = from_roots(roots, scale)
    slope = P.polyval(roots, P.polyder(coeffs))
    return np.sort([r for r, d in zip(roots, slope) if 0.0 < r < 1.0 and d > 0.0])


def tolerance(coeffs, roots):
    """Return how well each root is determined by the float coefficients."""
    rounding = np.finfo(float).eps * np.abs(coeffs).sum()
    slope = np.abs(P.polyval(roots, P.polyder(coeffs)))
    return ROOT_TOL + CONDITIONING_FACTOR * rounding / slope


def found(row):
    """Return the finite roots of one output row, sorted."""
    return np.sort(row[np.isfinite(row)])


def test_bernstein_coefficients_end_at_the_values_and_bound_the_polynomial():
    """Check the first and last Bernstein coefficients are the values at the ends."""
    rng = np.random.default_rng(SEED)
    coeffs = rng.normal(size=(5, 10))
    bern = (coeffs @ bernstein_on_subintervals(10, ROOT_SUBINTERVALS)).reshape(
        5, ROOT_SUBINTERVALS, 10)
    edges = np.linspace(0.0, 1.0, ROOT_SUBINTERVALS + 1)
    values = polyval_rows(coeffs, np.broadcast_to(edges, (5, edges.size)))
    np.testing.assert_allclose(bern[..., 0], values[:, :-1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(bern[..., -1], values[:, 1:], rtol=1e-9, atol=1e-12)
    # Convex-hull property: the polynomial stays within its coefficients' range.
    inside = np.linspace(0.0, 1.0, 11)[1:-1]
    for cell in range(ROOT_SUBINTERVALS):
        s = (cell + inside) / ROOT_SUBINTERVALS
        value = polyval_rows(coeffs, np.broadcast_to(s, (5, s.size)))
        assert np.all(value >= bern[:, cell].min(axis=1, keepdims=True) - 1e-12)
        assert np.all(value <= bern[:, cell].max(axis=1, keepdims=True) + 1e-12)


@pytest.mark.parametrize('spread', ['separated', 'close pairs'])
def test_rising_roots_match_the_construction(spread):
    """Random degree-9 polynomials with known roots: every rising root in (0, 1), nothing else."""
    rng = np.random.default_rng(SEED)
    rows, expected = [], []
    for _ in range(CASES):
        roots = rng.uniform(-0.3, 1.3, 9)
        if spread == 'close pairs':
            roots[1] = roots[0] + rng.uniform(1e-4, 1e-2)
        scale = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-3, 5)
        rows.append(from_roots(roots, scale))
        expected.append(rising(roots, scale))
    result = rising_roots(np.array(rows))
    for coeffs, row, want in zip(rows, result, expected):
        got = found(row)
        assert got.shape == want.shape
        assert np.all(np.abs(got - want) <= tolerance(coeffs, want))


def test_rising_roots_keep_an_exact_root_at_an_end_and_skip_falling_ones():
    """
    Check roots at s = 0 and s = 1 do not disturb the interior ones.

    Whether an exact end root is reported is up to rounding (the caller
    drops roots within END_GAP of the ends); falling roots never are.
    """
    cases = [[1.0, 0.5, -2.0], [0.0, 0.7, 3.0], [0.0, 1.0, 0.4]]
    for roots in cases:
        for scale in (1.0, -1.0):
            got = found(rising_roots(from_roots(roots, scale)[None])[0])
            got = got[(got > END_GAP) & (got < 1.0 - END_GAP)]
            np.testing.assert_allclose(got, rising(roots, scale), atol=ROOT_TOL)


def test_rising_roots_of_constant_and_rootless_rows_are_empty():
    """Zero and root-free rows give no roots; rows are independent of each other."""
    coeffs = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [-0.25, 0.0, 1.0]])
    result = rising_roots(coeffs)
    assert found(result[0]).size == 0
    assert found(result[1]).size == 0
    np.testing.assert_allclose(found(result[2]), [0.5], atol=ROOT_TOL)


def test_a_root_on_a_boundary_between_subintervals_is_found_once():
    """Rising roots placed exactly on inner cell edges: each is reported exactly once."""
    rng = np.random.default_rng(SEED)
    start, stop = 1e-6, 1.0 - 1e-6
    edges = start + np.arange(1, ROOT_SUBINTERVALS) * (stop - start) / ROOT_SUBINTERVALS
    for edge in rng.choice(edges, CASES):
        others = rng.uniform(-1.0, 2.0, 8)
        others = others[np.abs(others - edge) > 0.05]
        coeffs = from_roots(np.concatenate([[edge], others]), rng.uniform(0.1, 10.0))
        if P.polyval(edge + 1e-4, coeffs) < 0.0:
            coeffs = -coeffs
        roots = found(rising_roots(np.pad(coeffs, (0, 10 - coeffs.size))[None], start, stop)[0])
        assert np.sum(np.abs(roots - edge) < ROOT_TOL) == 1, (edge, roots)


def test_a_mid_motion_minimum_of_a_symmetric_task_is_found_for_every_T():
    """A task symmetric about mid-motion has its minimum of |rho| on a cell edge (s = 1/2)."""
    from xr_planner_ros.core.flatness import FlatTrajectoryBatch, Pose2D, RestToRestTask
    from xr_planner_ros.core.model import PassiveLink
    task = RestToRestTask(Pose2D(0.5, 1.0, np.pi / 2), Pose2D(1.5, 1.0, np.pi / 2),
                          xi_s=-0.1, xi_g=-0.1, eta_s=0.0, eta_g=0.0)
    batch = FlatTrajectoryBatch(PassiveLink(K=0.3, g0=9.81), task, np.linspace(0.5, 30.0, 500))
    poly = batch.regularity_polynomial()
    slope = P.polyval(0.5, (poly[:, 1:] * np.arange(1, poly.shape[1])).T)
    curvature = np.array([P.polyval(0.5, P.polyder(row, 2)) for row in poly])
    expected = (np.abs(slope) < 1e-9 * np.abs(poly).max(axis=1)) & (curvature > 0.0)
    minima = batch.near_singular_instants()
    at_middle = np.sum(np.abs(minima - 0.5) < 1e-7, axis=1)
    assert expected.sum() > 0
    np.testing.assert_array_equal(at_middle[expected], 1)
