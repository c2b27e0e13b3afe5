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
The node entry points as processes under concurrent calls and signals (issue 14).

- Item 1: concurrent ``plan`` (GetPlan) calls are each answered with a
  real path, in order; calls beyond the queue get a prompt empty Path and
  the reason is on ``/diagnostics``.
- Item 2: SIGINT with a GetPlan in flight ends the planner within seconds
  (it waited 600 s), with exit code 0 and no traceback.
- Item 7: SIGINT or SIGTERM at any moment of a node's start-up (from the
  start of its ``main``) ends it with exit code 0.
- Item 10: two SIGINTs in quick succession (a launch's Ctrl-C) end the
  planner (its child started), the controller and the plant with exit
  code 0, every time.
"""

import math
from pathlib import Path
import signal
import time

from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.srv import GetPlan
import pytest
from std_srvs.srv import Trigger
from test_nodes_harness import (assert_ros_isolated, make_probe, node_process_command,
                                PAPER_GOAL, PAPER_START, StatusLog, unique_namespace,
                                wait_until, write_override_file)

STARTUP_TIMEOUT_S = 60.0
ANSWER_TIMEOUT_S = 60.0
EXIT_TIMEOUT_S = 60.0
# Concurrent clients of one burst that the queue takes whole.
CONCURRENT_CLIENTS = 6
# Clients of a burst beyond the queue: they must be refused, and promptly.
EXTRA_CLIENTS = 3
REFUSAL_TIMEOUT_S = 15.0
# A dense scan takes seconds: plans stay queued while the test looks.
SLOW_SCAN = {'optimizer.method': 'scan', 'optimizer.scan.step': 0.0005}
# The planner must be gone this soon after SIGINT with a plan in flight (it
# was 600 s). Its own shutdown takes about 0.1 s; the rest is Python's
# teardown of the process (module and GC clean-up), 0.3 s on a quiet
# machine, but up to 10 s and more at load average 10 to 17 on 2 cores.
SIGINT_EXIT_LIMIT_S = 20.0
# Delays between the two SIGINTs of a double Ctrl-C [s].
SECOND_SIGINT_DELAYS_S = (0.0, 0.005, 0.02, 0.05, 0.1)
END_POSE_TOL = 1e-9
# Allowed extreme settings (issue 14, item 5): unbounded, one check of the
# first swarm iteration needed tens of GB; under this address-space limit
# (inherited by the planning child) it then failed with MemoryError.
EXTREME_SETTINGS = {'sampling.n_uniform': 100000, 'optimizer.pso.particles': 10000,
                    'optimizer.pso.iterations': 100000}
EXTREME_ADDRESS_SPACE_BYTES = 6 * 1024 ** 3
PLANNING_FOR_S = 2.0
# Peak resident memory of the planning child while it plans them.
EXTREME_PEAK_RSS_LIMIT_KB = 1024 * 1024
# Cancel reply to the 'cancelled' status: within 1 s in the child (0.2 s to
# 0.5 s measured), plus the status on /diagnostics, with room for a loaded
# machine. Before the fix the state stayed 'planning'.
CANCELLED_WITHIN_S = 5.0
# Moments after a node's handlers are in place [s]: rclpy.init, the node's
# construction (the planner starts its child), the first spins.
STARTUP_SIGNAL_DELAYS_S = (0.0, 0.1, 0.4)


@pytest.fixture
def launch(tmp_path, ros_isolation):
    """Return a function that starts one node process; every one is ended after the test."""
    import os
    import subprocess
    assert_ros_isolated(ros_isolation)
    started = []

    def start(name, overrides=None, label=None, address_space_bytes=None):
        namespace = unique_namespace(label or name)
        override_file = None
        if overrides:
            override_file = write_override_file(tmp_path / f'{name}_{len(started)}.yaml',
                                                {name: overrides})
        log_path = tmp_path / f'{name}_{len(started)}.log'
        with open(log_path, 'w', encoding='utf-8') as log:
            process = subprocess.Popen(node_process_command(name, namespace, override_file),
                                       stdout=log, stderr=subprocess.STDOUT,
                                       env=dict(os.environ, PYTHONUNBUFFERED='1'),
                                       preexec_fn=_address_space_limit(address_space_bytes))
        process.log_path = log_path
        process.namespace = namespace
        started.append(process)
        return process

    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
            process.wait()


def _address_space_limit(limit):
    """Return a ``preexec_fn`` that limits the address space (children inherit it), or None."""
    if limit is None:
        return None
    import resource

    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return apply


def log_text(process):
    """Everything the process wrote."""
    return Path(process.log_path).read_text(encoding='utf-8', errors='replace')


def pose_stamped(pose):
    """``PoseStamped`` at ``(x, y, yaw)``."""
    msg = PoseStamped()
    msg.header.frame_id = 'world'
    msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.orientation = Quaternion(z=math.sin(pose[2] / 2.0), w=math.cos(pose[2] / 2.0))
    return msg


def plan_request(goal=PAPER_GOAL):
    """Return a GetPlan request from the paper's start to ``goal``."""
    return GetPlan.Request(start=pose_stamped(PAPER_START), goal=pose_stamped(goal))


def plan_clients(probe, count):
    """``count`` GetPlan clients of the probe's ``plan``, each with the service found."""
    clients = [probe.create_client(GetPlan, 'plan') for _ in range(count)]
    for client in clients:
        assert client.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S), 'no plan service'
    return clients


