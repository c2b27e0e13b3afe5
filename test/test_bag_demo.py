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
Bags against the real demo: report agrees with it, a replayed goal re-plans exactly.

One ``xr-demo --json`` run (lockstep, recorded to a bag) is shared by the
tests of this module.
"""

import json
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
CONFIG = PACKAGE_ROOT / 'config' / 'ppr.yaml'
DEMO_NAMESPACE = '/xr_demo'
DEMO_TIMEOUT_S = 300.0
REFERENCE_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 10.0
SUBSCRIBER_WAIT_S = 30.0
FINAL_ERROR_ATOL = 1e-12
TRACKING_ERROR_ATOL = 1e-6
POLL_S = 0.05


@pytest.fixture(scope='module')
def demo_run(tmp_path_factory):
    """Run ``xr-demo --json`` once, recording to a bag; return its summary."""
    out = tmp_path_factory.mktemp('demo_run')
    command = [sys.executable, '-m', 'xr_planner_ros.demo', '--json', '--out', str(out)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=DEMO_TIMEOUT_S,
                          env=dict(os.environ))
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout)
    assert summary['bag'] and Path(summary['bag']).is_dir()
    return summary


def test_report_gives_the_final_error_the_demo_printed(demo_run):
    """Recompute the final and tracking errors from the bag, without ROS."""
    from xr_planner_ros.bag.report import compute_report
    report = compute_report(demo_run['bag'])
    assert report['final_position_error_m'] == pytest.approx(
        demo_run['final_position_error_m'], abs=FINAL_ERROR_ATOL)
    assert report['final_angle_error_rad'] == pytest.approx(
        demo_run['final_angle_error_rad'], abs=FINAL_ERROR_ATOL)
    assert report['max_tracking_error_m'] == pytest.approx(
        demo_run['max_tracking_error_m'], abs=TRACKING_ERROR_ATOL)


def recorded_reference(bag):
    """Return the reference message recorded in the demo's bag."""
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import JointTrajectory
    from xr_planner_ros.bag.storage import BagSource
    with BagSource(bag) as source:
        messages = list(source.messages([f'{DEMO_NAMESPACE}/reference']))
    assert len(messages) == 1
    return deserialize_message(messages[0].data, JointTrajectory)


def start_planner():
    """Start a fresh planner in the demo's namespace (no plant: plans from task.start)."""
    command = [sys.executable, '-m', 'xr_planner_ros.nodes.planner', '--ros-args',
               '-r', f'__ns:={DEMO_NAMESPACE}', '--params-file', str(CONFIG)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, PYTHONUNBUFFERED='1'))


def replay_goal(bag):
    """Replay only the recorded goal, once the planner listens."""
    command = [sys.executable, '-m', 'xr_planner_ros.bag.replay', str(bag), '--topics',
               f'{DEMO_NAMESPACE}/goal', '--wait-for-subscribers', str(SUBSCRIBER_WAIT_S)]
    return subprocess.run(command, capture_output=True, text=True,
                          timeout=SUBSCRIBER_WAIT_S + REFERENCE_TIMEOUT_S, env=dict(os.environ))


def stop(process):
    """Interrupt a node process, then kill it if it does not stop."""
    if process.poll() is None:
        process.send_signal(subprocess.signal.SIGINT)
        try:
            process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def assert_same_points(replanned, recorded):
    """Every point of the two references is identical (the start stamp may differ)."""
    assert list(replanned.joint_names) == list(recorded.joint_names)
    assert len(replanned.points) == len(recorded.points)
    for new, old in zip(replanned.points, recorded.points):
        assert new.time_from_start == old.time_from_start
        for field in ('positions', 'velocities', 'accelerations', 'effort'):
            assert list(getattr(new, field)) == list(getattr(old, field)), field


def test_replayed_goal_reproduces_the_reference(demo_run, ros_context, spinning):
    """A fresh planner fed the bag's goal publishes exactly the recorded reference."""
    import rclpy
    from trajectory_msgs.msg import JointTrajectory
    from xr_planner_ros.nodes.qos import REFERENCE_QOS
    recorded = recorded_reference(demo_run['bag'])
    received = []
    node = rclpy.create_node('reference_probe', namespace=DEMO_NAMESPACE,
                             context=ros_context)
    node.create_subscription(JointTrajectory, 'reference', received.append, REFERENCE_QOS)
    spinning(node)
    planner = start_planner()
    try:
        replay = replay_goal(demo_run['bag'])
        assert replay.returncode == 0, replay.stderr[-2000:]
        deadline = time.monotonic() + REFERENCE_TIMEOUT_S
        while not received and time.monotonic() < deadline:
            assert planner.poll() is None, planner.stdout.read()[-2000:]
            time.sleep(POLL_S)
    finally:
        stop(planner)
    assert received, f'no reference; planner: {planner.stdout.read()[-3000:]}'
    assert_same_points(received[-1], recorded)
