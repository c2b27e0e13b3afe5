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
Constraint check of planned motions, vectorised over a batch of T.

Each constraint is reported as a normalised peak value ``g`` (``g <= 1``
satisfied) and a margin ``1 - g``: the fraction of the limit left unused.
The regularity constraint ``|rho| >= rho_min`` is normalised as
``rho_min / min |rho|``. Samples are dense around every local minimum of
``|rho|^2``, located exactly from its polynomial, so narrow near-singular
peaks are never missed between samples.
"""

import contextlib
from dataclasses import dataclass
import enum
import functools
import math
from typing import ClassVar

import numpy as np

from .flatness import FlatTrajectoryBatch
from .parameter_table import default_values, TableSection
from .work_bound import check_chunks, merge_reports, rows_of


# Normalised value given to NaN or infinite samples (a singular trajectory).
SINGULAR_VALUE = 1e12
# Peak refinement between samples: points per bracket (each round shrinks the
# bracket around the best point by (points + 1) / 2).
PEAK_REFINE_POINTS = 9
# A lower hump of the same constraint is refined too when its sample is
# within this fraction of the highest one: three times the sampling error
# (about 1.5 %), so a hump that could really be the highest never is missed.
RIVAL_HUMP_FRACTION = 0.05


@dataclass(frozen=True)
class Precision:
    """
    How thoroughly :meth:`ConstraintChecker.check` refines peaks.

    Attributes
    ----------
    refine_above : float
        Peaks below this fraction of their limit are not refined (sampling
        alone is accurate to about 1.5 %, so they cannot decide feasibility).
    skip_decided : bool
        Skip rows that the samples already show infeasible (refinement only
        raises peaks). Global searches may; local (gradient) methods need
        every near-limit value refined, to stay smooth.
    rounds : int
        Refinement rounds.
    humps : int
        Local maxima refined per constraint and trajectory.
    uniform_fraction : float
        Fraction of the configured evenly spaced samples to use (the
        samples around near-singular instants are always all used).
    local_fraction : float
        Fraction of the configured samples around each near-singular
        instant to use (rounded to an odd count, so one falls on it).
    interpolate : bool
        Raise each refined peak to the vertex of the parabola through the
        last round's best probe and its neighbours (accurate to ~1e-9 after
        three rounds; after one, on a coarse grid, it can over-estimate by
        ~1e-5). Without it every value is a sampled one, so never above the
        truth, and an "infeasible" verdict is certain.

    """

    refine_above: float
    skip_decided: bool
    rounds: int
    humps: int = 1
    uniform_fraction: float = 1.0
    local_fraction: float = 1.0
    interpolate: bool = True


# Final results: every peak refined, so reported margins are exact. Up to
# HUMPS local maxima of a constraint are refined (those within
# RIVAL_HUMP_FRACTION of its highest): a minimum-time plan often holds
# several humps at the limit at once.
HUMPS = 8
FINAL_PRECISION = Precision(refine_above=0.0, skip_decided=False, rounds=3, humps=HUMPS)
# Feasibility boundaries: the same verdict as FINAL_PRECISION (peaks below
# 0.9 of the limit cannot exceed it, and a sampled violation is a violation),
# at a fraction of the cost.
BOUNDARY_PRECISION = Precision(refine_above=0.9, skip_decided=True, rounds=3, humps=HUMPS)
# Searches that only rank candidates (the paper-mode swarm, the scan) use a
# third of the even samples and 9 of the 21 around each near-singular
# instant, unrefined: every value is a sampled one, so what they find
# infeasible is; what they return is confirmed at the final verdict before
# it is used. Optimisers that lean on values more use
# REFINED_SEARCH_PRECISION (the measurements behind both choices are in
# docs/performance.md).
GLOBAL_SEARCH_PRECISION = Precision(refine_above=0.9, skip_decided=True, rounds=0,
                                    uniform_fraction=1.0 / 3.0, local_fraction=0.43,
                                    interpolate=False)
# Optimisers that compare candidates by value (differential evolution stops
# when its population's spread vanishes; fast mode's penalised swarm crowds
# toward the limits) rank on every local sample and one round of refinement,
# still sampled values only.
REFINED_SEARCH_PRECISION = Precision(refine_above=0.9, skip_decided=True, rounds=1,
                                     uniform_fraction=1.0 / 3.0, interpolate=False)
# Local (gradient) methods: every near-limit value refined, so the margins
# they follow are smooth.
LOCAL_SEARCH_PRECISION = Precision(refine_above=0.9, skip_decided=False, rounds=3)
# Fast mode's time-scaled search ranks on sampled peaks (a third of the even
# samples, no refinement); the T of the chosen shape then follows from a
# full-precision check.
SCALED_SEARCH_PRECISION = Precision(refine_above=0.0, skip_decided=False, rounds=0,
                                    uniform_fraction=1.0 / 3.0)
MIN_UNIFORM_SAMPLES = 16
# At least this many local samples on each side of a near-singular instant.
MIN_LOCAL_HALF = 2


class PlanCancelled(Exception):
    """Raised by a check when the caller's cancel token is set."""


