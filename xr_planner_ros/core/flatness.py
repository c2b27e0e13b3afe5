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
Flat-output trajectories to rest at a goal (centre-of-percussion outputs).

The flat output is the position of the passive link's centre of percussion,
``Y = (x + K cos theta, y + K sin theta)``. Each component is a degree-7
polynomial in the normalised time ``s = t / T`` meeting position, velocity,
acceleration and jerk conditions at both ends (method.md, section 3). The
coefficients are one fixed 8x8 inverse times a boundary vector, so a whole
batch of candidate ``T`` values is evaluated as one array operation.

Fast mode adds, per row, its own boundary accelerations ``xi_s, xi_g`` and
free shape coefficients: each output gains ``b(s) sum_k c_k B_k(s)`` with
the bump ``b(s) = 256 s^4 (1 - s)^4`` (zero with its first three derivatives
at both ends, 1 at mid-motion) and the Bernstein basis ``B_k`` of degree
``n - 1``. The boundary conditions, and with them the flatness guarantee,
are untouched; ``c_k`` is roughly the CP's detour [m] near ``s = k / (n - 1)``.

Both maps of the flat system live here, once: the reverse map (flat outputs
to the state, :meth:`FlatTrajectoryBatch.state`, and to the compensator
reference, :meth:`FlatTrajectoryBatch.compensator`) and the forward map
(a compensated state to its flat outputs, :func:`forward_map`, which also
sets the boundary conditions), with the drift terms ``b1, b2`` of the
compensated system (:func:`compensator_terms`) that both the planner's
compensator reference and the controller use.

