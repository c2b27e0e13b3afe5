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
Tests of the planner node's solvers, without ROS.

A child process plans what the core plans, cancels, reports bad input, and
survives a killed child.
"""

import os
import threading
import time

import numpy as np
import pytest

from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.nodes.plan_process import InlineSolver, ProcessSolver
from xr_planner_ros.resources import default_config_path

# A scan of the whole T range takes long enough to be cancelled while it runs.
SLOW_METHOD = 'scan'
CANCEL_AFTER_S = 0.05
CANCEL_WITHIN_S = 2.0
# A child whose parent died stops at its next check, then finds no parent.
ORPHAN_EXIT_S = 5.0
# A child that has used this much CPU time on a job is computing it (its
# imports are done by a first, short job).
BUSY_CPU_S = 0.2
BUSY_TIMEOUT_S = 60.0
POLL_S = 0.01


@pytest.fixture(scope='module')
def config():
    """Return the packaged configuration."""
    return load_planner_config(str(default_config_path()))


@pytest.fixture(scope='module')
def solver():
    """Return a process solver shared by the tests of this module, closed at the end."""
    process_solver = ProcessSolver()
    yield process_solver
    process_solver.close()


def test_the_child_plans_what_the_core_plans(config, solver):
    """Same T, same evaluations, and the reference table of the plan."""
    solved = solver.solve(config, config.start, config.goal, threading.Event())
    expected = Planner(config).plan(config.start, config.goal)
    assert solved.error == ''
    assert solved.plan.result.T == expected.result.T
    assert solved.plan.result.evaluations == expected.result.evaluations
    np.testing.assert_array_equal(solved.table.q, expected.table().q)
    inline = InlineSolver().solve(config, config.start, config.goal, threading.Event())
    assert inline.plan.result.T == expected.result.T


def test_bad_input_is_an_error_and_the_child_keeps_serving(config, solver):
    """Start equal to goal is refused with the core's message; the next job plans."""
    solved = solver.solve(config, config.start, config.start, threading.Event())
    assert solved.plan is None and 'start equals goal' in solved.error
    assert solver.solve(config, config.start, config.goal, threading.Event()).plan is not None


def test_a_cancel_reaches_the_child(config, solver):
    """A cancel set while the child scans ends the job with status cancelled."""
    from dataclasses import replace
    slow = replace(config, optimizer=replace(config.optimizer, method=SLOW_METHOD))
    cancel = threading.Event()
    timer = threading.Timer(CANCEL_AFTER_S, cancel.set)
    timer.start()
    started = time.monotonic()
    solved = solver.solve(slow, slow.start, Pose2D(2.5, 2.5, 3.0), cancel)
    assert time.monotonic() - started < CANCEL_WITHIN_S
    assert solved.plan.result.status.value == 'cancelled'
    assert solver.solve(config, config.start, config.goal, threading.Event()).plan.result.feasible


def test_a_child_killed_while_idle_is_replaced_before_the_next_job(config):
    """Kill an idle child: the next job starts a new one and plans."""
    process_solver = ProcessSolver()
    try:
        process_solver._process.kill()
        process_solver._process.join()
        solved = process_solver.solve(config, config.start, config.goal, threading.Event())
    finally:
        process_solver.close()
    assert solved.error == '' and solved.plan.result.feasible


def test_a_lazy_solver_starts_its_child_at_the_first_job(config):
    """start_now=False: no child until a job comes; then it plans; close ends it."""
    process_solver = ProcessSolver(start_now=False)
    assert process_solver._process is None
    solved = process_solver.solve(config, config.start, config.goal, threading.Event())
    child = process_solver._process
    process_solver.close()
    assert solved.plan.result.feasible
    assert not child.is_alive()


def cpu_seconds(pid):
    """CPU time (user and system) a process has used [s]."""
    with open(f'/proc/{pid}/stat') as stat:
        fields = stat.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait_until_computing(pid):
    """Wait until a (warmed-up) child has used ``BUSY_CPU_S`` of CPU from now on."""
    base = cpu_seconds(pid)
    deadline = time.monotonic() + BUSY_TIMEOUT_S
    while cpu_seconds(pid) - base < BUSY_CPU_S:
        assert time.monotonic() < deadline, f'the child did not start computing in ' \
            f'{BUSY_TIMEOUT_S:g} s'
        time.sleep(POLL_S)


def warmed_up_solver(config):
    """Return a new ProcessSolver whose child has planned once (its imports done)."""
    process_solver = ProcessSolver()
    assert process_solver.solve(config, config.start, config.goal,
                                threading.Event()).plan.result.feasible
    return process_solver


def test_close_during_a_job_ends_the_child_promptly(config):
    """Closing while the child scans cancels it; the child is gone within the timeout."""
    from dataclasses import replace
    from xr_planner_ros.nodes.plan_process import STOP_TIMEOUT_S
    slow = replace(config, optimizer=replace(config.optimizer, method=SLOW_METHOD))
    process_solver = warmed_up_solver(config)
    job = threading.Thread(target=process_solver.solve,
                           args=(slow, slow.start, Pose2D(2.5, 2.5, 3.0), threading.Event()))
    job.start()
    wait_until_computing(process_solver._process.pid)
    started = time.monotonic()
    process_solver.close()
    job.join(timeout=STOP_TIMEOUT_S)
    assert time.monotonic() - started < STOP_TIMEOUT_S
    assert not job.is_alive() and not process_solver._process.is_alive()


ORPHAN_SCRIPT = """
import sys, threading
from dataclasses import replace
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.nodes.plan_process import ProcessSolver
if __name__ == '__main__':
    config = load_planner_config()
    slow = replace(config, optimizer=replace(config.optimizer, method='scan',
                                             scan=replace(config.optimizer.scan, step=1e-4)))
    solver = ProcessSolver()
    solver.solve(config, config.start, config.goal, threading.Event())
    print(solver._process.pid, flush=True)
    solver.solve(slow, slow.start, Pose2D(2.5, 2.5, 3.0), threading.Event())
"""


def test_a_child_stops_when_its_parent_dies_mid_job(tmp_path):
    """SIGKILL the parent during a long scan: the child notices and exits."""
    import signal
    import subprocess
    import sys
    script = tmp_path / 'orphan.py'
    script.write_text(ORPHAN_SCRIPT)
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    child_pid = int(parent.stdout.readline())
    wait_until_computing(child_pid)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + ORPHAN_EXIT_S
    while time.monotonic() < deadline and _alive(child_pid):
        time.sleep(0.05)
    alive = _alive(child_pid)
    if alive:
        os.kill(child_pid, signal.SIGKILL)
    assert not alive


def _alive(pid):
    """Whether a process exists and is not a zombie."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def test_a_child_killed_mid_job_fails_that_job_clearly(config):
    """Kill the child while it scans: that job fails with the reason, the next one plans."""
    from dataclasses import replace
    slow = replace(config, optimizer=replace(config.optimizer, method=SLOW_METHOD))
    process_solver = warmed_up_solver(config)
    child = process_solver._process

    def kill_when_computing():
        wait_until_computing(child.pid)
        child.kill()

    killer = threading.Thread(target=kill_when_computing, daemon=True)
    try:
        killer.start()
        failed = process_solver.solve(slow, slow.start, Pose2D(2.5, 2.5, 3.0),
                                      threading.Event())
        after = process_solver.solve(config, config.start, config.goal, threading.Event())
    finally:
        process_solver.close()
    assert failed.plan is None and 'planning process ended' in failed.error
    assert after.plan.result.feasible
