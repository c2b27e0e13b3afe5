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
Fast mode: minimum time over T, the boundary accelerations and the path shape.

The paper fixes ``xi_s = xi_g`` and the degree-7 outputs, so only ``T`` is
free. Here the decision vector is ``(T, xi_s, xi_g, c)``: a common sign of
``xi_s`` and ``xi_g`` (opposite signs end the link off by pi), either fixed
in config or a coordinate of its own, magnitudes on a log scale, and ``n``
free shape coefficients ``c`` per flat output (see :mod:`.flatness`). Every
candidate meets the rest-to-rest boundary conditions exactly, so the passive
joint's constraint holds by construction.

Without in-plane gravity (``g0 = 0``) a trajectory with normalised boundary
accelerations ``xi T^2`` and fixed ``c`` is a pure time-scaling of one shape:
velocities scale as ``1/T``, accelerations, forces and ``rho`` as ``1/T^2``,
and positions and winding not at all. The swarm then searches
``(xi_s T^2, xi_g T^2, c)`` and each particle's smallest feasible ``T``
follows in closed form from one check, so there is no penalty and no sliver
of feasible T to hit. With gravity, ``T`` stays a swarm coordinate and
infeasible particles are penalised.

The vectorised swarm of :mod:`.swarm` searches the box (the whole swarm is
one constraint check), then a compass search polishes the best particle
(each round one batch of all coordinate steps). Every limit keeps a safety
margin, and the result is checked once more at full precision.
"""

from dataclasses import dataclass, replace
import enum
import math
import time

import numpy as np

from .constraints import (FINAL_PRECISION, PlanCancelled, REFINED_SEARCH_PRECISION,
                          SCALED_SEARCH_PRECISION)
from .parameter_table import values_under
from .result import cancelled_result, PlanResult, Status
from .search_settings import PSOSettings
from .swarm import particle_swarm

# Reference motion time of the time-scaled search [s].
T_REFERENCE = 1.0
# How each normalised value scales with 1/T (positions, and a chain's reach and
# det J, do not scale; efforts without gravity scale like accelerations; rho is
# normalised as rho_min / min|rho|, which grows with T^2).
SCALING_POWERS = {'position': 0.0, 'velocity': 1.0, 'acceleration': 2.0, 'force': 2.0,
                  'torque': 2.0, 'reachability': 0.0, 'singularity': 0.0, 'rho': -2.0}
# The closed-form T is raised by this relative amount, so that round-off
# cannot put its binding value a hair above the limit; should it still, the
# realised T is stretched by these factors in turn until it passes.
T_ROUNDING_GUARD = 1e-9
T_STRETCHES = (1.0, 1.0 + 1e-6, 1.0 + 1e-4)
# With gravity (no exact scaling) the best particle's T is stretched by these.
UNSCALED_STRETCHES = (1.0, 1.001, 1.01, 1.05)
# Compass-search polish: first step (fraction of the box width), the step
# below which it stops, and the factor a step shrinks by after a failed round.
POLISH_FIRST_STEP = 0.05
POLISH_LAST_STEP = 1e-4
POLISH_SHRINK = 0.5
# The swarm's best personal bests re-evaluated at full precision: all of a
# default swarm, because the search ranks on sampled peaks, which sit a few
# per cent below the true ones, so the best few can all fail together (the
# tallies are in docs/fast_mode.md).
CONFIRM_CANDIDATES = 48
# Random particles are replaced by these seeds: the paper's boundary values
# and the straight path at a few fractions of the T range.
SEED_T_FRACTIONS = (1.0, 0.5, 0.25)


class XiSign(enum.Enum):
    """Allowed common sign of ``xi_s`` and ``xi_g``."""

    NEGATIVE = 'negative'
    POSITIVE = 'positive'
    EITHER = 'either'


@dataclass(frozen=True)
class FastSettings:
    """
    Fast-mode search space and effort (``optimizer.fast.*``; no defaults here).

    Attributes
    ----------
    shape_coefficients : int
        Free shape coefficients per flat output (0: T and xi only).
    shape_bound : float
        Bound on every shape coefficient [m].
    xi_min, xi_max : float
        Bounds on ``|xi_s|`` and ``|xi_g|`` [m/s^2] (with in-plane gravity,
        on ``|rho| = |xi + g0 sin(theta)|`` at the ends).
    xi_sign : XiSign
        Their common sign (with gravity, that of ``rho``).
    safety_margin : float
        Fraction of every limit a plan keeps free.
    swarm : PSOSettings
        Particle-swarm parameters of the search.
    polish_rounds : int
        Compass-search rounds cap (0: no polish).
    time_budget_s : float
        Wall time the swarm and the polish may take (0: no limit) [s]: then
        they stop, and the best candidate found so far is checked and used
        (an anytime search, for plans that must be ready by an instant).

    """

    shape_coefficients: int
    shape_bound: float
    xi_min: float
    xi_max: float
    xi_sign: XiSign
    safety_margin: float
    swarm: PSOSettings
    polish_rounds: int
    time_budget_s: float

    @classmethod
    def from_values(cls, values):
        """
        Typed snapshot of ``optimizer.fast.*`` from validated flat values.

        The swarm has its own size, iteration cap, stall rule and tolerance;
        its weights (inertia, cognitive, social) are paper mode's
        ``optimizer.pso.*``.
        """
        v = values_under(values, 'optimizer.fast.')
        swarm = replace(PSOSettings.from_values(values), particles=v['particles'],
                        iterations=v['iterations'], stall_iterations=v['stall_iterations'],
                        tolerance=v['tolerance'])
        return cls(shape_coefficients=v['shape_coefficients'], shape_bound=v['shape_bound'],
                   xi_min=v['xi_min'], xi_max=v['xi_max'], xi_sign=XiSign(v['xi_sign']),
                   safety_margin=v['safety_margin'], swarm=swarm,
                   polish_rounds=v['polish_rounds'], time_budget_s=v['time_budget_s'])

    def __post_init__(self):
        """Reject an empty xi range, a margin outside [0, 1) or a negative budget."""
        if not 0.0 < self.xi_min < self.xi_max:
            raise ValueError(f'need 0 < fast.xi_min < fast.xi_max, got {self.xi_min}, '
                             f'{self.xi_max}')
        if not 0.0 <= self.safety_margin < 1.0:
            raise ValueError(f'fast.safety_margin must be in [0, 1), got {self.safety_margin}')
        if not (math.isfinite(self.time_budget_s) and self.time_budget_s >= 0.0):
            raise ValueError(f'fast.time_budget_s must be finite and >= 0, got '
                             f'{self.time_budget_s}')


@dataclass(frozen=True)
class Candidates:
    """
    Decoded decision vectors, one row each.

    Attributes
    ----------
    T, xi_s, xi_g : numpy.ndarray
        ``(B,)``.
    shape : numpy.ndarray
        ``(B, n, 2)`` shape coefficients [m].

    """

    T: np.ndarray
    xi_s: np.ndarray
    xi_g: np.ndarray
    shape: np.ndarray


class DecisionSpace:
    """
    The box the swarm searches and its map to trajectory parameters.

    Parameters
    ----------
    settings : FastSettings
        Search space.
    T_min, T_max : float
        Motion-time range [s].
    time_scaled : bool
        Search ``log10 |xi T^2|`` with ``T`` in closed form (``g0 = 0`` and
        ``eta = 0`` at both ends) instead of ``T`` and ``log10 |rho|``.
    rho_offsets : tuple of float
        ``g0 sin(theta)`` at start and goal. The coordinates are those of
        ``rho = xi + offset`` at the ends, so that the common sign (which
        regularity needs) is that of ``rho``; the bounds ``xi_min, xi_max``
        apply to ``|rho|`` at the ends (``= |xi|`` without gravity).
    start_xi : float, optional
        The start's ``xi`` when it is given (a moving start): its coordinate
        is pinned there and the common sign is that of its ``rho``.

    """

    def __init__(self, settings, T_min, T_max, time_scaled, rho_offsets=(0.0, 0.0),
                 start_xi=None):
        self.settings = settings
        self.time_scaled = time_scaled
        self.rho_offsets = np.asarray(rho_offsets, dtype=float)
        self.n_shape = settings.shape_coefficients
        sign = XiSign(settings.xi_sign)
        self.has_sign = sign is XiSign.EITHER
        self.fixed_sign = -1.0 if sign is XiSign.NEGATIVE else 1.0
        log_lo, log_hi = np.log10(settings.xi_min), np.log10(settings.xi_max)
        if time_scaled:
            lower = [log_lo + 2.0 * np.log10(T_min)] * 2
            upper = [log_hi + 2.0 * np.log10(T_max)] * 2
        else:
            lower, upper = [T_min, log_lo, log_lo], [T_max, log_hi, log_hi]
        self.xi_start = len(lower) - 2
        self.start_xi = start_xi
        if start_xi is not None:
            if time_scaled:
                raise ValueError('a moving start is never time-scaled')
            rho_start = start_xi + self.rho_offsets[0]
            self.has_sign, self.fixed_sign = False, float(np.sign(rho_start))
            lower[self.xi_start] = upper[self.xi_start] = float(np.log10(abs(rho_start)))
        lower += [-1.0] if self.has_sign else []
        upper += [1.0] if self.has_sign else []
        self.sign_index = len(lower) - 1 if self.has_sign else None
        self.shape_start = len(lower)
        bound = settings.shape_bound
        self.lower = np.array(lower + [-bound] * 2 * self.n_shape)
        self.upper = np.array(upper + [bound] * 2 * self.n_shape)

    def decode(self, x):
        """
        Map decision vectors ``(B, D)`` to :class:`Candidates`.

        Time-scaled vectors are decoded at ``T_REFERENCE``.
        """
        x = np.atleast_2d(x)
        if self.has_sign:
            sign = np.where(x[:, self.sign_index] < 0.0, -1.0, 1.0)
        else:
            sign = self.fixed_sign
        T = np.full(len(x), T_REFERENCE) if self.time_scaled else x[:, 0]
        rho = sign * 10.0 ** x[:, self.xi_start:self.xi_start + 2].T
        if self.time_scaled:
            rho = rho / T_REFERENCE ** 2
        xi = rho - self.rho_offsets[:, None]
        if self.start_xi is not None:
            xi[0] = self.start_xi
        shape = x[:, self.shape_start:].reshape(len(x), 2, self.n_shape).transpose(0, 2, 1)
        return Candidates(T=T, xi_s=xi[0], xi_g=xi[1], shape=shape)

    def encode(self, T, xi_s, xi_g, shape=None):
        """Decision vector of one candidate (the inverse of :meth:`decode`)."""
        scale = T ** 2 if self.time_scaled else 1.0
        rho_s, rho_g = xi_s + self.rho_offsets[0], xi_g + self.rho_offsets[1]
        head = [] if self.time_scaled else [T]
        head += [np.log10(abs(rho_s) * scale), np.log10(abs(rho_g) * scale)]
        head += [np.sign(rho_s)] if self.has_sign else []
        shape = np.zeros((self.n_shape, 2)) if shape is None else np.asarray(shape)
        return np.concatenate([head, shape.T.ravel()])

    def seeds(self, xi_s, xi_g, T_min, T_max):
        """Straight-path seeds at the paper's boundary values, where they fit the box."""
        rho_s, rho_g = xi_s + self.rho_offsets[0], xi_g + self.rho_offsets[1]
        if rho_s * rho_g <= 0.0 or not (self.has_sign or np.sign(rho_s) == self.fixed_sign):
            return None
        T = T_min + (T_max - T_min) * np.array(SEED_T_FRACTIONS)
        return np.clip([self.encode(t, xi_s, xi_g) for t in T], self.lower, self.upper)


