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
The extended-state reference the controller tracks, at any instant.

A plan is published as samples of the extended state ``(x, y, theta, xi)``
with first and second derivatives (``xi' = eta``, ``xi'' = sigma1``).
Between samples each component is the quintic Hermite polynomial that
matches value, rate and acceleration at both ends, so the reference is C2
and exact at the samples. From the extended state, the flat outputs and
their derivatives up to order 4 follow in closed form (method.md sec. 5).
"""

from dataclasses import dataclass

import numpy as np

# The forward map and the terms of Eq. 19 live with the reverse map in
# flatness; the controller imports them from here.
from .flatness import decoupling_terms, flat_from_compensated_state, rotation
from .polynomials import derivative_powers, hermite_inverse

EXTENDED_NAMES = ('x', 'y', 'theta', 'xi')
QUINTIC_INVERSE = hermite_inverse(3)
QUINTIC_POWERS = derivative_powers(6, 2)


@dataclass(frozen=True)
class ExtendedState:
    """
    Extended state with derivatives at one instant.

    Attributes
    ----------
    value, rate, accel : numpy.ndarray
        ``(x, y, theta, xi)``, their first and second time derivatives.

    """

    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray


class SampledReference:
    """
    Quintic-Hermite interpolation of extended-state samples.

    Parameters
    ----------
    t : array_like
        Strictly increasing times from the start [s], ``(N,)``.
    value, rate, accel : array_like
        ``(N, 4)`` samples of ``(x, y, theta, xi)`` and derivatives.
    forces : array_like, optional
        ``(N, 2)`` feed-forward forces.

    """

    def __init__(self, t, value, rate, accel, forces=None):
        self.t = np.asarray(t, dtype=float)
        self.value = np.asarray(value, dtype=float)
        self.rate = np.asarray(rate, dtype=float)
        self.accel = np.asarray(accel, dtype=float)
        self.forces = None if forces is None else np.asarray(forces, dtype=float)
        _validate_samples(self.t, self.value, self.rate, self.accel)

    @classmethod
    def from_table(cls, table):
        """Build from a :class:`~xr_planner_ros.core.planner.TrajectoryTable`."""
        value = np.column_stack([table.q, table.xi])
        rate = np.column_stack([table.qd, table.eta])
        accel = np.column_stack([table.qdd, table.sigma1])
        return cls(table.t, value, rate, accel, table.forces)

    @property
    def duration(self):
        """Time of the last sample [s]."""
        return float(self.t[-1])

    def at(self, t):
        """Interpolated extended state at ``t`` (held at the ends)."""
        t = float(np.clip(t, self.t[0], self.t[-1]))
        i = int(np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, self.t.size - 2))
        h = self.t[i + 1] - self.t[i]
        tau = (t - self.t[i]) / h
        ends = np.stack([self.value[i], h * self.rate[i], h * h * self.accel[i],
                         self.value[i + 1], h * self.rate[i + 1], h * h * self.accel[i + 1]])
        coeffs = QUINTIC_INVERSE @ ends
        basis = tau ** np.arange(6)
        value, rate, accel = (basis @ QUINTIC_POWERS[k] @ coeffs / h ** k for k in range(3))
        return ExtendedState(value=value, rate=rate, accel=accel)


def _validate_samples(t, value, rate, accel):
    """Reject malformed reference samples with a clear message."""
    if t.ndim != 1 or t.size < 2:
        raise ValueError('a reference needs at least two samples')
    if not np.all(np.diff(t) > 0.0):
        raise ValueError('reference times must increase strictly')
    for name, array in (('positions', value), ('velocities', rate),
                        ('accelerations', accel)):
        if array.shape != (t.size, len(EXTENDED_NAMES)):
            raise ValueError(f'reference {name} must have shape ({t.size}, '
                             f'{len(EXTENDED_NAMES)}), got {array.shape}')
        if not np.all(np.isfinite(array)):
            raise ValueError(f'reference {name} contain non-finite values')


def passive_acceleration(link, theta, axis_accel):
    """
    Angular acceleration of the passive link for an acceleration of its axis.

    The link's own equation (no torque at the passive joint):
    ``K theta'' = sin(theta) x'' - cos(theta) (y'' + g0)``; it holds for any
    chain, since only the axis' motion acts on the link.

    Parameters
    ----------
    link : PassiveLink
        ``K`` and ``g0``.
    theta : float or numpy.ndarray
        Link angle [rad].
    axis_accel : array_like
        ``(x'', y'')`` of the passive axis [m/s^2], component first.

    Returns
    -------
    float or numpy.ndarray
        ``theta''`` [rad/s^2].

    """
    return (np.sin(theta) * axis_accel[0]
            - np.cos(theta) * (axis_accel[1] + link.g0)) / link.K


def flat_reference(link, state):
    """
    Flat outputs and derivatives 0..4 of an extended reference state.

    Parameters
    ----------
    link : PassiveLink
        ``K`` and ``g0``.
    state : ExtendedState
        ``(x, y, theta, xi)`` with rates and accelerations.

    Returns
    -------
    numpy.ndarray
        ``(5, 2)``: ``Y, Y', Y'', Y''', Y''''``.

    """
    q, qd = state.value[:3], state.rate[:3]
    xi, eta = state.value[3], state.rate[3]
    theta, theta_d, theta_dd = q[2], qd[2], state.accel[2]
    sigma = np.array([state.accel[3], -link.K * theta_dd - link.g0 * np.cos(theta)])
    A, b = decoupling_terms(link, theta, theta_d, xi, eta)
    fourth = rotation(theta) @ (A @ sigma + b)
    return np.vstack([flat_from_compensated_state(link, q, qd, xi, eta), fourth])
