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
Minimum-time search over the motion time T.

The feasible set of T is a union of intervals (near-singular values of T
make the forces blow up), so the methods are:

- ``pso``: our vectorised particle swarm (the whole swarm is one batch),
  followed by a bisection onto the feasibility boundary below the best
  particle;
- ``sqp``: SciPy SLSQP from a given T0 (a local method);
- ``evolutionary``: SciPy ``differential_evolution`` (vectorised);
- ``scan``: a dense grid of T plus simultaneous bisection at every
  feasibility boundary; it lists every feasible interval at least one grid
  step wide and so certifies the global optimum at that resolution.
"""

from dataclasses import dataclass, field
import enum
import time

import numpy as np
from scipy import optimize as sciopt

from .constraints import (BOUNDARY_PRECISION, FINAL_PRECISION, GLOBAL_SEARCH_PRECISION,
                          LOCAL_SEARCH_PRECISION, PlanCancelled, REFINED_SEARCH_PRECISION)
from .swarm import particle_swarm

# How far above a local method's last iterate the feasible side is looked for [s].
SQP_BOUNDARY_STEP = 1e-3
# Secant-guided bracket probes: the estimate and a geometric ladder on each
# side, from half the target resolution (so an accurate estimate ends the
# bisection in one round) to SECANT_FARTHEST of the bracket, used while the
# excess over the limit at the infeasible end stays below SMOOTH_EXCESS;
# probes keep SECANT_EDGE from the ends.
SECANT_FARTHEST = 0.2
SECANT_NEAREST_MAX = 0.02
SMOOTH_EXCESS = 0.5
SECANT_POINTS = 9
SECANT_EDGE = 1e-9
# A boundary's feasible end keeps at least this much of its binding limit
# free (normalised): the final check batches its rows differently, so its
# rounding differs in the last bits, and it must agree with the bisection.
BOUNDARY_GUARD = 1e-9
# Interior probes per bracket and round of the evenly spaced bisection.
BOUNDARY_POINTS = 15
# Candidates confirmed per check when a search's best T is confirmed.
CONFIRM_BATCH = 4
# Feasible T next above a search's lowest, checked with it in case it fails.
RUNNER_UPS = 2
# A bracket narrower than this many float spacings of T cannot shrink further.
FLOAT_SPACINGS = 4.0
# Largest dense-scan grid (memory: each point is a full trajectory check).
MAX_SCAN_POINTS = 2e6
# The scan checks its grid in batches of this many T values, so that a
# cancel request (tested at every check) takes effect within one batch.
SCAN_CHUNK = 1024


class Method(enum.Enum):
    """Minimum-time search methods."""

    PSO = 'pso'
    SQP = 'sqp'
    EVOLUTIONARY = 'evolutionary'
    SCAN = 'scan'


class PlannerMode(enum.Enum):
    """What the planner optimises."""

    PAPER = 'paper'    # T only; the paper's xi and degree-7 outputs
    FAST = 'fast'      # T, xi_s, xi_g and free shape coefficients


# Check precision of each method's search (whatever a search returns is
# confirmed at the final verdict: see _confirm_and_polish, _confirmed_best
# and _confirm_edges).
SEARCH_PRECISIONS = {Method.PSO: GLOBAL_SEARCH_PRECISION,
                     Method.EVOLUTIONARY: REFINED_SEARCH_PRECISION,
                     Method.SQP: LOCAL_SEARCH_PRECISION,
                     Method.SCAN: GLOBAL_SEARCH_PRECISION}


class Status(enum.Enum):
    """Outcome of a plan."""

    OPTIMAL = 'optimal'          # certified global optimum at the stated resolution
    CONVERGED = 'converged'      # feasible minimum found, not certified global
    FEASIBLE = 'feasible'        # the given T satisfies every constraint
    INFEASIBLE = 'infeasible'    # no feasible T found, or the given T violates a limit
    CANCELLED = 'cancelled'      # stopped by the caller before it finished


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


@dataclass
class _SearchLog:
    """Counters a search fills in."""

    iterations: int = 0
    intervals: list = field(default_factory=list)
    note: str = ''
    closest_T: float = None
    # The final-precision check of the T returned, when the search made it.
    final_report: object = None


def minimum_time(checker, settings, rng=None, cancel=None):
    """
    Find the minimum feasible motion time.

    Parameters
    ----------
    checker : ConstraintChecker
        Constraint check of the task.
    settings : OptimizerSettings
        Method, range and per-method settings.
    rng : numpy.random.Generator, optional
        Randomness for ``pso`` and ``evolutionary``; seeded by the caller.
    cancel : threading.Event, optional
        Anything with ``is_set()``; when set, the search stops at its next
        trajectory evaluation and the result has status ``cancelled``.

    Returns
    -------
    PlanResult
        The named result.

    """
    rng = np.random.default_rng(0) if rng is None else rng
    method = Method(settings.method)
    start_evals = checker.evaluations
    started = time.perf_counter()
    log = _SearchLog()
    search = {Method.PSO: _pso, Method.SQP: _sqp, Method.EVOLUTIONARY: _evolutionary,
              Method.SCAN: _scan}[method]
    checker.cancel = cancel
    checker.precision = SEARCH_PRECISIONS[method]
    try:
        T_best = search(checker, settings, rng, log)
    except PlanCancelled:
        return cancelled_result('paper', method.value, checker, started, start_evals)
    finally:
        checker.cancel = None
        checker.precision = FINAL_PRECISION
    if not np.isfinite(T_best) and log.closest_T is None:
        log.closest_T = 0.5 * (settings.T_min + settings.T_max)
    return _finish(checker, method, T_best, log, started, start_evals)


def cancelled_result(mode, method, checker, started, start_evals):
    """Build the result of a search stopped by its caller."""
    return PlanResult(
        T=float('nan'), feasible=False, status=Status.CANCELLED, method=method,
        winding=checker.winding.value, iterations=0,
        evaluations=checker.evaluations - start_evals,
        wall_time_s=time.perf_counter() - started, binding_constraint='', margins={},
        turns=0, message=f'{method}: cancelled', mode=mode,
        safety_margin=checker.safety_margin)


def evaluate_fixed(checker, T):
    """Check one given motion time without optimising."""
    started = time.perf_counter()
    start_evals = checker.evaluations
    log = _SearchLog(note='evaluated at the given T')
    return _finish(checker, None, float(T), log, started, start_evals)


def _finish(checker, method, T_best, log, started, start_evals):
    """Build the result from the search's best T, checking it once more."""
    T_check = T_best if np.isfinite(T_best) else log.closest_T
    report = log.final_report
    if report is None or report.T[0] != T_check:
        report = checker.check([T_check])
    feasible = bool(report.feasible[0] and np.isfinite(T_best))
    if method is None:
        status = Status.FEASIBLE if feasible else Status.INFEASIBLE
    elif not feasible:
        status = Status.INFEASIBLE
    else:
        status = Status.OPTIMAL if method is Method.SCAN else Status.CONVERGED
    binding = report.binding(0)
    turns = int(report.turns[0])
    message = _message(status, method, T_best if feasible else T_check, binding, turns,
                       checker, log)
    return PlanResult(
        T=float(T_best) if feasible or method is None else float('nan'),
        feasible=feasible, status=status,
        method='fixed' if method is None else method.value,
        winding=checker.winding.value, iterations=log.iterations,
        evaluations=checker.evaluations - start_evals,
        wall_time_s=time.perf_counter() - started, binding_constraint=binding,
        margins=report.margins(0), turns=turns, message=message, intervals=log.intervals,
        safety_margin=checker.safety_margin, xi_s=checker.task.xi_s, xi_g=checker.task.xi_g)