class Winding(enum.Enum):
    """How many turns the passive link may make on its way to the goal angle."""

    EXACT = 'exact'
    ANY = 'any'


@dataclass(frozen=True)
class Limits:
    """
    Limits of the active joints and of the regularity index.

    Attributes
    ----------
    position_min, position_max : tuple of float
        Joint ranges of the active joints [m or rad]; both infinite for a
        joint without a range (a continuous revolute joint).
    velocity, acceleration, force : float or tuple of float
        Symmetric bounds on |q_a'|, |q_a''| and the joint efforts |f|
        [m/s or rad/s, m/s^2 or rad/s^2, N or N m]: one for every joint,
        or one value per joint.
    rho_min : float
        Lower bound on |rho| [m/s^2]; 0 disables the check.
    singularity_min : float
        Lower bound on |det J| of a chain's passive axis (chains other than
        PP only); 0 disables the check.

    """

    position_min: tuple
    position_max: tuple
    velocity: object
    acceleration: object
    force: object
    rho_min: float
    singularity_min: float

    def __post_init__(self):
        """Reject limits that make no sense."""
        for name in ('velocity', 'acceleration', 'force'):
            for value in np.atleast_1d(getattr(self, name)):
                if not math.isfinite(value) or value <= 0.0:
                    raise ValueError(f'limits.{name} must be positive and finite, got {value}')
        if not math.isfinite(self.rho_min) or self.rho_min < 0.0:
            raise ValueError(f'limits.rho_min must be >= 0, got {self.rho_min}')
        if not math.isfinite(self.singularity_min) or self.singularity_min < 0.0:
            raise ValueError(f'limits.singularity_min must be >= 0, got {self.singularity_min}')
        for lo, hi in zip(self.position_min, self.position_max):
            if lo == -math.inf and hi == math.inf:
                continue
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
                raise ValueError(f'joint range [{lo}, {hi}] is empty or not finite')


@dataclass(frozen=True)
class SamplingSettings(TableSection):
    """
    How densely a trajectory is checked (``sampling.*``).

    Attributes
    ----------
    n_uniform : int
        Evenly spaced samples on [0, T].
    n_local : int
        Extra samples around each local minimum of |rho|.

    """

    SECTION: ClassVar[str] = 'sampling.'
    n_uniform: int
    n_local: int


