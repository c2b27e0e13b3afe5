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
1 mm and 0.1 deg nominally and with the plant's masses 1 % off.
"""

import json
import math
from pathlib import Path

import pytest
from test_demo import run_demo, stop_group
from test_nodes_harness import (assert_ros_isolated, GOAL_ANGLE_TOL_RAD, GOAL_POSITION_TOL_M,
                                unique_namespace)

ROOT = Path(__file__).resolve().parents[1]
RRR_CONFIG = ROOT / 'config' / 'rrr.yaml'
RRR_T = 8.156111
T_TOL_S = 1e-5
RRR_JOINTS = 3
EXIT_OK = 0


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
