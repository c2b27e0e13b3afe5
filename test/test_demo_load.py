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
``xr-demo --load N`` and a goal sequence (repeated ``--goal``), end to end.

The demo runs as a subprocess in a session of its own (lockstep, the
session's ROS domain, loopback only). Its CPU burners must be gone after a
failing run, after Ctrl-C (SIGINT) and after SIGTERM sent to the demo alone;
a bad ``--load`` or ``--switch-fraction`` is refused with exit 2 before any
process starts. A two-goal sequence reports one outcome per goal and the
``planner/replan_events`` counts.
"""

import json
import math
import os
import signal
import subprocess

import pytest
from test_cpu_load import alive, burner_pids
from test_demo import demo_command, EXIT_FAILED, OUTSIDE_GOAL_ARGS, run_demo, stop_group
from test_nodes_harness import assert_ros_isolated
from waiting import wait_until
from xr_planner_ros.cpu_load import max_load
from xr_planner_ros.goal_sequence import GoalOutcome, ReplanEventName

EXIT_BAD_INPUT = 2
BURNER_START_TIMEOUT_S = 60.0
DEMO_EXIT_TIMEOUT_S = 60.0
GONE_TIMEOUT_S = 30.0
SEQUENCE_TIMEOUT_S = 300.0
# Two goals in fast mode: the second is sent at 40 % of the first motion.
SEQUENCE_ARGS = ['--set', 'optimizer.mode=fast', '--goal', '1.5', '2.0', '45',
                 '--goal', '1.2', '1.8', '30', '--switch-fraction', '0.4']


def test_bad_load_is_refused_before_anything_starts(tmp_path):
    """``--load`` above the CPU count or negative: exit 2, one line, no traceback."""
    for value in (str(max_load() + 1), '-1'):
        run = subprocess.run(demo_command() + ['--load', value, '--out', str(tmp_path)],
                             capture_output=True, text=True, timeout=DEMO_EXIT_TIMEOUT_S)
        assert run.returncode == EXIT_BAD_INPUT, run.stderr
        assert run.stderr.strip().startswith('xr-demo: error: --load must be an integer')
        assert 'Traceback' not in run.stderr
        assert not (tmp_path / 'planner.log').exists()


@pytest.mark.parametrize('fraction', ['0', '1', '-0.2', '1.5'])
def test_bad_switch_fraction_is_refused(tmp_path, fraction):
    """``--switch-fraction`` outside (0, 1): exit 2 with the reason."""
    run = subprocess.run(demo_command() + ['--switch-fraction', fraction, '--out',
                                           str(tmp_path)],
                         capture_output=True, text=True, timeout=DEMO_EXIT_TIMEOUT_S)
    assert run.returncode == EXIT_BAD_INPUT
    assert 'strictly between 0 and 1' in run.stderr


def test_no_burner_survives_a_failing_demo(ros_isolation, tmp_path):
    """A goal the planner refuses, with ``--load 1``: exit 1, no burner left."""
    assert_ros_isolated(ros_isolation)
    run = run_demo(tmp_path, '--load', '1', *OUTSIDE_GOAL_ARGS)
    try:
        assert run.returncode == EXIT_FAILED, run.stderr
        summary = json.loads(run.stdout)
        assert summary['load'] == 1
        wait_until(lambda: not burner_pids(run.group), GONE_TIMEOUT_S, 'no burner left')
    finally:
        stop_group(run.group)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_no_burner_survives_a_signal_to_the_demo(ros_isolation, tmp_path, signum):
    """Ctrl-C or SIGTERM to the demo process alone, mid-run: it ends, its burner too."""
    assert_ros_isolated(ros_isolation)
    demo = subprocess.Popen(demo_command() + ['--load', '1', '--out', str(tmp_path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=dict(os.environ), start_new_session=True)
    try:
        burners = wait_until(lambda: burner_pids(demo.pid), BURNER_START_TIMEOUT_S,
                             'the demo\'s burner')
        demo.send_signal(signum)
        demo.wait(timeout=DEMO_EXIT_TIMEOUT_S)
        wait_until(lambda: not any(alive(pid) for pid in burners), GONE_TIMEOUT_S,
                   f'the end of the burners {burners}')
    finally:
        stop_group(demo.pid)
        demo.wait()


def test_a_goal_sequence_reports_each_goal(ros_isolation, tmp_path):
    """Two goals, the second mid-motion: one outcome per goal, replan counts present."""
    assert_ros_isolated(ros_isolation)
    run = run_demo(tmp_path, *SEQUENCE_ARGS, timeout_s=SEQUENCE_TIMEOUT_S)
    try:
        summary = json.loads(run.stdout)
        assert summary.get('error') is None, summary.get('error')
        goals = summary['goals']
        assert [g['goal'][:2] for g in goals] == [[1.5, 2.0], [1.2, 1.8]]
        assert goals[0]['outcome'] == GoalOutcome.PLANNED.value
        outcomes = {o.value for o in GoalOutcome} - {GoalOutcome.NO_ANSWER.value}
        assert goals[1]['outcome'] in outcomes, goals[1]
        assert set(summary['replan_counts']) == {name.value for name in ReplanEventName}
        # The final error is taken against the last goal of the sequence.
        assert summary['goal'] == pytest.approx([1.2, 1.8, math.radians(30.0)])
        assert run.returncode == (0 if summary['success'] else EXIT_FAILED)
    finally:
        stop_group(run.group)
