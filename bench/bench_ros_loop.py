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
Benchmark of the ROS loop: controller timing and goal-to-reference latency.

Every node is a separate process (``python -m xr_planner_ros.nodes.<name>``
with ``config/ppr.yaml``) talking over real DDS on loopback, in a domain of
its own. Measures, in one run,

* the controller's achieved rate and period jitter in wall time at 200, 500
  and 1000 Hz, with the plant in wall mode at the same rate: inter-arrival
  times of ``controller/commands`` taken with ``time.perf_counter`` in a
  subscriber here, the same from the publisher's DDS source timestamps, and
  the controller's own figures from ``/diagnostics``. The controller is idle
  (no reference, zero force): this times the loop, not the control law;
* a baseline: a plain-Python loop sleeping until each next deadline at the
  same rates, in a child process, to show how much jitter is the machine's;
* the latency from publishing a ``goal`` to receiving its ``reference``,
  with the planner and a plant at rest (no controller), beside the planner's
  own solve time from ``/diagnostics``.

Prints a table, or one JSON object with ``--json``. Takes about 70 s.

Usage::

    python bench/bench_ros_loop.py [--json] [--duration SCALE] [--domain-id ID]
"""

import argparse
from contextlib import contextmanager
from dataclasses import asdict, dataclass
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose2D
import numpy as np
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import parameter_value_to_python
from rclpy.utilities import get_rmw_implementation_identifier
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
from xr_planner_ros.core.loop_timing import LoopSummary, LoopTimer, summarise_periods
from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.demo_processes import stop_processes
from xr_planner_ros.nodes.qos import COMMAND_QOS, DIAGNOSTICS_QOS, GOAL_QOS, REFERENCE_QOS

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
CONFIG = PACKAGE_ROOT / 'config' / 'ppr.yaml'
DEFAULT_DOMAIN_ID = 42
MAX_DOMAIN_ID = 232
RATES_HZ = (200.0, 500.0, 1000.0)
CONTROLLER_SECONDS = 8.0
SLEEP_SECONDS = 5.0
WARMUP_S = 1.0
GOAL_COUNT = 10
# The paper's goal (Eq. 29) and a second one, alternated. The second is
# (1.2, 1.8, 0.5 rad), but with ``passive_winding: exact`` the link can only
# reach it one turn lower, so its angle is given as 0.5 - 2 pi (same pose).
GOALS = ((1.5, 2.0, 0.785398), (1.2, 1.8, 0.5 - 2.0 * math.pi))
STARTUP_TIMEOUT_S = 60.0
GOAL_TIMEOUT_S = 60.0
DIAGNOSTICS_TIMEOUT_S = 5.0
STATE_SETTLE_S = 0.5
SPIN_STEP_S = 0.01
LIVENESS_PERIOD_S = 0.2
LOG_TAIL_CHARS = 2000
MS_PER_S = 1e3
LATENCY_PERCENTILE = 90
CONTROLLER_SUFFIX = ': controller'
PLANNER_SUFFIX = ': planner'
IDLE_NOTE = ('controller idle (no reference: zero force); this times the loop, '
             'not the control law')
SLEEP_CHILD_FLAG = '--sleep-child'


@dataclass(frozen=True)
class ControllerResult:
    """
    Timing of ``controller/commands`` at one rate.

    Attributes
    ----------
    rate_hz : float
        Configured controller and plant rate.
    received : LoopSummary
        Inter-arrival times at the subscriber here (``time.perf_counter``).
    publisher : LoopSummary
        Periods between the DDS source timestamps of the same messages.
    controller : LoopSummary
        The controller's own loop figures from ``/diagnostics``.
    controller_mode : str
        The controller's mode (``idle`` expected).
    lost : int
        Gaps in the publication sequence numbers within the window.

    """

    rate_hz: float
    received: LoopSummary
    publisher: LoopSummary
    controller: LoopSummary
    controller_mode: str
    lost: int


@dataclass(frozen=True)
class SleepResult:
    """Periods of a plain-Python sleep-until-deadline loop at one rate."""

    rate_hz: float
    periods: LoopSummary


@dataclass(frozen=True)
class Spread:
    """Median, 90th percentile and maximum of a handful of samples [ms]."""

    median_ms: float
    p90_ms: float
    max_ms: float


@dataclass(frozen=True)
class GoalSample:
    """
    One goal: publish-to-answer time and the planner's solve time.

    ``latency_ms`` runs to the reference when ``outcome`` is ``planned``, else
    to the planner's ``/diagnostics`` saying why there is none.
    """

    goal: tuple
    outcome: str
    latency_ms: float
    solve_ms: float
    motion_time_s: float
    reference_points: int


@dataclass(frozen=True)
class LatencyResult:
    """Goal-to-reference latency over the planned goals, and the solve time beside it."""

    goals: int
    failed: int
    latency: Spread
    solve: Spread
    overhead: Spread
    samples: list


@dataclass(frozen=True)
class BenchResult:
    """All figures of one benchmark run."""

    rmw: str
    domain_id: int
    cpus: int
    duration_scale: float
    note: str
    controller: list
    sleep_baseline: list
    latency: LatencyResult
    elapsed_s: float
    load_average_start: float
    load_average_end: float


def isolate_ros(domain_id):
    """Keep ROS on loopback in domain ``domain_id`` (inherited by every child)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['PYTHONUNBUFFERED'] = '1'


