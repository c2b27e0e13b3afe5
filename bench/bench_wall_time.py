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
Wall-time benchmark: final pose, recoveries and splices on a busy machine.

Every run is one ``xr-demo --json --wall-time --rate 200 --load 1``: the
three nodes as processes on real DDS (loopback), beside one bounded CPU
burner. Three cases:

* ``paper``: the paper's task in paper mode, ``--runs`` times;
* ``fast``: the same task in fast mode, ``--runs`` times;
* ``sequence``: fast mode, ``--sequences`` seeded random sequences of
  ``--goals`` goals, each sent mid-motion of the previous one
  (``--switch-fraction`` of its duration). Every leg of a sequence is
  feasible in fast mode from rest at the previous goal (checked with the
  core planner before the runs; a goal that is not is drawn again).

Per run: the final position and angle error against the (last) goal, pass
(within ``--tolerance-mm`` and ``--tolerance-deg``), the counts of
``planner/replan_events`` (splices, refused splices, recoveries, failed
recoveries), and the time the motion took beyond the first plan's T (what
recoveries and splices cost). From the bag, at each splice: the largest step
of the commanded force across the switch instant, and the jump of the
centre-of-percussion reference (position, velocity) from the old reference
to the new one at that instant. Prints a table, or one JSON object with
``--json``. The full run takes about 20 minutes; ``--quick`` runs one of
each (a smoke test). The controller and the plant run under ``SCHED_FIFO``
at their ``thread_priority`` (the config's 50, as a robot's control loop
would; normal scheduling, with a warning in their logs, without the
privilege); ``--thread-priority N`` sets it, 0 for normal scheduling.

    python bench/bench_wall_time.py [--runs 10] [--sequences 20] [--goals 3]
                                    [--quick] [--cases paper fast sequence]
                                    [--seed 0] [--json] [--out DIR]
"""

import argparse
from dataclasses import asdict, dataclass, field
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from _common import default_config, default_planner, output
import numpy as np
from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.demo import demo_command
from xr_planner_ros.nodes.scheduling import priority_argument

CASES = ('paper', 'fast', 'sequence')
DEFAULT_RUNS = 10
DEFAULT_SEQUENCES = 20
DEFAULT_GOALS = 3
QUICK_GOALS = 2
RATE_HZ = 200.0
LOAD = 1
NAMESPACE = '/xr_demo'
SETTLE_S = 2.0
DEMO_TIMEOUT_S = 240.0
RUN_TIMEOUT_S = DEMO_TIMEOUT_S + 120.0
DEMO_STOP_TIMEOUT_S = 60.0
DEFAULT_DOMAIN_ID = 46
TOLERANCE_MM = 1.0
TOLERANCE_DEG = 0.1
DEFAULT_SWITCH_FRACTION = 0.5
# Random goals: a box inside the joint range [-1, 3] m and a band of angles.
GOAL_X_RANGE = (0.2, 2.3)
GOAL_Y_RANGE = (0.3, 2.3)
GOAL_THETA_RANGE_DEG = (-60.0, 60.0)
MAX_DRAWS_PER_GOAL = 20
# Commands within this many control periods of a splice count as "at" it.
SPLICE_WINDOW_PERIODS = 2
MS_PER_S = 1e3


@dataclass
class RunResult:
    """Figures of one ``xr-demo`` run."""

    case: str
    index: int
    goals: list
    success: bool = False
    error: str = None
    final_position_error_m: float = math.nan
    final_angle_error_rad: float = math.nan
    T: float = math.nan
    extra_motion_s: float = math.nan
    splices: int = 0
    splices_refused: int = 0
    recoveries: int = 0
    recoveries_failed: int = 0
    goal_outcomes: list = field(default_factory=list)
    max_force_jump_at_splice_n: float = math.nan
    max_force_step_n: float = math.nan
    max_cp_jump_at_splice_m: float = math.nan
    max_cp_velocity_jump_at_splice_mps: float = math.nan
    wall_s: float = math.nan
    load_average: float = math.nan
    bag_error: str = None


def demo_arguments(case, goals, out_dir, args):
    """Arguments of one run's ``xr-demo``."""
    command = demo_command() + ['--json', '--wall-time', '--rate', f'{RATE_HZ:g}',
                                '--load', str(args.load), '--settle', f'{SETTLE_S:g}',
                                '--timeout', f'{DEMO_TIMEOUT_S:g}', '--out', str(out_dir),
                                '--namespace', NAMESPACE,
                                '--tolerance-m', repr(args.tolerance_mm / MS_PER_S),
                                '--tolerance-deg', repr(args.tolerance_deg),
                                '--switch-fraction', repr(args.switch_fraction)]
    if case != 'paper':
        command += ['--set', 'optimizer.mode=fast']
    if args.winding is not None:
        command += ['--set', f'optimizer.passive_winding={args.winding}']
    if args.thread_priority is not None:
        command += ['--thread-priority', str(args.thread_priority)]
    for x, y, theta in goals:
        command += ['--goal', repr(x), repr(y), repr(math.degrees(theta))]
    return command


