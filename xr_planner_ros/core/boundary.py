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
Feasibility boundaries in T, located by simultaneous multi-section.

Every search ends on a boundary of the feasible set of T (its infimum in
the interval found). :func:`refine_boundaries` shrinks many brackets
``[feasible, infeasible]`` at once, one constraint check per round: where
the excess over the limits is smooth at both ends the probes cluster around
an inverse-quadratic estimate of the crossing, elsewhere they are evenly
spaced. The boundary is judged by the final check's verdict, so the T
returned is feasible there too.
"""

from dataclasses import dataclass

import numpy as np

from .constraints import BOUNDARY_PRECISION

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
# A bracket narrower than this many float spacings of T cannot shrink further.
FLOAT_SPACINGS = 4.0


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
    brackets = Brackets.of(feasible, infeasible, at_feasible, at_infeasible)
    # The boundary is located with the verdict of the final check, so the
    # T returned is feasible there too.
    with checker.at_precision(BOUNDARY_PRECISION):
        return multisection(checker, brackets, resolution, points, within_limits)


@dataclass
class Brackets:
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


def probe_verdicts(report, within_limits=False):
    """Which probes count as feasible (with BOUNDARY_GUARD to spare), and their excesses."""
    ok = report.within_limits if within_limits else report.feasible
    ok = ok & (report.limit_excess <= -BOUNDARY_GUARD)
    return ok, bisection_excess(report, within_limits)


def multisection(checker, brackets, resolution, points, within_limits):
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
        ok, excess = probe_verdicts(report, within_limits)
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


def bisection_excess(report, within_limits=False):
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
