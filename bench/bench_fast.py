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
Benchmark #6: paper mode, fast mode and the physical optimum, per winding.

On the packaged task, for both windings, paper mode (the configured method)
and fast mode plan with seeds ``0..seeds-1``: T and the planning wall time
(the whole ``Planner.plan`` call) are given as medians, with the T range over
the seeds. The collocation optimum ``T_opt`` of the full dynamics
(``collocation.solve_minimum_time``, its default multistart; its time is that
of every IPOPT call) is given twice: ``optimum`` is the physical bound (its
forces may switch the sign of ``rho`` by a jump, bang-bang), ``regular``
adds the condition every flat plan meets (``rho`` keeps one sign, ``|rho| >=
rho_min``), the fair bound for this planner. The ratios are ``T / T_opt`` of
the medians against each.

Per fast plan: the smallest margin ``1 - g`` over the constraints at its T
(``result.margins``; the fast mode keeps ``optimizer.fast.safety_margin``
free), the smallest ``|rho|`` along the plan (``plan.table().rho``) against
that of the paper plan of the same seed (paper mode passes close to the
singularity ``rho = 0``), and the largest ``|f|`` at ``t = 0`` and ``t = T``
(the step the forces make from rest).

    python bench/bench_fast.py [--seeds 5] [--nodes 100] [--json]
"""

import argparse
import time

from _common import default_config, default_planner, output
from collocation import DEFAULT_NODES, solve_minimum_time
import numpy as np

WINDINGS = ('exact', 'any')
MODES = ('paper', 'fast')
OPTIMA = ('optimum', 'regular')
DEFAULT_SEEDS = 5


def timed_plan(planner, config, mode, winding, seed):
    """Plan the packaged task; return the plan and the wall time of the call [s]."""
    started = time.perf_counter()
    plan = planner.plan(config.start, config.goal, mode=mode, winding=winding,
                        rng=np.random.default_rng(seed))
    return plan, time.perf_counter() - started


def plan_row(plan, seconds, seed):
    """Return the figures of one plan."""
    result = plan.result
    row = {'seed': seed, 'T': float(result.T), 'feasible': bool(result.feasible),
           'turns': int(result.turns), 'plan_time_s': seconds,
           'search_time_s': float(result.wall_time_s), 'evaluations': int(result.evaluations)}
    if result.margins:
        binding = min(result.margins, key=result.margins.get)
        row.update(min_margin=float(result.margins[binding]), min_margin_constraint=binding)
    if np.isfinite(result.T):
        table = plan.table()
        row['min_abs_rho'] = float(np.min(np.abs(table.rho)))
        row['end_force'] = float(np.max(np.abs(table.forces[[0, -1]])))
    return row


def mode_summary(rows):
    """Return the medians and the T range of the plans of one mode."""
    T = np.array([r['T'] for r in rows])
    return {'T_median': float(np.median(T)), 'T_min': float(np.min(T)),
            'T_max': float(np.max(T)),
            'plan_time_median_s': float(np.median([r['plan_time_s'] for r in rows])),
            'all_feasible': all(r['feasible'] for r in rows), 'plans': rows}


def bench_winding(planner, config, winding, seeds, nodes):
    """Run both modes over the seeds and the collocation optimum of one winding."""
    modes = {}
    for mode in MODES:
        rows = [plan_row(*timed_plan(planner, config, mode, winding, seed), seed)
                for seed in range(seeds)]
        modes[mode] = mode_summary(rows)
    optima = {name: _optimum(solve_minimum_time(config, winding, nodes=nodes,
                                                regular=name == 'regular'), nodes)
              for name in OPTIMA}
    for summary in modes.values():
        summary['ratio_to'] = {name: summary['T_median'] / opt['T'] if opt['T'] else None
                               for name, opt in optima.items()}
    paper_rho = {r['seed']: r.get('min_abs_rho') for r in modes['paper']['plans']}
    for row in modes['fast']['plans']:
        row['paper_min_abs_rho'] = paper_rho[row['seed']]
    return {'winding': winding, 'modes': modes, 'optima': optima}


def _optimum(result, nodes):
    """Return the figures of one collocation optimum."""
    return {'T': float(result.T) if result.success else None, 'success': bool(result.success),
            'turns': result.turns, 'status': result.status,
            'solve_time_s': result.solve_time_s, 'attempts': result.attempts, 'nodes': nodes}


def print_table(payload):
    """Print the per-mode summary, then the per-seed figures of the fast plans."""
    print(f"{payload['seeds']} seed(s); fast safety margin {payload['fast_safety_margin']:g}; "
          f"collocation {payload['nodes']} nodes")
    print(f"{'winding':8} {'mode':8} {'T med [s]':>10} {'T range [s]':>17} "
          f"{'time med [s]':>12} {'T/T_opt':>8} {'T/T_reg':>8}")
    for entry in payload['results']:
        for mode, s in entry['modes'].items():
            spread = f"{s['T_min']:.4f}-{s['T_max']:.4f}"
            ratios = [_fmt(s['ratio_to'][name], '8.2f') for name in OPTIMA]
            print(f"{entry['winding']:8} {mode:8} {s['T_median']:10.4f} {spread:>17} "
                  f"{s['plan_time_median_s']:12.3f} {ratios[0]} {ratios[1]}")
        for name, opt in entry['optima'].items():
            print(f"{entry['winding']:8} {name:8} {_fmt(opt['T'], '10.4f')} "
                  f"{'k=' + str(opt['turns']):>17} {opt['solve_time_s']:12.3f} "
                  f"{'':17} {opt['status']}")
    print()
    print(f"{'fast plan':14} {'T [s]':>7} {'k':>3} {'min margin':>10} {'(constraint)':16} "
          f"{'min|rho| fast':>13} {'paper':>9} {'|f| ends':>8}")
    for entry in payload['results']:
        for r in entry['modes']['fast']['plans']:
            print(f"{entry['winding']:8} s={r['seed']:<3d} {r['T']:7.4f} {r['turns']:+3d} "
                  f"{r['min_margin']:10.4f} {r['min_margin_constraint']:16} "
                  f"{r['min_abs_rho']:13.3e} {r['paper_min_abs_rho']:9.2e} "
                  f"{r['end_force']:8.1f}")


def _fmt(value, spec):
    """Format a number, or '-' (right-aligned to the width of ``spec``) for None."""
    return format(value, spec) if value is not None else format('-', '>' + spec.split('.')[0])


def main(argv=None):
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=DEFAULT_SEEDS)
    parser.add_argument('--nodes', type=int, default=DEFAULT_NODES,
                        help='collocation intervals')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args(argv)
    config = default_config()
    planner = default_planner(config)
    results = [bench_winding(planner, config, winding, args.seeds, args.nodes)
               for winding in WINDINGS]
    payload = {'seeds': args.seeds, 'nodes': args.nodes,
               'paper_method': config.optimizer.method.value,
               'fast_safety_margin': config.fast.safety_margin, 'results': results}
    output(args, payload, print_table)


if __name__ == '__main__':
    main()
