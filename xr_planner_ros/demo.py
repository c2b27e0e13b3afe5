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
``xr-demo``: the closed-loop demo on a preset's task (the paper's by default), one command.

Starts the planner, controller and plant as separate processes with the
configuration file, publishes the goal, waits until the motion and the
settling time are over, and prints T, the final error and loop statistics
(``--json`` for a JSON summary). Exit codes: 0 goal reached, 1 failure, 2 bad
input (parameter file or ``--set``, refused with one line before any node
starts). ROS traffic is kept on loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``),
and every receiving DDS socket is bound to 127.0.0.1 (the package's Fast DDS
profile; ``--no-loopback-profile`` or ``XR_PLANNER_LOOPBACK_PROFILE=0`` turn the
profile off, see docs/network.md).
"""

import argparse
import json
import math
from pathlib import Path
import sys

from .core.parameter_files import (check_package_parameter_file, did_you_mean, load_planner_config,
                                   parse_override)
from .core.parameter_table import EVERY_NODE_PARAMS, is_ros_parameter, NODE_PARAMS, spec_table
from .cpu_load import CpuLoad, MAX_LIFETIME_S
from .demo_processes import DemoOptions, run_demo, STARTUP_TIMEOUT_S, STOP_TIMEOUT_S
from .goal_sequence import check_switch_fraction, DEFAULT_SWITCH_FRACTION, goal_lines
from .nodes.scheduling import priority_argument
from .resources import default_config_path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def demo_command():
    """Return the command that runs ``xr-demo``: the script beside this Python, else the module."""
    script = Path(sys.executable).with_name('xr-demo')
    if script.exists():
        return [str(script)]
    return [sys.executable, '-c', 'import sys; from xr_planner_ros.demo import main; '
            'sys.exit(main())']


def build_parser():
    """Command-line parser of ``xr-demo``."""
    parser = argparse.ArgumentParser(prog='xr-demo', description=__doc__.split('\n\n')[1])
    parser.add_argument('--config', default=None, help='ROS parameter file '
                        '(default: the installed config/ppr.yaml; the chain presets are '
                        'config/rrr.yaml, prr.yaml, rpr.yaml)')
    parser.add_argument('--goal', nargs=3, type=float, metavar=('X', 'Y', 'THETA_DEG'),
                        action='append', help='goal pose (default: task.goal of the config); '
                        'repeat for a sequence, each goal sent mid-motion of the previous')
    parser.add_argument('--switch-fraction', type=float, default=DEFAULT_SWITCH_FRACTION,
                        help='with several goals: part of the motion in progress after which '
                        'the next goal is sent, in (0, 1) (default %(default)g)')
    parser.add_argument('--load', type=int, default=0, metavar='N',
                        help='run N bounded CPU-burner processes beside the nodes, from 0 to '
                        'the number of CPUs (default 0)')
    timing = parser.add_mutually_exclusive_group()
    timing.add_argument('--lockstep', dest='lockstep', action='store_true', default=True,
                        help='deterministic run on simulated time: the plant steps on each '
                        'command (the default)')
    timing.add_argument('--wall-time', dest='lockstep', action='store_false',
                        help='real-time run: plant and controller on wall-clock timers '
                        '(sensitive to this machine\'s stalls near the singularity)')
    parser.add_argument('--rate', type=float, help='controller and plant rate [Hz]')
    parser.add_argument('--thread-priority', type=priority_argument, metavar='0-99',
                        help='SCHED_FIFO priority of the controller and the plant, as a '
                        "robot's control loop runs (needs the privilege; 0: normal "
                        'scheduling; default: the config\'s thread_priority)')
    parser.add_argument('--mass-scale', type=float, default=1.0,
                        help="plant's masses relative to the controller's model")
    parser.add_argument('--settle', type=float, default=2.0,
                        help='time after T before the final error is taken [s]')
    parser.add_argument('--timeout', type=float, default=180.0, help='wall-time limit [s]')
    parser.add_argument('--tolerance-m', type=float, default=1e-3,
                        help='largest final position error that counts as success [m]')
    parser.add_argument('--tolerance-deg', type=float, default=0.1,
                        help='largest final angle error that counts as success [deg]')
    parser.add_argument('--namespace', default='/xr_demo', help='namespace of the three nodes')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='ROS parameter override for every node (repeatable)')
    parser.add_argument('--out', help='folder for node logs and the bag '
                        '(default: a new temporary one)')
    parser.add_argument('--no-bag', dest='record', action='store_false',
                        help='do not record the run to a bag')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                        help='bag storage (default mcap)')
    parser.add_argument('--no-loopback-profile', dest='loopback_profile', action='store_false',
                        help='do not apply the loopback-only Fast DDS profile: discovery '
                        'range from ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST when unset)')
    parser.add_argument('--json', action='store_true', help='print a JSON summary')
    return parser


def options_from(args):
    """Turn parsed arguments into :class:`DemoOptions`."""
    goals = [(x, y, math.radians(theta_deg)) for x, y, theta_deg in args.goal or ()]
    return DemoOptions(config=str(args.config or default_config_path()),
                       goal=goals[0] if goals else None, next_goals=tuple(goals[1:]),
                       switch_fraction=args.switch_fraction,
                       lockstep=args.lockstep, rate_hz=args.rate, mass_scale=args.mass_scale,
                       thread_priority=args.thread_priority,
                       settle_s=args.settle, timeout_s=args.timeout,
                       namespace=args.namespace, out_dir=args.out,
                       overrides=tuple(args.set), record=args.record, storage=args.storage,
                       loopback_profile=args.loopback_profile)


def summary_text(summary):
    """Human-readable lines of a demo summary."""
    lines = [
        f"T = {summary['T']:.6f} s ({summary['method']}, {summary['mode']})",
        f"final error: {1e3 * summary['final_position_error_m']:.4g} mm, "
        f"{math.degrees(summary['final_angle_error_rad']):.4g} deg",
        f"max tracking error: {1e3 * summary['max_tracking_error_m']:.4g} mm",
        f"controller: {summary['controller_rate_hz']:.1f} Hz, period p50 "
        f"{summary['controller_period_p50_ms']:.3f} ms, p99 "
        f"{summary['controller_period_p99_ms']:.3f} ms, max "
        f"{summary['controller_period_max_ms']:.3f} ms",
    ]
    lines += goal_lines(summary)
    if summary.get('bag'):
        lines.append(f"bag: {summary['bag']}")
    return '\n'.join(lines)


def succeeded(summary, args):
    """Whether the run reached the goal within the tolerances."""
    return (summary.get('error') is None
            and summary['final_position_error_m'] <= args.tolerance_m
            and abs(math.degrees(summary['final_angle_error_rad'])) <= args.tolerance_deg)


def _json_ready(value):
    """Replace NaN and infinities (not valid JSON) by null."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def burner_lifetime_s(timeout_s):
    """Hard lifetime of each ``--load`` burner: the demo's own bound on its run."""
    return min(MAX_LIFETIME_S, max(timeout_s, 0.0) + STARTUP_TIMEOUT_S + STOP_TIMEOUT_S)