def ros_environment(domain_id):
    """Return this environment with the bench's domain and loopback-only discovery."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def run_once(case, index, goals, out_dir, args):
    """Run ``xr-demo`` once; return its :class:`RunResult`."""
    result = RunResult(case=case, index=index, goals=[list(g) for g in goals])
    started = time.monotonic()
    try:
        returncode, stdout, stderr = run_demo_process(
            demo_arguments(case, goals, out_dir, args), ros_environment(args.domain_id))
        summary = json.loads(stdout)
    except subprocess.TimeoutExpired:
        result.error = f'xr-demo did not end within {RUN_TIMEOUT_S:g} s'
        return result
    except json.JSONDecodeError:
        result.error = f'xr-demo printed no JSON (exit {returncode}): {stderr.strip()[-300:]}'
        return result
    result.wall_s = time.monotonic() - started
    result.load_average = os.getloadavg()[0]
    fill_from_summary(result, summary)
    if summary.get('bag') and summary.get('error') is None:
        try:
            fill_from_bag(result, summary)
        except Exception as exc:  # noqa: B902 - one unreadable bag must not end the bench
            result.bag_error = f'{type(exc).__name__}: {exc}'
    return result


def run_demo_process(command, env):
    """
    Run one ``xr-demo``; return its exit code, stdout and stderr.

    If this process is interrupted (Ctrl-C, SIGTERM, the run's timeout), the
    demo gets SIGINT and the time to stop its nodes and burners.
    """
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=env)
    try:
        stdout, stderr = process.communicate(timeout=RUN_TIMEOUT_S)
    except BaseException:
        process.send_signal(signal.SIGINT)
        try:
            process.communicate(timeout=DEMO_STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
        raise
    return process.returncode, stdout, stderr


def _exit_on_sigterm(signum, frame):
    sys.exit(f'bench_wall_time: stopped by signal {signum}')


def fill_from_summary(result, summary):
    """Copy the demo summary's figures into ``result``."""
    result.error = summary.get('error')
    result.success = bool(summary.get('success'))
    for key in ('final_position_error_m', 'final_angle_error_rad', 'T'):
        value = summary.get(key)
        setattr(result, key, math.nan if value is None else float(value))
    counts = summary.get('replan_counts') or {}
    result.splices = counts.get('splice', 0)
    result.splices_refused = counts.get('splice_refused', 0)
    result.recoveries = counts.get('recovery', 0)
    result.recoveries_failed = counts.get('recovery_failed', 0)
    result.goal_outcomes = [g['outcome'] for g in summary.get('goals') or ()]


def fill_from_bag(result, summary):
    """Splice jumps and the motion's length, from the run's bag."""
    from xr_planner_ros.bag.run_data import load_run
    references = read_references(summary['bag'])
    if references:
        end_ns = max(reference_end_ns(ref) for ref in references)
        extra_ns = end_ns - references[0].start_ns - round(result.T * NS_PER_S)
        result.extra_motion_s = extra_ns / NS_PER_S
    run = load_run(summary['bag'], NAMESPACE)
    forces = run.commands.forces if run.commands is not None else np.zeros((0, 2))
    steps = np.abs(np.diff(forces, axis=0)).max(axis=1) if len(forces) > 1 else np.zeros(0)
    result.max_force_step_n = float(steps.max()) if steps.size else math.nan
    splice_stamps = [event['stamp_ns'] for event in summary.get('replan_events') or ()
                     if event['name'] == 'splice']
    if not splice_stamps:
        return
    K = default_planner().robot.K
    force_jumps, cp_jumps, cp_velocity_jumps = [], [], []
    for stamp in splice_stamps:
        force_jumps.append(force_jump(run.commands, steps, stamp))
        jump = reference_jump(references, stamp, K)
        if jump is not None:
            cp_jumps.append(jump[0])
            cp_velocity_jumps.append(jump[1])
    result.max_force_jump_at_splice_n = _max_or_nan(force_jumps)
    result.max_cp_jump_at_splice_m = _max_or_nan(cp_jumps)
    result.max_cp_velocity_jump_at_splice_mps = _max_or_nan(cp_velocity_jumps)


def _max_or_nan(values):
    values = [v for v in values if math.isfinite(v)]
    return float(max(values)) if values else math.nan


def read_references(bag):
    """Every ``reference`` message of the bag, as received references, in bag order."""
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import JointTrajectory
    from xr_planner_ros.bag.storage import BagSource
    from xr_planner_ros.demo_processes import demo_robot
    from xr_planner_ros.nodes.conversions import reference_from_message
    robot = demo_robot(default_config())
    topic = f'{NAMESPACE}/reference'
    with BagSource(bag) as source:
        return [reference_from_message(deserialize_message(m.data, JointTrajectory), robot)
                for m in source.messages([topic])]


def reference_end_ns(received):
    """Stamp at which a received reference ends."""
    return received.start_ns + int(round(received.reference.duration * NS_PER_S))


def force_jump(commands, steps, stamp_ns):
    """Largest per-step change of a force component within a few periods of a splice."""
    if commands is None or not steps.size:
        return math.nan
    window_ns = SPLICE_WINDOW_PERIODS * NS_PER_S / RATE_HZ
    # steps[i] is the change from command i to command i + 1.
    near = np.abs(commands.stamps_ns[1:] - stamp_ns) <= window_ns
    return float(steps[near].max()) if near.any() else math.nan


def cp_state(reference, t, K):
    """Centre-of-percussion position and velocity of a reference at time ``t``."""
    state = reference.at(t)
    x, y, theta = state.value[:3]
    xd, yd, theta_d = state.rate[:3]
    position = np.array([x + K * math.cos(theta), y + K * math.sin(theta)])
    velocity = np.array([xd - K * math.sin(theta) * theta_d, yd + K * math.cos(theta) * theta_d])
    return position, velocity


def reference_jump(references, stamp_ns, K):
    """
    CP position and velocity jump from the old to the new reference at a splice.

    The new reference is the first one starting at or after the splice
    instant (less one control period); the old one is the one before it.
    Returns None if either is missing.
    """
    slack_ns = NS_PER_S / RATE_HZ
    later = [i for i, ref in enumerate(references) if ref.start_ns >= stamp_ns - slack_ns]
    if not later or later[0] == 0:
        return None
    new, old = references[later[0]], references[later[0] - 1]
    t_old = (stamp_ns - old.start_ns) / NS_PER_S
    t_new = max(0.0, (stamp_ns - new.start_ns) / NS_PER_S)
    p_old, v_old = cp_state(old.reference, min(t_old, old.reference.duration), K)
    p_new, v_new = cp_state(new.reference, t_new, K)
    return float(np.linalg.norm(p_new - p_old)), float(np.linalg.norm(v_new - v_old))


def draw_sequences(count, goals_per_sequence, seed, winding=None):
    """
    Seeded random goal sequences whose every leg is feasible from rest (fast mode).

    Returns a list of ``count`` lists of ``(x, y, theta_rad)``.
    """
    config = default_config()
    planner = default_planner(config)
    pose = type(config.start)
    rng = np.random.default_rng(seed)
    sequences = []
    for _ in range(count):
        previous, sequence = config.start, []
        for _ in range(goals_per_sequence):
            goal = draw_goal(planner, pose, previous, rng, winding)
            sequence.append((goal.x, goal.y, goal.theta))
            previous = goal
        sequences.append(sequence)
    return sequences


def saved_sequences(path, count):
    """Return the first ``count`` goal sequences of a ``--save`` file."""
    sequences = json.loads(Path(path).read_text(encoding='utf-8'))['sequences'][:count]
    return [[tuple(goal) for goal in sequence] for sequence in sequences]


def draw_goal(planner, pose, previous, rng, winding=None):
    """Draw goals until one is feasible in fast mode from rest at ``previous``."""
    for _ in range(MAX_DRAWS_PER_GOAL):
        goal = pose(float(rng.uniform(*GOAL_X_RANGE)), float(rng.uniform(*GOAL_Y_RANGE)),
                    math.radians(float(rng.uniform(*GOAL_THETA_RANGE_DEG))))
        if planner.plan(previous, goal, mode='fast', winding=winding).result.feasible:
            return goal
    raise RuntimeError(f'no feasible goal in {MAX_DRAWS_PER_GOAL} draws from {previous}')


def run_case(case, jobs, out_root, args):
    """Run every job of a case; return the results."""
    results = []
    for index, goals in enumerate(jobs):
        out_dir = Path(out_root) / f'{case}_{index:02d}'
        results.append(run_once(case, index, goals, out_dir, args))
        if not args.json:
            print_run(results[-1], args.tolerance_mm, args.tolerance_deg)
    return results


def passed(result, tolerance_mm, tolerance_deg):
    """Whether a run ended within the tolerances of its last goal."""
    return (result.error is None and result.final_position_error_m * MS_PER_S <= tolerance_mm
            and abs(math.degrees(result.final_angle_error_rad)) <= tolerance_deg)


def _stats(values):
    values = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if not values.size:
        return {'median': None, 'max': None}
    return {'median': float(np.median(values)), 'max': float(values.max())}


def case_summary(case, results, tolerance_mm, tolerance_deg):
    """Aggregate figures of one case."""
    recovered = [r.extra_motion_s for r in results if r.recoveries and r.error is None]
    return {
        'case': case, 'runs': len(results),
        'passed': sum(passed(r, tolerance_mm, tolerance_deg) for r in results),
        'errors': sum(r.error is not None for r in results),
        'final_position_error_mm': _stats([1e3 * r.final_position_error_m for r in results]),
        'final_angle_error_deg': _stats([abs(math.degrees(r.final_angle_error_rad))
                                         for r in results]),
        'recoveries_per_run': float(np.mean([r.recoveries for r in results])),
        'recoveries_failed': sum(r.recoveries_failed for r in results),
        'splices': sum(r.splices for r in results),
        'splices_refused': sum(r.splices_refused for r in results),
        'goals_not_spliced': sum(outcome not in ('planned', 'spliced')
                                 for r in results for outcome in r.goal_outcomes[1:]),
        'max_force_jump_at_splice_n': _stats([r.max_force_jump_at_splice_n
                                              for r in results])['max'],
        'max_force_step_n': _stats([r.max_force_step_n for r in results])['max'],
        'max_cp_jump_at_splice_mm': _stats([1e3 * r.max_cp_jump_at_splice_m
                                            for r in results])['max'],
        'max_cp_velocity_jump_at_splice_mm_s': _stats(
            [1e3 * r.max_cp_velocity_jump_at_splice_mps for r in results])['max'],
        'extra_motion_s_with_recovery': _stats(recovered),
        'extra_motion_s': _stats([r.extra_motion_s for r in results]),
        'wall_s': _stats([r.wall_s for r in results]),
        'load_average': _stats([r.load_average for r in results]),
    }


def _fmt(value, scale=1.0, digits=3):
    if value is None or not math.isfinite(value):
        return '-'
    return f'{scale * value:.{digits}g}'


def print_run(r, tolerance_mm, tolerance_deg):
    """Print one run's line."""
    verdict = 'pass' if passed(r, tolerance_mm, tolerance_deg) else 'FAIL'
    angle_deg = abs(math.degrees(r.final_angle_error_rad))
    outcomes = f" goals: {', '.join(r.goal_outcomes)}" if len(r.goal_outcomes) > 1 else ''
    error = f' error: {r.error}' if r.error else ''
    if r.bag_error:
        error += f' bag: {r.bag_error}'
    print(f'{r.case:8} #{r.index:02d} {verdict}  final {_fmt(r.final_position_error_m, 1e3)} mm '
          f'{_fmt(angle_deg)} deg  '
          f'recoveries {r.recoveries}  splices {r.splices}  '
          f'extra {_fmt(r.extra_motion_s)} s  wall {_fmt(r.wall_s)} s  '
          f'load avg {_fmt(r.load_average)}{outcomes}{error}',
          flush=True)


def print_table(payload):
    """Print the comparable table of every case."""
    print(f"\nwall time, {payload['rate_hz']:g} Hz, --load {payload['load']}, "
          f"thread priority {payload.get('thread_priority', 'config')}, seed "
          f"{payload['seed']}, winding {payload.get('winding', 'config')}, pass = within "
          f"{payload['tolerance_mm']:g} mm and "
          f"{payload['tolerance_deg']:g} deg of the (last) goal")
    header = ('| case | runs | pass | final pos. median / max [mm] | final angle median / max '
              '[deg] | recoveries per run | splices (refused) | max force jump at splice '
              '[N] (max step anywhere) | max CP jump at splice [mm, mm/s] | time beyond T '
              'median [s] |')
    print(header)
    print('|' + '---|' * header.count(' | ') + '---|')
    for s in payload['cases']:
        pos, ang = s['final_position_error_mm'], s['final_angle_error_deg']
        print(f"| {s['case']} | {s['runs']} | {s['passed']}/{s['runs']} | "
              f"{_fmt(pos['median'])} / {_fmt(pos['max'])} | {_fmt(ang['median'])} / "
              f"{_fmt(ang['max'])} | {s['recoveries_per_run']:.2g} | {s['splices']} "
              f"({s['splices_refused']}) | {_fmt(s['max_force_jump_at_splice_n'])} "
              f"({_fmt(s['max_force_step_n'])}) | {_fmt(s['max_cp_jump_at_splice_mm'])}, "
              f"{_fmt(s['max_cp_velocity_jump_at_splice_mm_s'])} | "
              f"{_fmt(s['extra_motion_s']['median'])} |")
    loads = [s['load_average']['median'] for s in payload['cases']]
    print('machine load average (1 min) at the end of the runs, median per case: '
          + ', '.join(f"{s['case']} {_fmt(load)}" for s, load in zip(payload['cases'], loads))
          + f' ({os.cpu_count()} CPUs)')
    cost = [s for s in payload['cases'] if s['extra_motion_s_with_recovery']['median']]
    for s in cost:
        print(f"{s['case']}: runs with a recovery took "
              f"{_fmt(s['extra_motion_s_with_recovery']['median'])} s (median, max "
              f"{_fmt(s['extra_motion_s_with_recovery']['max'])} s) beyond the first plan's T")


def json_ready(value):
    """Replace NaN and infinities (not valid JSON) by None, recursively."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def build_parser():
    """Command-line parser of the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=DEFAULT_RUNS, help='runs per mode')
    parser.add_argument('--sequences', type=int, default=DEFAULT_SEQUENCES,
                        help='random goal sequences')
    parser.add_argument('--goals', type=int, default=DEFAULT_GOALS, help='goals per sequence')
    parser.add_argument('--quick', action='store_true',
                        help=f'smoke test: one run per case, one sequence of {QUICK_GOALS} goals')
    parser.add_argument('--cases', nargs='+', choices=CASES, default=list(CASES))
    parser.add_argument('--load', type=int, default=LOAD, help='CPU burners (xr-demo --load)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the goal sequences')
    parser.add_argument('--thread-priority', type=priority_argument, metavar='0-99',
                        help='SCHED_FIFO priority of the controller and the plant (xr-demo '
                        '--thread-priority; default: the config\'s, 50; 0: normal scheduling)')
    parser.add_argument('--winding', choices=('exact', 'any'),
                        help='optimizer.passive_winding of every run (default: the config\'s)')
    parser.add_argument('--switch-fraction', type=float, default=DEFAULT_SWITCH_FRACTION)
    parser.add_argument('--tolerance-mm', type=float, default=TOLERANCE_MM)
    parser.add_argument('--tolerance-deg', type=float, default=TOLERANCE_DEG)
    parser.add_argument('--domain-id', type=int,
                        default=int(os.environ.get('ROS_DOMAIN_ID', DEFAULT_DOMAIN_ID)))
    parser.add_argument('--out', help='folder for the runs\' logs and bags (default: temporary)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--save', help='also write the JSON object to this file')
    parser.add_argument('--sequences-from', metavar='JSON',
                        help="take the goal sequences from an earlier run's --save file "
                        '(the same sequences, no feasibility checks)')
    return parser