def _gravity_offsets(link, task):
    """``g0 sin(theta)`` at the start and goal: ``rho = xi + offset`` there."""
    return (link.g0 * np.sin(task.start.theta), link.g0 * np.sin(task.goal.theta))


def check_candidates(checker, candidates):
    """Check decoded candidates; returns the :class:`ConstraintReport`."""
    return checker.check(candidates.T, candidates.xi_s, candidates.xi_g, candidates.shape)


@dataclass(frozen=True)
class ScaledTimes:
    """
    Smallest feasible motion time of time-scaled candidates.

    Attributes
    ----------
    T : numpy.ndarray
        Smallest T meeting every limit, ``(B,)`` [s].
    feasible : numpy.ndarray
        Whether that T is also within every upper bound on T and the
        T-independent constraints (positions, winding) hold, ``(B,)``.
    shortfall : numpy.ndarray
        How far an infeasible row is from feasibility (0 when feasible).

    """

    T: np.ndarray
    feasible: np.ndarray
    shortfall: np.ndarray


def scaled_times(report, candidates, settings, fast):
    """
    Closed-form smallest T of every time-scaled candidate.

    A value ``v`` at ``T_REFERENCE`` that scales as ``T^-p`` is within its
    limit ``L`` for ``T >= T_REFERENCE (v / L)^(1/p)`` (``p > 0``) or
    ``T <= T_REFERENCE (L / v)^(1/-p)`` (``p < 0``, the rho bound). The xi
    bounds add ``|xi T^2| / xi_max <= T^2 <= |xi T^2| / xi_min``.
    """
    limit = 1.0 - report.safety_margin
    powers = np.array([SCALING_POWERS[name.split('_')[0]] for name in report.names])
    values = np.maximum(report.values, 0.0)
    with np.errstate(divide='ignore', over='ignore'):
        ratio = values / limit
        grows = powers > 0.0
        low = T_REFERENCE * ratio[:, grows] ** (1.0 / powers[grows])
        shrinks = powers < 0.0
        high = T_REFERENCE * ratio[:, shrinks] ** (1.0 / powers[shrinks])
    xi_hat = np.abs(np.stack([candidates.xi_s, candidates.xi_g])) * T_REFERENCE ** 2
    T_low = np.maximum.reduce([low.max(axis=1), np.sqrt(xi_hat / fast.xi_max).max(axis=0),
                               np.full(len(values), settings.T_min)])
    T_high = np.minimum.reduce([high.min(axis=1), np.sqrt(xi_hat / fast.xi_min).min(axis=0),
                                np.full(len(values), settings.T_max)])
    fixed_excess = np.maximum(ratio[:, powers == 0.0].max(axis=1) - 1.0, 0.0)
    gap = np.maximum(T_low - T_high, 0.0)
    winding = np.where(report.winding_ok, 0.0, 1.0 + np.abs(report.turns))
    shortfall = np.where(np.isfinite(gap), gap, settings.T_max) + fixed_excess + winding
    feasible = (shortfall == 0.0) & np.isfinite(T_low)
    return ScaledTimes(T=T_low * (1.0 + T_ROUNDING_GUARD), feasible=feasible,
                       shortfall=shortfall)