def _message(status, method, T, binding, turns, checker, log):
    """One-line human-readable summary."""
    name = 'given T' if method is None else method.value
    if status is Status.INFEASIBLE:
        if binding == 'winding':
            why = (f'the passive link ends {turns:+d} turn(s) away from the goal angle; '
                   f'{checker.winding.value} winding requires 0')
        else:
            why = f'binding constraint {binding}'
        where = 'at the given T' if method is None else f'closest attempt T={T:.6g} s'
        return f'{name}: infeasible ({where}: {why}). {log.note}'.strip()
    text = f'{name}: T={T:.6f} s, binding constraint {binding}, {turns:+d} net turn(s)'
    return f'{text}. {log.note}'.strip()


def refine_boundaries(checker, infeasible, feasible, resolution, points=None,
                      within_limits=False, excess=None):
    """
    Locate feasibility boundaries by simultaneous multi-section.

    Parameters
    ----------
    checker : ConstraintChecker
        Constraint check.
    infeasible, feasible : numpy.ndarray
        Brackets: each pair has one infeasible and one feasible end (either order).
    resolution : float
        Stop when every bracket is narrower than this [s].
    points : int
        Interior points evaluated per bracket and round.
    within_limits : bool
        Judge only the continuous limits (``peak <= 1``), not the winding.
    excess : tuple of array_like, optional
        ``(at_infeasible, at_feasible)``: peak minus limit at the ends, when
        known (NaN where not), so that the first round can use the secant.

    Returns
    -------
    numpy.ndarray
        The feasible end of every refined bracket.

    """
    points = BOUNDARY_POINTS if points is None else points
    if np.size(infeasible) == 0:
        return np.array(feasible, dtype=float)
    at_infeasible, at_feasible = (None, None) if excess is None else excess
    brackets = _Brackets.of(feasible, infeasible, at_feasible, at_infeasible)
    # The boundary is located with the verdict of the final check, so the
    # T returned is feasible there too.
    with checker.at_precision(BOUNDARY_PRECISION):
        return _multisection(checker, brackets, resolution, points, within_limits)


