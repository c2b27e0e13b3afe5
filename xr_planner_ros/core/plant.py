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
Simulated robot in joint space: RK4 of ``M(q) q'' + h(q, q') = (tau; 0)``, with end stops.

One plant for every robot of the seam (:class:`~xr_planner_ros.core.model.ActiveChain`):
the PPR robot or a URDF chain. Its state is the joint positions and rates
in ``robot.joint_names`` order (the passive joint last); it holds one
effort per active joint over each step (zero-order hold), saturated at
``force_limit``.

The active joints stop at their joint ranges (a chain's URDF limits, prismatic
or revolute) as a real robot's end stops do: a joint that reaches a stop
is held at it, and its velocity into the stop is removed by a plastic
impact. The impact's impulse acts on the stopped joints only, so the
generalized momentum of the other joints (``M(q) qd`` along them) is kept:
the passive link goes on turning with the rate the impact leaves it.
"""

from dataclasses import dataclass
import enum

import numpy as np

from .integrate import rk4_step


@dataclass(frozen=True)
class Measurement:
    """
    A (possibly noisy) joint-state measurement.

    Attributes
    ----------
    q, qd : numpy.ndarray
        Joint positions and rates (``robot.joint_names`` order; ``(x, y,
        theta)`` [m, m, rad] for the PPR robot).
    forces : numpy.ndarray
        Efforts applied during the last step, one per active joint [N or N m].

    """

    q: np.ndarray
    qd: np.ndarray
    forces: np.ndarray


class StopSide(enum.Enum):
    """Which end of its range a joint stops at."""

    LOWER = 'lower'
    UPPER = 'upper'


@dataclass(frozen=True)
class EndStopEvent:
    """
    A joint reached an end stop.

    Attributes
    ----------
    joint : int
        Index of the active joint (0: the first, e.g. x).
    side : StopSide
        The end of the range it reached.
    position : float
        The stop's position [m or rad].
    velocity : float
        Velocity the stop removed [m/s or rad/s] (into the stop, so its
        sign is the side's: negative at the lower stop).

    """

    joint: int
    side: StopSide
    position: float
    velocity: float


class Plant:
    """
    Joint-space forward dynamics of a robot under zero-order-hold efforts.

    Parameters
    ----------
    robot : PPRRobot or ChainRobot
        The plant's own model (may differ from the controller's: mismatch,
        e.g. ``robot.scaled(1.01)``).
    q0, qd0 : array_like
        Initial joint positions and rates (``qd0`` default: at rest).
    substeps : int
        RK4 sub-steps per :meth:`step`.
    position_noise, velocity_noise : float
        Standard deviation of the measurement noise [m or rad, per second].
    rng : numpy.random.Generator, optional
        Randomness of the noise (seeded by the caller).
    force_limit : float or array_like
        Actuator saturation, one for all or one per active joint [N or N m].
    position_min, position_max : array_like, optional
        End stops of the active joints [m or rad]; default: the robot's
        range (``robot.active_limits()``: a chain's URDF limits, none for
        the PPR model).

    Raises
    ------
    ValueError
        For bad settings, a state of the wrong length, or an initial state
        outside the end stops.

    """

    def __init__(self, robot, q0, qd0=None, substeps=4, position_noise=0.0,
                 velocity_noise=0.0, rng=None, force_limit=float('inf'), position_min=None,
                 position_max=None):
        if substeps < 1:
            raise ValueError('plant substeps must be at least 1')
        self.active_count = robot.active_count
        joints = len(robot.joint_names)
        limits = robot.active_limits()
        self.position_min = _stops(position_min, limits.lower, 'position_min',
                                   self.active_count)
        self.position_max = _stops(position_max, limits.upper, 'position_max',
                                   self.active_count)
        if np.any(self.position_min > self.position_max):
            raise ValueError(f'plant end stops: position_min {self.position_min} is above '
                             f'position_max {self.position_max}')
        self.q = _joint_vector(q0, joints, 'initial position', robot)
        self.qd = np.zeros(joints) if qd0 is None else _joint_vector(
            qd0, joints, 'initial rate', robot)
        active = self.q[:self.active_count]
        if np.any(active < self.position_min) or np.any(active > self.position_max):
            raise ValueError(f'plant initial position {active} is outside the end stops '
                             f'[{self.position_min}, {self.position_max}]')
        self.robot = robot
        self.forces = np.zeros(self.active_count)
        self._held = self.forces
        self.substeps = int(substeps)
        self.position_noise = float(position_noise)
        self.velocity_noise = float(velocity_noise)
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.force_limit = np.broadcast_to(np.asarray(force_limit, dtype=float),
                                           (self.active_count,))
        self.at_stop = {}

    def _derivative(self, _, state):
        """Joint rates and accelerations under the held efforts."""
        joints = self.q.size
        q, qd = state[:joints], state[joints:]
        return np.concatenate([qd, self.robot.forward_dynamics(q, qd, self._held)])

    def check_effort(self, forces):
        """
        Return ``forces`` as an array of one finite effort per active joint.

        Raises
        ------
        ValueError
            When the length is not the robot's active joint count or a value
            is not finite, with the reason.

        """
        forces = np.asarray(forces, dtype=float)
        names = ', '.join(self.robot.active_joint_names)
        if forces.shape != (self.active_count,):
            raise ValueError(f'plant efforts must be {self.active_count} finite numbers, '
                             f'one per active joint ({names}); got {forces.size}: {forces}')
        if not np.all(np.isfinite(forces)):
            raise ValueError(f'plant efforts must be {self.active_count} finite numbers, '
                             f'one per active joint ({names}); got {forces}')
        return forces

    def step(self, forces, dt):
        """
        Advance by ``dt`` seconds with constant efforts (one per active joint).

        Returns
        -------
        list of EndStopEvent
            The stops joints reached during the step (a joint that rests at
            a stop is reported once, when it reaches it).

        Raises
        ------
        ValueError
            For ``dt <= 0`` or efforts of the wrong length (see
            :meth:`check_effort`).

        """
        if not dt > 0.0:
            raise ValueError(f'plant step needs dt > 0, got {dt}')
        forces = np.clip(self.check_effort(forces), -self.force_limit, self.force_limit)
        self.forces = forces
        self._held = forces
        state = np.concatenate([self.q, self.qd])
        events = []
        h = dt / self.substeps
        for _ in range(self.substeps):
            state = rk4_step(self._derivative, state, h).state
            events += self._enforce_stops(state)
        joints = self.q.size
        self.q, self.qd = state[:joints], state[joints:]
        return events

    def _enforce_stops(self, state):
        """
        Clamp the active joints to their stops and remove velocity into them (in place).

        A joint at or beyond a stop is set on it; the impulse that zeroes
        the velocities into the stops acts on those joints only:
        ``M dqd = E lambda`` with ``(E^T M^-1 E) lambda = -qd_stopped``.
        """
        joints = self.q.size
        q, qd = state[:joints], state[joints:]
        stopped, events = [], []
        for joint in range(self.active_count):
            side = self._side(joint, q[joint])
            if side is None:
                self.at_stop.pop(joint, None)
                continue
            q[joint] = self.position_min[joint] if side is StopSide.LOWER else \
                self.position_max[joint]
            into = qd[joint] < 0.0 if side is StopSide.LOWER else qd[joint] > 0.0
            if self.at_stop.get(joint) is not side:
                events.append(EndStopEvent(joint=joint, side=side, position=float(q[joint]),
                                           velocity=float(qd[joint]) if into else 0.0))
            self.at_stop[joint] = side
            if into:
                stopped.append(joint)
        if stopped:
            inverse = np.linalg.inv(self.robot.joint_mass_matrix(q))
            columns = inverse[:, stopped]
            impulse = np.linalg.solve(columns[stopped, :], -qd[stopped])
            qd += columns @ impulse
            qd[stopped] = 0.0
        return events

    def _side(self, joint, position):
        """Stop that ``joint`` is at or beyond, or None inside its range."""
        if position <= self.position_min[joint]:
            return StopSide.LOWER
        if position >= self.position_max[joint]:
            return StopSide.UPPER
        return None

    def kick(self, rate_change):
        """
        Add ``rate_change`` to the joint rates at once: an impulsive disturbance (tests).

        Raises
        ------
        ValueError
            If it is not one finite number per joint.

        """
        change = np.asarray(rate_change, dtype=float)
        if change.shape != self.qd.shape or not np.all(np.isfinite(change)):
            raise ValueError(f'a kick needs {self.qd.size} finite joint rate changes, '
                             f'got {rate_change}')
        self.qd = self.qd + change

    def measure(self):
        """Return the state, with noise if configured."""
        joints = self.q.size
        q = self.q + self.rng.normal(0.0, self.position_noise, joints) \
            if self.position_noise else self.q.copy()
        qd = self.qd + self.rng.normal(0.0, self.velocity_noise, joints) \
            if self.velocity_noise else self.qd.copy()
        return Measurement(q=q, qd=qd, forces=self.forces.copy())


# The name of the plant before it took any robot (its PPR use is unchanged).
PPRPlant = Plant


def _stops(values, default, name, count):
    """End stops of the active joints as an array (``default`` when not given)."""
    if values is None:
        return np.array(default, dtype=float)
    stops = np.asarray(values, dtype=float)
    if stops.shape != (count,) or np.any(np.isnan(stops)):
        raise ValueError(f'plant {name} must be {count} numbers, got {values}')
    return stops


def _joint_vector(values, joints, name, robot):
    """Return a joint vector of the right length, or raise ValueError naming the joints."""
    vector = np.array(values, dtype=float)
    if vector.shape != (joints,) or not np.all(np.isfinite(vector)):
        raise ValueError(f'plant {name} must be {joints} finite numbers '
                         f'({", ".join(robot.joint_names)}), got {values}')
    return vector