def fast_minimum_time(checker, settings, fast, rng, cancel=None, clock=time.perf_counter):
    """
    Minimum time over the fast-mode decision vector.

    Parameters
    ----------
    checker : ConstraintChecker
        Constraint check of the task, built with ``fast.safety_margin``.
    settings : OptimizerSettings
        The T range.
    fast : FastSettings
        Search space, margin and effort.
    rng : numpy.random.Generator
        Randomness of the swarm.
    cancel : threading.Event, optional
        Stops the search when set.
    clock : callable, optional
        ``() -> seconds``, the clock of ``fast.time_budget_s``.

    Returns
    -------
    PlanResult
        The named result (``mode='fast'``) with the chosen ``xi_s``,
        ``xi_g`` and shape coefficients.

    """
    started = time.perf_counter()
    stop = _budget_stop(fast.time_budget_s, clock)
    start_evals = checker.evaluations
    task = checker.task
    # A measured start keeps its xi, and a moving start its rates: the plan is then
    # no time-scaling of a shape.
    time_scaled = (checker.robot.link.g0 == 0.0 and task.eta_s == 0.0 and task.eta_g == 0.0
                   and not task.start_measured and task.starts_at_rest)
    space = DecisionSpace(fast, settings.T_min, settings.T_max, time_scaled,
                          rho_offsets=_gravity_offsets(checker.robot.link, task),
                          start_xi=task.xi_s if task.start_measured else None)
    try:
        with checker.cancelled_by(cancel), checker.at_precision(FINAL_PRECISION):
            found = _search(checker, space, settings, fast, rng, stop)
    except PlanCancelled:
        return cancelled_result('fast', METHOD_NAME, checker, started, start_evals)
    with checker.at_precision(FINAL_PRECISION):
        return _fast_result(checker, space, found, settings, started, start_evals)