@dataclass
class _Brackets:
    """
    Brackets ``[good, bad]`` of feasibility boundaries, with what is known of them.

    Attributes
    ----------
    good, bad : numpy.ndarray
        Feasible and infeasible ends, ``(K,)`` [s].
    excess_good, excess_bad : numpy.ndarray
        Peak minus limit there (NaN where unknown or the winding fails).
    third, excess_third : numpy.ndarray
        A third nearby T and its excess (NaN until a round has run).
    reports : list, optional
        Per bracket, the one-row report of the check that put ``good`` where
        it is (None until it moves); only kept when asked for.

    """

    good: np.ndarray
    bad: np.ndarray
    excess_good: np.ndarray
    excess_bad: np.ndarray
    third: np.ndarray
    excess_third: np.ndarray
    reports: list = None

    @classmethod
    def of(cls, good, bad, excess_good=None, excess_bad=None, keep_reports=False):
        """Brackets from their ends and, optionally, the excesses there."""
        good, bad = np.array(good, dtype=float), np.array(bad, dtype=float)
        unknown = np.full(good.size, np.nan)

        def known(value):
            return unknown.copy() if value is None else np.array(value, dtype=float)

        return cls(good, bad, known(excess_good), known(excess_bad), unknown.copy(),
                   unknown.copy(), [None] * good.size if keep_reports else None)

    @property
    def width(self):
        """Bracket widths, ``(K,)`` [s]."""
        return np.abs(self.bad - self.good)

    def probe_fractions(self, points, resolution):
        """Where to probe next, as fractions from each feasible end (``_bracket_fractions``)."""
        crossing = _crossing_estimate(self.good, self.bad, self.excess_good, self.excess_bad,
                                      self.third, self.excess_third)
        return _bracket_fractions(crossing, _smooth(self.excess_good, self.excess_bad),
                                  points, _nearest_rung(resolution, self.width))

    def advance(self, probe, ok, excess, report=None):
        """
        Move the ends after a round of probes, ``(K, P)`` each, sorted from ``good``.

        The feasible end moves as far as the feasible run from it reaches,
        the infeasible end to the first probe past it. The third point is
        the probe just past the new infeasible end, else the one just before
        the new feasible end, else the end given up.
        """
        count = probe.shape[1]
        idx = np.arange(probe.shape[0])
        last_good = np.cumprod(ok, axis=1).sum(axis=1)
        moved_good, moved_bad = last_good > 0, last_good < count
        at_good, at_bad = np.maximum(last_good - 1, 0), np.minimum(last_good, count - 1)
        outside = np.where(at_bad + 1 < count, at_bad + 1, at_good - 1)
        usable = moved_good & moved_bad & (outside >= 0)
        outside = np.clip(outside, 0, count - 1)
        self.third = np.where(usable, probe[idx, outside],
                              np.where(moved_good, self.good, self.bad))
        self.excess_third = np.where(usable, excess[idx, outside],
                                     np.where(moved_good, self.excess_good, self.excess_bad))
        if self.reports is not None and report is not None:
            for k in np.flatnonzero(moved_good):
                self.reports[k] = report.take([k * count + at_good[k]])
        self.good = np.where(moved_good, probe[idx, at_good], self.good)
        self.excess_good = np.where(moved_good, excess[idx, at_good], self.excess_good)
        self.bad = np.where(moved_bad, probe[idx, at_bad], self.bad)
        self.excess_bad = np.where(moved_bad, excess[idx, at_bad], self.excess_bad)


