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
``xr-demo --json`` end to end: three node processes, lockstep, the paper's goal.

The demo runs as a subprocess (its default is lockstep on simulated time)
with the session's ROS domain and loopback-only discovery; it must exit 0
and print a JSON summary whose final errors are below 1 mm and 0.1 deg.
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path
import signal
import subprocess
import time

import pytest
from test_nodes_harness import assert_ros_isolated, GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M
from xr_planner_ros.demo import demo_command

DEMO_TIMEOUT_S = 240.0
FAILING_DEMO_TIMEOUT_S = 120.0
EXIT_FAILED = 1
# Outside the joint range [-1, 3] m: the planner refuses it at once.
OUTSIDE_GOAL_ARGS = ['--goal', '3.5', '2.0', '45']
STOP_TIMEOUT_S = 10.0
POLL_PERIOD_S = 0.05
LAST_STDERR_CHARS = 300
REQUIRED_KEYS = ('T', 'final_position_error_m', 'final_angle_error_rad',
                 'max_tracking_error_m', 'controller_rate_hz', 'controller_period_p99_ms')
PAPER_T_APPROX_S = 16.28
PAPER_T_TOL_S = 0.05


@dataclass(frozen=True)
class DemoRun:
    """What one ``xr-demo`` run left: exit code, output, and its process group."""

    returncode: int
    stdout: str
    stderr: str
    group: int


def run_demo(out, *args, timeout_s=DEMO_TIMEOUT_S):
    """
    Run ``xr-demo --json --out OUT ARGS`` in a process group of its own.

    The node processes the demo starts inherit the group, so whatever
    outlives the demo can be found (and stopped) by the group id.
    """
    process = subprocess.Popen(demo_command() + ['--json', '--out', str(out), *args],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=dict(os.environ), start_new_session=True)
    try:
        stdout, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        stop_group(process.pid)
        stdout, stderr = process.communicate()
    return DemoRun(process.returncode, stdout, stderr, process.pid)


def group_members(group):
    """Pids of the running processes of process group ``group``."""
    members = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        # After the command: state, ppid, pgrp; a zombie has already ended.
        if int(fields[2]) == group and fields[0] != 'Z':
            members.append(int(entry.name))
    return members


def signal_group(group, signum):
    """Send ``signum`` to process group ``group`` unless it is gone."""
    try:
        os.killpg(group, signum)
    except ProcessLookupError:
        pass


def stop_group(group):
    """Interrupt, then kill, what is left of a demo's process group."""
    signal_group(group, signal.SIGINT)
    deadline = time.monotonic() + STOP_TIMEOUT_S
    while time.monotonic() < deadline and group_members(group):
        time.sleep(POLL_PERIOD_S)
    signal_group(group, signal.SIGKILL)


@pytest.fixture(scope='module')
def demo_run(ros_isolation, tmp_path_factory):
    """Run ``xr-demo --json`` once; return the :class:`DemoRun`."""
    assert_ros_isolated(ros_isolation)
    run = run_demo(tmp_path_factory.mktemp('xr_demo'))
    stop_group(run.group)
    return run


def test_demo_exits_0_and_reaches_the_goal(demo_run):
    """Exit code 0; the JSON has the contract keys; final error below 1 mm and 0.1 deg."""
    assert demo_run.returncode == 0, demo_run.stdout + demo_run.stderr
    summary = json.loads(demo_run.stdout)
    print({key: summary.get(key) for key in REQUIRED_KEYS + ('mode', 'min_abs_rho')})
    missing = [key for key in REQUIRED_KEYS if key not in summary]
    assert not missing, f'missing keys: {missing}'
    assert summary['mode'] == 'lockstep'
    assert summary['success'] is True
    assert summary['goal_status'] == 'reached', 'the demo ended before the planner was done'
    assert summary['T'] == pytest.approx(PAPER_T_APPROX_S, abs=PAPER_T_TOL_S)
    assert summary['final_position_error_m'] <= GOAL_POSITION_TOL_M
    assert abs(summary['final_angle_error_rad']) <= GOAL_ANGLE_TOL_RAD
    assert summary['max_tracking_error_m'] >= summary['final_position_error_m'] >= 0.0
    assert summary['controller_rate_hz'] > 0.0
    assert summary['controller_period_p99_ms'] > 0.0
    assert set(summary['exit_codes'].values()) == {0}


def test_failing_demo_reports_the_error_and_stops_its_nodes(ros_isolation, tmp_path):
    """A goal the planner refuses: exit 1, JSON with the reason, no node process left."""
    assert_ros_isolated(ros_isolation)
    run = run_demo(tmp_path, *OUTSIDE_GOAL_ARGS, timeout_s=FAILING_DEMO_TIMEOUT_S)
    try:
        leftovers = group_members(run.group)
        assert not leftovers, f'node processes left running: {leftovers}; ' \
            f'stderr: {run.stderr[-LAST_STDERR_CHARS:]}'
        assert 'Traceback' not in run.stderr, run.stderr
        assert run.returncode == EXIT_FAILED
        summary = json.loads(run.stdout)
        assert summary['success'] is False
        assert 'outside the joint range' in summary['error']
    finally:
        stop_group(run.group)
