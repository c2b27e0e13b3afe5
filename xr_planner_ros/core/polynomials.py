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
Polynomial building blocks shared by flatness and reference interpolation.

Coefficients are stored low to high: ``p(s) = sum_i c[i] s**i``.
"""

from dataclasses import dataclass
import functools
import math

import numpy as np


def derivative_matrix(n_coeffs):
    """Return ``D`` such that ``D @ c`` holds the coefficients of ``p'``."""
    d = np.zeros((n_coeffs, n_coeffs))
    for i in range(1, n_coeffs):
        d[i - 1, i] = i
    return d


def derivative_powers(n_coeffs, max_order):
    """Stack ``D**k`` for ``k = 0..max_order``, shape ``(max_order + 1, n, n)``."""
    d = derivative_matrix(n_coeffs)
    return np.array([np.linalg.matrix_power(d, k) for k in range(max_order + 1)])


def hermite_inverse(n_derivatives):
    """
    Inverse of the two-point Hermite boundary matrix on ``[0, 1]``.

    Parameters
    ----------
    n_derivatives : int
        Conditions per end: value and derivatives ``0..n_derivatives - 1``.

    Returns
    -------
    numpy.ndarray
        ``(2n, 2n)`` matrix mapping ``[p(0), p'(0), ..., p(1), p'(1), ...]``
        to the coefficients of the unique degree ``2n - 1`` polynomial.

    """
    n_coeffs = 2 * n_derivatives
    powers = derivative_powers(n_coeffs, n_derivatives - 1)
    at_zero = np.zeros(n_coeffs)
    at_zero[0] = 1.0
    at_one = np.ones(n_coeffs)
    rows = [at_zero @ powers[k] for k in range(n_derivatives)]
    rows += [at_one @ powers[k] for k in range(n_derivatives)]
    return np.linalg.inv(np.array(rows))


# Root isolation: each row's polynomial is written in the Bernstein basis of
# this many equal subintervals of [0, 1]. Its coefficients on a subinterval
# change sign at least as often as the polynomial does there (variation
# diminishing), so one sign change means exactly one simple root inside.
ROOT_SUBINTERVALS = 32
# Each isolated root's cell is then narrowed to one of this many + 1 steps.
ROOT_CELL_POINTS = 15
# Safeguarded Newton on a bracket: stop once every step is below ROOT_XTOL
# (rounding makes the last steps wander by ~1e-12; the roots place samples,
# and at a minimum of |rho|^2 an error of 1e-10 changes it by ~1e-20),
# after at most ROOT_MAX_STEPS (bisection alone needs ~25 from a 1/512 step).
ROOT_XTOL = 1e-10
ROOT_MAX_STEPS = 60
# Eigenvalue roots: imaginary parts below this (relative) count as real.
ROOT_IMAG_TOL = 1e-7


@functools.lru_cache(maxsize=None)
def bernstein_on_subintervals(n_coeffs, count, start=0.0, stop=1.0):
    """
    Map monomial coefficients to Bernstein coefficients on subintervals.

    Parameters
    ----------
    n_coeffs : int
        Number of coefficients (degree + 1).
    count : int
        Number of equal subintervals of ``[start, stop]``.
    start, stop : float
        The interval that is divided.

    Returns
    -------
    numpy.ndarray
        ``(n_coeffs, count * n_coeffs)``: ``coeffs @ M`` holds, for each
        subinterval in turn, the Bernstein coefficients of the polynomial
        there (the first and last are its values at the subinterval's ends).

    """
    degree = n_coeffs - 1
    to_bernstein = np.array([[math.comb(j, k) / math.comb(degree, k) if j >= k else 0.0
                              for j in range(n_coeffs)] for k in range(n_coeffs)])
    width = (stop - start) / count
    blocks = []
    for left in start + np.arange(count) * width:
        # p(left + width t) = sum_k q_k t^k with q_k = sum_i c_i C(i, k) left^(i-k) width^k.
        shift = np.array([[math.comb(i, k) * left ** (i - k) * width ** k if i >= k else 0.0
                           for k in range(n_coeffs)] for i in range(n_coeffs)])
        blocks.append(shift @ to_bernstein)
    matrix = np.concatenate(blocks, axis=1)
    # Neighbouring cells share their common end value (computed two ways it
    # can differ in the last bit, and a root there would fall in neither
    # cell or in both).
    for cell in range(1, count):
        matrix[:, cell * n_coeffs - 1] = matrix[:, cell * n_coeffs]
    matrix.setflags(write=False)
    return matrix