def _probe_verdicts(report, within_limits=False):
    """Which probes count as feasible (with BOUNDARY_GUARD to spare), and their excesses."""
    ok = report.within_limits if within_limits else report.feasible
    ok = ok & (report.limit_excess <= -BOUNDARY_GUARD)
    return ok, _bisection_excess(report, within_limits)


def _multisection(checker, brackets, resolution, points, within_limits):
    """
    Shrink every bracket below the resolution (see refine_boundaries).

    Where the peak constraint value is known and smooth at both ends (no
    winding change, a modest excess at the infeasible end), the probes
    cluster around an estimate of the crossing (inverse quadratic through
    the ends and a third point, else the secant), so a round shrinks the
    bracket by orders of magnitude; elsewhere they are evenly spaced.
    """
    # Below a few float spacings of T no bracket can shrink further.
    floor = FLOAT_SPACINGS * np.spacing(np.maximum(np.abs(brackets.good),
                                                   np.abs(brackets.bad)))
    while np.any(brackets.width > np.maximum(resolution, floor)):
        frac = brackets.probe_fractions(points, resolution)
        probe = brackets.good[:, None] + (brackets.bad - brackets.good)[:, None] * frac
        report = checker.check(probe.ravel())
        ok, excess = _probe_verdicts(report, within_limits)
        brackets.advance(probe, ok.reshape(probe.shape), excess.reshape(probe.shape), report)
    return brackets.good


def _smooth(excess_good, excess_bad):
    """Whether each bracket's excess is known at both ends and crosses zero modestly."""
    return np.isfinite(excess_good) & np.isfinite(excess_bad) & \
        (excess_bad < SMOOTH_EXCESS) & (excess_bad > excess_good)


def _crossing_estimate(good, bad, excess_good, excess_bad, third, excess_third):
    """
    Where the excess crosses zero, as a fraction of each bracket from its feasible end.

    Inverse quadratic interpolation through the two ends and a third point
    where that is known and lands inside the bracket, else the secant.
    """
    with np.errstate(divide='ignore', invalid='ignore'):
        secant = excess_good / (excess_good - excess_bad)
        x3 = (third - good) / (bad - good)
        # x(e) through (e_good, 0), (e_bad, 1), (e_third, x3), at e = 0.
        to_bad = excess_good * excess_third / ((excess_bad - excess_good)
                                               * (excess_bad - excess_third))
        to_third = excess_good * excess_bad / ((excess_third - excess_good)
                                               * (excess_third - excess_bad))
        quadratic = to_bad + x3 * to_third
    inside = np.isfinite(quadratic) & (quadratic > 0.0) & (quadratic < 1.0)
    return np.where(inside, quadratic, secant)


def _nearest_rung(resolution, width):
    """Innermost secant offset, as a fraction of each bracket: half the resolution."""
    with np.errstate(divide='ignore'):
        return np.minimum(0.5 * resolution / width, SECANT_NEAREST_MAX)


def _bracket_fractions(crossing, smooth, points, nearest):
    """
    Where to probe each bracket, as fractions from its feasible end, ``(K, P)``.

    Smooth brackets get the ``crossing`` estimate and a geometric ladder on
    each side; the others ``points`` evenly spaced probes. When every
    bracket is smooth, a ladder of ``SECANT_POINTS`` will do.
    """
    count = SECANT_POINTS if smooth.all() else points
    secant = np.sort(np.clip(crossing[:, None] + _secant_offsets(count, nearest),
                             SECANT_EDGE, 1.0 - SECANT_EDGE), axis=1)
    if smooth.all():
        return secant
    uniform = np.broadcast_to(np.linspace(0.0, 1.0, points + 2)[1:-1], secant.shape)
    return np.where(smooth[:, None], secant, uniform)