@dataclass(frozen=True)
class ConstraintReport:
    """
    Result of checking a batch of trajectories.

    Attributes
    ----------
    T : numpy.ndarray
        Motion times, ``(B,)``.
    names : tuple of str
        Constraint names, one per column of ``values``.
    values : numpy.ndarray
        Normalised peak values, ``(B, C)``; ``<= 1`` is satisfied.
    turns : numpy.ndarray
        Net turns of the passive link beyond the goal angle, ``(B,)``.
    winding_ok : numpy.ndarray
        Whether the turns are allowed by the winding mode, ``(B,)``.
    safety_margin : float
        Fraction of every limit kept free: a row is feasible when every
        value is at most ``1 - safety_margin``.

    """

    T: np.ndarray
    names: tuple
    values: np.ndarray
    turns: np.ndarray
    winding_ok: np.ndarray
    safety_margin: float = 0.0

    @property
    def peak(self):
        """Largest normalised value of each row, ``(B,)``."""
        return self.values.max(axis=1)

    @property
    def within_limits(self):
        """Whether each row keeps every limit with its safety margin, ``(B,)``."""
        return self.peak <= 1.0 - self.safety_margin

    @property
    def limit_excess(self):
        """Largest value minus its limit (with the margin), ``(B,)``: > 0 outside."""
        return self.peak - (1.0 - self.safety_margin)

    @property
    def feasible(self):
        """Whether each row satisfies every constraint, ``(B,)``."""
        return self.within_limits & self.winding_ok

    @property
    def violation(self):
        """How far each row is from feasibility (0 when feasible), ``(B,)``."""
        excess = np.maximum(self.limit_excess, 0.0)
        return np.where(self.winding_ok, excess, excess + 1.0 + np.abs(self.turns))

    def take(self, rows):
        """Return the report of some rows only."""
        return ConstraintReport(T=self.T[rows], names=self.names, values=self.values[rows],
                                turns=self.turns[rows], winding_ok=self.winding_ok[rows],
                                safety_margin=self.safety_margin)

    def binding(self, row=0):
        """Name of the constraint closest to (or furthest past) its limit."""
        if not self.winding_ok[row] and self.within_limits[row]:
            return 'winding'
        return self.names[int(np.argmax(self.values[row]))]

    def margins(self, row=0):
        """Margin ``1 - g`` of every constraint of one row, as a dict."""
        return {name: float(1.0 - v) for name, v in zip(self.names, self.values[row])}


