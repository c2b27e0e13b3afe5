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
What a plan is asked to do and what it returns: modes, methods, statuses, results.

Every planner (paper mode, fast mode, a rejected task) returns a
:class:`PlanResult`, built here by :meth:`PlanResult.checked` from the final
constraint check of its motion time, or by :meth:`PlanResult.not_planned`
when no motion was checked (a cancelled search, a task refused up front).
"""

from dataclasses import dataclass, field
import enum
import time

import numpy as np


class Method(enum.Enum):
    """Minimum-time search methods of paper mode."""

    PSO = 'pso'
    SQP = 'sqp'
    EVOLUTIONARY = 'evolutionary'
    SCAN = 'scan'


class PlannerMode(enum.Enum):
    """What the planner optimises."""

    PAPER = 'paper'    # T only; the paper's xi and degree-7 outputs
    FAST = 'fast'      # T, xi_s, xi_g and free shape coefficients


class Status(enum.Enum):
    """Outcome of a plan."""

    OPTIMAL = 'optimal'          # certified global optimum at the stated resolution
    CONVERGED = 'converged'      # feasible minimum found, not certified global
    TIME_BUDGET = 'time_budget'  # feasible, the best found when the time budget ran out
    FEASIBLE = 'feasible'        # the given T satisfies every constraint
    INFEASIBLE = 'infeasible'    # no feasible T found, or the given T violates a limit
    CANCELLED = 'cancelled'      # stopped by the caller before it finished


@dataclass(frozen=True)
class PlanResult:
    """
    Named result of every minimum-time method.

    Attributes
    ----------
    T : float
        Motion time [s] (NaN when nothing feasible was found).
    feasible : bool
        Whether ``T`` satisfies every constraint.
    status : Status
        Outcome.
    method : str
        Method name.
    winding : str
        Winding mode.
    iterations, evaluations : int
        Optimiser iterations and trajectory evaluations.
    wall_time_s : float
        Wall time of the search [s].
    intervals : list
        Feasible ``[T_from, T_to]`` intervals (``scan`` only).
    binding_constraint : str
        Constraint closest to its limit at ``T`` (or the one most violated).
    margins : dict
        ``1 - g`` per constraint at ``T``.
    turns : int
        Net whole turns of the passive link beyond the goal angle.
    message : str
        Human-readable summary.
    mode : str
        Planner mode: ``paper`` (T only) or ``fast``.
    safety_margin : float
        Fraction of every limit the plan was required to keep free.
    xi_s, xi_g : float
        Boundary accelerations of the plan (None: the task's).
    shape : list
        Free shape coefficients ``[[c_x, c_y], ...]`` [m] (empty in paper mode).

    """

    T: float
    feasible: bool
    status: Status
    method: str
    winding: str
    iterations: int
    evaluations: int
    wall_time_s: float
    binding_constraint: str
    margins: dict
    turns: int
    message: str
    intervals: list = field(default_factory=list)
    mode: str = 'paper'
    safety_margin: float = 0.0
    xi_s: float = None
    xi_g: float = None
    shape: list = field(default_factory=list)

    @classmethod
    def checked(cls, report, *, T, feasible, status, method, checker, describe, **extra):
        """
        Build the result from the final check of the plan's motion.

        Parameters
        ----------
        report : ConstraintReport
            The final-precision check; its first row is the plan.
        T : float
            The plan's motion time (NaN when infeasible).
        feasible : bool
            The verdict.
        status : Status
            The outcome.
        method : str
            Method name.
        checker : ConstraintChecker
            The check (winding and safety margin are read from it).
        describe : callable
            ``describe(binding, turns)`` gives the one-line message.
        **extra
            The remaining fields: ``iterations``, ``evaluations``,
            ``wall_time_s`` and, where they apply, ``intervals``, ``mode``,
            ``xi_s``, ``xi_g``, ``shape``.

        Returns
        -------
        PlanResult
            The named result.

        """
        binding = report.binding(0)
        turns = int(report.turns[0])
        return cls(T=T, feasible=feasible, status=status, method=method,
                   winding=checker.winding.value, binding_constraint=binding,
                   margins=report.margins(0), turns=turns, message=describe(binding, turns),
                   safety_margin=checker.safety_margin, **extra)

    @classmethod
    def not_planned(cls, *, status, method, checker, mode, message, binding='',
                    evaluations=0, wall_time_s=0.0):
        """Build the result of a task that was never checked to the end (cancelled, refused)."""
        return cls(T=float('nan'), feasible=False, status=status, method=method,
                   winding=checker.winding.value, iterations=0, evaluations=evaluations,
                   wall_time_s=wall_time_s, binding_constraint=binding, margins={}, turns=0,
                   message=message, mode=mode, safety_margin=checker.safety_margin)

    def as_dict(self):
        """JSON-ready dict (angles in radians, times in seconds)."""
        return {
            'T': None if not np.isfinite(self.T) else float(self.T),
            'feasible': bool(self.feasible), 'status': self.status.value,
            'method': self.method, 'winding': self.winding, 'turns': int(self.turns),
            'iterations': int(self.iterations), 'evaluations': int(self.evaluations),
            'wall_time_s': float(self.wall_time_s),
            'binding_constraint': self.binding_constraint,
            'margins': {k: float(v) for k, v in self.margins.items()},
            'intervals': [[float(a), float(b)] for a, b in self.intervals],
            'message': self.message, 'mode': self.mode,
            'safety_margin': float(self.safety_margin),
            'xi_s': None if self.xi_s is None else float(self.xi_s),
            'xi_g': None if self.xi_g is None else float(self.xi_g),
            'shape_coefficients': [[float(v) for v in row] for row in self.shape],
        }


def cancelled_result(mode, method, checker, started, start_evals):
    """Build the result of a search stopped by its caller (``started``: perf_counter)."""
    return PlanResult.not_planned(status=Status.CANCELLED, method=method, checker=checker,
                                  mode=mode, message=f'{method}: cancelled',
                                  evaluations=checker.evaluations - start_evals,
                                  wall_time_s=time.perf_counter() - started)