def _bisection_excess(report, within_limits=False):
    """Excess over the limits, NaN where the verdict also needs a winding that fails."""
    if within_limits:
        return report.limit_excess
    return np.where(report.winding_ok, report.limit_excess, np.nan)


def _secant_offsets(points, nearest):
    """
    Fractions of each bracket around its secant estimate, ``(K, points)``.

    0 and +- a geometric ladder from ``nearest`` ``(K,)`` to SECANT_FARTHEST.
    """
    rungs = (points - 1) // 2
    steps = np.linspace(0.0, 1.0, rungs)
    ladder = nearest[:, None] * (SECANT_FARTHEST / nearest[:, None]) ** steps
    offsets = np.concatenate([-ladder[:, ::-1], np.zeros((nearest.size, 1)), ladder], axis=1)
    return np.pad(offsets, ((0, 0), (0, points - offsets.shape[1])), mode='edge')


def _penalised(report, T_max):
    """Objective for the global methods: T if feasible, else above any feasible T."""
    return np.where(report.feasible, report.T, T_max + 1.0 + report.violation)


def _polish_down(checker, settings, T_best, infeasible_below):
    """Bisect from the best feasible T down to the nearest infeasible T below it."""
    if not np.isfinite(T_best):
        return T_best
    if not np.isfinite(infeasible_below):
        with checker.at_precision(BOUNDARY_PRECISION):
            T_min_feasible = checker.check([settings.T_min]).feasible[0]
        if T_min_feasible:
            return settings.T_min
        infeasible_below = settings.T_min
    return float(refine_boundaries(checker, [infeasible_below], [T_best],
                                   settings.boundary_resolution)[0])


class _SeenChecks:
    """Every T a global search checked: its verdict and its excess over the limits."""

    def __init__(self):
        self._T, self._ok, self._excess = [], [], []

    def record(self, report):
        """Keep one report's T, verdicts and excesses (NaN where the winding fails)."""
        self._T.append(report.T)
        self._ok.append(report.feasible)
        self._excess.append(_bisection_excess(report))

    def arrays(self):
        """Return ``(T, feasible, excess)`` of everything recorded, ``(M,)`` each."""
        return (np.concatenate(self._T), np.concatenate(self._ok),
                np.concatenate(self._excess))


def _pso(checker, settings, rng, log):
    """Vectorised global-best particle swarm over T, then polish onto the boundary."""
    seen = _SeenChecks()

    def objective(x):
        report = checker.check(x[:, 0])
        seen.record(report)
        return _penalised(report, settings.T_max)

    def same_interval(old, new):
        """Whether both bests are feasible and no infeasible T was seen between them."""
        T_all, ok_all, _ = seen.arrays()
        between = (T_all > new[0]) & (T_all < old[0])
        old_feasible = np.any(ok_all[T_all == old[0]])
        return bool(old_feasible and np.all(ok_all[between]))

    # The objective is T itself or above T_max: never below T.
    swarm = particle_swarm(objective, [settings.T_min], [settings.T_max], settings.pso, rng,
                           same_basin=same_interval, lower_bound=lambda x: x[:, 0])
    log.iterations = swarm.iterations
    return _best_after_polish(checker, settings, float(swarm.x[0]),
                              swarm.value <= settings.T_max, seen, log)


def _best_after_polish(checker, settings, T_best, found, seen, log):
    """Confirm a global method's best T, then polish it onto the boundary below it."""
    T_all, ok_all, excess_all = seen.arrays()
    # A best value within T_max with no feasible sample is no plan (e.g. an
    # overflowed winding penalty): an infeasible result, never an empty pick.
    found = bool(found and np.any(ok_all))
    if found:
        T_fast = _confirm_and_polish(checker, settings, T_all, ok_all, excess_all, log)
        if T_fast is not None:
            return T_fast
        T_best, confirmed_bad = _confirmed_best(checker, T_all[ok_all])
        T_all = np.concatenate([T_all, confirmed_bad])
        ok_all = np.concatenate([ok_all, np.zeros(confirmed_bad.size, bool)])
    if not found or not np.isfinite(T_best):
        log.closest_T = float(T_best) if np.isfinite(T_best) else None
        log.note = 'no sampled T satisfied every constraint'
        return float('nan')
    below = T_all[(~ok_all) & (T_all < T_best)]
    infeasible_below = below.max() if below.size else float('nan')
    return _polish_down(checker, settings, float(T_best), infeasible_below)