class ConstraintChecker:
    """
    Checks a task's trajectories for any batch of motion times.

    Parameters
    ----------
    robot : PPRRobot
        The robot (active chain and passive link).
    task : RestToRestTask
        Start, goal and boundary compensator values.
    limits : Limits
        The limits to check.
    winding : Winding
        Allowed winding of the passive joint.
    sampling : SamplingSettings, optional
        Sample density (default: the parameter table's ``sampling.*``).
    safety_margin : float
        Fraction of every limit a feasible plan keeps free (0 <= m < 1).
    precision : Precision
        How thoroughly peaks are refined outside an :meth:`at_precision`
        block (default: the final verdict).

    A search changes the precision only inside :meth:`at_precision` and
    lets a caller stop it only inside :meth:`cancelled_by`; both restore
    what was there when the block ends.

    """

    def __init__(self, robot, task, limits, winding=Winding.EXACT,
                 sampling=None, safety_margin=0.0, precision=FINAL_PRECISION):
        if not 0.0 <= safety_margin < 1.0:
            raise ValueError(f'safety margin must be in [0, 1), got {safety_margin}')
        self.safety_margin = float(safety_margin)
        self.robot = robot
        self.task = task
        self.limits = limits
        self.winding = Winding(winding)
        self.sampling = (SamplingSettings.from_values(default_values()) if sampling is None
                         else sampling)
        joints = robot.active_joint_names
        efforts = getattr(robot, 'effort_labels', ('force',) * len(joints))
        self.extra_constraints = tuple(getattr(robot, 'extra_constraints', ()))
        self.names = tuple(
            [f'position_{j}' for j in joints] + [f'velocity_{j}' for j in joints]
            + [f'acceleration_{j}' for j in joints]
            + [f'{label}_{j}' for label, j in zip(efforts, joints)]
            + list(self.extra_constraints) + ['rho'])
        self.evaluations = 0
        self._cancel = None
        self._precision = precision

    @property
    def precision(self):
        """Return the :class:`Precision` checks use now (set with :meth:`at_precision`)."""
        return self._precision

    @contextlib.contextmanager
    def at_precision(self, precision):
        """Check at ``precision`` inside the block, then restore the previous one."""
        previous, self._precision = self._precision, precision
        try:
            yield self
        finally:
            self._precision = previous

    @contextlib.contextmanager
    def cancelled_by(self, cancel):
        """
        Inside the block, every check raises :class:`PlanCancelled` once ``cancel`` is set.

        ``cancel`` is anything with ``is_set()`` (a ``threading.Event``), or
        None for a search nobody stops.
        """
        previous, self._cancel = self._cancel, cancel
        try:
            yield self
        finally:
            self._cancel = previous

    def trajectory(self, T, xi_s=None, xi_g=None, shape=None):
        """Return the flat trajectory batch of motion times and, optionally, shapes."""
        return FlatTrajectoryBatch(self.robot.link, self.task, T, xi_s, xi_g, shape)

    def samples(self, T):
        """Evaluate trajectories at the dense check grid; returns ``(batch, samples)``."""
        batch = self.trajectory(T)
        grid = batch.sample_grid(self.sampling.n_uniform, self.sampling.n_local)
        return batch, batch.state(grid)

    def check(self, T, xi_s=None, xi_g=None, shape=None):
        """
        Check every constraint for a batch of motion times.

        Parameters
        ----------
        T : array_like
            Motion times [s].
        xi_s, xi_g, shape : array_like, optional
            Per-row boundary accelerations and shape coefficients (fast mode;
            see :class:`FlatTrajectoryBatch`).

        Returns
        -------
        ConstraintReport
            Normalised peak values, turns and winding status.

        """
        if self._cancel is not None and self._cancel.is_set():
            raise PlanCancelled()
        T = np.atleast_1d(np.asarray(T, dtype=float)).ravel()
        chunks = check_chunks(T.size, *self._sample_counts())
        if len(chunks) > 1:  # bounded work per check (see work_bound)
            return merge_reports([self.check(*rows_of(chunk, T.size, T, xi_s, xi_g, shape))
                                  for chunk in chunks])
        batch = self.trajectory(T, xi_s, xi_g, shape)
        self.evaluations += batch.T.size
        grid = batch.sample_grid(*self._sample_counts())
        samples = batch.state(grid)
        turns = samples.turns
        if self.winding is Winding.EXACT:
            winding_ok = turns == 0
        else:
            winding_ok = np.ones(batch.T.size, bool)
        values = self.normalised_values(samples, batch, grid, winding_ok & batch.valid)
        values[~batch.valid] = SINGULAR_VALUE
        return ConstraintReport(T=batch.T, names=self.names, values=values, turns=turns,
                                winding_ok=winding_ok, safety_margin=self.safety_margin)

    def _sample_counts(self):
        """Evenly spaced and local sample counts at the current precision."""
        sampling, precision = self.sampling, self.precision
        n_uniform = max(MIN_UNIFORM_SAMPLES,
                        int(round(precision.uniform_fraction * sampling.n_uniform)))
        n_local = sampling.n_local
        if precision.local_fraction < 1.0 and n_local > 0:
            half = int(round(0.5 * (precision.local_fraction * n_local - 1.0)))
            n_local = min(n_local, 2 * max(half, MIN_LOCAL_HALF) + 1)
        return min(n_uniform, sampling.n_uniform), n_local

    def normalised_values(self, samples, batch=None, grid=None, candidates=None):
        """
        Normalised peak value of every constraint, ``(B, C)``.

        With ``batch`` and ``grid`` (the trajectories and the normalised
        times of ``samples``), peaks are refined between the samples around
        them, so peaks that fall between samples are not missed. Only rows
        in ``candidates`` (default all) that the samples do not already show
        infeasible are refined while a search runs.
        """
        magnitudes = self._normalised_magnitudes(samples)
        peaks = magnitudes.max(axis=2)
        min_rho = np.abs(samples.rho).min(axis=1)
        with np.errstate(divide='ignore', invalid='ignore'):
            rho_value = np.where(min_rho > 0.0, self.limits.rho_min / min_rho, SINGULAR_VALUE)
        if batch is not None:
            limit = 1.0 - self.safety_margin
            refine = peaks > self.precision.refine_above * limit
            if self.precision.skip_decided:
                undecided = np.maximum(peaks.max(axis=0), rho_value) <= limit
                if candidates is not None:
                    undecided &= candidates
                refine &= undecided[None, :]
            peaks = self._refine_peaks(batch, grid, magnitudes, peaks, refine)
        values = np.concatenate([peaks.T, rho_value[:, None]], axis=1)
        return np.where(np.isfinite(values), np.minimum(values, SINGULAR_VALUE), SINGULAR_VALUE)

    def _normalised_magnitudes(self, samples):
        """
        |Quantity| / limit, ``(C - 1, B, N)``.

        Positions (from the range centre), rates and efforts of the active
        joints, then a chain's reachability and singularity: where the
        passive axis is out of reach only the reachability (above 1) counts.
        """
        lim = self.limits
        motion = self.robot.joint_space(samples)
        active = motion.position
        joints = active.shape[0]
        expand = (slice(None),) + (None,) * (active.ndim - 1)
        lo = np.asarray(lim.position_min, dtype=float)
        hi = np.asarray(lim.position_max, dtype=float)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        with np.errstate(invalid='ignore'):
            centre = np.where(bounded, (lo + hi) / 2.0, 0.0)
            half = np.where(bounded, (hi - lo) / 2.0, np.inf)
        extra = len(self.extra_constraints)
        out = np.empty((4 * joints + extra,) + active.shape[1:])
        np.subtract(active, centre[expand], out=out[:joints])
        out[:joints] /= half[expand]
        for row, (value, bound) in enumerate(((motion.velocity, lim.velocity),
                                              (motion.acceleration, lim.acceleration),
                                              (motion.effort, lim.force)), start=1):
            scale = 1.0 / np.broadcast_to(np.asarray(bound, dtype=float), (joints,))
            np.multiply(value, scale[expand], out=out[row * joints:(row + 1) * joints])
        if extra:
            self._chain_magnitudes(motion, out[:4 * joints], out[4 * joints:])
        return np.abs(out, out=out)

    def _chain_magnitudes(self, motion, joint_rows, extra_rows):
        """Reachability and singularity rows of a chain; joint rows zeroed out of reach."""
        reach = np.nan_to_num(motion.reach, nan=SINGULAR_VALUE)
        unreachable = ~(reach <= 1.0)
        joint_rows[:, unreachable] = 0.0
        extra_rows[0] = reach
        with np.errstate(divide='ignore', invalid='ignore'):
            extra_rows[1] = self.limits.singularity_min / np.abs(motion.det)
        extra_rows[1][unreachable | (self.limits.singularity_min == 0.0)] = 0.0

    def _refine_peaks(self, batch, grid, magnitudes, peaks, refine):
        """
        Search between the samples around the selected peaks.

        The (constraint, row) pairs marked in ``refine`` are gathered into
        one sub-batch and refined together.
        """
        pairs = np.argwhere(refine)
        if pairs.size == 0 or self.precision.rounds == 0:
            return peaks
        which, rows = pairs[:, 0], pairs[:, 1]
        # Refine around the highest few local maxima of each pair: two humps
        # of nearly equal height may swap order between the samples.
        humps = _highest_local_maxima(magnitudes[which, rows], self.precision.humps)
        count = humps.shape[1]
        which, rows = np.repeat(which, count), np.repeat(rows, count)
        best = humps.ravel()
        # A lower hump is refined only where it could really be the highest
        # (and, while searching, decide the verdict); repeats of a row's
        # highest one (rows with fewer maxima) never are.
        limit = 1.0 - self.safety_margin
        first = np.repeat(humps[:, 0], count)
        sampled, highest = magnitudes[which, rows, best], magnitudes[which, rows, first]
        rival = (sampled > self.precision.refine_above * limit) & (best != first) & \
            (sampled >= (1.0 - RIVAL_HUMP_FRACTION) * highest)
        useful = rival | (np.arange(best.size) % count == 0)
        which, rows, best = which[useful], rows[useful], best[useful]
        width = grid.shape[1]
        centre = grid[rows, best]
        # Neighbours strictly below and above the best sample (rows may repeat s = 0).
        below = np.sum(grid[rows] < centre[:, None], axis=1) - 1
        above = np.sum(grid[rows] <= centre[:, None], axis=1)
        low = grid[rows, np.maximum(below, 0)]
        high = grid[rows, np.minimum(above, width - 1)]
        found = peaks[which, rows]
        sub_batch = batch.take(rows)
        fractions = _refine_fractions()
        index = np.arange(rows.size)
        for _ in range(self.precision.rounds):
            probe = low[:, None] + (high - low)[:, None] * fractions
            state = sub_batch.state(probe, follow_angle=False)
            values = self._normalised_magnitudes(state)[which, index]
            pick = np.argmax(values, axis=1)
            centre = probe[index, pick]
            found = np.maximum(found, values[index, pick])
            span = (high - low) / (PEAK_REFINE_POINTS + 1)
            low, high = np.maximum(centre - span, 0.0), np.minimum(centre + span, 1.0)
        if self.precision.interpolate:
            found = np.maximum(found, _parabolic_peak(values, pick))
        refined = peaks.copy()
        np.maximum.at(refined, (which, rows), found)
        return refined


