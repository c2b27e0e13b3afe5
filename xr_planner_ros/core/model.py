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

from .reference import passive_acceleration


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


@dataclass(frozen=True)
class AxisState:
    """
    Passive-axis state of a joint state (see :meth:`ActiveChain.to_axis`).

    Attributes
    ----------
    q, qd : numpy.ndarray
        ``(x, y, theta)`` of the passive axis and its rates, ``(3, ...)``;
        ``theta`` is continuous in the joint angles (a whole turn of the
        joints is a whole turn of ``theta``).
    qdd : numpy.ndarray or None
        Accelerations, ``(3, ...)``, when joint accelerations were given.
    det : numpy.ndarray
        ``det J`` of the passive axis' Jacobian ``dk/dq_a``, ``(...)``
        (1 for the PPR robot, whose joints are the axis coordinates).

    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray = None
    det: np.ndarray = None


@dataclass(frozen=True)
class JointRange:
    """
    Position range of the active joints (the end stops).

    Attributes
    ----------
    lower, upper : numpy.ndarray
        ``(active_count,)``; infinite for an unbounded joint [m or rad].

    """

    lower: np.ndarray
    upper: np.ndarray


class ActiveChain(Protocol):
    """
    What a robot provides to the planner, the controller and the plant.

    Joint quantities are in ``joint_names`` order (the active joints, then
    the passive one), component first: ``(3, ...)``. Efforts are for the
    active joints only, ``(active_count, ...)``. Passive-axis quantities are
    ``(x, y, theta)``. :class:`PPRRobot` and
    :class:`~xr_planner_ros.core.robots.chain.ChainRobot` implement it; for
    the PPR robot the joints are the axis coordinates (every map is the
    identity).
    """

    joint_names: tuple
    active_joint_names: tuple
    active_count: int
    active_revolute: tuple

    def joint_trajectory(self, q):
        """Map passive-axis positions ``(3, ...)`` to active joint positions."""

    def joint_positions(self, q):
        """Map passive-axis positions ``(3, ...)`` to all joint positions."""

    def inverse_dynamics(self, q, qd, qdd, direction=None):
        """Return active efforts and the passive residual of a passive-axis motion."""

    def to_axis(self, q, qd, qdd=None):
        """Return the :class:`AxisState` of a joint state."""

    def joint_accelerations(self, q, qd, axis_qdd):
        """Joint accelerations that give the passive-axis accelerations ``axis_qdd``."""

    def active_efforts(self, q, qd, qdd):
        """Active efforts of a joint motion (the passive joint's residual dropped)."""

    def free_passive_efforts(self, q, qd, qdd_active):
        """Active efforts that give the active accelerations with the passive joint free."""

    def reduced_inertia(self, q, qd):
        """Return the effort per unit active joint acceleration, passive joint free."""

    def forward_dynamics(self, q, qd, forces):
        """Return joint accelerations for given active efforts (passive joint free)."""

    def joint_mass_matrix(self, q):
        """Return the joint-space mass matrix at joint positions ``q``."""

    def static_efforts(self, q):
        """Return the active efforts that hold the joints at rest (gravity)."""

    def active_limits(self):
        """Return the :class:`JointRange` of the active joints."""

    def scaled(self, mass_factor):
        """Return a copy with every link's mass and inertia times a factor."""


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
    active_count = 2
    active_revolute = (False, False)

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

    def scaled(self, mass_factor):
        """Return the robot with masses and inertia times a factor (model mismatch)."""
        return PPRRobot(self.params.scaled(mass_factor))

    def to_axis(self, q, qd, qdd=None):
        """
        Passive-axis state of a joint state: the identity for the PPR robot.

        Parameters
        ----------
        q, qd : array_like
            ``(x, y, theta)`` and rates, ``(3, ...)``.
        qdd : array_like, optional
            Accelerations, ``(3, ...)``.

        Returns
        -------
        AxisState
            The same values, and ``det J = 1``.

        """
        q = np.asarray(q, dtype=float)
        return AxisState(q=q, qd=np.asarray(qd, dtype=float),
                         qdd=None if qdd is None else np.asarray(qdd, dtype=float),
                         det=np.ones(q.shape[1:]))

    def joint_accelerations(self, q, qd, axis_qdd):
        """Return the joint accelerations of axis accelerations (the identity)."""
        return axis_qdd

    def active_efforts(self, q, qd, qdd):
        """Return the forces ``(f1, f2)`` of a joint motion (the passive residual dropped)."""
        return self.inverse_dynamics(q, qd, qdd).forces

    def free_passive_efforts(self, q, qd, qdd_active):
        """
        Return the forces that give carriage accelerations with the passive link free.

        The link's acceleration follows from its own equation
        (:func:`~xr_planner_ros.core.reference.passive_acceleration`).
        """
        theta_dd = passive_acceleration(self.link, q[2], qdd_active)
        qdd = np.array([qdd_active[0], qdd_active[1], theta_dd])
        return self.inverse_dynamics(q, qd, qdd).forces

    def reduced_inertia(self, q, qd):
        """
        Return ``B_a``: force per unit carriage acceleration with the passive link free.

        Columns of :meth:`free_passive_efforts` for unit accelerations, less
        the efforts at zero acceleration (paper Eq. 8).
        """
        base = self.free_passive_efforts(q, qd, np.zeros(2))
        return np.column_stack([self.free_passive_efforts(q, qd, unit) - base
                                for unit in np.eye(2)])

    def joint_mass_matrix(self, q):
        """Return the mass matrix at joint positions ``q`` (see :meth:`mass_matrix`)."""
        return self.mass_matrix(q[2])

    def static_efforts(self, q):
        """Return :meth:`static_forces` at joint positions ``q``."""
        return self.static_forces(q[2])

    def active_limits(self):
        """Return an unbounded :class:`JointRange`: the PPR model has no end stops."""
        return JointRange(lower=np.full(2, -np.inf), upper=np.full(2, np.inf))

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
        fx = forces[0] + self.md * c * theta_d ** 2
        fy = forces[1] + self.md * s * theta_d ** 2 - self.my * g0
        torque = -self.md * g0 * c
        # M(q) is arrow-shaped: eliminate x'' and y'' (the Schur complement of theta).
        theta_dd = (torque + self.md * s * fx / self.mx - self.md * c * fy / self.my) / \
            (self.inertia - self.md ** 2 * (s * s / self.mx + c * c / self.my))
        return np.array([(fx + self.md * s * theta_dd) / self.mx,
                         (fy - self.md * c * theta_dd) / self.my, theta_dd])

    def static_forces(self, theta):
        """
        Return the forces that hold the carriages at rest at angle ``theta``.

        At rest with ``g0 != 0`` the passive link cannot be held unless it
        hangs vertically; the returned forces cancel the carriage weight only.
        """
        return np.array([0.0, self.my * self.params.g0])
