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
Paper mode: the minimum motion time T for the task's fixed boundary accelerations.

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

Each search ranks at its own check precision and returns a
:class:`SearchOutcome`; whatever it returns is confirmed at the final
verdict before it becomes the :class:`~.result.PlanResult`.
"""

from dataclasses import dataclass, field, replace
import time

import numpy as np
from scipy import optimize as sciopt

from .boundary import (bisection_excess, BOUNDARY_POINTS, Brackets, multisection,
                       probe_verdicts, refine_boundaries)
from .constraints import (BOUNDARY_PRECISION, FINAL_PRECISION, GLOBAL_SEARCH_PRECISION,
                          LOCAL_SEARCH_PRECISION, PlanCancelled, REFINED_SEARCH_PRECISION)
from .result import cancelled_result, Method, PlanResult, Status
from .swarm import particle_swarm

# How far above a local method's last iterate the feasible side is looked for [s].
SQP_BOUNDARY_STEP = 1e-3
# Candidates confirmed per check when a search's best T is confirmed.
CONFIRM_BATCH = 4
# Feasible T next above a search's lowest, checked with it in case it fails.
RUNNER_UPS = 2
# The scan checks its grid in batches of this many T values, so that a
# cancel request (tested at every check) takes effect within one batch.
SCAN_CHUNK = 1024

# Check precision of each method's search (whatever a search returns is
# confirmed at the final verdict: see _confirm_and_polish, _confirmed_best
# and _confirm_edges).
SEARCH_PRECISIONS = {Method.PSO: GLOBAL_SEARCH_PRECISION,
                     Method.EVOLUTIONARY: REFINED_SEARCH_PRECISION,
                     Method.SQP: LOCAL_SEARCH_PRECISION,
                     Method.SCAN: GLOBAL_SEARCH_PRECISION}


@dataclass(frozen=True)
class SearchOutcome:
    """
    What a search returns.

    Attributes
    ----------
    T : float
        The best feasible T found (NaN when none).
    iterations : int
        Iterations of the search.
    intervals : list
        Feasible ``[T_from, T_to]`` intervals (``scan`` only).
    note : str
        A sentence for the message.
    closest_T : float
        Where to report the closest attempt when nothing was feasible.
    final_report : ConstraintReport
        The final-precision check of ``T``, when the search made it.

    """

    T: float
    iterations: int = 0
    intervals: list = field(default_factory=list)
    note: str = ''
    closest_T: float = None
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
    search = {Method.PSO: _pso, Method.SQP: _sqp, Method.EVOLUTIONARY: _evolutionary,
              Method.SCAN: _scan}[method]
    try:
        with checker.cancelled_by(cancel), checker.at_precision(SEARCH_PRECISIONS[method]):
            outcome = search(checker, settings, rng)
    except PlanCancelled:
        return cancelled_result('paper', method.value, checker, started, start_evals)
    if not np.isfinite(outcome.T) and outcome.closest_T is None:
        outcome = replace(outcome, closest_T=0.5 * (settings.T_min + settings.T_max))
    return _finish(checker, method, outcome, started, start_evals)


def evaluate_fixed(checker, T):
    """Check one given motion time without optimising."""
    started = time.perf_counter()
    start_evals = checker.evaluations
    outcome = SearchOutcome(T=float(T), note='evaluated at the given T')
    return _finish(checker, None, outcome, started, start_evals)


def _finish(checker, method, outcome, started, start_evals):
    """Build the result from the search's best T, checking it once more (final precision)."""
    T_best = outcome.T
    T_check = T_best if np.isfinite(T_best) else outcome.closest_T
    report = outcome.final_report
    if report is None or report.T[0] != T_check:
        with checker.at_precision(FINAL_PRECISION):
            report = checker.check([T_check])
    feasible = bool(report.feasible[0] and np.isfinite(T_best))
    if method is None:
        status = Status.FEASIBLE if feasible else Status.INFEASIBLE
    elif not feasible:
        status = Status.INFEASIBLE
    else:
        status = Status.OPTIMAL if method is Method.SCAN else Status.CONVERGED
    T_said = T_best if feasible else T_check

    def describe(binding, turns):
        return _message(status, method, T_said, binding, turns, checker, outcome.note)

    return PlanResult.checked(
        report, T=float(T_best) if feasible or method is None else float('nan'),
        feasible=feasible, status=status, method='fixed' if method is None else method.value,
        checker=checker, describe=describe, iterations=outcome.iterations,
        evaluations=checker.evaluations - start_evals,
        wall_time_s=time.perf_counter() - started, intervals=outcome.intervals,
        xi_s=checker.task.xi_s, xi_g=checker.task.xi_g)


def _message(status, method, T, binding, turns, checker, note):
    """One-line human-readable summary."""
    name = 'given T' if method is None else method.value
    if status is Status.INFEASIBLE:
        if binding == 'winding':
            why = (f'the passive link ends {turns:+d} turn(s) away from the goal angle; '
                   f'{checker.winding.value} winding requires 0')
        else:
            why = f'binding constraint {binding}'
        where = 'at the given T' if method is None else f'closest attempt T={T:.6g} s'
        return f'{name}: infeasible ({where}: {why}). {note}'.strip()
    text = f'{name}: T={T:.6f} s, binding constraint {binding}, {turns:+d} net turn(s)'
    return f'{text}. {note}'.strip()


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
        self._excess.append(bisection_excess(report))

    def arrays(self):
        """Return ``(T, feasible, excess)`` of everything recorded, ``(M,)`` each."""
        return (np.concatenate(self._T), np.concatenate(self._ok),
                np.concatenate(self._excess))