def main(argv=None):
    """Entry point."""
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    if args.quick:
        args.runs, args.sequences, args.goals = 1, 1, QUICK_GOALS
    config = default_config()
    task = (config.goal.x, config.goal.y, config.goal.theta)
    out_root = Path(args.out or tempfile.mkdtemp(prefix='bench_wall_time_'))
    jobs = {'paper': [[task]] * args.runs, 'fast': [[task]] * args.runs}
    if 'sequence' in args.cases:
        jobs['sequence'] = (saved_sequences(args.sequences_from, args.sequences)
                            if args.sequences_from else
                            draw_sequences(args.sequences, args.goals, args.seed, args.winding))
    cases = []
    for case in args.cases:
        results = run_case(case, jobs[case], out_root, args)
        cases.append({**case_summary(case, results, args.tolerance_mm, args.tolerance_deg),
                      'results': [asdict(r) for r in results]})
    payload = {'rate_hz': RATE_HZ, 'load': args.load, 'seed': args.seed,
               'thread_priority': ('config' if args.thread_priority is None
                                   else args.thread_priority),
               'winding': args.winding or 'config',
               'tolerance_mm': args.tolerance_mm, 'tolerance_deg': args.tolerance_deg,
               'switch_fraction': args.switch_fraction, 'out': str(out_root),
               'sequences': jobs.get('sequence', []), 'cases': cases}
    payload = json_ready(payload)
    if args.save:
        Path(args.save).write_text(json.dumps(payload, indent=2), encoding='utf-8')
    output(args, payload, print_table)
    return 0


if __name__ == '__main__':
    sys.exit(main())