def _confirm_and_polish(checker, settings, T_all, ok_all, excess_all, log):
    """
    Confirm the lowest feasible T and start the bisection below it in one batch.

    The lowest T the search found feasible, the next ones above it
    (``RUNNER_UPS``), and one round of probes between it and the nearest
    infeasible T below are checked together at the final verdict. Where the
    search's own excesses at both ends are smooth (see :func:`_multisection`),
    the probes cluster around their secant crossing (the search
    under-estimates peaks, so the true crossing is near, not at it);
    elsewhere they are evenly spaced. When the lowest one fails (it lies in
    the sliver the search's coarser samples let through), the boundary is
    bracketed by it and the first runner-up that passes. The later rounds
    check at the final precision itself (the same verdict), so the check of
    the boundary found is the final one (``log.final_report``). Returns the
    boundary, or None when no candidate passes or no infeasible T lies below
    (the general path then takes over).
    """
    feasible_T = np.unique(T_all[ok_all])
    if not feasible_T.size:
        return None
    T_best = feasible_T[0]
    below = (~ok_all) & (T_all < T_best)
    if not below.any():
        return None
    nearest = int(np.argmax(np.where(below, T_all, -np.inf)))
    best = int(np.argmax(ok_all & (T_all == T_best)))
    brackets = _Brackets.of([T_best], [T_all[nearest]], [excess_all[best]],
                            [excess_all[nearest]], keep_reports=True)
    resolution = settings.boundary_resolution
    fractions = np.concatenate([[0.0], brackets.probe_fractions(BOUNDARY_POINTS,
                                                                resolution)[0]])
    probes = brackets.good + (brackets.bad - brackets.good) * fractions
    runner_ups = feasible_T[1:1 + RUNNER_UPS]
    with checker.at_precision(BOUNDARY_PRECISION):
        report = checker.check(np.concatenate([probes, runner_ups]))
    ok, excess = _probe_verdicts(report)
    if ok[0]:
        brackets.excess_good = excess[:1]
        count = probes.size
        brackets.advance(probes[None], ok[None, :count], excess[None, :count])
    else:
        brackets = _runner_up_brackets(T_best, runner_ups, ok, excess, probes.size)
        if brackets is None:
            return None
    with checker.at_precision(FINAL_PRECISION):
        T_boundary = float(_multisection(checker, brackets, resolution, BOUNDARY_POINTS,
                                         False)[0])
    log.final_report = brackets.reports[0]
    return T_boundary


def _runner_up_brackets(T_best, runner_ups, ok, excess, first):
    """
    Bracket from a failed lowest candidate up to the first runner-up that passed.

    ``ok`` and ``excess`` hold the checks of ``T_best`` at index 0 and of
    the runner-ups from index ``first``; None when no runner-up passed.
    """
    passed = np.flatnonzero(ok[first:])
    if passed.size == 0:
        return None
    k = int(passed[0])
    low = first + k - 1 if k > 0 else 0
    brackets = _Brackets.of([runner_ups[k]], [runner_ups[k - 1] if k > 0 else T_best],
                            [excess[first + k]], [excess[low]], keep_reports=True)
    if k > 0:
        brackets.third, brackets.excess_third = np.array([T_best]), excess[:1].copy()
    return brackets


def _confirmed_best(checker, candidates):
    """
    Lowest candidate T that is feasible at the verdict of the final check.

    The searches rank on fewer samples than the final check; a candidate
    they found feasible is confirmed here, lowest first, in small batches.

    Returns
    -------
    T : float
        The lowest confirmed T (NaN if none).
    rejected : numpy.ndarray
        Candidates below it that the confirmation found infeasible.

    """
    ordered = np.unique(candidates)
    with checker.at_precision(BOUNDARY_PRECISION):
        for first in range(0, ordered.size, CONFIRM_BATCH):
            chunk = ordered[first:first + CONFIRM_BATCH]
            ok = checker.check(chunk).feasible
            if ok.any():
                hit = int(np.argmax(ok))
                return float(chunk[hit]), ordered[:first + hit]
    return float('nan'), ordered