@functools.lru_cache(maxsize=None)
def _refine_fractions():
    """Positions of the refinement probes inside a bracket (read-only)."""
    fractions = np.linspace(0.0, 1.0, PEAK_REFINE_POINTS + 2)[1:-1]
    fractions.setflags(write=False)
    return fractions


def _highest_local_maxima(values, count):
    """
    Find the ``count`` highest local maxima of every row; indices ``(R, count)``.

    Rows with fewer maxima repeat their highest one. A run of equal values
    (samples repeated at the same instant, e.g. local samples clipped to
    ``s = 1``) is one maximum, at its last sample.
    """
    if count == 1:
        return np.argmax(values, axis=1)[:, None]
    is_max = np.ones(values.shape, bool)
    is_max[:, 1:] &= values[:, 1:] >= values[:, :-1]
    is_max[:, :-1] &= values[:, :-1] > values[:, 1:]
    ranked = np.argsort(np.where(is_max, -values, np.inf), axis=1, kind='stable')[:, :count]
    first = ranked[:, :1]
    taken = np.take_along_axis(is_max, ranked, axis=1)
    return np.where(taken, ranked, first)


def _parabolic_peak(values, pick):
    """
    Peak of the parabola through the best probe and its neighbours, row-wise.

    Falls back to the best probe value at the ends of a row or where the
    three values do not bend down.
    """
    rows = np.arange(values.shape[0])
    inner = np.clip(pick, 1, values.shape[1] - 2)
    left, mid, right = (values[rows, inner - 1], values[rows, inner], values[rows, inner + 1])
    bend = 2.0 * mid - left - right
    with np.errstate(divide='ignore', invalid='ignore'):
        vertex = mid + (right - left) ** 2 / (8.0 * bend)
    usable = (pick == inner) & (bend > 0.0) & np.isfinite(vertex)
    best = values[rows, pick]
    return np.where(usable, np.maximum(vertex, best), best)
