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
Scaling of the PSO plan time, and per-call cost of one constraint check.

The paper's task is planned with ``pso`` (seeds 0..runs-1, after one
warm-up plan per setting) while one setting is varied through
``dataclasses.replace`` of the configuration:

(i) trajectory samples ``sampling.n_uniform``; (ii) particles
``optimizer.pso.particles``; (iii) the T-range width ``T_max - T_min`` with
``T_min`` fixed at ``--t-min``. The default winding is ``any``: its optimum
(about 7.55 s) lies inside every T range of (iii) with ``T_min = 5 s``
(the ``exact`` optimum, about 16.3 s, would not). For each sweep the
exponent p of ``median plan time ~ c x^p`` is fitted on a log-log scale
(numpy.polyfit), and likewise for the median CPU time of the process (less
disturbed by other load on the machine), the evaluations and the wall time
per evaluation.

(iv) One ``checker.check`` of B random T in [T_min, T_max], at the precision
of a global search, is timed for B = 1..1024 (median of ``--repeats``) and
fitted as ``t = a + b B`` (weights 1/t, i.e. relative errors): ``a`` is the
per-call overhead and ``b`` the cost per trajectory.

    python bench/bench_scaling.py [--runs 10] [--repeats 7] [--winding any]
        [--t-min 5] [--json]
