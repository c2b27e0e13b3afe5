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
The planning child's watchdog and cancel guarantee (issue 14, item 5).

A SIGSTOPped child once left goals waiting forever; a cancel of a plan with
extreme settings waited minutes. Now a child that stops answering is found
by its heartbeat, killed and replaced, and its job fails with the reason;
a cancel takes effect within a second whatever the settings, also when the
child does not answer.
"""

from dataclasses import replace
import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.nodes.plan_process import CANCEL_TIMEOUT_S, ProcessSolver

WATCHDOG_S = 1.0
# Time past the watchdog timeout allowed for the detection (a busy machine).
DETECTION_MARGIN_S = 10.0
CANCEL_WITHIN_S = 1.0
# The child of the extreme-settings run inherits this address-space limit.
HUGE_ADDRESS_SPACE_BYTES = 3 * 1024 ** 3
HUGE_RUN_TIMEOUT_S = 120.0

HUGE_SCRIPT = """
import json, resource, sys, threading, time
from dataclasses import replace
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.constraints import SamplingSettings
from xr_planner_ros.nodes.plan_process import ProcessSolver
if __name__ == '__main__':
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    config = load_planner_config()
    optimizer = config.optimizer
    config = replace(config, sampling=SamplingSettings(n_uniform=100000, n_local=21),
                     optimizer=replace(optimizer, pso=replace(
                         optimizer.pso, particles=10000, iterations=100000)))
    solver = ProcessSolver()
    solver.solve(load_planner_config(), config.start, config.goal, threading.Event())
    cancel = threading.Event()
    asked = {}
    def ask():
        asked['at'] = time.monotonic()
        cancel.set()
    threading.Timer(1.0, ask).start()
    solved = solver.solve(config, config.start, config.goal, cancel)
    latency = time.monotonic() - asked['at']
    status = solved.plan.result.status.value if solved.plan else solved.error
    solver.close()
    print(json.dumps({'status': status, 'latency_s': latency}))
"""


@pytest.fixture(scope='module')
def config():
    """Return the packaged configuration."""
    return load_planner_config()


def _resume_and_kill(pid):
    """Let a stopped process go and end it (it may be gone already)."""
    for signum in (signal.SIGCONT, signal.SIGKILL):
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            return


def _solve_in_thread(solver, config, cancel):
    """Start ``solver.solve`` on a thread; return the thread and the box of its answer."""
    box = {}
    job = threading.Thread(target=lambda: box.update(
        solved=solver.solve(config, config.start, config.goal, cancel)), daemon=True)
    job.start()
    return job, box


def test_a_stopped_child_fails_its_job_and_is_replaced(config):
    """SIGSTOP the child: the next job fails with the reason, a new child plans the one after."""
    solver = ProcessSolver(watchdog_timeout_s=WATCHDOG_S)
    stopped = solver.pid
    try:
        assert solver.solve(config, config.start, config.goal, threading.Event()).plan
        os.kill(stopped, signal.SIGSTOP)
        began = time.monotonic()
        job, box = _solve_in_thread(solver, config, threading.Event())
        job.join(WATCHDOG_S + DETECTION_MARGIN_S)
        detected_s = time.monotonic() - began
        assert not job.is_alive(), 'the job still waits for a stopped child'
        print(f'watchdog: stopped child found and replaced in {detected_s:.2f} s')
        assert box['solved'].plan is None
        assert 'stopped answering' in box['solved'].error
        assert solver.pid != stopped
        after = solver.solve(config, config.start, config.goal, threading.Event())
        assert after.plan.result.feasible
    finally:
        _resume_and_kill(stopped)
        solver.close()


def test_a_cancel_takes_effect_within_a_second_when_the_child_does_not_answer(config):
    """A cancelled job whose child is stopped ends within CANCEL_TIMEOUT_S; the child goes."""
    slow = replace(config, optimizer=replace(config.optimizer, method='scan',
                                             scan=replace(config.optimizer.scan, step=1e-4)))
    solver = ProcessSolver()
    stopped = solver.pid
    try:
        assert solver.solve(config, config.start, config.goal, threading.Event()).plan
        cancel = threading.Event()
        job, box = _solve_in_thread(solver, slow, cancel)
        os.kill(stopped, signal.SIGSTOP)
        asked = time.monotonic()
        cancel.set()
        job.join(CANCEL_TIMEOUT_S + DETECTION_MARGIN_S)
        latency_s = time.monotonic() - asked
        assert not job.is_alive(), 'the cancelled job still waits for its child'
        print(f'cancel with a stopped child: {latency_s:.3f} s')
        assert latency_s < CANCEL_WITHIN_S
        assert 'did not stop' in box['solved'].error and solver.pid != stopped
    finally:
        _resume_and_kill(stopped)
        solver.close()


def test_extreme_settings_in_the_child_cancel_within_a_second(tmp_path):
    """10000 particles and 100000 samples in the child: a cancel ends the job in < 1 s."""
    script = tmp_path / 'huge_child.py'
    script.write_text(HUGE_SCRIPT)
    run = subprocess.run([sys.executable, str(script), str(HUGE_ADDRESS_SPACE_BYTES)],
                         capture_output=True, text=True, timeout=HUGE_RUN_TIMEOUT_S)
    assert run.returncode == 0, run.stderr[-2000:]
    outcome = json.loads(run.stdout.strip().splitlines()[-1])
    print(f'extreme settings in the child: cancel took {outcome["latency_s"]:.3f} s')
    assert outcome['status'] == 'cancelled', outcome
    assert outcome['latency_s'] < CANCEL_WITHIN_S
