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

"""Tests of ``<node>.thread_priority``: every thread, or a refusal that says why."""

import errno
import json
import os
import subprocess
import sys
import threading

from xr_planner_ros.core.parameter_table import (CONTROLLER_PARAMS, DEFAULT_THREAD_PRIORITY,
                                                 PLANT_PARAMS)
from xr_planner_ros.nodes.scheduling import set_thread_priority

# Run in a child process: the test process itself must keep normal scheduling.
CHILD = '''
import json, os, threading
from xr_planner_ros.nodes.scheduling import set_thread_priority
started = threading.Event()
stop = threading.Event()
worker = threading.Thread(target=lambda: (started.set(), stop.wait()))
worker.start()
started.wait()
result = set_thread_priority(7)
policies = {tid: os.sched_getscheduler(int(tid)) & ~os.SCHED_RESET_ON_FORK
            for tid in os.listdir('/proc/self/task')}
stop.set()
worker.join()
print(json.dumps({'threads': result.threads, 'refusal': result.refusal,
                  'policies': list(policies.values()), 'fifo': os.SCHED_FIFO}))
'''


def test_zero_leaves_the_scheduling_alone():
    """Priority 0 (the default) calls nothing and logs nothing."""
    calls = []
    result = set_thread_priority(0, scheduler=lambda *args: calls.append(args))
    assert calls == [] and result.refusal is None and result.message is None


def test_every_thread_of_the_process_is_asked_for():
    """The spinning thread and the others (DDS threads in a node) all get the policy."""
    calls = []
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        result = set_thread_priority(30, scheduler=lambda tid, policy, param: calls.append(
            (tid, policy, param.sched_priority)))
        expected = sorted(int(tid) for tid in os.listdir('/proc/self/task'))
    finally:
        stop.set()
        worker.join()
    assert [tid for tid, _, _ in calls] == expected and len(expected) >= 2
    assert all(policy == os.SCHED_FIFO | os.SCHED_RESET_ON_FORK and priority == 30
               for _, policy, priority in calls)
    assert result.threads == len(expected) and 'priority 30' in result.message


def test_a_refusal_says_why_and_the_node_goes_on():
    """Without the privilege: the reason, and normal priority."""
    def refuse(tid, policy, param):
        raise PermissionError(errno.EPERM, 'Operation not permitted')

    result = set_thread_priority(50, scheduler=refuse)
    assert result.refusal == 'Operation not permitted' and result.threads == 0
    assert 'refused (Operation not permitted)' in result.message
    assert 'normal priority' in result.message


def test_the_real_call_sets_every_thread_or_is_refused():
    """In a child process: SCHED_FIFO on each thread when permitted, else the refusal."""
    run = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True,
                         timeout=60, check=True)
    outcome = json.loads(run.stdout)
    if outcome['refusal'] is None:
        assert outcome['threads'] >= 2
        assert set(outcome['policies']) == {outcome['fifo']}
    else:
        assert outcome['threads'] == 0 and outcome['fifo'] not in outcome['policies']


def test_the_parameter_is_declared_for_both_loop_nodes():
    """One declaration each, read-only, ros2_control's 50 by default, 0-99."""
    for table, name in ((CONTROLLER_PARAMS, 'controller.thread_priority'),
                        (PLANT_PARAMS, 'plant.thread_priority')):
        spec = next(spec for spec in table if spec.name == name)
        assert spec.default == DEFAULT_THREAD_PRIORITY == 50 and spec.read_only
        assert (spec.low, spec.high) == (0, 99)


def test_the_demo_sets_it_on_the_loop_nodes_only():
    """``xr-demo --thread-priority N``: the controller and the plant, never the planner."""
    from xr_planner_ros.demo import build_parser, options_from
    from xr_planner_ros.demo_processes import node_overrides
    options = options_from(build_parser().parse_args(['--wall-time', '--thread-priority', '40']))
    assert node_overrides('controller', options)['controller.thread_priority'] == 40
    assert node_overrides('plant', options)['plant.thread_priority'] == 40
    assert not any('thread_priority' in key for key in node_overrides('planner', options))
    default = options_from(build_parser().parse_args([]))
    assert 'plant.thread_priority' not in node_overrides('plant', default)


def test_the_plant_node_logs_what_became_of_it(ros_isolation, tmp_path):
    """A real plant process with a priority: granted on every thread, or refused with why."""
    from test_nodes_harness import (assert_ros_isolated, interrupt, node_process_command,
                                    start_process, unique_namespace, write_override_file)
    from waiting import wait_until
    assert_ros_isolated(ros_isolation)
    overrides = write_override_file(tmp_path / 'priority.yaml',
                                    {'plant': {'plant.thread_priority': 5}})
    log = tmp_path / 'plant.log'
    plant = start_process(node_process_command('plant', unique_namespace('priority'),
                                               overrides), log)
    try:
        line = wait_until(lambda: next((text for text in log.read_text().splitlines()
                                        if 'priority 5' in text or 'refused' in text), None),
                          60.0, 'the plant\'s scheduling log line')
    finally:
        interrupt(plant)
    assert 'under SCHED_FIFO at priority 5' in line or 'thread_priority 5 refused' in line


def test_lockstep_and_in_process_nodes_keep_normal_scheduling(ros_context):
    """Lockstep asks for none; building a node in this process changes nothing here."""
    from test_nodes_harness import make_node, unique_namespace
    from xr_planner_ros.nodes.plant import PlantNode
    wall = make_node(ros_context, PlantNode, unique_namespace('wall_priority'),
                     {'plant.thread_priority': 20})
    lockstep = make_node(ros_context, PlantNode, unique_namespace('lockstep_priority'),
                         {'plant.thread_priority': 20, 'plant.lockstep': True})
    try:
        assert wall.thread_priority == 20 and lockstep.thread_priority == 0
        assert os.sched_getscheduler(0) == os.SCHED_OTHER
    finally:
        wall.destroy_node()
        lockstep.destroy_node()
