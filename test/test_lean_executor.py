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
Tests of the package's executor against what rclpy's executor does.

Each test waits for a condition (a message, a reply, a count), with a
deadline only against a hang.
"""

import threading
import time

import pytest
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import Int32

from xr_planner_ros.nodes.lean_executor import BlockingCallbackGroup, LeanExecutor

DEADLINE_S = 20.0
SPIN_STEP_S = 0.05


def spin_until(executor, condition, deadline_s=DEADLINE_S):
    """Spin ``executor`` until ``condition()``; fail the test past the deadline."""
    deadline = time.monotonic() + deadline_s
    while not condition():
        assert time.monotonic() < deadline, 'condition not reached'
        executor.spin_once(timeout_sec=SPIN_STEP_S)


@pytest.fixture
def lean(ros_context):
    """Give an executor and a node factory on the test's context; all shut down afterwards."""
    import rclpy
    executor = LeanExecutor(context=ros_context, pool_threads=2)
    nodes = []

    def node(name):
        created = rclpy.create_node(name, context=ros_context)
        nodes.append(created)
        executor.add_node(created)
        return created

    yield executor, node
    executor.shutdown()
    for created in nodes:
        created.destroy_node()


def test_messages_and_timers_are_delivered_in_order(lean):
    """Every message published arrives once and in order; the timer ticks meanwhile."""
    executor, node = lean
    talker, listener = node('talker'), node('listener')
    received, ticks = [], []
    listener.create_subscription(Int32, 'numbers', lambda msg: received.append(msg.data), 10)
    publisher = talker.create_publisher(Int32, 'numbers', 10)
    listener.create_timer(0.01, lambda: ticks.append(1))
    spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    for number in range(20):
        publisher.publish(Int32(data=number))
        spin_until(executor, lambda: received and received[-1] == number)
    spin_until(executor, lambda: len(ticks) >= 3)
    assert received == list(range(20))


def test_a_service_answers_a_client_on_the_same_executor(lean):
    """A parameter service (called directly) answers a client (rclpy's handler)."""
    executor, node = lean
    server, caller = node('server'), node('caller')
    server.declare_parameter('answer', 42)
    client = caller.create_client(GetParameters, '/server/get_parameters')
    spin_until(executor, client.service_is_ready)
    future = client.call_async(GetParameters.Request(names=['answer']))
    executor.spin_until_future_complete(future, timeout_sec=DEADLINE_S)
    assert future.done() and future.result().values[0].integer_value == 42


def test_a_blocking_service_runs_on_the_pool_while_messages_flow(lean):
    """A request of a BlockingCallbackGroup waits on the pool; the spinning thread goes on."""
    executor, node = lean
    server, caller = node('blocking_server'), node('blocking_caller')
    release = threading.Event()

    def answer(request, response):
        release.wait(DEADLINE_S)
        response.values = []
        return response

    server.create_service(GetParameters, 'slow', answer,
                          callback_group=BlockingCallbackGroup())
    received = []
    server.create_subscription(Int32, 'flow', lambda msg: received.append(msg.data), 10)
    publisher = caller.create_publisher(Int32, 'flow', 10)
    client = caller.create_client(GetParameters, '/slow')
    spin_until(executor, lambda: client.service_is_ready()
               and publisher.get_subscription_count() > 0)
    future = client.call_async(GetParameters.Request())
    for number in range(5):
        publisher.publish(Int32(data=number))
        spin_until(executor, lambda: len(received) == number + 1)
    assert not future.done()
    release.set()
    executor.spin_until_future_complete(future, timeout_sec=DEADLINE_S)
    assert future.done()


def test_entities_created_and_destroyed_while_spinning(lean):
    """A subscription made later is waited on; one destroyed in its own callback stops."""
    executor, node = lean
    listener, talker = node('late_listener'), node('late_talker')
    publisher = talker.create_publisher(Int32, 'late', 10)
    spin_until(executor, lambda: True)
    once = []

    def first(msg):
        once.append(msg.data)
        listener.destroy_subscription(subscription)

    subscription = listener.create_subscription(Int32, 'late', first, 10)
    later = []
    listener.create_subscription(Int32, 'late', lambda msg: later.append(msg.data), 10)
    spin_until(executor, lambda: publisher.get_subscription_count() == 2)
    for number in range(3):
        publisher.publish(Int32(data=number))
        spin_until(executor, lambda: len(later) == number + 1)
    assert once == [0]
    assert later == [0, 1, 2]


