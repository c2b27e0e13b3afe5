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
Our PSO against pyswarms' GlobalBestPSO and SciPy's differential evolution.

All three minimise the same objective on the paper's task, ``T`` if feasible
else ``T_max + 1 + violation`` (``paper_mode._penalised``), computed by the same
``ConstraintChecker`` over the same ``[T_min, T_max]``. The peers check at
the precision of our final verdict (``--peer-precision boundary``): they
have no confirmation step, and the coarser ranking precision our swarm uses
(``search``) puts its boundary up to ~1e-5 s off. The
certified optimum ``T*`` is ``scan``'s. Both winding modes, seeds
0..seeds-1; success means ``|T - T*| <= tol``.

(a) Equal budget: the peers get the median number of trajectory evaluations
of our PSO plan (``result.evaluations``, which include its final bisection
and check), rounded to whole iterations (generations for DE).
(b) Budget to reach: each peer's iterations are doubled from (a) until it
succeeds in at least ``--target`` of the seeds, then bisected ``--bisect``
times (success is monotone in the budget: a longer run of a seed repeats the
shorter one first); capped at ``--max-evals``. Speed-up = the peer's median
wall time there / our median wall time.

Every objective call is timed: "objective" is the time spent in it, and
"overhead" the rest of the wall time (the optimiser itself). pyswarms:
default star topology and boundary handling, ``c1, c2, w`` and the particle
count from ``optimizer.pso``, one call per iteration with the whole swarm,
its log file and progress bar switched off. DE: ``popsize`` from
``optimizer.evolutionary``, ``vectorized=True, updating='deferred',
polish=False``, ``tol=atol=0`` so that the budget alone stops it.

    python bench/bench_peers.py [--seeds 20] [--tol 1e-3] [--target 0.9]
        [--max-evals 16384] [--bisect 2] [--repeats 3] [--json]
"""

import argparse
import atexit
import functools
from dataclasses import dataclass, replace
import json
import logging
import os
import tempfile
import time

from _common import (default_planner, median_p90_ms, output, task_checker, time_checks,
                     TimedCall)
import numpy as np
from scipy.optimize import differential_evolution

from xr_planner_ros.core.paper_mode import _penalised, minimum_time
from xr_planner_ros.core.result import Method

WINDINGS = ('exact', 'any')


def import_quiet_pyswarms():
    """
    Import ``GlobalBestPSO`` with pyswarms' logging switched off.

    pyswarms configures logging at import and at every optimiser it builds:
    INFO to the console and a ``report.log`` file in the working directory,
    unless ``LOG_CFG`` names a logging configuration; this gives it an empty one.
    """
    handle, path = tempfile.mkstemp(prefix='pyswarms-logging-', suffix='.json')
    with os.fdopen(handle, 'w') as stream:
        json.dump({'version': 1, 'disable_existing_loggers': False}, stream)
    atexit.register(os.remove, path)
    os.environ['LOG_CFG'] = path
    from pyswarms.single import GlobalBestPSO
    logging.getLogger('pyswarms').setLevel(logging.WARNING)
    return GlobalBestPSO


@dataclass(frozen=True)
class Peer:
    """A peer optimiser: its name, evaluations per iteration, and one seeded run."""

    name: str
    per_iteration: int
    run: object


def search_checker(planner, winding, precision='boundary'):
    """Checker of the paper's task at the named precision (see ``_common.PRECISIONS``)."""
    return task_checker(planner, winding, precision)


def penalised_objective(checker, T_max):
    """Return the timed search objective of a checker, for a batch of T of any shape."""
    return TimedCall(lambda T: _penalised(checker.check(np.ravel(T)), T_max))


def outcome(T, wall_s, timer, evaluations):
    """One run's figures."""
    return {'T': float(T), 'wall_s': float(wall_s), 'objective_s': timer.seconds,
            'calls': timer.calls, 'evaluations': int(evaluations)}


