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
The RRR arm's closed loop across three processes, in lockstep.

``xr-demo --config config/rrr.yaml`` starts the planner, controller and
plant as processes on the URDF chain (joint_states ``q1, q2, theta``, two
torques on ``controller/commands``), publishes the preset's goal and
measures the final error at the passive axis and the link angle: within
1 mm and 0.1 deg nominally and with the plant's masses 1 % off. The
visualizer, given the same URDF, draws the passive link where the chain's
joints put it.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from test_demo import run_demo, stop_group
from test_nodes_harness import (assert_ros_isolated, GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M,
                                make_node, make_probe, TopicLog, unique_namespace, wait_until)
from visualization_msgs.msg import MarkerArray

from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.nodes.conversions import joint_state_message
from xr_planner_ros.nodes.qos import STATE_QOS, VISUALIZATION_QOS
from xr_planner_ros.nodes.visualizer import VisualizerNode

ROOT = Path(__file__).resolve().parents[1]
RRR_CONFIG = ROOT / 'config' / 'rrr.yaml'
RRR_T = 8.156111
T_TOL_S = 1e-5
RRR_JOINTS = 3
EXIT_OK = 0
RRR_URDF = ROOT / 'urdf' / 'rrr.urdf'
MESSAGE_TIMEOUT_S = 20.0
STATE_STAMP_NS = 7_000_000_000
POSE_TOL = 1e-9


@pytest.mark.parametrize('label, mass_scale', [('nominal', 1.0), ('mass_plus_1pct', 1.01)])
def test_the_rrr_loop_reaches_the_goal_across_processes(ros_isolation, tmp_path, label,
                                                        mass_scale):
    """Lockstep, three processes: final error <= 1 mm and 0.1 deg at the passive axis."""
    assert_ros_isolated(ros_isolation)
    run = run_demo(tmp_path, '--config', str(RRR_CONFIG), '--mass-scale', str(mass_scale),
                   '--no-bag', '--namespace', unique_namespace(f'rrr_{label}'))
    stop_group(run.group)
    assert run.stdout.strip(), f'no summary; stderr: {run.stderr[-2000:]}'
    summary = json.loads(run.stdout)
    print(f"rrr {label}: T={summary['T']:.6f} s, final error "
          f"{1e3 * summary['final_position_error_m']:.3g} mm, "
          f"{math.degrees(summary['final_angle_error_rad']):.3g} deg, max tracking error "
          f"{1e3 * summary['max_tracking_error_m']:.3g} mm")
    assert summary['error'] is None, summary['error']
    assert run.returncode == EXIT_OK, run.stderr[-2000:]
    assert summary['T'] == pytest.approx(RRR_T, abs=T_TOL_S)
    assert len(summary['final_joints']) == RRR_JOINTS
    assert summary['final_position_error_m'] <= GOAL_POSITION_TOL_M
    assert abs(summary['final_angle_error_rad']) <= GOAL_ANGLE_TOL_RAD
    assert all(code == 0 for code in summary['exit_codes'].values()), summary['exit_codes']


def test_the_visualizer_draws_a_chain_at_its_passive_axis(ros_isolation, ros_context,
                                                          spinning):
    """RRR joint_states at the preset's start: passive link and CP at the axis (1.2, 0.2, 0)."""
    assert_ros_isolated(ros_isolation)
    probe = spinning(make_probe(ros_context, unique_namespace('chain_markers')))
    markers = TopicLog(probe, MarkerArray, 'robot_markers', VISUALIZATION_QOS)
    state_pub = probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    node = spinning(make_node(ros_context, VisualizerNode, probe.get_namespace(),
                              {'robot.urdf_file': str(RRR_URDF)}))
    config = load_planner_config(RRR_CONFIG)
    start = np.array([config.start.x, config.start.y, config.start.theta])
    joints = node.robot.joint_positions(start[:, None])[:, 0]
    wait_until(lambda: state_pub.get_subscription_count(), MESSAGE_TIMEOUT_S,
               'the visualizer to subscribe to joint_states')
    state_pub.publish(joint_state_message(joints, np.zeros(3), np.zeros(2), STATE_STAMP_NS,
                                          node.robot.joint_names))
    msg = markers.wait_for_count(1, MESSAGE_TIMEOUT_S)
    parts = {marker.ns: marker for marker in msg.markers}
    assert sorted(parts) == ['cp', 'passive_link']
    cp = parts['cp'].pose.position
    K = node.robot.K
    assert (cp.x, cp.y) == pytest.approx((start[0] + K, start[1]), abs=POSE_TOL)
