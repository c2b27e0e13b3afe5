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
Vectorised global-best particle swarm over a box.

The objective takes the whole swarm, ``(particles, dimensions)``, and
returns one value per particle, so every iteration is one array operation.
"""

from dataclasses import dataclass

import numpy as np

# Initial velocities are uniform in +- this fraction of the box width.
INITIAL_SPEED = 0.1


@dataclass(frozen=True)
class SwarmResult:
    """
    Best point of a swarm run.

    Attributes
    ----------
    x : numpy.ndarray
        Best position, ``(dimensions,)``.
    value : float
        Objective at ``x``.
    iterations : int
        Iterations run (the initial evaluation not counted).
    personal_x : numpy.ndarray
        Every particle's best position, ``(particles, dimensions)``, sorted
        by value (best first).
    personal_value : numpy.ndarray
        Their objective values, ``(particles,)``, ascending.
    stopped : bool
        Whether ``stop`` ended the run before its own rules did.

    """

    x: np.ndarray
    value: float
    iterations: int
    personal_x: np.ndarray = None
    personal_value: np.ndarray = None
    stopped: bool = False


def particle_swarm(objective, lower, upper, settings, rng, seeds=None, same_basin=None,
                   lower_bound=None, stop=None):
    """
    Minimise ``objective`` over the box ``[lower, upper]``.

    Parameters
    ----------
    objective : callable
        ``(P, D) -> (P,)``.
    lower, upper : array_like
        Box bounds, ``(D,)``.
    settings : PSOSettings
        Swarm size, iterations, weights and stall rule: the run stops after
        ``stall_iterations`` iterations that improve the best value by less
        than ``tolerance``.
    rng : numpy.random.Generator
        Randomness.
    seeds : array_like, optional
        ``(S, D)`` positions that replace the first ``S`` random particles.
    same_basin : callable, optional
        ``(old_best, new_best) -> bool``: an improvement within the same
        basin counts as stalled (a later polish reaches its bottom anyway).
    lower_bound : callable, optional
        ``(P, D) -> (P,)``: a value the objective never goes below. A
        particle whose bound is not below its personal best cannot improve
        it, so it is not evaluated; the run is the same, with fewer
        evaluations.
    stop : callable, optional
        ``() -> bool``, asked before every iteration: True ends the run
        there (a time budget). The initial swarm is always evaluated.

    Returns
    -------
    SwarmResult
        The best position found.

    """
    lower = np.atleast_1d(np.asarray(lower, dtype=float))
    upper = np.atleast_1d(np.asarray(upper, dtype=float))
    shape = (settings.particles, lower.size)
    width = upper - lower
    x = rng.uniform(lower, upper, shape)
    v = rng.uniform(-width, width, shape) * INITIAL_SPEED
    if seeds is not None:
        seeds = np.atleast_2d(seeds)[:settings.particles]
        x[:len(seeds)] = np.clip(seeds, lower, upper)
    best_x, best_f = x.copy(), objective(x)
    g = int(np.argmin(best_f))
    stall = iterations = 0
    stopped = False
    while iterations < settings.iterations and stall < settings.stall_iterations:
        if stop is not None and stop():
            stopped = True
            break
        iterations += 1
        r1, r2 = rng.random(shape), rng.random(shape)
        v = (settings.inertia * v + settings.cognitive * r1 * (best_x - x)
             + settings.social * r2 * (best_x[g] - x))
        x = np.clip(x + v, lower, upper)
        f = _evaluate_hopeful(objective, lower_bound, x, best_f)
        previous, previous_x = best_f[g], best_x[g].copy()
        improved = f < best_f
        best_x[improved], best_f[improved] = x[improved], f[improved]
        g = int(np.argmin(best_f))
        stalled = previous - best_f[g] < settings.tolerance
        if not stalled and same_basin is not None:
            stalled = same_basin(previous_x, best_x[g])
        stall = stall + 1 if stalled else 0
    order = np.argsort(best_f, kind='stable')
    return SwarmResult(x=best_x[g].copy(), value=float(best_f[g]), iterations=iterations,
                       personal_x=best_x[order], personal_value=best_f[order], stopped=stopped)


def _evaluate_hopeful(objective, lower_bound, x, personal_best):
    """
    Objective of the particles that could beat their personal best, +inf elsewhere.

    Without ``lower_bound`` every particle is evaluated.
    """
    if lower_bound is None:
        return objective(x)
    hopeful = lower_bound(x) < personal_best
    f = np.full(x.shape[0], np.inf)
    if hopeful.any():
        f[hopeful] = objective(x[hopeful])
    return f
