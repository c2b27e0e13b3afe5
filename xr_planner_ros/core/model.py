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
Robot models for X_(n-1) R_p manipulators.

Planning happens in the coordinates ``(x, y, theta)`` of the passive axis.
A :class:`PassiveLink` holds what flatness needs (``K`` and ``g0``); an
active chain (here :class:`PPRRobot`) maps a planned ``(x, y, theta)``
motion to its own joints and forces. Another chain, e.g. an RRR arm with a
passive third joint, only has to provide the same methods (see
:class:`ActiveChain`).
"""

from dataclasses import dataclass
import math
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class PassiveLink:
    """
    The passive last link, as seen by flatness.

    Attributes
    ----------
    K : float
        Distance from the passive axis to the centre of percussion [m].
    g0 : float
        Gravity component in the plane of motion [m/s^2].

    """

    K: float
    g0: float = 0.0


@dataclass(frozen=True)
class PPRParameters:
    """
    Physical parameters of the PPR robot.

    Attributes
    ----------
    m1, m2, m3 : float
        Masses of the x carriage, the y carriage and the passive link [kg].
    l3 : float
        Length of the passive link [m].
    d : float
        Distance from the passive axis to the link's centre of mass [m].
    I3 : float
        Inertia of the link about its centre of mass [kg m^2].
    g0 : float
        Gravity component in the plane of motion [m/s^2].

    """

    m1: float
    m2: float
    m3: float
    l3: float
    d: float
    I3: float
    g0: float = 0.0

    def __post_init__(self):
        """Reject non-physical values with a clear message."""
        for name in ('m1', 'm2', 'm3', 'l3', 'd', 'I3', 'g0'):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f'robot.{name} must be a finite number, got {value!r}')
        for name in ('m1', 'm2', 'm3', 'l3', 'd'):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'robot.{name} must be positive, got {getattr(self, name)}')
        if self.I3 < 0.0:
            raise ValueError(f'robot.I3 must be non-negative, got {self.I3}')
        if self.d > self.l3:
            raise ValueError(f'robot.d ({self.d}) must not exceed robot.l3 ({self.l3})')

    @classmethod
    def uniform_bar(cls, m1, m2, m3, l3, g0=0.0):
        """Build parameters for a uniform bar of length ``l3`` as last link."""
        return cls(m1=m1, m2=m2, m3=m3, l3=l3, d=l3 / 2.0, I3=m3 * l3 ** 2 / 12.0, g0=g0)

    def scaled(self, mass_factor):
        """Copy the parameters with masses and inertia times a factor (model mismatch)."""
        return PPRParameters(m1=self.m1 * mass_factor, m2=self.m2 * mass_factor,
                             m3=self.m3 * mass_factor, l3=self.l3, d=self.d,
                             I3=self.I3 * mass_factor, g0=self.g0)


class ActiveChain(Protocol):
    """What an active chain must provide on top of the passive-link plan."""

    joint_names: tuple

    def joint_trajectory(self, q):
        """Map passive-axis positions ``(3, ...)`` to active joint positions."""

    def inverse_dynamics(self, q, qd, qdd, direction=None):
        """Return active forces and the passive-joint residual."""

    def forward_dynamics(self, q, qd, forces):
        """Return joint accelerations for given active forces."""


@dataclass(frozen=True)
class DynamicsResult:
    """
    Inverse-dynamics output.

    Attributes
    ----------
    forces : numpy.ndarray
        Active forces, shape ``(2, ...)`` [N].
    passive_residual : numpy.ndarray
        Torque the passive joint would need, shape ``(...)`` [N m];
        zero for a motion that respects the nonholonomic constraint.

    """

    forces: np.ndarray
    passive_residual: np.ndarray


@dataclass(frozen=True)
class JointMotion:
    """
    The chain's joint-space motion along planned passive-axis motion.

    Attributes
    ----------
    position, velocity, acceleration : numpy.ndarray
        Active joints, ``(2, ...)`` [m or rad and their rates].
    effort : numpy.ndarray
        Active forces or torques, ``(2, ...)`` [N or N m].
    passive_residual : numpy.ndarray
        Torque the passive joint would need, ``(...)`` [N m].
    reach : numpy.ndarray or None
        Normalised reach (see :class:`IKSolution`); None for the PPR model.
    det : numpy.ndarray or None
        ``det J`` of the passive axis' Jacobian; None for the PPR model.

    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray
    passive_residual: np.ndarray
    reach: np.ndarray = None
    det: np.ndarray = None