METHOD_NAME = 'pso+compass'


@dataclass(frozen=True)
class _Found:
    """Chosen candidate of the search (None: nothing passed the full check)."""

    candidate: Candidates
    x: np.ndarray
    iterations: int
    polish_rounds: int
    improved_by_polish: float
    out_of_time: bool = False


def _budget_stop(budget_s, clock):
    """Return ``() -> bool``, True once ``budget_s`` has passed on ``clock`` (None: no budget)."""
    if budget_s <= 0.0:
        return None
    deadline = clock() + budget_s

    def stop():
        return clock() >= deadline

    return stop


def _objective(checker, space, settings, fast):
    """Batched swarm objective: T where feasible, above ``T_max`` elsewhere."""
    infeasible = settings.T_max + 1.0

    def scaled(x):
        candidates = space.decode(x)
        times = scaled_times(check_candidates(checker, candidates), candidates, settings, fast)
        return np.where(times.feasible, times.T, infeasible + times.shortfall)

    def penalised(x):
        report = check_candidates(checker, space.decode(x))
        return np.where(report.feasible, report.T, infeasible + report.violation)

    return scaled if space.time_scaled else penalised


def _search(checker, space, settings, fast, rng, stop=None):
    """
    Swarm over the box, confirm its best particles at full precision, polish.

    ``stop`` (a time budget) ends the swarm and the polish early; the
    confirmation and the final check always run.

    Runs at the final precision except for the swarm itself, which ranks on
    coarse samples; its best personal bests are then
    re-evaluated at the final check's precision and the compass search
    polishes the best of them at that precision, so what it returns is
    judged exactly as the final check will judge it.
    """
    objective = _objective(checker, space, settings, fast)
    seeds = space.seeds(checker.task.xi_s, checker.task.xi_g, settings.T_min, settings.T_max)
    # The penalised search (gravity, eta != 0, or a moving start) ranks on
    # every local sample and one refinement round: a coarser ranking lets its
    # personal bests crowd into the sliver of T that coarse samples
    # under-estimate.
    with checker.at_precision(SCALED_SEARCH_PRECISION if space.time_scaled
                              else REFINED_SEARCH_PRECISION):
        swarm = particle_swarm(objective, space.lower, space.upper, fast.swarm, rng, seeds,
                               stop=stop)
    shortlist = swarm.personal_x[:CONFIRM_CANDIDATES]
    confirmed = objective(shortlist)
    best = int(np.argmin(confirmed))
    polish = _compass(objective, shortlist[best], float(confirmed[best]), space,
                      fast.polish_rounds, stop)
    return _Found(candidate=_realise(checker, space, polish.x, settings, fast), x=polish.x,
                  iterations=swarm.iterations, polish_rounds=polish.rounds,
                  improved_by_polish=float(confirmed[best]) - polish.value,
                  out_of_time=swarm.stopped or polish.stopped)