@functools.lru_cache(maxsize=None)
def bernstein_evaluation(n_coeffs, points=ROOT_CELL_POINTS):
    """
    Evaluate Bernstein polynomials at evenly spaced interior points of their interval.

    Returns
    -------
    numpy.ndarray
        ``(n_coeffs, points)``: ``bern @ E`` gives the values at
        ``t = 1 / (points + 1), ..., points / (points + 1)``.

    """
    degree = n_coeffs - 1
    t = np.arange(1, points + 1) / (points + 1)
    matrix = np.array([[math.comb(degree, j) * ti ** j * (1.0 - ti) ** (degree - j)
                        for ti in t] for j in range(n_coeffs)])
    matrix.setflags(write=False)
    return matrix


def polyval_rows(coeffs, x):
    """Evaluate low-to-high polynomials row-wise: ``coeffs (B, n)``, ``x (B, m)``."""
    out = np.zeros_like(x)
    for k in range(coeffs.shape[1] - 1, -1, -1):
        out = out * x + coeffs[:, k:k + 1]
    return out


@dataclass(frozen=True)
class RootBrackets:
    """
    Intervals that hold one rising root each.

    Attributes
    ----------
    rows : numpy.ndarray
        Row of the polynomial, ``(K,)``.
    low, high : numpy.ndarray
        Ends, ``(K,)``: the polynomial is negative at ``low``, not at ``high``.
    guess : numpy.ndarray
        First estimate of the root inside, ``(K,)``.

    """

    rows: np.ndarray
    low: np.ndarray
    high: np.ndarray
    guess: np.ndarray

    @staticmethod
    def concatenate(parts):
        """Join several sets of brackets."""
        return RootBrackets(*(np.concatenate([getattr(p, name) for p in parts])
                              for name in ('rows', 'low', 'high', 'guess')))


def rising_roots(coeffs, start=0.0, stop=1.0):
    """
    Roots in ``(start, stop)`` where each row's polynomial goes from negative to positive.

    Every root is bracketed, then polished by safeguarded Newton steps to
    ``ROOT_XTOL``. Brackets come from the Bernstein coefficients on the
    subintervals of :func:`bernstein_on_subintervals`; rows where some
    subinterval has two or more sign changes (roots closer than a
    subinterval) are bracketed around their companion-matrix eigenvalues.
    Keep roots that are known (a rest end, where the value is zero up to
    rounding) just outside ``[start, stop]``: a root at ``start`` or ``stop``
    itself may or may not be reported, depending on rounding; one on a
    boundary between two subintervals is reported once (they share that
    value).

    Parameters
    ----------
    coeffs : numpy.ndarray
        ``(B, n)`` low-to-high coefficients.
    start, stop : float
        The interval searched.

    Returns
    -------
    numpy.ndarray
        ``(B, M)`` roots, sorted, NaN-padded (``M`` the largest count).

    """
    isolated, ambiguous = _bernstein_brackets(coeffs, start, stop)
    brackets = RootBrackets.concatenate([isolated,
                                         _eigen_brackets(coeffs, ambiguous, start, stop)])
    roots = _polish(coeffs[brackets.rows], brackets)
    inside = (roots > start) & (roots < stop)
    rows, roots = brackets.rows[inside], roots[inside]
    order = np.lexsort((roots, rows))
    rows, roots = rows[order], roots[order]
    counts = np.bincount(rows, minlength=coeffs.shape[0])
    out = np.full((coeffs.shape[0], counts.max(initial=0)), np.nan)
    out[rows, np.arange(rows.size) - np.repeat(np.cumsum(counts) - counts, counts)] = roots
    return out


def _bernstein_brackets(coeffs, start, stop):
    """Brackets of the rows whose subintervals each change sign at most once, and the rest."""
    batch, n_coeffs = coeffs.shape
    count = ROOT_SUBINTERVALS
    bern = (coeffs @ bernstein_on_subintervals(n_coeffs, count, start, stop)).reshape(
        batch, count, n_coeffs)
    negative = np.signbit(bern)
    changes = np.count_nonzero(negative[..., 1:] != negative[..., :-1], axis=2)
    ambiguous = np.any(changes > 1, axis=1)
    rows, cells = np.nonzero((changes == 1) & negative[..., 0] & ~ambiguous[:, None])
    # Narrow each cell to the step of an evenly spaced evaluation where the
    # sign changes, then start at the regula falsi point of that step.
    cell_bern = bern[rows, cells]
    values = np.concatenate([cell_bern[:, :1], cell_bern @ bernstein_evaluation(n_coeffs),
                             cell_bern[:, -1:]], axis=1)
    step = np.argmax(~np.signbit(values), axis=1)
    step = np.clip(step, 1, values.shape[1] - 1)
    picks = np.arange(rows.size)
    at_low, at_high = values[picks, step - 1], values[picks, step]
    width = (stop - start) / count / (values.shape[1] - 1)
    low = start + (cells * (values.shape[1] - 1) + step - 1) * width
    with np.errstate(divide='ignore', invalid='ignore'):
        guess = low + width * at_low / (at_low - at_high)
    return RootBrackets(rows, low, low + width, guess), np.flatnonzero(ambiguous)