class PPRRobot:
    """
    Prismatic-prismatic-revolute robot: q = (x, y, theta).

    Parameters
    ----------
    params : PPRParameters
        Physical parameters.

    """

    joint_names = ('x', 'y', 'theta')
    active_joint_names = ('x', 'y')

    def __init__(self, params):
        self.params = params
        self.mx = params.m1 + params.m2 + params.m3
        self.my = params.m2 + params.m3
        self.md = params.m3 * params.d
        self.inertia = params.I3 + params.m3 * params.d ** 2
        self.link = PassiveLink(K=self.inertia / self.md, g0=params.g0)

    @property
    def K(self):
        """Distance from the passive axis to the centre of percussion [m]."""
        return self.link.K

    def joint_trajectory(self, q):
        """Return the active joint positions ``(2, ...)`` (identity for PPR)."""
        return q[:2]

    def joint_positions(self, q):
        """Return all joint positions ``(3, ...)`` (identity for PPR)."""
        return q

    def joint_states(self, q, qd, qdd):
        """Return positions, rates and accelerations of all joints (identity for PPR)."""
        return q, qd, qdd

    def joint_space(self, samples):
        """
        Joint-space motion of state samples: the axis motion itself, and the forces.

        Parameters
        ----------
        samples : StateSamples
            Passive-axis state (see :mod:`~xr_planner_ros.core.flatness`).

        Returns
        -------
        JointMotion
            Positions, rates, accelerations and forces of the carriages.

        """
        dynamics = self.inverse_dynamics(samples.q, samples.qd, samples.qdd,
                                         samples.direction)
        return JointMotion(position=samples.q[:2], velocity=samples.qd[:2],
                           acceleration=samples.qdd[:2], effort=dynamics.forces,
                           passive_residual=dynamics.passive_residual)

    def inverse_dynamics(self, q, qd, qdd, direction=None):
        """
        Compute active forces and the passive residual.

        Parameters
        ----------
        q, qd, qdd : numpy.ndarray
            Positions, velocities and accelerations, component first:
            shape ``(3, ...)``.
        direction : numpy.ndarray, optional
            ``(cos theta, sin theta)``, ``(2, ...)``, when already known.

        Returns
        -------
        DynamicsResult
            Forces ``(f1, f2)`` and the passive-joint residual.

        """
        theta, theta_d = q[2], qd[2]
        x_dd, y_dd, theta_dd = qdd[0], qdd[1], qdd[2]
        c, s = (np.cos(theta), np.sin(theta)) if direction is None else direction
        g0 = self.params.g0
        f1 = self.mx * x_dd - self.md * (c * theta_d ** 2 + s * theta_dd)
        f2 = self.my * (y_dd + g0) - self.md * (s * theta_d ** 2 - c * theta_dd)
        residual = self.inertia * theta_dd + self.md * (c * (y_dd + g0) - s * x_dd)
        return DynamicsResult(forces=np.stack([f1, f2]), passive_residual=residual)

    def mass_matrix(self, theta):
        """Return the symmetric positive-definite mass matrix ``M(q)``."""
        c, s = math.cos(theta), math.sin(theta)
        return np.array([[self.mx, 0.0, -self.md * s],
                         [0.0, self.my, self.md * c],
                         [-self.md * s, self.md * c, self.inertia]])

    def forward_dynamics(self, q, qd, forces):
        """
        Solve ``M(q) q'' = rhs`` for one state.

        Parameters
        ----------
        q, qd : array_like
            Positions and velocities, length 3.
        forces : array_like
            Active forces ``(f1, f2)``.

        Returns
        -------
        numpy.ndarray
            Accelerations ``(x'', y'', theta'')``.

        """
        theta, theta_d = q[2], qd[2]
        c, s = math.cos(theta), math.sin(theta)
        g0 = self.params.g0
        rhs = np.array([forces[0] + self.md * c * theta_d ** 2,
                        forces[1] + self.md * s * theta_d ** 2 - self.my * g0,
                        -self.md * g0 * c])
        return np.linalg.solve(self.mass_matrix(theta), rhs)

    def static_forces(self, theta):
        """
        Return the forces that hold the carriages at rest at angle ``theta``.

        At rest with ``g0 != 0`` the passive link cannot be held unless it
        hangs vertically; the returned forces cancel the carriage weight only.
        """
        return np.array([0.0, self.my * self.params.g0])
