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
Simulated PPR robot: RK4 integration of the forward dynamics, with end stops.

The active joints stop at their joint ranges as a real robot's end stops
do: a carriage that reaches a stop is held at it, and its velocity into
the stop is removed by a plastic impact. The impact's impulse acts on the
stopped joints only, so the generalized momentum of the other joints
(``M(q) qd`` along them) is kept: the passive link goes on turning with
the rate the impact leaves it.
"""

from dataclasses import dataclass
import enum

import numpy as np

# The end stops act on the active joints (x, y); the passive joint turns freely.
ACTIVE_JOINTS = 2


@dataclass(frozen=True)
class Measurement:
    """
    A (possibly noisy) joint-state measurement.

    Attributes
    ----------
    q, qd : numpy.ndarray
        ``(x, y, theta)`` [m, m, rad] and rates.
    forces : numpy.ndarray
        Forces applied during the last step [N].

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
        Index of the active joint (0: x, 1: y).
    side : StopSide
        The end of the range it reached.
    position : float
        The stop's position [m].
    velocity : float
        Velocity the stop removed [m/s] (into the stop, so its sign is the
        side's: negative at the lower stop).

    """

    joint: int
    side: StopSide
    position: float
    velocity: float


class PPRPlant:
    """
    PPR forward dynamics under zero-order-hold forces.

    Parameters
    ----------
    robot : PPRRobot
        The plant's own model (may differ from the controller's: mismatch).
    q0, qd0 : array_like
        Initial state.
    substeps : int
        RK4 sub-steps per :meth:`step`.
    position_noise, velocity_noise : float
        Standard deviation of the measurement noise [m or rad, per second].
    rng : numpy.random.Generator, optional
        Randomness of the noise (seeded by the caller).
    force_limit : float
        Actuator saturation [N].
    position_min, position_max : array_like, optional
        End stops of the active joints ``(x, y)`` [m]; none by default.

    Raises
    ------
    ValueError
        For bad settings, or an initial state outside the end stops.

    """

    def __init__(self, robot, q0, qd0=(0.0, 0.0, 0.0), substeps=4, position_noise=0.0,
                 velocity_noise=0.0, rng=None, force_limit=float('inf'), position_min=None,
                 position_max=None):
        if substeps < 1:
            raise ValueError('plant substeps must be at least 1')
        self.position_min = _stops(position_min, -np.inf, 'position_min')
        self.position_max = _stops(position_max, np.inf, 'position_max')
        if np.any(self.position_min > self.position_max):
            raise ValueError(f'plant end stops: position_min {self.position_min} is above '
                             f'position_max {self.position_max}')
        active = np.asarray(q0, dtype=float)[:ACTIVE_JOINTS]
        if np.any(active < self.position_min) or np.any(active > self.position_max):
            raise ValueError(f'plant initial position {active} is outside the end stops '
                             f'[{self.position_min}, {self.position_max}]')
        self.robot = robot
        self.q = np.array(q0, dtype=float)
        self.qd = np.array(qd0, dtype=float)
        self.forces = np.zeros(2)
        self.substeps = int(substeps)
        self.position_noise = float(position_noise)
        self.velocity_noise = float(velocity_noise)
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.force_limit = float(force_limit)
        self.at_stop = {}

    def _derivative(self, state, forces):
        q, qd = state[:3], state[3:]
        return np.concatenate([qd, self.robot.forward_dynamics(q, qd, forces)])

    def step(self, forces, dt):
        """
        Advance by ``dt`` seconds with constant ``forces``.

        Returns
        -------
        list of EndStopEvent
            The stops joints reached during the step (a joint that rests at
            a stop is reported once, when it reaches it).

        """
        if not dt > 0.0:
            raise ValueError(f'plant step needs dt > 0, got {dt}')
        forces = np.asarray(forces, dtype=float)
        if forces.shape != (2,) or not np.all(np.isfinite(forces)):
            raise ValueError(f'plant forces must be two finite numbers, got {forces}')
        forces = np.clip(forces, -self.force_limit, self.force_limit)
        self.forces = forces
        state = np.concatenate([self.q, self.qd])
        events = []
        h = dt / self.substeps
        for _ in range(self.substeps):
            k1 = self._derivative(state, forces)
            k2 = self._derivative(state + 0.5 * h * k1, forces)
            k3 = self._derivative(state + 0.5 * h * k2, forces)
            k4 = self._derivative(state + h * k3, forces)
            state = state + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            events += self._enforce_stops(state)
        self.q, self.qd = state[:3], state[3:]
        return events

    def _enforce_stops(self, state):
        """
        Clamp the active joints to their stops and remove velocity into them (in place).

        A joint at or beyond a stop is set on it; the impulse that zeroes
        the velocities into the stops acts on those joints only:
        ``M dqd = E lambda`` with ``(E^T M^-1 E) lambda = -qd_stopped``.
        """
        q, qd = state[:3], state[3:]
        stopped, events = [], []
        for joint in range(ACTIVE_JOINTS):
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
            inverse = np.linalg.inv(self.robot.mass_matrix(q[2]))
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
        q = self.q + self.rng.normal(0.0, self.position_noise, 3) if self.position_noise \
            else self.q.copy()
        qd = self.qd + self.rng.normal(0.0, self.velocity_noise, 3) if self.velocity_noise \
            else self.qd.copy()
        return Measurement(q=q, qd=qd, forces=self.forces.copy())


def _stops(values, unbounded, name):
    """End stops of the active joints as an array (``unbounded`` when not given)."""
    if values is None:
        return np.full(ACTIVE_JOINTS, unbounded)
    stops = np.asarray(values, dtype=float)
    if stops.shape != (ACTIVE_JOINTS,) or np.any(np.isnan(stops)):
        raise ValueError(f'plant {name} must be {ACTIVE_JOINTS} numbers, got {values}')
    return stops