def children(pid):
    """Process ids of the children of ``pid``."""
    path = Path(f'/proc/{pid}/task/{pid}/children')
    return [int(text) for text in path.read_text().split()] if path.exists() else []


def peak_rss_kb(pid):
    """Peak resident set size of a process [kB] (VmHWM), 0 if it is gone."""
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return int(line.split()[1])
    except FileNotFoundError:
        pass
    return 0


def wait_exit(process, timeout_s=EXIT_TIMEOUT_S):
    """Exit code of ``process`` (None if it did not end in time)."""
    try:
        return process.wait(timeout=timeout_s)
    except Exception:  # noqa: B902 - subprocess.TimeoutExpired: report as None
        return None


def assert_clean_exit(process, code):
    """Exit code 0 and no traceback in the log."""
    text = log_text(process)
    assert code == 0, f'exit code {code}; log:\n{text[-3000:]}'
    assert 'Traceback' not in text, text[-3000:]


def test_concurrent_plan_calls_are_each_answered_with_a_path(launch, ros_context, spinning):
    """Six clients at once: six paths, each from the start to the goal."""
    planner = launch('planner', label='concurrent')
    probe = spinning(make_probe(ros_context, planner.namespace))
    clients = plan_clients(probe, CONCURRENT_CLIENTS)
    futures = [client.call_async(plan_request()) for client in clients]
    wait_until(lambda: all(future.done() for future in futures), ANSWER_TIMEOUT_S,
               'every plan call to be answered')
    paths = [future.result().plan for future in futures]
    assert [len(path.poses) > 0 for path in paths] == [True] * CONCURRENT_CLIENTS
    for path in paths:
        end = path.poses[-1].pose.position
        assert (end.x, end.y) == pytest.approx(PAPER_GOAL[:2], abs=END_POSE_TOL)
    assert planner.poll() is None
    assert_clean_exit(planner, interrupt(planner))


def test_calls_beyond_the_queue_get_a_prompt_empty_path_with_the_reason(
        launch, ros_context, spinning):
    """A full queue refuses the rest at once (reason on /diagnostics); cancel drains it."""
    from xr_planner_ros.nodes.planner import PLAN_QUEUE_SIZE
    planner = launch('planner', SLOW_SCAN, label='queue_full')
    probe = spinning(make_probe(ros_context, planner.namespace))
    status = StatusLog(probe, 'planner', 'planner')
    clients = plan_clients(probe, PLAN_QUEUE_SIZE + EXTRA_CLIENTS)
    futures = [client.call_async(plan_request()) for client in clients]
    refused = wait_until(
        lambda: [f for f in futures if f.done()] if sum(f.done() for f in futures) >=
        EXTRA_CLIENTS else None, REFUSAL_TIMEOUT_S, 'the calls beyond the queue to be refused')
    assert len(refused) == EXTRA_CLIENTS, 'only the calls beyond the queue are answered early'
    assert all(not future.result().plan.poses for future in refused)
    status.wait_for(lambda level, message, values: 'queued or running' in message,
                    REFUSAL_TIMEOUT_S, 'the reason of the refusal')
    canceller = probe.create_client(Trigger, 'cancel')
    assert canceller.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S)
    cancelled = canceller.call_async(Trigger.Request())
    wait_until(lambda: cancelled.done() and all(future.done() for future in futures),
               ANSWER_TIMEOUT_S, 'every call to be answered after cancel')
    assert cancelled.result().success
    assert planner.poll() is None
    assert_clean_exit(planner, interrupt(planner))


def interrupt(process, second_after_s=None):
    """Send SIGINT (and a second one after ``second_after_s``); return the exit code."""
    process.send_signal(signal.SIGINT)
    if second_after_s is not None:
        time.sleep(second_after_s)
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    return wait_exit(process)