def run_ours(planner, winding, seed, stall_iterations=None):
    """Our PSO plan (through ``minimum_time``; default stall rule unless given), timed."""
    config = planner.config
    checker = planner.checker(planner.task(config.start, config.goal), winding)
    timer = time_checks(checker)
    settings = replace(config.optimizer, method=Method.PSO)
    if stall_iterations is not None:
        settings = replace(settings, pso=replace(settings.pso,
                                                 stall_iterations=stall_iterations))
    result = minimum_time(checker, settings, rng=np.random.default_rng(seed))
    T = result.T if result.feasible else float('nan')
    return outcome(T, result.wall_time_s, timer, result.evaluations)


def pyswarms_runner(global_best_pso, precision):
    """Seeded pyswarms run for a number of iterations (one swarm batch each)."""
    def run(planner, winding, iterations, seed):
        settings = planner.config.optimizer
        pso = settings.pso
        checker = search_checker(planner, winding, precision)
        objective = penalised_objective(checker, settings.T_max)
        np.random.seed(seed)
        started = time.perf_counter()
        optimizer = global_best_pso(
            n_particles=pso.particles, dimensions=1,
            options={'c1': pso.cognitive, 'c2': pso.social, 'w': pso.inertia},
            bounds=(np.array([settings.T_min]), np.array([settings.T_max])))
        cost, position = optimizer.optimize(objective, iterations, verbose=False)
        wall = time.perf_counter() - started
        T = position[0] if cost <= settings.T_max else float('nan')
        return outcome(T, wall, objective, checker.evaluations)
    return run


def run_de(planner, winding, generations, seed, precision):
    """Seeded differential evolution for a number of generations (initial one included)."""
    settings = planner.config.optimizer
    checker = search_checker(planner, winding, precision)
    objective = penalised_objective(checker, settings.T_max)
    started = time.perf_counter()
    result = differential_evolution(
        objective, bounds=[(settings.T_min, settings.T_max)],
        popsize=settings.evolutionary.popsize, maxiter=max(generations - 1, 0), tol=0.0,
        atol=0.0, rng=np.random.default_rng(seed), polish=False, vectorized=True,
        updating='deferred')
    wall = time.perf_counter() - started
    T = result.x[0] if result.fun <= settings.T_max else float('nan')
    return outcome(T, wall, objective, checker.evaluations)


def finite(value):
    """Return a float for JSON: None for NaN or infinity."""
    return float(value) if np.isfinite(value) else None


def summarise(runs, T_opt, tol):
    """Median figures of a set of seeded runs."""
    error = np.abs(np.array([r['T'] for r in runs]) - T_opt)
    error = np.where(np.isfinite(error), error, np.inf)
    wall = np.array([r['wall_s'] for r in runs])
    objective = np.array([r['objective_s'] for r in runs])
    overhead = wall - objective
    median, p90 = median_p90_ms(wall)
    successes = int(np.sum(error <= tol))
    return {'evaluations': int(np.median([r['evaluations'] for r in runs])),
            'error_median_s': finite(np.median(error)), 'error_max_s': finite(error.max()),
            'successes': successes, 'runs': len(runs), 'success_rate': successes / len(runs),
            'wall_median_ms': median, 'wall_p90_ms': p90,
            'objective_median_ms': float(1e3 * np.median(objective)),
            'overhead_median_ms': float(1e3 * np.median(overhead)),
            'overhead_fraction': float(overhead.sum() / wall.sum()),
            'overhead_per_call_us': float(1e6 * overhead.sum()
                                          / sum(r['calls'] for r in runs))}