def node_command(name, overrides=()):
    """Command line of one node process with ``-p NAME:=VALUE`` overrides."""
    command = [sys.executable, '-m', f'xr_planner_ros.nodes.{name}', '--ros-args',
               '--params-file', str(CONFIG)]
    for item in overrides:
        command += ['-p', item]
    return command


def rate_overrides(name, rate_hz):
    """
    Override the rate of ``name`` (``controller`` or ``plant``).

    Node-scoped (``NODE:PARAM:=VALUE``): a plain ``-p PARAM:=VALUE`` is a
    ``/**`` override, which the parameter file's own section for the node
    shadows.
    """
    return (f'{name}:{rate_parameter(name)}:={float(rate_hz)}',)


def rate_parameter(name):
    """Name of the rate parameter of node ``name``."""
    return f'{name}.rate_hz'


@contextmanager
def running(nodes, log_dir):
    """Run ``{name: overrides}`` as node processes; SIGINT, then kill, on exit."""
    processes = {}
    try:
        for name, overrides in nodes.items():
            with open(Path(log_dir) / f'{name}.log', 'w', encoding='utf-8') as log:
                processes[name] = subprocess.Popen(node_command(name, overrides), stdout=log,
                                                   stderr=subprocess.STDOUT)
        yield processes
    finally:
        stop_processes(processes)


def log_tail(log_dir, name):
    """Return the end of a node's log."""
    path = Path(log_dir) / f'{name}.log'
    return path.read_text(encoding='utf-8', errors='replace')[-LOG_TAIL_CHARS:] \
        if path.exists() else ''


def check_alive(processes, log_dir):
    """Raise if a node process has exited."""
    for name, process in processes.items():
        if process.poll() is not None:
            raise RuntimeError(f'node {name} exited with code {process.returncode}:\n'
                               f'{log_tail(log_dir, name)}')


def number(text):
    """Parse a diagnostic value, NaN when it is not a number."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def diagnostic_values(msg, suffix):
    """Return ``{key: value}`` of the last status named ``*suffix``, or None."""
    found = None
    for status in msg.status:
        if status.name.endswith(suffix):
            found = {kv.key: kv.value for kv in status.values}
    return found


def loop_summary_of(values):
    """Rebuild a LoopSummary from the controller's ``loop_*`` diagnostic values."""
    count = number(values.get('loop_count'))
    return LoopSummary(count=int(count) if math.isfinite(count) else 0,
                       rate_hz=number(values.get('loop_rate_hz')),
                       period_p50_ms=number(values.get('loop_period_p50_ms')),
                       period_p99_ms=number(values.get('loop_period_p99_ms')),
                       period_max_ms=number(values.get('loop_period_max_ms')))


