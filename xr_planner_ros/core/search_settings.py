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
Typed settings of the paper-mode minimum-time search.

The fields carry no defaults: the parameter table (:mod:`.parameter_table`) is their
one home, and :meth:`OptimizerSettings.from_values` builds the snapshot
from its validated values (``default_values()`` for the table's defaults).
"""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .parameter_table import TableSection
from .result import Method

# Largest dense-scan grid (memory: each point is a full trajectory check).
MAX_SCAN_POINTS = 2e6


@dataclass(frozen=True)
class PSOSettings(TableSection):
    """Particle-swarm parameters (``optimizer.pso.*``)."""

    SECTION: ClassVar[str] = 'optimizer.pso.'
    particles: int
    iterations: int
    inertia: float
    cognitive: float
    social: float
    tolerance: float
    stall_iterations: int


@dataclass(frozen=True)
class ScanSettings(TableSection):
    """Dense-scan grid step and boundary resolution [s] (``optimizer.scan.*``)."""

    SECTION: ClassVar[str] = 'optimizer.scan.'
    step: float
    resolution: float


@dataclass(frozen=True)
class SQPSettings(TableSection):
    """SLSQP start point and iteration cap (``optimizer.sqp.*``)."""

    SECTION: ClassVar[str] = 'optimizer.sqp.'
    T0: float
    max_iterations: int


@dataclass(frozen=True)
class EvolutionarySettings(TableSection):
    """SciPy ``differential_evolution`` settings (``optimizer.evolutionary.*``)."""

    SECTION: ClassVar[str] = 'optimizer.evolutionary.'
    popsize: int
    max_iterations: int
    tolerance: float


@dataclass(frozen=True)
class OptimizerSettings:
    """Which method, the T range, the paper-mode safety margin, and each method's settings."""

    method: Method
    T_min: float
    T_max: float
    boundary_resolution: float
    safety_margin: float
    pso: PSOSettings
    scan: ScanSettings
    sqp: SQPSettings
    evolutionary: EvolutionarySettings

    @classmethod
    def from_values(cls, values):
        """Typed snapshot of ``optimizer.*`` (paper mode) from validated flat values."""
        v = values
        return cls(method=Method(v['optimizer.method']), T_min=v['optimizer.T_min'],
                   T_max=v['optimizer.T_max'],
                   boundary_resolution=v['optimizer.boundary_resolution'],
                   safety_margin=v['optimizer.safety_margin'],
                   pso=PSOSettings.from_values(v), scan=ScanSettings.from_values(v),
                   sqp=SQPSettings.from_values(v),
                   evolutionary=EvolutionarySettings.from_values(v))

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