def test_coroutine_callbacks_guard_conditions_and_tasks_run(lean):
    """What the executor does not call itself runs through rclpy's own handlers."""
    executor, node = lean
    host = node('host')
    seen = []

    async def coroutine(msg):
        seen.append(('coroutine', msg.data))

    host.create_subscription(Int32, 'async', coroutine, 10)
    publisher = host.create_publisher(Int32, 'async', 10)
    guard = host.create_guard_condition(lambda: seen.append(('guard', None)))

    async def task():
        seen.append(('task', None))

    executor.create_task(task)
    guard.trigger()
    spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    publisher.publish(Int32(data=7))
    spin_until(executor, lambda: len(seen) == 3)
    assert sorted(seen, key=str) == [('coroutine', 7), ('guard', None), ('task', None)]


def test_a_callback_error_is_raised_from_spin_once(lean):
    """An exception in a callback reaches the spinning code, as with rclpy's executor."""
    executor, node = lean
    host = node('failing')

    def fail():
        raise ValueError('from the callback')

    host.create_timer(0.01, fail)
    with pytest.raises(ValueError, match='from the callback'):
        spin_until(executor, lambda: False)


def test_shutdown_from_another_thread_ends_spin(lean):
    """A spin that waits with nothing to do returns once another thread shuts it down."""
    executor, node = lean
    node('idle')
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    executor.shutdown()
    spinner.join(DEADLINE_S)
    assert not spinner.is_alive()


def test_spin_once_times_out_when_nothing_is_ready(lean):
    """With nothing ready, spin_once returns after its timeout."""
    executor, node = lean
    node('quiet')
    started = time.monotonic()
    executor.spin_once(timeout_sec=0.1)
    assert time.monotonic() - started < DEADLINE_S


def test_destroying_publishers_and_subscriptions_while_spinning(lean):
    """Their QoS event handlers go with them; spinning goes on (as the recorder's close does)."""
    executor, node = lean
    host, talker = node('churn'), node('churn_talker')
    kept = []
    host.create_subscription(Int32, 'kept', lambda msg: kept.append(msg.data), 10)
    publisher = talker.create_publisher(Int32, 'kept', 10)
    spin_until(executor, lambda: publisher.get_subscription_count() > 0)
    for number in range(3):
        doomed = host.create_subscription(Int32, 'kept', lambda msg: None, 10)
        extra = host.create_publisher(Int32, 'other', 10)
        spin_until(executor, lambda: publisher.get_subscription_count() == 2)
        host.destroy_subscription(doomed)
        host.destroy_publisher(extra)
        publisher.publish(Int32(data=number))
        spin_until(executor, lambda: len(kept) == number + 1)
    assert kept == [0, 1, 2]


def test_a_timer_cancelled_by_an_earlier_callback_is_skipped(lean):
    """Two timers ready together, the first cancels the second: no error, as with rclpy."""
    executor, node = lean
    host = node('cancelling')
    calls = []

    def first():
        calls.append('first')
        second.cancel()

    host.create_timer(0.05, first)
    second = host.create_timer(0.05, lambda: calls.append('second'))
    spin_until(executor, lambda: calls.count('first') >= 3)
    assert 'second' not in calls


def test_shutdown_waits_for_a_pooled_callback_to_answer(lean):
    """A released blocking request still gets its reply: shutdown waits for the pool."""
    executor, node = lean
    server, caller = node('releasing_server'), node('releasing_caller')
    started, release = threading.Event(), threading.Event()

    def answer(request, response):
        started.set()
        release.wait(DEADLINE_S)
        time.sleep(0.05)  # some work after the release
        return response

    server.create_service(GetParameters, 'released', answer,
                          callback_group=BlockingCallbackGroup())
    client = caller.create_client(GetParameters, '/released')
    spin_until(executor, client.service_is_ready)
    future = client.call_async(GetParameters.Request())
    spin_until(executor, started.is_set)
    executor.remove_node(caller)
    release.set()
    assert executor.shutdown(timeout_sec=DEADLINE_S)
    reader = LeanExecutor(context=caller.context)
    try:
        reader.add_node(caller)
        reader.spin_until_future_complete(future, timeout_sec=DEADLINE_S)
    finally:
        reader.shutdown()
    assert future.done()