def reach(peer, planner, winding, tried, start, T_opt, args):
    """
    Smallest tried iteration count with the target success rate (None if not reached).

    ``tried`` maps iteration counts already run to their summaries; it is
    filled in with every count run here.
    """

    def succeeds(n):
        if n not in tried:
            runs = [peer.run(planner, winding, n, seed) for seed in range(args.seeds)]
            tried[n] = summarise(runs, T_opt, args.tol)
        return tried[n]['success_rate'] >= args.target

    cap = max(1, args.max_evals // peer.per_iteration)
    low, high, n = 0, None, min(start, cap)
    while high is None:
        if succeeds(n):
            high = n
        elif n >= cap:
            break
        else:
            low, n = n, min(2 * n, cap)
    for _ in range(args.bisect if high is not None else 0):
        mid = (low + high) // 2
        if mid <= low:
            break
        if succeeds(mid):
            high = mid
        else:
            low = mid
    return high


def interleaved_walls(runners, seeds, repeats):
    """
    Wall time of every runner and seed, fastest of ``repeats``, runners taking turns.

    ``runners`` maps a name to ``seed -> outcome``; returns name -> ``(seeds,)`` [s].
    """
    walls = {name: np.full(seeds, np.inf) for name in runners}
    for seed in range(seeds):
        for _ in range(repeats):
            for name, runner in runners.items():
                walls[name][seed] = min(walls[name][seed], runner(seed)['wall_s'])
    return walls


def our_stall_for_target(planner, winding, T_opt, args):
    """
    Smallest stall rule with which our PSO reaches the peers' success target.

    Our budget knob, as the iteration count is theirs: the swarm stops after
    this many iterations without progress. Returns ``(stall, summary)``;
    the default when nothing smaller reaches the target.
    """
    default = planner.config.optimizer.pso.stall_iterations
    for stall in range(1, default):
        runs = [run_ours(planner, winding, s, stall) for s in range(args.seeds)]
        summary = summarise(runs, T_opt, args.tol)
        if summary['success_rate'] >= args.target:
            return stall, summary
    runs = [run_ours(planner, winding, s) for s in range(args.seeds)]
    return default, summarise(runs, T_opt, args.tol)


def compare(planner, peers, winding, args):
    """Ours and every peer in one winding mode: rows of (a) and (b)."""
    config = planner.config
    T_opt = planner.plan(config.start, config.goal, method=Method.SCAN,
                         winding=winding).result.T
    ours = summarise([run_ours(planner, winding, s) for s in range(args.seeds)], T_opt,
                     args.tol)
    budget = ours['evaluations']
    equal = [dict(method='ours (pso)', winding=winding, **ours)]
    needed = [dict(method='ours (pso)', winding=winding, reached=True, speedup=1.0, **ours)]
    for peer in peers:
        start = max(1, round(budget / peer.per_iteration))
        runs = [peer.run(planner, winding, start, s) for s in range(args.seeds)]
        tried = {start: summarise(runs, T_opt, args.tol)}
        equal.append(dict(method=peer.name, winding=winding, iterations=start, **tried[start]))
        high = reach(peer, planner, winding, tried, start, T_opt, args)
        last = tried[max(tried) if high is None else high]
        needed.append(dict(
            method=peer.name, winding=winding, reached=high is not None,
            iterations=high if high is not None else max(tried),
            tried=[{'iterations': n, 'evaluations': s['evaluations'],
                    'success_rate': s['success_rate']} for n, s in sorted(tried.items())],
            **last))
    stall, at_target = our_stall_for_target(planner, winding, T_opt, args)
    target_name = f'ours, stall {stall}'
    needed.insert(1, dict(method=target_name, winding=winding,
                          reached=at_target['success_rate'] >= args.target, iterations=stall,
                          **at_target))
    runners = {'ours (pso)': functools.partial(run_ours, planner, winding),
               target_name: functools.partial(run_ours, planner, winding,
                                              stall_iterations=stall)}
    for peer, row in zip(peers, needed[2:]):
        runners[peer.name] = functools.partial(peer.run, planner, winding, row['iterations'])
    walls = interleaved_walls(runners, args.seeds, args.repeats)
    ours_ms = 1e3 * float(np.median(walls['ours (pso)']))
    target_ms = 1e3 * float(np.median(walls[target_name]))
    for row in needed:
        row['interleaved_ms'] = 1e3 * float(np.median(walls[row['method']]))
        row['speedup'] = row['interleaved_ms'] / ours_ms
        row['speedup_at_target'] = row['interleaved_ms'] / target_ms
    return {'winding': winding, 'T_optimum': float(T_opt), 'budget': budget,
            'equal_budget': equal, 'to_reach': needed}


def run(args):
    """Compare in both winding modes."""
    planner = default_planner()
    pso = planner.config.optimizer.pso
    precision = args.peer_precision
    peers = [Peer('pyswarms', pso.particles,
                  pyswarms_runner(import_quiet_pyswarms(), precision)),
             Peer('scipy DE', planner.config.optimizer.evolutionary.popsize,
                  functools.partial(run_de, precision=precision))]
    return {'seeds': args.seeds, 'tol_s': args.tol, 'target': args.target,
            'max_evals': args.max_evals, 'bisect': args.bisect, 'repeats': args.repeats,
            'peer_check_precision': precision,
            'results': [compare(planner, peers, w, args) for w in WINDINGS]}


def print_table(payload):
    """Print (a) and (b) as tables."""
    tol, seeds = payload['tol_s'], payload['seeds']
    print(f'tol {tol:g} s, {seeds} seeds; T* from scan')
    print(f"\n(a) equal budget (peers: our PSO's median evaluations)\n"
          f"{'winding':8} {'method':13} {'evals':>6} {'med |dT| s':>11} {'max |dT| s':>11} "
          f"{'ok':>6} {'wall ms':>8} {'p90 ms':>7} {'obj ms':>7} {'ovh ms':>7} {'ovh %':>6} "
          f"{'ovh/call us':>11}")
    for block in payload['results']:
        print(f"{block['winding']:8} T* = {block['T_optimum']:.6f} s")
        for r in block['equal_budget']:
            print(f"{r['winding']:8} {r['method']:13} {r['evaluations']:6d} "
                  f"{_error(r['error_median_s']):>11} {_error(r['error_max_s']):>11} "
                  f"{r['successes']:>3}/{r['runs']:<2} {r['wall_median_ms']:8.1f} "
                  f"{r['wall_p90_ms']:7.1f} {r['objective_median_ms']:7.1f} "
                  f"{r['overhead_median_ms']:7.1f} {100 * r['overhead_fraction']:6.1f} "
                  f"{r['overhead_per_call_us']:11.0f}")
    print(f"\n(b) budget to reach |T - T*| <= {tol:g} s in >= {100 * payload['target']:.0f} % "
          f"of seeds (cap {payload['max_evals']} evaluations)\n"
          f"{'winding':8} {'method':13} {'evals':>6} {'ok':>6} {'wall ms':>8} {'obj ms':>7} "
          f"{'ovh ms':>7} {'timed ms':>9} {'speed-up':>9} {'same target':>11}  "
          "evaluations tried (success)\n"
          f"(timed ms: median over seeds of the fastest of {payload['repeats']} interleaved "
          "runs; speed-up from it, against our default and against ours with the smallest "
          "stall rule that reaches the same success target)")
    for block in payload['results']:
        for r in block['to_reach']:
            mark = '' if r['reached'] else '>='
            speedup = f"{mark}{r['speedup']:.2f}x"
            at_target = f"{mark}{r['speedup_at_target']:.2f}x"
            tried = ' '.join(f"{t['evaluations']}({100 * t['success_rate']:.0f}%)"
                             for t in r.get('tried', []))
            note = '' if r['reached'] else f"  not reached within {payload['max_evals']}"
            print(f"{r['winding']:8} {r['method']:13} {r['evaluations']:6d} "
                  f"{r['successes']:>3}/{r['runs']:<2} {r['wall_median_ms']:8.1f} "
                  f"{r['objective_median_ms']:7.1f} {r['overhead_median_ms']:7.1f} "
                  f"{r['interleaved_ms']:9.1f} {speedup:>9} "
                  f"{at_target:>11}  {tried}{note}")


def _error(value):
    """Format an error in seconds for the table (inf when nothing feasible was found)."""
    return 'inf' if value is None else f'{value:.1e}'


def main():
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=20)
    parser.add_argument('--tol', type=float, default=1e-3, help='success: |T - T*| <= tol [s]')
    parser.add_argument('--target', type=float, default=0.9,
                        help='fraction of seeds that must succeed in (b)')
    parser.add_argument('--max-evals', type=int, default=16384,
                        help='largest peer budget tried in (b)')
    parser.add_argument('--bisect', type=int, default=2,
                        help='bisection steps after doubling in (b)')
    parser.add_argument('--repeats', type=int, default=3,
                        help='interleaved repeats per seed when timing the speed-up')
    parser.add_argument('--peer-precision', choices=('boundary', 'search'), default='boundary',
                        help='check precision of the peers\' objective: boundary = the final '
                        'verdict (they have no confirmation step), search = what our swarm '
                        'ranks with')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    output(args, run(args), print_table)


if __name__ == '__main__':
    main()