class Probe:
    """An in-process node spun in the main thread while children run."""

    def __init__(self, name, log_dir):
        self.node = rclpy.create_node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.log_dir = log_dir

    def spin_until(self, condition, timeout_s, processes, what):
        """Spin until ``condition()`` holds; raise on timeout or a dead node."""
        deadline = time.monotonic() + timeout_s
        next_check = 0.0
        while not condition():
            now = time.monotonic()
            if now > deadline:
                raise TimeoutError(f'timed out after {timeout_s:g} s waiting for {what}')
            if now >= next_check:
                check_alive(processes, self.log_dir)
                next_check = now + LIVENESS_PERIOD_S
            self.executor.spin_once(timeout_sec=SPIN_STEP_S)

    def remote_parameter(self, node_name, name, processes):
        """Ask node ``node_name`` for the value of its parameter ``name``."""
        client = self.node.create_client(GetParameters, f'/{node_name}/get_parameters')
        try:
            self.spin_until(client.service_is_ready, STARTUP_TIMEOUT_S, processes,
                            f'the parameters of {node_name}')
            future = client.call_async(GetParameters.Request(names=[name]))
            self.spin_until(future.done, STARTUP_TIMEOUT_S, processes, f'{node_name} {name}')
            return parameter_value_to_python(future.result().values[0])
        finally:
            self.node.destroy_client(client)

    def spin_for(self, seconds, processes):
        """Spin for ``seconds``, checking the nodes are alive."""
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() >= end, seconds + 1.0, processes, 'time')

    def close(self):
        """Destroy the node and its executor."""
        self.executor.shutdown()
        self.node.destroy_node()


class CommandProbe(Probe):
    """Times ``controller/commands`` and keeps the controller's diagnostics."""

    def __init__(self, log_dir):
        super().__init__('bench_command_probe', log_dir)
        self.recording = False
        self.arrivals_s, self.sources_ns, self.sequences = [], [], []
        self.seen = 0
        self.status = None
        self.node.create_subscription(Float64MultiArray, 'controller/commands',
                                      self._on_command, COMMAND_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      DIAGNOSTICS_QOS)

    def _on_command(self, msg, info):
        now = time.perf_counter()
        self.seen += 1
        if self.recording:
            self.arrivals_s.append(now)
            self.sources_ns.append(info['source_timestamp'])
            self.sequences.append(info['publication_sequence_number'])

    def _on_diagnostics(self, msg):
        values = diagnostic_values(msg, CONTROLLER_SUFFIX)
        if values is not None:
            self.status = values

    def lost(self):
        """Messages missing between the first and last sequence number recorded."""
        if len(self.sequences) < 2 or self.sequences[-1] <= self.sequences[0]:
            return 0
        return int(self.sequences[-1] - self.sequences[0] + 1 - len(self.sequences))


def bench_controller(rate_hz, seconds, log_dir):
    """Run plant and controller at ``rate_hz`` and time the commands."""
    probe = CommandProbe(log_dir)
    nodes = {'plant': rate_overrides('plant', rate_hz),
             'controller': rate_overrides('controller', rate_hz)}
    try:
        with running(nodes, log_dir) as processes:
            probe.spin_until(lambda: probe.seen > 0, STARTUP_TIMEOUT_S, processes,
                             'the first command')
            check_rates(probe, rate_hz, processes)
            probe.spin_for(WARMUP_S, processes)
            probe.recording = True
            probe.spin_for(seconds, processes)
            probe.recording, probe.status = False, None
            probe.spin_until(lambda: probe.status is not None, DIAGNOSTICS_TIMEOUT_S,
                             processes, 'controller diagnostics')
    finally:
        probe.close()
    return ControllerResult(
        rate_hz=rate_hz, received=summarise_periods(np.diff(probe.arrivals_s)),
        publisher=summarise_periods(np.diff(probe.sources_ns) / NS_PER_S),
        controller=loop_summary_of(probe.status), controller_mode=probe.status.get('mode', ''),
        lost=probe.lost())


