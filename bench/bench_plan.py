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
Planning benchmark: latency and quality of every minimum-time method.

Runs each method on the paper's task (or the task of ``--config``, e.g.
``config/rrr.yaml``) in both winding modes, ``--runs`` times with seeds
0..runs-1, and reports the median and p90 wall time, the trajectory
evaluations, T against the certified optimum of ``scan`` and how many runs
reached it (within ``REACHED_TOL``). ``--json`` prints one JSON object.

    python bench/bench_plan.py [--config FILE] [--runs 20] [--json]
"""

import argparse
import json

import numpy as np

from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.result import Method
from xr_planner_ros.resources import default_config_path

WINDINGS = ('exact', 'any')
PERCENTILES = (50, 90)
REACHED_TOL = 1e-5


def time_method(planner, method, winding, runs):
    """Plan ``runs`` times with seeds 0..runs-1; return the figures."""
    config = planner.config
    walls, evaluations, times = [], [], []
    for seed in range(runs):
        plan = planner.plan(config.start, config.goal, method=method, winding=winding,
                            rng=np.random.default_rng(seed))
        walls.append(plan.result.wall_time_s)
        evaluations.append(plan.result.evaluations)
        times.append(plan.result.T)
    median, p90 = np.percentile(1e3 * np.array(walls), PERCENTILES)
    return {'method': method.value, 'winding': winding, 'median_ms': float(median),
            'p90_ms': float(p90), 'evaluations': int(np.median(evaluations)),
            'T_worst': float(np.nanmax(times)) if np.any(np.isfinite(times)) else None,
            'feasible_runs': int(np.sum(np.isfinite(times))), 'runs': runs, 'T_all': times}


def run(runs, config=None):
    """Benchmark every method in both windings."""
    planner = Planner(load_planner_config(str(config or default_config_path())))
    rows = []
    for winding in WINDINGS:
        optimum = planner.plan(planner.config.start, planner.config.goal, method=Method.SCAN,
                               winding=winding).result.T
        for method in Method:
            row = time_method(planner, method, winding, runs)
            row['T_optimum'] = float(optimum)
            worst = row['T_worst']
            row['T_gap_s'] = None if worst is None else float(worst - optimum)
            row['reached_runs'] = int(np.sum(np.abs(np.array(row.pop('T_all')) - optimum)
                                             <= REACHED_TOL))
            rows.append(row)
    return rows


def print_table(rows):
    """Print the figures as a table."""
    print(f"{'winding':8} {'method':13} {'median ms':>10} {'p90 ms':>8} {'evals':>6} "
          f"{'worst T [s]':>12} {'T - T* [s]':>11} {'feasible':>9} {'reached':>8}")
    for r in rows:
        worst = 'none' if r['T_worst'] is None else f"{r['T_worst']:.6f}"
        gap = '-' if r['T_gap_s'] is None else f"{r['T_gap_s']:.2e}"
        print(f"{r['winding']:8} {r['method']:13} {r['median_ms']:10.1f} {r['p90_ms']:8.1f} "
              f"{r['evaluations']:6d} {worst:>12} {gap:>11} "
              f"{r['feasible_runs']:>4}/{r['runs']} {r['reached_runs']:>4}/{r['runs']}")


def main():
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--config', help='ROS parameter file (default: config/ppr.yaml)')
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    rows = run(args.runs, args.config)
    if args.json:
        print(json.dumps({'runs': args.runs, 'results': rows}, indent=2))
    else:
        print_table(rows)


if __name__ == '__main__':
    main()