def _evolutionary(checker, settings, rng, log):
    """Run SciPy differential evolution on the penalised objective, vectorised."""
    cfg = settings.evolutionary
    seen = _SeenChecks()

    def objective(T):
        report = checker.check(np.atleast_2d(T)[0])
        seen.record(report)
        return _penalised(report, settings.T_max)

    result = sciopt.differential_evolution(
        objective, bounds=[(settings.T_min, settings.T_max)], popsize=cfg.popsize,
        maxiter=cfg.max_iterations, tol=cfg.tolerance, rng=rng, polish=False,
        vectorized=True, updating='deferred')
    log.iterations = int(result.nit)
    found = result.fun <= settings.T_max
    return _best_after_polish(checker, settings, float(result.x[0]), found, seen, log)


def _sqp(checker, settings, rng, log):
    """SLSQP from T0 on the continuous constraints; the final check decides."""
    cfg = settings.sqp
    T0 = float(np.clip(cfg.T0, settings.T_min, settings.T_max))

    def margins(x):
        return 1.0 - checker.check(x).values[0]

    result = sciopt.minimize(
        lambda x: float(x[0]), x0=[T0], jac=lambda x: np.array([1.0]), method='SLSQP',
        bounds=[(settings.T_min, settings.T_max)],
        constraints=[{'type': 'ineq', 'fun': margins}],
        options={'maxiter': cfg.max_iterations, 'ftol': settings.boundary_resolution})
    log.iterations = int(result.nit)
    log.closest_T = float(result.x[0])
    log.note = f'SLSQP from T0={T0:g} s: {result.message}'
    return _onto_feasible_side(checker, settings, float(result.x[0]))


def _onto_feasible_side(checker, settings, T):
    """Move a T that a local method left within its tolerance of a boundary onto it."""
    if checker.check([T]).within_limits[0]:
        return T
    upper = min(T + SQP_BOUNDARY_STEP, settings.T_max)
    if not checker.check([upper]).within_limits[0]:
        return T
    return float(refine_boundaries(checker, [T], [upper], settings.boundary_resolution,
                                   within_limits=True)[0])


def _confirm_edges(checker, grid, ok):
    """
    Confirm, at the final verdict, the feasible grid points that end a run.

    The grid is ranked on coarse samples: an infeasible verdict there is
    certain, a feasible one is confirmed where it bounds an interval (and
    again for the new ends wherever a confirmation fails).
    """
    ok = ok.copy()
    confirmed = np.zeros(ok.size, bool)
    with checker.at_precision(BOUNDARY_PRECISION):
        while True:
            padded = np.concatenate([[False], ok, [False]])
            ends = ok & ((padded[:-2] != ok) | (padded[2:] != ok)) & ~confirmed
            if not ends.any():
                return ok
            confirmed |= ends
            ok[ends] = checker.check(grid[ends]).feasible


def _scan(checker, settings, rng, log):
    """Dense grid plus bisection at every feasibility boundary."""
    cfg = settings.scan
    count = int(np.ceil((settings.T_max - settings.T_min) / cfg.step)) + 1
    grid = np.linspace(settings.T_min, settings.T_max, count)
    chunks = np.array_split(grid, max(1, int(np.ceil(count / SCAN_CHUNK))))
    ok = _confirm_edges(checker, grid,
                        np.concatenate([checker.check(chunk).feasible for chunk in chunks]))
    log.iterations = 1
    change = np.flatnonzero(ok[1:] != ok[:-1])
    left, right = grid[change], grid[change + 1]
    rising = ~ok[change]
    bad = np.where(rising, left, right)
    good = np.where(rising, right, left)
    edges = refine_boundaries(checker, bad, good, cfg.resolution)
    starts = list(edges[rising])
    ends = list(edges[~rising])
    if ok[0]:
        starts.insert(0, grid[0])
    if ok[-1]:
        ends.append(grid[-1])
    log.intervals = [[float(a), float(b)] for a, b in zip(starts, ends)]
    step = grid[1] - grid[0]
    log.note = (f'scan step {step:.4g} s, boundaries to {cfg.resolution:g} s; '
                f'{len(log.intervals)} feasible interval(s); a feasible interval narrower '
                'than one step can be missed')
    if not log.intervals:
        report = checker.check(grid)
        log.closest_T = float(grid[int(np.argmin(report.violation))])
        return float('nan')
    return log.intervals[0][0]