Every array below has a leading batch axis ``B`` (one row per ``T``) and a
sample axis ``N``.
"""

from dataclasses import dataclass
import functools
import math

import numpy as np
from numpy.polynomial import polynomial as P

from .polynomials import derivative_powers, hermite_inverse, rising_roots

DEGREE = 7
N_COEFFS = DEGREE + 1
MAX_ORDER = 4
# Near each local minimum of |u|^2 the link turns by up to pi in a time of
# order r / |u'|; the local samples are spaced evenly in that turning angle.
LOCAL_ANGLE_SPAN = 1.5
LOCAL_SCALE_MAX = 0.05
# Roots this close to s = 0 or 1 are the rest ends (d|rho|^2/ds = 0 there when
# eta = 0), not near-singular instants inside the motion; rounding can put
# such a root ~1e-9 inside when another root is near. A genuine minimum this
# close to an end is sampled by the end sample itself (|rho| changes by
# ~1e-12 over it).
END_ROOT_GAP = 1e-6


@dataclass(frozen=True)
class Pose2D:
    """A planar pose of the passive axis: position [m] and link angle [rad]."""

    x: float
    y: float
    theta: float

    def __post_init__(self):
        """Reject NaN and infinite coordinates."""
        for name in ('x', 'y', 'theta'):
            value = getattr(self, name)
            if not math.isfinite(float(value)):
                raise ValueError(f'pose.{name} must be finite, got {value!r}')

    def as_array(self):
        """Return ``[x, y, theta]``."""
        return np.array([self.x, self.y, self.theta], dtype=float)


@dataclass(frozen=True)
class RestToRestTask:
    """
    A task ending at rest at the goal, with the compensator state at both ends.

    The start is at rest unless ``start_rates`` says otherwise: a plan can
    start from a moving state whose flat outputs are known (the pose, its
    rates and the compensator state ``xi_s, eta_s`` fix the CP's position
    and its derivatives up to order 3).

    Attributes
    ----------
    start, goal : Pose2D
        Start and goal poses.
    xi_s, xi_g : float
        CP acceleration along the link at start and goal [m/s^2].
    eta_s, eta_g : float
        Its rate at start and goal [m/s^3].
    start_rates : tuple of float
        ``(x', y', theta')`` at the start [m/s, m/s, rad/s]; zero at rest.
    start_measured : bool
        The start's ``xi_s`` and ``eta_s`` are a measured state (a plan from
        the robot's state), not a choice: fast mode keeps them. A moving
        start may leave them free (a robot held with its link turning: the
        effort may step at the start, as from rest).

    """

    start: Pose2D
    goal: Pose2D
    xi_s: float
    xi_g: float
    eta_s: float
    eta_g: float
    start_rates: tuple = (0.0, 0.0, 0.0)
    start_measured: bool = False

    def __post_init__(self):
        """Reject non-finite compensator values and start rates."""
        for name in ('xi_s', 'xi_g', 'eta_s', 'eta_g'):
            if not math.isfinite(float(getattr(self, name))):
                raise ValueError(f'boundary.{name} must be finite')
        rates = tuple(float(value) for value in self.start_rates)
        if len(rates) != 3 or not all(math.isfinite(value) for value in rates):
            raise ValueError('start rates must be three finite numbers (x_dot, y_dot, '
                             f'theta_dot), got {self.start_rates!r}')
        object.__setattr__(self, 'start_rates', rates)
        object.__setattr__(self, 'start_measured', bool(self.start_measured))

    @property
    def starts_at_rest(self):
        """Whether the start has zero velocity."""
        return not any(self.start_rates)


BOUNDARY_INVERSE = hermite_inverse(4)
# The shape bump s^4 (1 - s)^4, scaled to 1 at s = 1/2.
BUMP_ORDER = 4
BUMP_PEAK = 0.5 ** (-2 * BUMP_ORDER)


@functools.lru_cache(maxsize=None)
def _derivative_powers(n_coeffs):
    """Return ``D**k`` for ``k = 0..MAX_ORDER`` for polynomials of ``n_coeffs`` terms."""
    return derivative_powers(n_coeffs, MAX_ORDER)


@functools.lru_cache(maxsize=None)
def shape_basis(n_shape):
    """
    Monomial coefficients of the free shape functions.

    Parameters
    ----------
    n_shape : int
        Number of free coefficients per output.

    Returns
    -------
    numpy.ndarray
        ``(n_shape, N_COEFFS + n_shape)``: row ``k`` holds the coefficients
        (low to high in ``s``) of ``b(s) B_k(s)``.

    """
    bump = BUMP_PEAK * P.polymul(P.polypow([0.0, 1.0], BUMP_ORDER),
                                 P.polypow([1.0, -1.0], BUMP_ORDER))
    degree = n_shape - 1
    basis = np.zeros((n_shape, N_COEFFS + n_shape))
    for k in range(n_shape):
        bernstein = math.comb(degree, k) * P.polymul(P.polypow([0.0, 1.0], k),
                                                     P.polypow([1.0, -1.0], degree - k))
        row = P.polymul(bump, bernstein)
        basis[k, :row.size] = row
    basis.setflags(write=False)
    return basis


def boundary_rows(link, pose, xi, eta, rates=(0.0, 0.0, 0.0)):
    """
    Flat-output value and derivatives 1..3 at an end, for a batch of xi values.

    Parameters
    ----------
    link : PassiveLink
        The passive link.
    pose : Pose2D
        Pose at the end.
    xi : numpy.ndarray
        CP acceleration along the link, ``(B,)``.
    eta : float
        Its rate.
    rates : tuple of float
        ``(x', y', theta')`` there; zero at rest.

    Returns
    -------
    numpy.ndarray
        ``(B, 4, 2)``: ``Y`` and its first three time derivatives, per row
        (see :func:`forward_map`).

    """
    return forward_map(link, (pose.x, pose.y, pose.theta), rates, xi, eta)


def forward_map(link, q, qd, xi, eta):
    """
    Flat outputs and derivatives 0..3 of a compensated state: the forward map.

    With ``rho = xi + g0 sin(theta)``, ``(c, s)`` the link direction and
    ``w = theta'``: ``Y = (x + K c, y + K s)``, ``Y' = (x' - K s w, y' + K c w)``,
    ``Y'' = rho (c, s) - (0, g0)``, and the jerk is
    ``(eta + g0 c w) (c, s) + rho w (-s, c)`` (method.md, Eq. 12-14).

    Parameters
    ----------
    link : PassiveLink
        The passive link.
    q, qd : sequence of float
        ``(x, y, theta)`` and its rates ``(x', y', theta')``.
    xi : array_like
        CP acceleration along the link, ``(B,)``: one row per value.
    eta : float
        Its rate.

    Returns
    -------
    numpy.ndarray
        ``(B, 4, 2)``.

    """
    c, s = math.cos(q[2]), math.sin(q[2])
    rho = np.asarray(xi, dtype=float) + link.g0 * s
    rows = np.zeros((rho.size, 4, 2))
    rows[:, 0] = [q[0] + link.K * c, q[1] + link.K * s]
    rows[:, 2, 0] = rho * c
    rows[:, 2, 1] = rho * s - link.g0
    rows[:, 3] = [eta * c, eta * s]
    if any(qd):
        x_d, y_d, theta_d = qd
        rows[:, 1] = [x_d - link.K * s * theta_d, y_d + link.K * c * theta_d]
        rows[:, 3, 0] += link.g0 * c * theta_d * c - rho * theta_d * s
        rows[:, 3, 1] += link.g0 * c * theta_d * s + rho * theta_d * c
    return rows


def flat_from_compensated_state(link, q, qd, xi, eta):
    """
    Flat outputs and derivatives 0..3 from ``(q, q')`` and ``(xi, eta)``, ``(4, 2)``.

    One state of :func:`forward_map`.
    """
    return forward_map(link, q, qd, [xi], eta)[0]


def rotation(theta):
    """Planar rotation matrix ``R(theta)``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def compensator_terms(link, c, s, theta_d, xi, eta, rho):
    """
    Drift terms ``b1, b2`` of the compensated system (method.md, Eq. 19).

    The fourth derivative of the flat output is ``R(theta) (A sigma + b)``.
    Every argument is a scalar or an array of one shape: ``c, s`` the link
    direction, ``rho = xi + g0 s``.
    """
    K, g0 = link.K, link.g0
    b1 = -(xi + 2.0 * g0 * s) * theta_d ** 2 - (g0 ** 2 / K) * c ** 2
    b2 = 2.0 * (eta + g0 * c * theta_d) * theta_d - (g0 / K) * rho * c
    return b1, b2


def decoupling_terms(link, theta, theta_d, xi, eta):
    """Matrix ``A`` and vector ``b`` of ``Y'''' = R(theta) (A sigma + b)`` (Eq. 19)."""
    K, g0 = link.K, link.g0
    c, s = np.cos(theta), np.sin(theta)
    rho = xi + g0 * s
    A = np.array([[1.0, -(g0 / K) * c], [0.0, -rho / K]])
    return A, np.array(compensator_terms(link, c, s, theta_d, xi, eta, rho))


def regularity_signs(link, task, xi_s, xi_g):
    """
    Sign of ``rho`` of every row, and whether both ends agree on it.

    Returns
    -------
    sign : numpy.ndarray
        ``(B,)`` of +-1 (+1 where the row is not valid).
    valid : numpy.ndarray
        ``(B,)``: ``rho`` non-zero at both ends with one sign.

    """
    rho_s = xi_s + link.g0 * math.sin(task.start.theta)
    rho_g = xi_g + link.g0 * math.sin(task.goal.theta)
    product = rho_s * rho_g
    valid = (product > 0.0) & np.isfinite(product)
    return np.where(valid & (rho_s < 0.0), -1.0, 1.0), valid


def regularity_sign(link, task):
    """Return the sign of ``rho`` on the task's branch, checking both ends agree."""
    rho_s = task.xi_s + link.g0 * math.sin(task.start.theta)
    rho_g = task.xi_g + link.g0 * math.sin(task.goal.theta)
    if rho_s == 0.0 or rho_g == 0.0:
        raise ValueError('rho = xi + g0 sin(theta) must be non-zero at start and goal '
                         f'(got {rho_s:g} and {rho_g:g}): the angle is undefined at rho = 0')
    if (rho_s > 0) != (rho_g > 0):
        raise ValueError('rho must have the same sign at start and goal (xi_s and xi_g with '
                         'a common sign); opposite signs end the link off by pi')
    return 1.0 if rho_s > 0 else -1.0


@dataclass(frozen=True)
class StateSamples:
    """
    Passive-axis state of a batch of trajectories, component first.

    Arrays have shape ``(B, N)`` per component (``B`` indexes T, ``N``
    samples), stacked on a leading component axis.

    Attributes
    ----------
    T : numpy.ndarray
        Motion times, ``(B,)`` [s].
    s : numpy.ndarray
        Normalised sample times, ``(N,)`` or ``(B, N)``.
    flat : numpy.ndarray
        CP outputs and time derivatives 0..4, ``(5, 2, B, N)``.
    q, qd, qdd : numpy.ndarray
        ``(x, y, theta)`` and derivatives, ``(3, B, N)``; theta is on the
        continuous branch that starts at the start angle (NaN when the
        state was evaluated without following it).
    direction : numpy.ndarray
        ``(cos theta, sin theta)``, ``(2, B, N)``.
    rho : numpy.ndarray
        Regularity index ``xi + g0 sin(theta)``, ``(B, N)`` [m/s^2].
    turns : numpy.ndarray
        Whole turns by which the final angle exceeds the goal angle, ``(B,)``.

    """

    T: np.ndarray
    s: np.ndarray
    flat: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    direction: np.ndarray
    rho: np.ndarray
    turns: np.ndarray

    @property
    def t(self):
        """Sample times ``(B, N)`` [s]."""
        return np.broadcast_to(self.s, self.rho.shape) * self.T[:, None]


@dataclass(frozen=True)
class CompensatorSamples:
    """
    Compensator reference of the dynamic feedback linearisation, ``(B, N)`` each.

    Attributes
    ----------
    xi, eta : numpy.ndarray
        Compensator state: CP acceleration along the link and its rate.
    sigma1, sigma2 : numpy.ndarray
        Auxiliary inputs (``eta' = sigma1``; ``sigma2`` the normal acceleration).

    """

    xi: np.ndarray
    eta: np.ndarray
    sigma1: np.ndarray
    sigma2: np.ndarray


class TimeExpansion:
    """
    A task's flat outputs as polynomials in the motion time T.

    With the task's own ``xi`` and ``eta`` and no shape terms, the boundary
    vector scales derivative ``k`` by ``T^k``, so the coefficients in ``s``
    are ``sum_k T^k C_k`` with ``C_k`` fixed per task; so are their time
    derivatives (``T^(k - j) D^j C_k``) and ``|rho|^2`` (products of the
    ``C_k''`` and gravity). A batch of T then costs a few small matrix
    products instead of solving the boundary conditions row by row.

    Parameters
    ----------
    link : PassiveLink
        The passive link.
    task : RestToRestTask
        Start, goal and compensator boundary values.

    """

    def __init__(self, link, task):
        start = boundary_rows(link, task.start, np.array([task.xi_s]), task.eta_s,
                              task.start_rates)[0]
        goal = boundary_rows(link, task.goal, np.array([task.xi_g]), task.eta_g)[0]
        orders = MAX_ORDER + 1
        self.powers_of_T = np.arange(4)
        # C[k]: coefficients (N_COEFFS, 2) of the part that scales with T^k.
        boundary = np.zeros((4, 2 * 4, 2))
        boundary[self.powers_of_T, self.powers_of_T] = start
        boundary[self.powers_of_T, 4 + self.powers_of_T] = goal
        self.C = np.einsum('ij,kja->kia', BOUNDARY_INVERSE, boundary)
        # D[k, j] = D^j C_k, laid out (k, j, component, coefficient).
        derivatives = np.einsum('jmn,kna->kjam', _derivative_powers(N_COEFFS), self.C)
        self.derivatives = derivatives
        self.derivative_exponents = self.powers_of_T[:, None] - np.arange(orders)[None, :]
        self.regularity = self._regularity_terms(link)

    def _regularity_terms(self, link):
        """Products of the accelerations: ``|u|^2 = sum T^e G[e]`` for the exponents ``e``."""
        second = self.derivatives[:, 2, :, :N_COEFFS - 2]          # (k, component, 6)
        gravity = np.zeros((1, 2, N_COEFFS - 2))
        gravity[0, 1, 0] = link.g0
        terms = np.concatenate([second, gravity])                  # u = sum T^p_k A_k
        exponents = np.concatenate([self.powers_of_T - 2, [0]])
        width = 2 * (N_COEFFS - 2) - 1
        table = {}
        for k in range(terms.shape[0]):
            for m in range(terms.shape[0]):
                product = sum(np.convolve(terms[k, a], terms[m, a]) for a in range(2))
                key = int(exponents[k] + exponents[m])
                table[key] = table.get(key, np.zeros(width)) + product
        self.regularity_exponents = np.array(sorted(table))
        return np.array([table[key] for key in self.regularity_exponents])

    def coefficients(self, T):
        """Coefficients in ``s`` of every row, ``(B, N_COEFFS, 2)``."""
        return np.einsum('bk,kna->bna', T[:, None] ** self.powers_of_T, self.C)

    def derivative_coefficients(self, T):
        """Coefficients of the time derivatives 0..4, ``(B, 2 * 5, N_COEFFS)``, order-major."""
        scale = T[:, None, None] ** self.derivative_exponents
        out = np.einsum('bkj,kjan->bjan', scale, self.derivatives)
        return out.reshape(T.size, 2 * (MAX_ORDER + 1), N_COEFFS)

    def regularity_polynomial(self, T):
        """Coefficients in ``s`` of ``|rho|^2`` of every row, ``(B, 2 DEGREE - 3)``."""
        return (T[:, None] ** self.regularity_exponents) @ self.regularity


@functools.lru_cache(maxsize=64)
def time_expansion(link, task):
    """Return the (cached) :class:`TimeExpansion` of a link and task."""
    return TimeExpansion(link, task)


class FlatTrajectoryBatch:
    """
    Rest-to-rest CP trajectories for a batch of motion times.

    Parameters
    ----------
    link : PassiveLink
        The passive link (``K``, ``g0``).
    task : RestToRestTask
        Start, goal and compensator boundary values.
    T : array_like
        Motion times [s], any shape; flattened to ``(B,)``.
    xi_s, xi_g : array_like, optional
        Per-row boundary accelerations ``(B,)`` replacing the task's (fast
        mode). Rows where ``rho`` is zero or changes sign between the ends
        are marked not :attr:`valid` instead of raising.
    shape : array_like, optional
        Free shape coefficients ``(B, n, 2)`` [m]; the degree becomes ``7 + n``.

    """

    def __init__(self, link, task, T, xi_s=None, xi_g=None, shape=None):
        self.link = link
        self.task = task
        self.T = np.atleast_1d(np.asarray(T, dtype=float)).ravel()
        if not np.all(np.isfinite(self.T)) or np.any(self.T <= 0.0):
            raise ValueError('motion times T must be finite and positive')
        per_row = xi_s is not None or xi_g is not None
        self.xi_s = _per_row(task.xi_s if xi_s is None else xi_s, self.T.size)
        self.xi_g = _per_row(task.xi_g if xi_g is None else xi_g, self.T.size)
        if per_row:
            self.sign, self.valid = regularity_signs(link, task, self.xi_s, self.xi_g)
        else:
            self.sign = np.full(self.T.size, regularity_sign(link, task))
            self.valid = np.ones(self.T.size, bool)
        self.shape = None if shape is None else np.asarray(shape, dtype=float)
        if per_row or (self.shape is not None and self.shape.shape[1] > 0):
            self.expansion = None
            self.coeffs = self._coefficients()
            self.derivative_coefficients = self._derivative_coefficients()
        else:
            self.expansion = time_expansion(link, task)
            self.coeffs = self.expansion.coefficients(self.T)
            self.derivative_coefficients = self.expansion.derivative_coefficients(self.T)
        self.degree = self.coeffs.shape[1] - 1

    def take(self, rows):
        """Return the sub-batch of the given rows, without recomputing anything."""
        sub = object.__new__(FlatTrajectoryBatch)
        sub.link, sub.task, sub.degree = self.link, self.task, self.degree
        sub.expansion = self.expansion
        for name in ('T', 'sign', 'valid', 'xi_s', 'xi_g', 'coeffs',
                     'derivative_coefficients'):
            setattr(sub, name, getattr(self, name)[rows])
        sub.shape = None if self.shape is None else self.shape[rows]
        return sub

    def _derivative_coefficients(self):
        """Coefficients of the time derivatives 0..4, ``(B, 2 * 5, n)``, order-major."""
        orders = MAX_ORDER + 1
        n_coeffs = self.coeffs.shape[1]
        per_order = np.matmul(_derivative_powers(n_coeffs)[None], self.coeffs[:, None])
        per_order = per_order * (self.T[:, None] ** -np.arange(orders))[:, :, None, None]
        return per_order.transpose(0, 1, 3, 2).reshape(self.T.size, 2 * orders, n_coeffs)

    def _coefficients(self):
        """Coefficients in ``s`` for every row, shape ``(B, n, 2)``."""
        task = self.task
        start = boundary_rows(self.link, task.start, self.xi_s, task.eta_s, task.start_rates)
        goal = boundary_rows(self.link, task.goal, self.xi_g, task.eta_g)
        scale = (self.T[:, None] ** np.arange(4)[None, :])[..., None]
        base = np.einsum('ij,bja->bia', BOUNDARY_INVERSE,
                         np.concatenate([start * scale, goal * scale], axis=1))
        if self.shape is None or self.shape.shape[1] == 0:
            return base
        if self.shape.shape != (self.T.size, self.shape.shape[1], 2):
            raise ValueError(f'shape coefficients must be (B, n, 2), got {self.shape.shape}')
        coeffs = np.einsum('kn,bka->bna', shape_basis(self.shape.shape[1]), self.shape)
        coeffs[:, :N_COEFFS] += base
        return coeffs

    def flat_outputs(self, s, max_order=MAX_ORDER):
        """
        Evaluate the CP outputs and their time derivatives.

        Parameters
        ----------
        s : numpy.ndarray
            Normalised times, shape ``(N,)`` or ``(B, N)``.
        max_order : int
            Highest derivative order.

        Returns
        -------
        numpy.ndarray
            Shape ``(max_order + 1, 2, B, N)``.

        """
        s = np.broadcast_to(np.asarray(s, dtype=float), (self.T.size, np.shape(s)[-1]))
        n_coeffs = self.degree + 1
        powers = np.empty((self.T.size, n_coeffs) + s.shape[1:])
        powers[:, 0] = 1.0
        for i in range(1, n_coeffs):
            np.multiply(powers[:, i - 1], s, out=powers[:, i])
        orders = max_order + 1
        stacked = self.derivative_coefficients[:, :2 * orders]
        out = np.matmul(stacked, powers)
        return out.transpose(1, 0, 2).reshape((orders, 2) + s.shape)

    def regularity_polynomial(self):
        """Coefficients (low to high) in ``s`` of ``|u|^2 = rho^2``, ``(B, 2 degree - 3)``."""
        if self.expansion is not None:
            return self.expansion.regularity_polynomial(self.T)
        powers = _derivative_powers(self.degree + 1)[2]
        second = np.einsum('ij,bja->bia', powers, self.coeffs)[:, :self.degree - 1]
        second = second / self.T[:, None, None] ** 2
        second[:, 0, 1] += self.link.g0
        outer = np.einsum('bia,bja->bij', second, second)
        n = self.degree - 1
        poly = np.zeros((self.T.size, 2 * n - 1))
        for i in range(n):
            poly[:, i:i + n] += outer[:, i, :]
        return poly

    def near_singular_instants(self):
        """
        Locate the local minima of ``|rho(s)|^2`` in ``(0, 1)`` exactly.

        Returns
        -------
        numpy.ndarray
            Shape ``(B, M)``: normalised times of local minima, sorted, NaN
            where a row has fewer than ``M`` minima (``M`` is the largest count).

        """
        poly = self.regularity_polynomial()
        deriv = poly[:, 1:] * np.arange(1, poly.shape[1])
        return rising_roots(deriv, END_ROOT_GAP, 1.0 - END_ROOT_GAP)

    def sample_grid(self, n_uniform, n_local):
        """
        Sorted normalised sample times, dense near every near-singular instant.

        Parameters
        ----------
        n_uniform : int
            Evenly spaced samples on ``[0, 1]`` (both ends included).
        n_local : int
            Samples around each local minimum of ``|rho|``, evenly spaced in
            the angle the link turns there.

        Returns
        -------
        numpy.ndarray
            Shape ``(B, N)``, each row sorted, starting at 0 and ending at 1.

        """
        uniform = np.broadcast_to(_uniform_grid(n_uniform), (self.T.size, n_uniform))
        minima = self.near_singular_instants() if n_local > 0 else np.zeros((self.T.size, 0))
        if minima.shape[1] == 0:
            return np.array(uniform)
        centre = np.where(np.isnan(minima), 0.0, minima)
        flat = self.flat_outputs(centre, max_order=3)
        u = flat[2] + np.array([0.0, self.link.g0])[:, None, None]
        u_rate = flat[3] * self.T[:, None]
        scale = np.hypot(*u) / np.maximum(np.hypot(*u_rate), 1e-300)
        scale = np.clip(scale, 1e-12, LOCAL_SCALE_MAX)
        angles = _local_offsets(n_local)
        local = centre[..., None] + scale[..., None] * angles
        local = np.where(np.isnan(minima)[..., None], 0.0, np.clip(local, 0.0, 1.0))
        grid = np.concatenate([uniform, local.reshape(self.T.size, -1)], axis=1)
        return np.sort(grid, axis=1)

    def state(self, s, follow_angle=True):
        """
        Evaluate flat outputs, the state on its branch, and rho.

        Parameters
        ----------
        s : numpy.ndarray
            Sorted normalised times, ``(N,)`` or ``(B, N)``, starting at 0:
            theta is followed along the samples from the start angle.
        follow_angle : bool
            With False, ``s`` may be any times: theta itself (``q[2]``) is
            NaN and ``turns`` 0; everything else, including ``direction``,
            is computed (peak refinement between samples needs no branch).

        Returns
        -------
        StateSamples
            Component-first state at the samples.

        """
        flat = self.flat_outputs(s)
        K = self.link.K
        u1, u2 = flat[2, 0], flat[2, 1] + self.link.g0
        (w1, w2), (z1, z2) = flat[3], flat[4]
        uu = u1 * u1 + u2 * u2
        theta_d = (u1 * w2 - u2 * w1) / uu
        theta_dd = (u1 * z2 - u2 * z1 - 2.0 * theta_d * (u1 * w1 + u2 * w2)) / uu
        norm = np.sqrt(uu)
        direction = np.empty((2,) + uu.shape)
        c, sn = direction
        np.multiply(u1, self.sign[:, None] / norm, out=c)
        np.multiply(u2, self.sign[:, None] / norm, out=sn)
        q, qd, qdd = (np.empty((3,) + uu.shape) for _ in range(3))
        q[2] = self._continuous_angle(c, sn) if follow_angle else np.nan
        qd[2], qdd[2] = theta_d, theta_dd
        np.subtract(flat[0, 0], K * c, out=q[0])
        np.subtract(flat[0, 1], K * sn, out=q[1])
        np.add(flat[1, 0], K * sn * theta_d, out=qd[0])
        np.subtract(flat[1, 1], K * c * theta_d, out=qd[1])
        rate_squared = theta_d * theta_d
        np.add(flat[2, 0], K * (c * rate_squared + sn * theta_dd), out=qdd[0])
        np.add(flat[2, 1], K * (sn * rate_squared - c * theta_dd), out=qdd[1])
        turns = np.zeros(self.T.size, int)
        if follow_angle:
            turns = np.round((q[2, :, -1] - self.task.goal.theta) / (2.0 * math.pi)).astype(int)
        return StateSamples(T=self.T, s=np.asarray(s, dtype=float), flat=flat, q=q, qd=qd,
                            qdd=qdd, direction=direction, rho=self.sign[:, None] * norm,
                            turns=turns)

    def compensator(self, state):
        """
        Compensator reference ``(xi, eta, sigma1, sigma2)`` from a state.

        Parameters
        ----------
        state : StateSamples
            Output of :meth:`state`.

        Returns
        -------
        CompensatorSamples
            The reference the dynamic feedback linearisation tracks.

        """
        K, g0 = self.link.K, self.link.g0
        theta_d = state.qd[2]
        (w1, w2), (z1, z2) = state.flat[3], state.flat[4]
        c, sn = state.direction
        rho = state.rho
        xi = rho - g0 * sn
        eta = c * w1 + sn * w2 - g0 * c * theta_d
        b1, b2 = compensator_terms(self.link, c, sn, theta_d, xi, eta, rho)
        sigma2 = -(K / rho) * (-sn * z1 + c * z2 - b2)
        sigma1 = c * z1 + sn * z2 - b1 + (g0 / K) * c * sigma2
        return CompensatorSamples(xi=xi, eta=eta, sigma1=sigma1, sigma2=sigma2)

    def _continuous_angle(self, c, sn):
        """
        Angle of ``(c, sn)`` followed along the samples from the start angle.

        Each step adds the wrapped angle between consecutive directions, so
        the branch is continuous as long as the link turns less than pi
        between samples (ensured near singular instants by the local samples).
        """
        step = np.arctan2(c[:, :-1] * sn[:, 1:] - sn[:, :-1] * c[:, 1:],
                          c[:, :-1] * c[:, 1:] + sn[:, :-1] * sn[:, 1:])
        first = np.arctan2(sn[:, :1], c[:, :1])
        first = first + 2.0 * math.pi * np.round((self.task.start.theta - first) / (2 * math.pi))
        theta = np.empty_like(c)
        theta[:, :1] = first
        np.cumsum(step, axis=1, out=theta[:, 1:])
        theta[:, 1:] += first
        return theta


@functools.lru_cache(maxsize=None)
def _uniform_grid(count):
    """Return ``count`` evenly spaced normalised times on ``[0, 1]`` (read-only)."""
    grid = np.linspace(0.0, 1.0, count)
    grid.setflags(write=False)
    return grid


@functools.lru_cache(maxsize=None)
def _local_offsets(count):
    """Offsets of the local samples, in units of the turning time scale (read-only)."""
    offsets = np.tan(np.linspace(-LOCAL_ANGLE_SPAN, LOCAL_ANGLE_SPAN, count))
    offsets.setflags(write=False)
    return offsets


def _per_row(value, rows):
    """Broadcast a scalar or ``(B,)`` value to a float array of ``rows``."""
    return np.broadcast_to(np.asarray(value, dtype=float), (rows,))