def check_alone(probe, topics, processes):
    """Wait for a publisher on each topic; raise if there is more than one."""
    node = probe.node
    probe.spin_until(lambda: all(node.count_publishers(t) > 0 for t in topics),
                     STARTUP_TIMEOUT_S, processes, f'publishers on {", ".join(topics)}')
    for topic in topics:
        count = node.count_publishers(topic)
        if count > 1:
            raise RuntimeError(f'{count} publishers on {topic}: another run shares domain '
                               f'{os.environ["ROS_DOMAIN_ID"]}? Use --domain-id.')


def check_rates(probe, rate_hz, processes):
    """Raise unless controller and plant really run at ``rate_hz``."""
    check_alone(probe, ('controller/commands', 'joint_states'), processes)
    for name in ('controller', 'plant'):
        actual = probe.remote_parameter(name, rate_parameter(name), processes)
        if actual != rate_hz:
            raise RuntimeError(f'{name} runs at {actual} Hz, not the requested {rate_hz} Hz')


def next_deadline(deadline, period_s, now):
    """Advance by one period, skipping missed ones as an rcl timer does."""
    deadline += period_s
    if deadline <= now:
        deadline += (math.floor((now - deadline) / period_s) + 1) * period_s
    return deadline


def sleep_loop(rate_hz, seconds):
    """Sleep until each next deadline at ``rate_hz``; return the wake-up periods."""
    period_s = 1.0 / rate_hz
    start = time.perf_counter()
    end, deadline = start + seconds, start + period_s
    wakes = [start]
    while wakes[-1] < end:
        delay = deadline - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        wakes.append(time.perf_counter())
        deadline = next_deadline(deadline, period_s, wakes[-1])
    return summarise_periods(np.diff(wakes))


def bench_sleep(rate_hz, seconds):
    """Run :func:`sleep_loop` in a child process and read its summary."""
    process = subprocess.Popen([sys.executable, str(Path(__file__).resolve()),
                                SLEEP_CHILD_FLAG, str(rate_hz), str(seconds)],
                               stdout=subprocess.PIPE, text=True)
    try:
        output, _ = process.communicate(timeout=seconds + STARTUP_TIMEOUT_S)
    finally:
        stop_processes({'sleep': process})
    if process.returncode != 0:
        raise RuntimeError(f'the sleep loop exited with code {process.returncode}')
    return SleepResult(rate_hz, LoopSummary(**json.loads(output.splitlines()[-1])))


class GoalProbe(Probe):
    """Publishes goals and times the references that answer them."""

    def __init__(self, log_dir):
        super().__init__('bench_goal_probe', log_dir)
        self.goal_pub = self.node.create_publisher(Pose2D, 'goal', GOAL_QOS)
        self.reference_at = None
        self.reference_points = 0
        self.planning_seen = False
        self.outcome = None
        self.outcome_at = None
        self.node.create_subscription(JointTrajectory, 'reference', self._on_reference,
                                      REFERENCE_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      DIAGNOSTICS_QOS)

    def _on_reference(self, msg):
        self.reference_at = time.perf_counter()
        self.reference_points = len(msg.points)

    def _on_diagnostics(self, msg):
        values = diagnostic_values(msg, PLANNER_SUFFIX)
        if values is None:
            return
        state = values.get('state')
        if state == 'planning':
            self.planning_seen = True
        elif self.planning_seen and self.outcome is None and state != 'idle':
            self.outcome, self.outcome_at = values, time.perf_counter()

    def ready(self):
        """Tell whether planner and plant are matched with us and each other."""
        node = self.node
        return self.goal_pub.get_subscription_count() > 0 and \
            node.count_publishers('reference') > 0 and \
            node.count_publishers('joint_states') > 0 and \
            node.count_subscribers('joint_states') > 0

    def send(self, goal, processes):
        """Publish one goal and wait for its reference and planner outcome."""
        self.reference_at, self.planning_seen, self.outcome = None, False, None
        x, y, theta = goal
        sent = time.perf_counter()
        self.goal_pub.publish(Pose2D(x=x, y=y, theta=theta))
        self.spin_until(self._answered, GOAL_TIMEOUT_S, processes, f'the answer to {goal}')
        outcome = self.outcome.get('state', '')
        answered = self.reference_at if outcome == 'planned' else self.outcome_at
        return GoalSample(goal=goal, outcome=outcome,
                          latency_ms=MS_PER_S * (answered - sent),
                          solve_ms=MS_PER_S * number(self.outcome.get('solve_time_s')),
                          motion_time_s=number(self.outcome.get('T')),
                          reference_points=self.reference_points)

    def _answered(self):
        if self.outcome is None:
            return False
        if self.outcome.get('state') != 'planned':
            self.node.get_logger().warn(f"planner {self.outcome.get('state')}: "
                                        f"{self.outcome.get('reason')}")
            return True
        return self.reference_at is not None