"""

import argparse
from dataclasses import replace
import time

from _common import (default_config, default_planner, loglog_slope, median_p90_ms, output,
                     task_checker)
import numpy as np

from xr_planner_ros.core.result import Method

SAMPLES = (50, 100, 200, 400, 800)
PARTICLES = (6, 12, 24, 48, 96)
WIDTHS = (5.0, 10.0, 20.0, 40.0, 80.0, 120.0)
BATCHES = tuple(2 ** k for k in range(11))


def with_samples(config, n, args):
    """Return the configuration with ``n_uniform`` samples per trajectory."""
    return replace(config, sampling=replace(config.sampling, n_uniform=int(n)))


def with_particles(config, n, args):
    """Return the configuration with ``n`` PSO particles."""
    opt = config.optimizer
    return replace(config, optimizer=replace(opt, pso=replace(opt.pso, particles=int(n))))


def with_width(config, width, args):
    """Return the configuration with ``T_max = T_min + width`` and ``T_min = --t-min``."""
    return replace(config, optimizer=replace(config.optimizer, T_min=args.t_min,
                                             T_max=args.t_min + width))


SWEEPS = (('n_uniform', SAMPLES, with_samples), ('particles', PARTICLES, with_particles),
          ('T_width_s', WIDTHS, with_width))


def time_plans(config, args):
    """Plan the configured task ``runs`` times; return the figures."""
    planner = default_planner(config)
    start, goal = config.start, config.goal
    planner.plan(start, goal, method=Method.PSO, winding=args.winding)  # warm-up
    walls, cpus, evaluations, times = [], [], [], []
    for seed in range(args.runs):
        cpu = time.process_time()
        result = planner.plan(start, goal, method=Method.PSO, winding=args.winding,
                              rng=np.random.default_rng(seed)).result
        cpus.append(time.process_time() - cpu)
        walls.append(result.wall_time_s)
        evaluations.append(result.evaluations)
        times.append(result.T)
    median, p90 = median_p90_ms(walls)
    evals = float(np.median(evaluations))
    feasible = np.isfinite(times)
    return {'median_ms': median, 'p90_ms': p90, 'cpu_ms': median_p90_ms(cpus)[0],
            'evaluations': evals,
            'us_per_evaluation': 1e3 * median / evals, 'feasible_runs': int(feasible.sum()),
            'T_worst': float(np.max(np.asarray(times)[feasible])) if feasible.any() else None}


def sweep(config, name, values, change, args):
    """One sweep: the figures at every value and the fitted exponents."""
    rows = [dict({name: v}, **time_plans(change(config, v, args), args)) for v in values]
    x = np.asarray(values, dtype=float)
    exponents = {key: loglog_slope(x, [r[key] for r in rows])
                 for key in ('median_ms', 'cpu_ms', 'evaluations', 'us_per_evaluation')}
    return {'parameter': name, 'rows': rows, 'exponents': exponents}


def time_checks(config, args):
    """Median time of one check of B random T, per B, and the fit ``a + b B``."""
    planner = default_planner(config)
    precision = 'search'
    checker = task_checker(planner, args.winding, precision)
    rng = np.random.default_rng(0)
    opt = config.optimizer
    rows = []
    for batch in BATCHES:
        T = rng.uniform(opt.T_min, opt.T_max, batch)
        checker.check(T)  # warm-up
        seconds = []
        for _ in range(args.repeats):
            started = time.perf_counter()
            checker.check(T)
            seconds.append(time.perf_counter() - started)
        rows.append({'batch': batch, 'median_ms': 1e3 * float(np.median(seconds))})
    B = np.array(BATCHES, dtype=float)
    t = np.array([r['median_ms'] for r in rows])
    b, a = np.polyfit(B, t, 1, w=1.0 / t)
    return {'precision': precision, 'rows': rows, 'call_overhead_ms': float(a),
            'per_trajectory_us': float(1e3 * b), 'break_even_batch': float(a / b),
            'exponent': loglog_slope(B, t)}


def run(args):
    """Every sweep, then the check timing."""
    config = default_config()
    return {'runs': args.runs, 'winding': args.winding, 't_min_s': args.t_min,
            'sweeps': [sweep(config, name, values, change, args)
                       for name, values, change in SWEEPS],
            'check': time_checks(config, args)}


def print_table(payload):
    """Print each sweep, its exponents, and the check timing."""
    print(f"pso plan of the paper's task, winding {payload['winding']}, {payload['runs']} seeds; "
          f"T_min {payload['t_min_s']:g} s in the T-width sweep")
    for s in payload['sweeps']:
        name = s['parameter']
        print(f"\n{name:>10} {'median ms':>10} {'p90 ms':>8} {'cpu ms':>7} {'evals':>7} "
              f"{'us/eval':>8} "
              f"{'feasible':>9} {'worst T s':>10}")
        for r in s['rows']:
            worst = 'none' if r['T_worst'] is None else f"{r['T_worst']:.6f}"
            print(f"{r[name]:10g} {r['median_ms']:10.1f} {r['p90_ms']:8.1f} {r['cpu_ms']:7.1f} "
                  f"{r['evaluations']:7.0f} {r['us_per_evaluation']:8.1f} "
                  f"{r['feasible_runs']:>5}/{payload['runs']:<3} {worst:>10}")
        e = s['exponents']
        print(f"exponents: time ~ {name}^{e['median_ms']:.2f}, cpu ~ {name}^{e['cpu_ms']:.2f}, "
              f"evaluations ~ "
              f"{name}^{e['evaluations']:.2f}, time/evaluation ~ {name}^"
              f"{e['us_per_evaluation']:.2f}")
    c = payload['check']
    print(f"\none check of B trajectories (checker precision: {c['precision']})")
    print(' '.join(f"B={r['batch']}: {r['median_ms']:.2f} ms" for r in c['rows']))
    print(f"fit t = a + b B: a = {c['call_overhead_ms']:.2f} ms per call, "
          f"b = {c['per_trajectory_us']:.1f} us per trajectory (break-even B = "
          f"{c['break_even_batch']:.0f}); log-log exponent {c['exponent']:.2f}")


def main():
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=10, help='seeds per setting')
    parser.add_argument('--repeats', type=int, default=7, help='timings per check batch')
    parser.add_argument('--winding', default='any', choices=('exact', 'any'))
    parser.add_argument('--t-min', type=float, default=5.0,
                        help='fixed T_min of the T-width sweep [s]')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    output(args, run(args), print_table)


if __name__ == '__main__':
    main()
