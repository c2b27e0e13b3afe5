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
Shared pytest fixtures: ROS kept on loopback in a domain of its own, helper processes.

Every test session gets ``ROS_DOMAIN_ID = 100 + pid % 100`` (or the value of
``XR_TEST_ROS_DOMAIN_ID``, for runs side by side that must not collide) and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` with the package's loopback Fast DDS
profile (receiving sockets on 127.0.0.1; ``XR_PLANNER_LOOPBACK_PROFILE=0``
leaves the profile out) before any rclpy context exists, and subprocesses
inherit them, so no DDS traffic leaves the machine and parallel sessions do
not see each other.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROS_DOMAIN_BASE = 100
ROS_DOMAIN_SPAN = 100
LOOPBACK_ONLY = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
ROSBAG2_FIXTURES = Path(__file__).resolve().parents[2] / 'shared' / 'fixtures' / 'rosbag2'
PROCESS_STOP_TIMEOUT_S = 10.0
POLL_PERIOD_S = 0.02
EXECUTOR_STOP_TIMEOUT_S = 10.0


def session_domain_id() -> int:
    """ROS domain of this test session: ``XR_TEST_ROS_DOMAIN_ID``, or derived from the pid."""
    chosen = os.environ.get('XR_TEST_ROS_DOMAIN_ID')
    if chosen:
        return int(chosen)
    return ROS_DOMAIN_BASE + os.getpid() % ROS_DOMAIN_SPAN


@pytest.fixture(scope='session', autouse=True)
def ros_isolation():
    """Set the ROS domain and loopback-only DDS for the session (restored after)."""
    from xr_planner_ros.network import network_settings
    settings = {'ROS_DOMAIN_ID': str(session_domain_id()), **LOOPBACK_ONLY}
    network = network_settings(dict(os.environ, **settings))
    settings.update(network.assign)
    saved = {key: os.environ.get(key) for key in (*settings, *network.remove)}
    for key in network.remove:
        os.environ.pop(key, None)
    os.environ.update(settings)
    yield settings
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


@pytest.fixture
def ros_context():
    """Give the test a fresh rclpy context, shut down afterwards."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def rosbag2_fixtures() -> Path:
    """Folder of the real rosbag2 bags in ``shared/fixtures``; skip if it is absent."""
    if not ROSBAG2_FIXTURES.is_dir():
        pytest.skip(f'rosbag2 fixtures not found at {ROSBAG2_FIXTURES}')
    return ROSBAG2_FIXTURES


def tool_command(name: str, module: str) -> list:
    """Command that runs console script ``name``, or ``module:main`` if it is not installed."""
    script = Path(sys.executable).with_name(name)
    if script.exists():
        return [str(script)]
    return [sys.executable, '-c', f'import sys; from {module} import main; sys.exit(main())']


@pytest.fixture
def start_tool():
    """
    Return a function that starts a bag tool as a subprocess.

    Use it as ``start_tool('record', '-o', path)``.

    Output is captured as text; every process still running at the end of the
    test is interrupted, then killed.
    """
    modules = {'record': 'xr_planner_ros.bag.record', 'replay': 'xr_planner_ros.bag.replay',
               'report': 'xr_planner_ros.bag.report'}
    processes = []

    def start(name: str, *args) -> subprocess.Popen:
        command = tool_command(name, modules[name]) + [str(arg) for arg in args]
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True, env=dict(os.environ))
        processes.append(process)
        return process

    yield start
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.communicate(timeout=PROCESS_STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.communicate()


def _wait_for(predicate, timeout_s: float) -> bool:
    """Poll ``predicate`` until it is true or ``timeout_s`` passed; return its last value."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_PERIOD_S)
    return True


@pytest.fixture
def wait_for():
    """Return a function of (predicate, timeout_s) that polls until true or timeout."""
    return _wait_for


@pytest.fixture
def spinning(ros_context):
    """
    Return a function that spins the node given to it in a background thread.

    The nodes are destroyed at the end of the test.
    """
    from xr_planner_ros.nodes.lean_executor import LeanExecutor
    executor = LeanExecutor(context=ros_context)
    thread = threading.Thread(target=executor.spin, daemon=True)
    nodes = []

    def spin(node):
        nodes.append(node)
        executor.add_node(node)
        if not thread.is_alive():
            thread.start()
        return node

    yield spin
    executor.shutdown()
    if thread.is_alive():
        thread.join(timeout=EXECUTOR_STOP_TIMEOUT_S)
    for node in nodes:
        node.destroy_node()


@pytest.fixture(scope='module')
def planner():
    """Return the core planner with the configuration defaults (the paper's task)."""
    from xr_planner_ros.core.parameter_files import load_planner_config
    from xr_planner_ros.core.planner import Planner
    return Planner(load_planner_config())


@pytest.fixture(scope='module')
def task(planner):
    """Return the paper's rest-to-rest task."""
    return planner.task(planner.config.start, planner.config.goal)