@dataclass(frozen=True)
class _Polished:
    """End of a compass search: the point, its value, the rounds, whether ``stop`` ended it."""

    x: np.ndarray
    value: float
    rounds: int
    stopped: bool


def _compass(objective, x, value, space, max_rounds, stop=None):
    """
    Batched compass search from ``x``.

    Each round evaluates one step up and down every free coordinate as one
    batch and moves to the best probe if it improves; otherwise the step
    shrinks. The sign coordinate stays fixed. ``stop`` is asked before
    every round.
    """
    free = np.ones(space.lower.size, bool)
    if space.sign_index is not None:
        free[space.sign_index] = False
    directions = np.eye(space.lower.size)[free] * (space.upper - space.lower)
    step, rounds = POLISH_FIRST_STEP, 0
    while step >= POLISH_LAST_STEP and rounds < max_rounds:
        if stop is not None and stop():
            return _Polished(x, value, rounds, stopped=True)
        rounds += 1
        probes = np.clip(np.vstack([x + step * directions, x - step * directions]),
                         space.lower, space.upper)
        values = objective(probes)
        best = int(np.argmin(values))
        if values[best] < value:
            x, value = probes[best], float(values[best])
        else:
            step *= POLISH_SHRINK
    return _Polished(x, value, rounds, stopped=False)


