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

"""Settings of the paper-mode minimum-time search (built from the parameter table)."""

from dataclasses import dataclass

import numpy as np

from .result import Method

# Largest dense-scan grid (memory: each point is a full trajectory check).
MAX_SCAN_POINTS = 2e6


@dataclass(frozen=True)
class PSOSettings:
    """Particle-swarm parameters (see ``config/ppr.yaml``)."""

    particles: int = 24
    iterations: int = 40
    inertia: float = 0.6
    cognitive: float = 1.5
    social: float = 1.5
    tolerance: float = 1e-4
    stall_iterations: int = 7


@dataclass(frozen=True)
class ScanSettings:
    """Dense-scan parameters: grid step and boundary resolution [s]."""

    step: float = 0.02
    resolution: float = 1e-6


@dataclass(frozen=True)
class SQPSettings:
    """SLSQP start point and iteration cap."""

    T0: float = 30.0
    max_iterations: int = 100


@dataclass(frozen=True)
class EvolutionarySettings:
    """``differential_evolution`` population size, iterations and tolerance."""

    popsize: int = 15
    max_iterations: int = 60
    tolerance: float = 1e-6


@dataclass(frozen=True)
class OptimizerSettings:
    """Which method, the T range, the paper-mode safety margin, and each method's settings."""

    method: Method = Method.PSO
    T_min: float = 1.0
    T_max: float = 60.0
    boundary_resolution: float = 1e-6
    safety_margin: float = 0.0
    pso: PSOSettings = PSOSettings()
    scan: ScanSettings = ScanSettings()
    sqp: SQPSettings = SQPSettings()
    evolutionary: EvolutionarySettings = EvolutionarySettings()

    def __post_init__(self):
        """Reject an empty T range."""
        if not (np.isfinite(self.T_min) and np.isfinite(self.T_max)):
            raise ValueError('optimizer.T_min and optimizer.T_max must be finite')
        if self.T_min <= 0.0 or self.T_min >= self.T_max:
            raise ValueError(f'need 0 < optimizer.T_min < optimizer.T_max, got '
                             f'T_min={self.T_min}, T_max={self.T_max}')
        points = (self.T_max - self.T_min) / self.scan.step
        if points > MAX_SCAN_POINTS:
            raise ValueError(f'optimizer.scan.step {self.scan.step:g} s gives {points:.3g} grid '
                             f'points over [T_min, T_max]; at most {MAX_SCAN_POINTS:.0e}')