def test_sigint_with_a_plan_call_in_flight_exits_promptly_with_code_zero(
        launch, ros_context, spinning):
    """Ctrl-C while a GetPlan runs: the planner ends within seconds, exit 0, no traceback."""
    planner = launch('planner', SLOW_SCAN, label='sigint_in_flight')
    probe = spinning(make_probe(ros_context, planner.namespace))
    status = StatusLog(probe, 'planner', 'planner')
    futures = [client.call_async(plan_request()) for client in plan_clients(probe, 2)]
    status.wait_for_value('state', 'planning', STARTUP_TIMEOUT_S)
    assert not any(future.done() for future in futures), 'the plans ended before SIGINT'
    began = time.monotonic()
    planner.send_signal(signal.SIGINT)
    code = wait_exit(planner)
    exit_s = time.monotonic() - began
    print(f'planner exit {exit_s:.3f} s after SIGINT with a GetPlan in flight')
    assert_clean_exit(planner, code)
    assert exit_s < SIGINT_EXIT_LIMIT_S


def wait_started(probe, process, name):
    """Wait until the node is in the graph (and, for the planner, its child runs)."""
    wait_until(lambda: (name, process.namespace) in probe.get_node_names_and_namespaces(),
               STARTUP_TIMEOUT_S, f'{name} in the graph')
    if name == 'planner':
        wait_until(lambda: children(process.pid), STARTUP_TIMEOUT_S, 'the planning child')


@pytest.mark.parametrize('name', ['planner', 'controller', 'plant'])
@pytest.mark.parametrize('delay_s', SECOND_SIGINT_DELAYS_S)
def test_a_second_sigint_during_cleanup_still_exits_with_code_zero(
        launch, ros_context, spinning, name, delay_s):
    """Two SIGINTs in quick succession: exit code 0, no traceback (was -2 one time in 5)."""
    process = launch(name, label=f'double_sigint_{name}')
    probe = spinning(make_probe(ros_context, process.namespace, name=f'probe_{name}'))
    wait_started(probe, process, name)
    assert_clean_exit(process, interrupt(process, second_after_s=delay_s))


@pytest.mark.parametrize('name', ['planner', 'controller', 'plant'])
@pytest.mark.parametrize('signame', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('delay_s', STARTUP_SIGNAL_DELAYS_S)
def test_a_signal_during_start_up_exits_with_code_zero(launch, name, signame, delay_s):
    """SIGINT or SIGTERM while the node starts (rclpy.init, node, child): exit 0."""
    from test_bag_signals import catches_sigterm
    process = launch(name, label=f'startup_{name}')
    wait_until(lambda: catches_sigterm(process.pid) or process.poll() is not None,
               STARTUP_TIMEOUT_S, f'{name} to install its handlers')
    time.sleep(delay_s)
    process.send_signal(getattr(signal, signame))
    assert_clean_exit(process, wait_exit(process))


def test_cancel_of_an_extreme_settings_goal_takes_effect_promptly(launch, ros_context, spinning):
    """Extreme allowed settings: the goal plans in bounded memory and cancel ends it."""
    from test_nodes_harness import goal_message
    planner = launch('planner', EXTREME_SETTINGS, label='extreme',
                     address_space_bytes=EXTREME_ADDRESS_SPACE_BYTES)
    probe = spinning(make_probe(ros_context, planner.namespace))
    status = StatusLog(probe, 'planner', 'planner')
    canceller = probe.create_client(Trigger, 'cancel')
    assert canceller.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S)
    wait_until(lambda: probe.goal_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
               'the planner on goal')
    probe.goal_pub.publish(goal_message(PAPER_GOAL))
    status.wait_for_value('state', 'planning', STARTUP_TIMEOUT_S)
    time.sleep(PLANNING_FOR_S)
    assert not any(values.get('state') in ('failed', 'planned')
                   for _, _, values in status.entries), status.entries[-1]
    peaks_kb = [peak_rss_kb(pid) for pid in children(planner.pid)]
    print(f'extreme settings: planning children peak RSS {peaks_kb} kB')
    assert peaks_kb and max(peaks_kb) < EXTREME_PEAK_RSS_LIMIT_KB
    seen = len(status.entries)
    reply = canceller.call_async(Trigger.Request())
    wait_until(reply.done, STARTUP_TIMEOUT_S, 'the cancel reply')
    replied = time.monotonic()
    assert reply.result().success, reply.result().message
    status.wait_for_value('state', 'cancelled', CANCELLED_WITHIN_S, since=seen)
    print(f'extreme settings: cancelled status {time.monotonic() - replied:.3f} s '
          'after the cancel reply')
    assert planner.poll() is None
    assert_clean_exit(planner, interrupt(planner))