def _pso(checker, settings, rng):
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
    outcome = _best_after_polish(checker, settings, float(swarm.x[0]),
                                 swarm.value <= settings.T_max, seen)
    return replace(outcome, iterations=swarm.iterations)


def _best_after_polish(checker, settings, T_best, found, seen):
    """Confirm a global method's best T, then polish it onto the boundary below it."""
    T_all, ok_all, excess_all = seen.arrays()
    # A best value within T_max with no feasible sample is no plan (e.g. an
    # overflowed winding penalty): an infeasible result, never an empty pick.
    found = bool(found and np.any(ok_all))
    if found:
        confirmed = _confirm_and_polish(checker, settings, T_all, ok_all, excess_all)
        if confirmed is not None:
            return confirmed
        T_best, confirmed_bad = _confirmed_best(checker, T_all[ok_all])
        T_all = np.concatenate([T_all, confirmed_bad])
        ok_all = np.concatenate([ok_all, np.zeros(confirmed_bad.size, bool)])
    if not found or not np.isfinite(T_best):
        return SearchOutcome(T=float('nan'),
                             closest_T=float(T_best) if np.isfinite(T_best) else None,
                             note='no sampled T satisfied every constraint')
    below = T_all[(~ok_all) & (T_all < T_best)]
    infeasible_below = below.max() if below.size else float('nan')
    return SearchOutcome(T=_polish_down(checker, settings, float(T_best), infeasible_below))


def _confirm_and_polish(checker, settings, T_all, ok_all, excess_all):
    """
    Confirm the lowest feasible T and start the bisection below it in one batch.

    The lowest T the search found feasible, the next ones above it
    (``RUNNER_UPS``), and one round of probes between it and the nearest
    infeasible T below are checked together at the final verdict. Where the
    search's own excesses at both ends are smooth (see :func:`multisection`),
    the probes cluster around their secant crossing (the search
    under-estimates peaks, so the true crossing is near, not at it);
    elsewhere they are evenly spaced. When the lowest one fails (it lies in
    the sliver the search's coarser samples let through), the boundary is
    bracketed by it and the first runner-up that passes. The later rounds
    check at the final precision itself (the same verdict), so the check of
    the boundary found is the final one (``final_report`` of the outcome).
    Returns the outcome with the boundary, or None when no candidate passes or
    no infeasible T lies below (the general path then takes over).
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
    brackets = Brackets.of([T_best], [T_all[nearest]], [excess_all[best]],
                           [excess_all[nearest]], keep_reports=True)
    resolution = settings.boundary_resolution
    fractions = np.concatenate([[0.0], brackets.probe_fractions(BOUNDARY_POINTS,
                                                                resolution)[0]])
    probes = brackets.good + (brackets.bad - brackets.good) * fractions
    runner_ups = feasible_T[1:1 + RUNNER_UPS]
    with checker.at_precision(BOUNDARY_PRECISION):
        report = checker.check(np.concatenate([probes, runner_ups]))
    ok, excess = probe_verdicts(report)
    if ok[0]:
        brackets.excess_good = excess[:1]
        count = probes.size
        brackets.advance(probes[None], ok[None, :count], excess[None, :count])
    else:
        brackets = _runner_up_brackets(T_best, runner_ups, ok, excess, probes.size)
        if brackets is None:
            return None
    with checker.at_precision(FINAL_PRECISION):
        T_boundary = float(multisection(checker, brackets, resolution, BOUNDARY_POINTS,
                                        False)[0])
    return SearchOutcome(T=T_boundary, final_report=brackets.reports[0])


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
    brackets = Brackets.of([runner_ups[k]], [runner_ups[k - 1] if k > 0 else T_best],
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


def _evolutionary(checker, settings, rng):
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
    found = result.fun <= settings.T_max
    outcome = _best_after_polish(checker, settings, float(result.x[0]), found, seen)
    return replace(outcome, iterations=int(result.nit))


def _sqp(checker, settings, rng):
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
    return SearchOutcome(T=_onto_feasible_side(checker, settings, float(result.x[0])),
                         iterations=int(result.nit), closest_T=float(result.x[0]),
                         note=f'SLSQP from T0={T0:g} s: {result.message}')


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


def _scan(checker, settings, rng):
    """Dense grid plus bisection at every feasibility boundary."""
    cfg = settings.scan
    count = int(np.ceil((settings.T_max - settings.T_min) / cfg.step)) + 1
    grid = np.linspace(settings.T_min, settings.T_max, count)
    chunks = np.array_split(grid, max(1, int(np.ceil(count / SCAN_CHUNK))))
    ok = _confirm_edges(checker, grid,
                        np.concatenate([checker.check(chunk).feasible for chunk in chunks]))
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
    intervals = [[float(a), float(b)] for a, b in zip(starts, ends)]
    step = grid[1] - grid[0]
    note = (f'scan step {step:.4g} s, boundaries to {cfg.resolution:g} s; '
            f'{len(intervals)} feasible interval(s); a feasible interval narrower '
            'than one step can be missed')
    if not intervals:
        report = checker.check(grid)
        return SearchOutcome(T=float('nan'), iterations=1, note=note,
                             closest_T=float(grid[int(np.argmin(report.violation))]))
    return SearchOutcome(T=intervals[0][0], iterations=1, intervals=intervals, note=note)