def _realise(checker, space, x, settings, fast):
    """
    Return the chosen candidate at its own T, feasible at full precision, or None.

    Time-scaled candidates get their T from a full-precision check.
    """
    candidate = space.decode(x)
    if not space.time_scaled:
        return _first_passing(checker, (replace(candidate, T=candidate.T * stretch)
                                        for stretch in UNSCALED_STRETCHES), settings.T_max)
    times = scaled_times(check_candidates(checker, candidate), candidate, settings, fast)
    if not times.feasible[0]:
        return None
    # The scaling is exact up to round-off in the peak refinement; a T whose
    # binding value lands a hair above its limit is stretched a little.
    return _first_passing(checker, (_scaled_to(candidate, times.T * stretch)
                                    for stretch in T_STRETCHES), settings.T_max)


def _first_passing(checker, candidates, T_max):
    """
    Return the first candidate that passes the full check within ``T <= T_max``.

    The candidates are the chosen one stretched to slightly longer T, in
    turn: a polished candidate a hair outside a limit moves just enough.
    None when none passes.
    """
    for candidate in candidates:
        if candidate.T[0] <= T_max and check_candidates(checker, candidate).feasible[0]:
            return candidate
    return None


def _scaled_to(candidate, T):
    """Return a time-scaled candidate (decoded at ``T_REFERENCE``) at motion time ``T``."""
    scale = (T_REFERENCE / T) ** 2
    return Candidates(T=T, xi_s=candidate.xi_s * scale, xi_g=candidate.xi_g * scale,
                      shape=candidate.shape)


def _fast_result(checker, space, found, settings, started, start_evals):
    """Check the chosen candidate at full precision and name the outcome."""
    candidate = found.candidate
    if candidate is None:
        # Nothing passed: report the best decision vector (time-scaled: at T_max).
        candidate = space.decode(found.x)
        if space.time_scaled:
            candidate = _scaled_to(candidate, np.array([settings.T_max]))
    report = check_candidates(checker, candidate)
    feasible = bool(report.feasible[0]) and found.candidate is not None
    T = float(candidate.T[0])
    status = Status.INFEASIBLE
    if feasible:
        status = Status.TIME_BUDGET if found.out_of_time else Status.CONVERGED

    def describe(binding, turns):
        return _message(status, T, binding, turns, checker, found)

    return PlanResult.checked(
        report, T=T if feasible else float('nan'), feasible=feasible, status=status,
        method=METHOD_NAME, checker=checker, describe=describe, iterations=found.iterations,
        evaluations=checker.evaluations - start_evals,
        wall_time_s=time.perf_counter() - started, mode='fast',
        xi_s=float(candidate.xi_s[0]) if feasible else None,
        xi_g=float(candidate.xi_g[0]) if feasible else None,
        shape=candidate.shape[0].tolist() if feasible else [])


def _message(status, T, binding, turns, checker, found):
    """One-line summary of a fast-mode result."""
    margin = f'{100.0 * checker.safety_margin:g} % safety margin'
    budget = '; the time budget ran out' if found.out_of_time else ''
    if status is Status.INFEASIBLE:
        return (f'fast: infeasible (no candidate met every limit with the {margin}; '
                f'closest binding constraint {binding}{budget})')
    return (f'fast: T={T:.6f} s, binding constraint {binding}, {turns:+d} net turn(s), '
            f'{margin}; {found.iterations} swarm iterations, {found.polish_rounds} polish '
            f'rounds gained {found.improved_by_polish:.3g} s{budget}')
