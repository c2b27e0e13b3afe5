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
``xr-plan``: plan a minimum-time motion offline, without ROS.

Exit codes: 0 feasible plan, 1 infeasible (a valid answer, with the reason),
2 bad input (a one-line error on stderr).

``--plot DIR`` writes the plan's figures and the comparison figures
(``compare_*.png``): the plan beside the plan of the other mode (same task,
winding and seed; not with ``--T``, which checks a given T instead of
searching) and beside the collocation optimum of ``--optimum FILE`` (a
``bench/collocation.py --save`` file) when given.
"""

import argparse
import csv
import json
import sys

import numpy as np

from .core.parameter_files import check_package_parameter_file, degrees_pose, load_planner_config
from .core.parameter_table import NODE_PARAMS
from .core.result import Method, PlannerMode

CSV_COLUMNS = ('t', 'x', 'y', 'theta', 'x_dot', 'y_dot', 'theta_dot', 'x_ddot', 'y_ddot',
               'theta_ddot', 'f1', 'f2', 'rho', 'cp_x', 'cp_y', 'cp_x_dot', 'cp_y_dot',
               'cp_x_ddot', 'cp_y_ddot', 'xi', 'eta', 'sigma1', 'sigma2', 'passive_residual')
EXIT_FEASIBLE, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2


class OneLineErrorParser(argparse.ArgumentParser):
    """Argument parser whose errors are one line and exit with code 2."""

    def error(self, message):
        """Print ``prog: error: message`` and exit 2."""
        print(f'{self.prog}: error: {message}', file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def build_parser():
    """Command-line parser of ``xr-plan``."""
    parser = OneLineErrorParser(
        prog='xr-plan', description='Minimum-time rest-to-rest plan for the PPR robot or a '
        'planar URDF chain with a passive last joint (robot.urdf_file). '
        'Angles on the command line are in degrees; JSON and CSV use radians.')
    parser.add_argument('--config', help='ROS parameter file (default: built-in values, '
                        'identical to config/ppr.yaml)')
    parser.add_argument('--start', nargs=3, type=float, metavar=('X', 'Y', 'THETA_DEG'))
    parser.add_argument('--goal', nargs=3, type=float, metavar=('X', 'Y', 'THETA_DEG'))
    parser.add_argument('--mode', choices=[m.value for m in PlannerMode],
                        help='paper: T only (default); fast: T, xi and the path shape')
    parser.add_argument('--method', choices=[m.value for m in Method],
                        help='paper-mode search method')
    parser.add_argument('--winding', choices=('exact', 'any'))
    parser.add_argument('--T', type=float, dest='T', help='evaluate this T [s], no search')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='override a parameter by its dotted name (repeatable)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')
    parser.add_argument('--csv', metavar='FILE', help='write the sampled trajectory')
    parser.add_argument('--plot', metavar='DIR', help='write PNG figures (needs matplotlib)')
    parser.add_argument('--optimum', metavar='FILE',
                        help='collocation optimum (JSON of bench/collocation.py --save) to '
                        'add to the comparison figures of --plot')
    return parser


def run(args):
    """Plan as the parsed arguments say; returns ``(plan, planner)``."""
    from .core.planner import Planner
    overrides = list(args.set)
    if args.method:
        overrides.append(f'optimizer.method={args.method}')
    if args.winding:
        overrides.append(f'optimizer.passive_winding={args.winding}')
    if args.mode:
        overrides.append(f'optimizer.mode={args.mode}')
    if args.config:
        for pattern in check_package_parameter_file(args.config):
            print(f'xr-plan: warning: section {pattern!r} of {args.config} applies to none of '
                  f'the nodes {", ".join(NODE_PARAMS)}', file=sys.stderr)
    config = load_planner_config(args.config, overrides)
    start = degrees_pose(args.start) if args.start else config.start
    goal = degrees_pose(args.goal) if args.goal else config.goal
    planner = Planner(config)
    return planner.plan(start, goal, method=args.method, T=args.T), planner


def other_mode_plan(plan, planner):
    """
    Plan the same task, winding and seed in the other mode (paper <-> fast).

    Returns None, with a warning on stderr, when the other mode cannot plan
    the task at all (e.g. paper mode's fixed xi gives rho of opposite signs
    at the ends with gravity).
    """
    other = (PlannerMode.PAPER if plan.result.mode == PlannerMode.FAST.value
             else PlannerMode.FAST)
    try:
        return planner.plan(plan.task.start, plan.task.goal, winding=plan.result.winding,
                            mode=other)
    except ValueError as exc:
        print(f'xr-plan: warning: no {other.value}-mode plan to compare with: {exc}',
              file=sys.stderr)
        return None


def write_figures(args, plan, planner, optima):
    """
    Write the plan's figures, then the comparison figures when there is a reference.

    The references are the other mode's plan (unless ``--T`` fixed the
    time; dropped when infeasible) and the optimum of the plan's winding.
    """
    from . import plan_figures as plots
    optimum = plots.pick_optimum(optima, plan.result.winding) if optima else None
    plots.write_plan_figures(plan, planner, args.plot)
    plans = [plan]
    if args.T is None:
        plans.append(other_mode_plan(plan, planner))
    plans = [p for p in plans if p is not None and np.isfinite(p.result.T)]
    if len(plans) > 1 or optimum is not None:
        plots.write_comparison_figures(plans, args.plot, planner.config.limits.force, optimum)


def result_json(plan):
    """Return the documented JSON document of a plan."""
    doc = plan.result.as_dict()
    task = plan.task
    doc.update({
        'units': {'T': 's', 'angles': 'rad', 'positions': 'm', 'forces': 'N'},
        'start': [task.start.x, task.start.y, task.start.theta],
        'goal': [task.goal.x, task.goal.y, task.goal.theta],
    })
    chain = getattr(plan.robot, 'description', None)
    if chain is not None:
        doc['robot'] = {
            'name': chain.name, 'type': chain.kinds, 'joints': list(plan.robot.joint_names),
            'active_joints': list(plan.robot.active_joint_names),
            'joint_units': list(plan.robot.joint_units),
            'efforts': [f'{label}_{name}' for label, name in
                        zip(plan.robot.effort_labels, plan.robot.active_joint_names)],
            'K': plan.robot.K}
        doc['units']['forces'] = 'N (prismatic), N m (revolute)'
    return doc


def csv_columns(robot):
    """
    CSV header of a robot's plans.

    A URDF chain adds every joint's position, rate and acceleration
    (``joint_<name>``, ``joint_<name>_dot``, ``joint_<name>_ddot``); ``f1``
    and ``f2`` are then its active joints' efforts [N or N m].
    """
    if getattr(robot, 'description', None) is None:
        return CSV_COLUMNS
    names = robot.joint_names
    return CSV_COLUMNS + tuple(f'joint_{n}{suffix}' for suffix in ('', '_dot', '_ddot')
                               for n in names)


def write_csv(path, table, robot=None):
    """Write the sampled trajectory with the documented header."""
    columns = csv_columns(robot)
    parts = [table.t, table.q, table.qd, table.qdd, table.forces, table.rho,
             table.flat[:, 0], table.flat[:, 1], table.flat[:, 2], table.xi, table.eta,
             table.sigma1, table.sigma2, table.passive_residual]
    if columns is not CSV_COLUMNS:
        parts += [table.joints, table.joint_rates, table.joint_accels]
    rows = np.column_stack(parts)
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        writer.writerows(rows.tolist())


def summary_text(plan):
    """Human-readable lines."""
    r = plan.result
    lines = [f'status: {r.status.value}   mode: {r.mode}   method: {r.method}   '
             f'winding: {r.winding}',
             f'T: {r.T:.6f} s   net turns: {r.turns:+d}   binding: {r.binding_constraint}',
             f'evaluations: {r.evaluations}   iterations: {r.iterations}   '
             f'wall time: {1e3 * r.wall_time_s:.1f} ms']
    if r.intervals:
        spans = ', '.join(f'[{a:.6f}, {b:.6f}]' for a, b in r.intervals)
        lines.append(f'feasible intervals of T [s]: {spans}')
    lines.append(r.message)
    return '\n'.join(lines)


def main(argv=None):
    """Entry point of ``xr-plan``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.optimum and not args.plot:
        parser.error('--optimum needs --plot DIR')
    try:
        optima = None
        if args.optimum:
            from . import plan_figures as plots
            optima = plots.load_optima(args.optimum)
        plan, planner = run(args)
        has_trajectory = np.isfinite(plan.result.T)
        if args.csv and has_trajectory:
            write_csv(args.csv, plan.table(), plan.robot)
        if args.plot and has_trajectory:
            write_figures(args, plan, planner, optima)
    except (ValueError, OSError, ImportError) as exc:
        print(f'xr-plan: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(result_json(plan), indent=2))
    else:
        print(summary_text(plan))
    return EXIT_FEASIBLE if plan.result.feasible else EXIT_INFEASIBLE


if __name__ == '__main__':
    sys.exit(main())