def spread(values_ms):
    """Median, 90th percentile and maximum of ``values_ms``."""
    values = np.asarray(values_ms, dtype=float)
    if values.size == 0:
        return Spread(math.nan, math.nan, math.nan)
    return Spread(float(np.median(values)), float(np.percentile(values, LATENCY_PERCENTILE)),
                  float(values.max()))


def bench_latency(goal_count, log_dir):
    """Send ``goal_count`` alternating goals to the planner and time the references."""
    probe = GoalProbe(log_dir)
    try:
        with running({'plant': (), 'planner': ()}, log_dir) as processes:
            probe.spin_until(probe.ready, STARTUP_TIMEOUT_S, processes, 'planner and plant')
            probe.spin_for(STATE_SETTLE_S, processes)
            check_alone(probe, ('reference', 'joint_states'), processes)
            samples = [probe.send(GOALS[i % len(GOALS)], processes)
                       for i in range(goal_count)]
    finally:
        probe.close()
    planned = [s for s in samples if s.outcome == 'planned']
    latency = [s.latency_ms for s in planned]
    solve = [s.solve_ms for s in planned]
    return LatencyResult(goals=goal_count, failed=goal_count - len(planned),
                         latency=spread(latency), solve=spread(solve),
                         overhead=spread(np.subtract(latency, solve)), samples=samples)


def run(duration_scale, domain_id):
    """Run every measurement; node logs go to a temporary folder."""
    began, load_start = time.perf_counter(), os.getloadavg()[0]
    isolate_ros(domain_id)
    sleeps = [bench_sleep(rate, SLEEP_SECONDS * duration_scale) for rate in RATES_HZ]
    rclpy.init()
    try:
        with tempfile.TemporaryDirectory(prefix='bench_ros_loop_') as log_dir:
            controllers = [bench_controller(rate, CONTROLLER_SECONDS * duration_scale, log_dir)
                           for rate in RATES_HZ]
            latency = bench_latency(GOAL_COUNT, log_dir)
        rmw = get_rmw_implementation_identifier()
    finally:
        rclpy.try_shutdown()
    return BenchResult(rmw=rmw, domain_id=domain_id, cpus=os.cpu_count(),
                       duration_scale=duration_scale, note=IDLE_NOTE, controller=controllers,
                       sleep_baseline=sleeps, latency=latency,
                       elapsed_s=time.perf_counter() - began, load_average_start=load_start,
                       load_average_end=os.getloadavg()[0])


def loop_row(rate_hz, source, summary, extra=''):
    """One row of the loop-timing table."""
    return (f'{rate_hz:>6g}  {source:<28} {summary.rate_hz:>9.1f} {summary.period_p50_ms:>8.3f} '
            f'{summary.period_p99_ms:>8.3f} {summary.period_max_ms:>8.2f} {summary.count:>7d}'
            f'  {extra}')