def check_input(options):
    """
    Refuse a parameter file or ``--set`` the nodes would refuse, before starting them.

    Raises
    ------
    ValueError
        One line: the file cannot be used (see ``load_planner_config``), or a
        ``--set`` name no node declares, or its value is invalid.

    """
    for pattern in check_package_parameter_file(options.config, options.namespace):
        print(f'xr-demo: warning: section {pattern!r} of {options.config} applies to none of '
              f'the nodes {", ".join(NODE_PARAMS)}', file=sys.stderr)
    load_planner_config(options.config)
    check_switch_fraction(options.switch_fraction)
    table = spec_table(EVERY_NODE_PARAMS)
    for text in options.overrides:
        name, value = parse_override(text)
        if name in table:
            table[name].validate(value)
        elif not is_ros_parameter(name):
            raise ValueError(f'unknown parameter {name!r} in --set{did_you_mean(name, table)}')


def main(argv=None):
    """Entry point of ``xr-demo`` (also ``ros2 run xr_planner_ros demo``)."""
    args = build_parser().parse_args(argv)
    options = options_from(args)
    try:
        check_input(options)
        load = CpuLoad(args.load, burner_lifetime_s(args.timeout))
    except ValueError as exc:
        print(f'xr-demo: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    with load:
        summary = run_demo(options)
    summary['load'] = args.load
    ok = succeeded(summary, args)
    summary['success'] = ok
    if args.json:
        print(json.dumps(_json_ready(summary), indent=2))
    elif summary.get('error'):
        print(f"xr-demo: failed: {summary['error']}", file=sys.stderr)
    else:
        print(summary_text(summary))
        if not ok:
            print('xr-demo: failed: final error above tolerance', file=sys.stderr)
    return EXIT_OK if ok else EXIT_FAILED


if __name__ == '__main__':
    sys.exit(main())
