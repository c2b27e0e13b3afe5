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
URDF chain presets against the PPR: certified T, PSO reliability, planning time.

For config/ppr.yaml and each chain preset (config/rrr.yaml, prr.yaml,
rpr.yaml), in one run: the scan's certified minimum T with its binding
constraint and turns, then PSO (the preset's winding) with seeds
0..runs-1: how many reach the certified T within ``REACHED_TOL``, and the
median and p90 planning time, also relative to the PPR's median.

    python bench/bench_chains.py [--runs 20] [--json]
"""

import argparse
import json
from pathlib import Path
import time

import numpy as np

from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner

CONFIG = Path(__file__).resolve().parents[1] / 'config'
PRESETS = ('ppr', 'rrr', 'prr', 'rpr')
REACHED_TOL = 1e-5
PERCENTILES = (50, 90)


def measure(name, runs):
    """Certify with scan, then time PSO over seeds; return one row."""
    planner = Planner(load_planner_config(CONFIG / f'{name}.yaml'))
    start, goal = planner.config.start, planner.config.goal
    scan = planner.plan(start, goal, method='scan').result
    walls, found = [], []
    for seed in range(runs):
        began = time.perf_counter()
        result = planner.plan(start, goal, rng=np.random.default_rng(seed)).result
        walls.append(time.perf_counter() - began)
        found.append(result.T)
    median, p90 = np.percentile(1e3 * np.array(walls), PERCENTILES)
    gaps = np.abs(np.array(found) - scan.T)
    return {'preset': name, 'winding': planner.config.winding.value, 'T_certified': scan.T,
            'binding': scan.binding_constraint, 'turns': scan.turns,
            'reached': int(np.sum(gaps <= REACHED_TOL)), 'runs': runs,
            'worst_gap_s': float(np.nanmax(gaps)) if np.any(np.isfinite(gaps)) else None,
            'median_ms': float(median), 'p90_ms': float(p90)}


def main():
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    rows = [measure(name, args.runs) for name in PRESETS]
    base = rows[0]['median_ms']
    for row in rows:
        row['median_vs_ppr'] = row['median_ms'] / base
    if args.json:
        print(json.dumps({'runs': args.runs, 'results': rows}, indent=2))
        return
    print(f"{'preset':6} {'winding':7} {'T* [s]':>10} {'binding':14} {'turns':>5} "
          f"{'reached':>8} {'median ms':>10} {'p90 ms':>8} {'vs PPR':>7}")
    for r in rows:
        print(f"{r['preset']:6} {r['winding']:7} {r['T_certified']:10.6f} {r['binding']:14} "
              f"{r['turns']:>+5d} {r['reached']:>4}/{r['runs']:<3} {r['median_ms']:10.1f} "
              f"{r['p90_ms']:8.1f} {r['median_vs_ppr']:7.2f}")


if __name__ == '__main__':
    main()