def loop_table(result):
    """Loop-timing rows: controller views and the sleep baseline, per rate."""
    lines = [f'{"Hz":>6}  {"measured by":<28} {"rate Hz":>9} {"p50 ms":>8} {"p99 ms":>8} '
             f'{"max ms":>8} {"periods":>7}']
    for ctrl, sleep in zip(result.controller, result.sleep_baseline):
        lines += [loop_row(ctrl.rate_hz, 'subscriber perf_counter', ctrl.received,
                           f'lost {ctrl.lost}'),
                  loop_row(ctrl.rate_hz, 'publisher source stamps', ctrl.publisher),
                  loop_row(ctrl.rate_hz, 'controller /diagnostics', ctrl.controller,
                           f'mode {ctrl.controller_mode}'),
                  loop_row(sleep.rate_hz, 'plain sleep baseline', sleep.periods), '']
    return lines


def latency_table(latency):
    """Goal-to-reference rows."""
    points = sorted({s.reference_points for s in latency.samples if s.outcome == 'planned'})
    lines = [f'{"":<34} {"median":>8} {"p90":>8} {"max":>8}']
    for name, value in (('goal -> reference latency [ms]', latency.latency),
                        ('planner solve_time_s [ms]', latency.solve),
                        ('latency - solve [ms]', latency.overhead)):
        lines.append(f'{name:<34} {value.median_ms:>8.1f} {value.p90_ms:>8.1f} '
                     f'{value.max_ms:>8.1f}')
    lines.append(f'reference points per message: {", ".join(map(str, points))}')
    lines.append('per goal [ms]: ' + ' '.join(f'{s.latency_ms:.0f}' for s in latency.samples))
    lines.append(f'goals the planner did not plan: {latency.failed}')
    return lines


def table(result):
    """Human-readable report of a result."""
    seconds = CONTROLLER_SECONDS * result.duration_scale
    lines = [f'ROS loop benchmark ({result.rmw}, domain {result.domain_id}, loopback, '
             f'{result.cpus} CPUs, {result.elapsed_s:.0f} s)',
             f'load average (1 min) at start {result.load_average_start:.2f}, '
             f'at end {result.load_average_end:.2f}', '',
             f'Controller loop in wall time, plant in wall mode at the same rate, '
             f'{seconds:g} s per rate', f'  {result.note}',
             f'  sleep baseline: {SLEEP_SECONDS * result.duration_scale:g} s per rate, '
             'child process, missed deadlines skipped like an rcl timer',
             f'  controller /diagnostics: its own rolling window of the last '
             f'{LoopTimer().periods.maxlen} periods, which can reach back to its startup', '']
    lines += loop_table(result)
    lines += [f'Goal -> reference, {result.latency.goals} goals alternating '
              f'{GOALS[0]} / {GOALS[1]}, plant at rest, no controller']
    return '\n'.join(lines + latency_table(result.latency))


def sleep_child(rate_hz, seconds):
    """Child-process entry: run the sleep loop and print its summary as JSON."""
    print(json.dumps(asdict(sleep_loop(float(rate_hz), float(seconds)))))
    return 0


def main(args=None):
    """Run the benchmark and print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--duration', type=float, default=1.0,
                        help=f'scale of every run length (1: {CONTROLLER_SECONDS:g} s per '
                        f'controller rate, {SLEEP_SECONDS:g} s per sleep rate)')
    parser.add_argument('--domain-id', type=int, default=DEFAULT_DOMAIN_ID,
                        help=f'ROS_DOMAIN_ID of the run (default {DEFAULT_DOMAIN_ID})')
    parser.add_argument(SLEEP_CHILD_FLAG, nargs=2, metavar=('HZ', 'SECONDS'),
                        help=argparse.SUPPRESS)
    options = parser.parse_args(args)
    if options.sleep_child:
        return sleep_child(*options.sleep_child)
    if options.duration <= 0:
        parser.error('--duration must be positive')
    if not 0 <= options.domain_id <= MAX_DOMAIN_ID:
        parser.error(f'--domain-id must be in 0..{MAX_DOMAIN_ID}')
    result = run(options.duration, options.domain_id)
    print(json.dumps(asdict(result)) if options.json else table(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
