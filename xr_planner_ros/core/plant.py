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

"""Simulated PPR robot: RK4 integration of the forward dynamics."""

from dataclasses import dataclass

import numpy as np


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

    """

    def __init__(self, robot, q0, qd0=(0.0, 0.0, 0.0), substeps=4, position_noise=0.0,
                 velocity_noise=0.0, rng=None, force_limit=float('inf')):
        if substeps < 1:
            raise ValueError('plant substeps must be at least 1')
        self.robot = robot
        self.q = np.array(q0, dtype=float)
        self.qd = np.array(qd0, dtype=float)
        self.forces = np.zeros(2)
        self.substeps = int(substeps)
        self.position_noise = float(position_noise)
        self.velocity_noise = float(velocity_noise)
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.force_limit = float(force_limit)

    def _derivative(self, state, forces):
        q, qd = state[:3], state[3:]
        return np.concatenate([qd, self.robot.forward_dynamics(q, qd, forces)])

    def step(self, forces, dt):
        """Advance by ``dt`` seconds with constant ``forces``."""
        if not dt > 0.0:
            raise ValueError(f'plant step needs dt > 0, got {dt}')
        forces = np.asarray(forces, dtype=float)
        if forces.shape != (2,) or not np.all(np.isfinite(forces)):
            raise ValueError(f'plant forces must be two finite numbers, got {forces}')
        forces = np.clip(forces, -self.force_limit, self.force_limit)
        self.forces = forces
        state = np.concatenate([self.q, self.qd])
        h = dt / self.substeps
        for _ in range(self.substeps):
            k1 = self._derivative(state, forces)
            k2 = self._derivative(state + 0.5 * h * k1, forces)
            k3 = self._derivative(state + 0.5 * h * k2, forces)
            k4 = self._derivative(state + h * k3, forces)
            state = state + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self.q, self.qd = state[:3], state[3:]

    def measure(self):
        """Return the state, with noise if configured."""
        q = self.q + self.rng.normal(0.0, self.position_noise, 3) if self.position_noise \
            else self.q.copy()
        qd = self.qd + self.rng.normal(0.0, self.velocity_noise, 3) if self.velocity_noise \
            else self.qd.copy()
        return Measurement(q=q, qd=qd, forces=self.forces.copy())