def _eigen_brackets(coeffs, rows, start, stop):
    """
    Brackets of the rising roots of some rows from their companion eigenvalues.

    The real eigenvalues in ``[start, stop]`` are sorted; each is bracketed
    by the midpoints to its neighbours (``start`` and ``stop`` beyond the
    first and last), and kept where the polynomial does rise across its
    bracket (a double root does not).
    """
    if rows.size == 0:
        return RootBrackets(rows, np.empty(0), np.empty(0), np.empty(0))
    roots = batched_real_roots(coeffs[rows])
    roots = np.sort(np.where((roots >= start) & (roots <= stop), roots, np.nan), axis=1)
    column = np.ones((rows.size, 1))
    below = np.concatenate([start * column, roots[:, :-1]], axis=1)
    above = np.concatenate([roots[:, 1:], np.nan * column], axis=1)
    low = np.where(np.arange(roots.shape[1]) == 0, start, 0.5 * (below + roots))
    high = np.where(np.isnan(above), stop, 0.5 * (roots + above))
    own = coeffs[rows]
    rising = (polyval_rows(own, low) < 0.0) & ~(polyval_rows(own, high) < 0.0)
    keep = np.isfinite(roots) & rising
    owner = np.broadcast_to(rows[:, None], roots.shape)
    return RootBrackets(owner[keep], low[keep], high[keep], roots[keep])


def _polish(coeffs, brackets):
    """Safeguarded Newton on brackets holding one rising root each, ``(K,)``."""
    exponents = np.arange(coeffs.shape[1])
    slope_coeffs = coeffs[:, 1:] * exponents[1:]
    low, high = brackets.low, brackets.high
    inside = (brackets.guess > low) & (brackets.guess < high)
    x = np.where(inside, brackets.guess, 0.5 * (low + high))
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        for _ in range(ROOT_MAX_STEPS):
            powers = x[:, None] ** exponents
            value = np.einsum('kn,kn->k', coeffs, powers)
            slope = np.einsum('kn,kn->k', slope_coeffs, powers[:, :-1])
            below = value < 0.0
            low, high = np.where(below, x, low), np.where(below, high, x)
            newton = x - value / slope
            step = np.where((newton >= low) & (newton <= high), newton, 0.5 * (low + high))
            converged = np.abs(step - x) <= ROOT_XTOL
            x = step
            if converged.all():
                break
    return x


def batched_real_roots(coeffs):
    """
    Real roots of low-to-high polynomials, one per row, NaN-padded.

    Uses the eigenvalues of the companion matrices of the whole batch in one
    call, then a Newton step to polish (:func:`rising_roots` brackets them
    and polishes them further).
    """
    batch, n = coeffs.shape
    degree = n - 1
    scale = np.max(np.abs(coeffs), axis=1)
    scale = np.where(scale > 0.0, scale, 1.0)
    lead = coeffs[:, -1]
    tiny = 1e-13 * scale
    lead = np.where(np.abs(lead) < tiny, np.where(lead < 0, -tiny, tiny), lead)
    companion = np.zeros((batch, degree, degree))
    companion[:, np.arange(1, degree), np.arange(degree - 1)] = 1.0
    companion[:, :, -1] = -coeffs[:, :-1] / lead[:, None]
    eig = np.linalg.eigvals(companion)
    real = np.abs(eig.imag) <= ROOT_IMAG_TOL * (1.0 + np.abs(eig.real))
    roots = np.where(real, eig.real, np.nan)
    value = polyval_rows(coeffs, roots)
    slope = polyval_rows(coeffs[:, 1:] * np.arange(1, n), roots)
    step = np.where(np.abs(slope) > 0.0, value / np.where(slope == 0.0, 1.0, slope), 0.0)
    return roots - np.clip(step, -1e-3, 1e-3)
