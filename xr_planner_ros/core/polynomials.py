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
