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
Batch throughput: plans per second over many random reachable goals.

Goals are drawn with a seeded generator (``--seed``): x and y uniform inside
the joint ranges shrunk by ``--margin`` on every side, theta uniform in
[-pi, pi); the start is the configured one and the winding the configured
one. Each goal is planned with ``--method`` (default ``pso``) and its own
seeded generator; the wall time of every ``Planner.plan`` call is measured
(after one warm-up plan), and so is the process CPU time of the batch.
Goals the planner rejects (an error, or a pose outside the joint ranges)
and goals with no feasible T are counted, not dropped from the throughput.
``--runs`` repeats the whole batch (same goals, other plan seeds).

    python bench/bench_batch.py [--goals 1000] [--runs 1] [--seed 0]
        [--margin 0.2] [--method pso] [--json]
"""

import argparse
import math
import time

from _common import default_planner, median_p90_ms, output
import numpy as np

from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.result import Method, Status

OUTCOMES = ('feasible', 'infeasible', 'rejected')


def random_goals(config, count, margin, seed):
    """``count`` goal poses inside the joint ranges (less ``margin``), random angles."""
    rng = np.random.default_rng(seed)
    lo = np.asarray(config.limits.position_min, dtype=float) + margin
    hi = np.asarray(config.limits.position_max, dtype=float) - margin
    xy = rng.uniform(lo, hi, size=(count, 2))
    theta = rng.uniform(-math.pi, math.pi, size=count)
    return [Pose2D(float(x), float(y), float(t)) for (x, y), t in zip(xy, theta)]


def plan_one(planner, goal, method, seed):
    """Plan one goal; return its outcome, wall time [s] and evaluations."""
    started = time.perf_counter()
    try:
        result = planner.plan(planner.config.start, goal, method=method,
                              rng=np.random.default_rng(seed)).result
    except ValueError:
        return 'rejected', time.perf_counter() - started, 0
    wall = time.perf_counter() - started
    if result.feasible:
        return 'feasible', wall, result.evaluations
    if result.status is Status.INFEASIBLE and result.evaluations == 0:
        return 'rejected', wall, 0
    return 'infeasible', wall, result.evaluations


def run_batch(planner, goals, method, run):
    """Plan every goal once; return the per-goal records and the batch's wall time."""
    started, cpu = time.perf_counter(), time.process_time()
    records = [plan_one(planner, goal, method, [run, i]) for i, goal in enumerate(goals)]
    return records, time.perf_counter() - started, time.process_time() - cpu


def summarise_run(records, wall_s, cpu_s):
    """Throughput and latency of one batch."""
    times = [t for outcome, t, _ in records]
    median, p90 = median_p90_ms(times)
    counts = {o: sum(1 for r in records if r[0] == o) for o in OUTCOMES}
    return {'goals': len(records), 'wall_s': wall_s, 'cpu_s': cpu_s,
            'plans_per_s': len(records) / wall_s,
            'median_ms': median, 'p90_ms': p90, **counts}


def by_outcome(records):
    """Latency and evaluations per outcome, over every run."""
    rows = []
    for name in OUTCOMES:
        picked = [r for r in records if r[0] == name]
        if not picked:
            continue
        median, p90 = median_p90_ms([t for _, t, _ in picked])
        rows.append({'outcome': name, 'count': len(picked), 'median_ms': median,
                     'p90_ms': p90, 'median_evaluations': int(np.median([e for *_, e in picked]))})
    return rows


def run(args):
    """Plan the batch ``--runs`` times."""
    planner = default_planner()
    config = planner.config
    goals = random_goals(config, args.goals, args.margin, args.seed)
    method = Method(args.method)
    planner.plan(config.start, config.goal, method=method)  # warm-up
    runs, everything = [], []
    for r in range(args.runs):
        records, wall, cpu = run_batch(planner, goals, method, r)
        runs.append(summarise_run(records, wall, cpu))
        everything.extend(records)
    return {'goals': args.goals, 'seed': args.seed, 'margin_m': args.margin,
            'method': method.value, 'winding': config.winding.value, 'runs': runs,
            'by_outcome': by_outcome(everything)}


def print_table(payload):
    """Print one row per run, then latency per outcome."""
    print(f"{payload['goals']} goals (seed {payload['seed']}, margin {payload['margin_m']:g} m), "
          f"method {payload['method']}, winding {payload['winding']}")
    print(f"{'run':>3} {'plans/s':>8} {'median ms':>10} {'p90 ms':>8} {'feasible':>9} "
          f"{'infeasible':>11} {'rejected':>9} {'wall s':>7} {'cpu s':>6}")
    for i, r in enumerate(payload['runs']):
        print(f"{i:3d} {r['plans_per_s']:8.1f} {r['median_ms']:10.1f} {r['p90_ms']:8.1f} "
              f"{r['feasible']:9d} {r['infeasible']:11d} {r['rejected']:9d} {r['wall_s']:7.1f} "
              f"{r['cpu_s']:6.1f}")
    print(f"\n{'outcome':10} {'count':>6} {'median ms':>10} {'p90 ms':>8} {'median evals':>13}")
    for r in payload['by_outcome']:
        print(f"{r['outcome']:10} {r['count']:6d} {r['median_ms']:10.1f} {r['p90_ms']:8.1f} "
              f"{r['median_evaluations']:13d}")


def main():
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--goals', type=int, default=1000)
    parser.add_argument('--runs', type=int, default=1, help='repeats of the whole batch')
    parser.add_argument('--seed', type=int, default=0, help='seed of the goals')
    parser.add_argument('--margin', type=float, default=0.2,
                        help='distance of the goals from the joint-range ends [m]')
    parser.add_argument('--method', default=Method.PSO.value,
                        choices=[m.value for m in Method])
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args()
    output(args, run(args), print_table)


if __name__ == '__main__':
    main()
