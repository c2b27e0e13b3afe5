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
Splices and recoveries in a lockstep loop of policy, controller and plant (no ROS).

Each run is deterministic: the plan is made at once and delivered a fixed
simulated time later (``PLAN_DELAY_S``, the time a plan takes).
"""

import math

import numpy as np
import pytest

from replan_loop import final_errors, ReplanLoop, scaled_robot
from xr_planner_ros.core.controller import ControllerSettings, Mode
from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.replanning import ReplanSettings

# Whole turns allowed: the paper's task then takes 7.55 s instead of 16.28 s.
OVERRIDES = ('optimizer.passive_winding=any',)
SPLICE_GOAL = Pose2D(2.0, 1.0, 0.0)
SPLICE_AT_S = 5.0
OUT_OF_RANGE = Pose2D(5.0, 5.0, 0.0)
PLAN_DELAY_S = 0.05
# The flat outputs 0..3 (CP position, velocity, acceleration, jerk) at a splice.
CONTINUITY_TOL = 1e-9
GOAL_TOL_M = 1e-3
GOAL_TOL_RAD = math.radians(0.1)
# The kick of the passive link that loses tracking [rad/s], and when [s].
KICK = (0.0, 0.0, 1.5)
KICK_AT_S = 1.0
KICK_TRACKING_BOUND_M = 0.01


@pytest.fixture(scope='module')
def planner():
    """Return the planner of the paper's robot and task, any winding."""
    return Planner(load_planner_config(overrides=OVERRIDES))


@pytest.fixture(scope='module')
def first_plan(planner):
    """Return the plan of the paper's task."""
    plan = planner.plan(planner.config.start, planner.config.goal)
    assert plan.result.feasible
    return plan


def loop_for(planner, plan, mass_factor=1.0, plan_delay_s=PLAN_DELAY_S, **replan):
    """Return a loop that starts ``plan`` at t = 0."""
    loop = ReplanLoop(planner, scaled_robot(planner.robot, mass_factor),
                      ControllerSettings.defaults(), ReplanSettings.defaults(**replan),
                      plan_delay_s=plan_delay_s)
    loop.start(plan)
    return loop


def end_pose(loop):
    """Return the end pose of the last published motion (its angle with the turns)."""
    motion = loop.policy.motions[-1]
    return motion.at(motion.end_t).value[:3]


def run_splice(planner, plan, mass_factor):
    """Send SPLICE_GOAL mid-motion; run to 1 s past the new motion's end."""
    loop = loop_for(planner, plan, mass_factor, settle_s=100.0)
    loop.run([(SPLICE_AT_S, SPLICE_GOAL)], SPLICE_AT_S + 1.0)
    return loop, loop.run_to_end(1.0)


@pytest.mark.parametrize('mass_factor', [1.0, 1.05])
def test_a_goal_mid_motion_is_spliced_without_a_jump(planner, first_plan, mass_factor):
    """One splice: the reference's flat outputs 0..3 continue; the robot ends at the new goal."""
    loop, record = run_splice(planner, first_plan, mass_factor)
    assert [r.event.value for r in record.reports] == ['splice']
    assert record.reports[0].stamp_t == pytest.approx(SPLICE_AT_S + loop.policy.lead_s)
    assert record.refusals == [] and len(record.switches) == 1
    assert np.max(record.flat_jumps[0]) <= CONTINUITY_TOL
    i = record.switches[0]
    forces = np.array(record.forces)
    assert np.max(np.abs(forces[i] - forces[i - 1])) < 10.0, 'only the snap may jump'
    assert np.max(record.position_error) < 0.03
    position, angle = final_errors(record, end_pose(loop))
    np.testing.assert_allclose(end_pose(loop)[:2], [SPLICE_GOAL.x, SPLICE_GOAL.y], atol=1e-9)
    assert position < GOAL_TOL_M
    assert angle < (GOAL_TOL_RAD if mass_factor == 1.0 else math.radians(1.0))


def test_splices_refused_for_a_late_plan_and_an_infeasible_goal_leave_the_motion(
        planner, first_plan):
    """
    A plan ready after its switch, then a goal out of range: both refused, motion on.

    Each refused goal is planned again from the motion's end; the newer one
    replaces the first, and is refused from rest too.
    """
    loop = loop_for(planner, first_plan, plan_delay_s=1.0, settle_s=100.0)
    record = loop.run([(2.0, SPLICE_GOAL), (4.0, OUT_OF_RANGE)], 5.0)
    record = loop.run_to_end(1.0)
    events = [(r.event.value, r.reason) for r in record.reports]
    assert [e for e, _ in events] == ['splice_refused'] * 3
    assert 'after its switch instant' in events[0][1]
    assert 'infeasible' in events[1][1] and 'joint range' in events[1][1]
    assert 'from rest at the end of the motion' in events[2][1]
    assert record.switches == []
    position, angle = final_errors(record, end_pose(loop))
    np.testing.assert_allclose(end_pose(loop)[:2], [planner.config.goal.x,
                                                    planner.config.goal.y], atol=1e-9)
    assert position < GOAL_TOL_M and angle < GOAL_TOL_RAD


def test_a_goal_refused_as_a_splice_is_reached_after_the_motion(planner, first_plan):
    """A plan ready after its switch instant: the motion ends, then the robot goes to the goal."""
    loop = loop_for(planner, first_plan, plan_delay_s=1.0, settle_s=100.0)
    loop.run([(2.0, SPLICE_GOAL)], 4.5)
    record = loop.run_to_end(1.0)
    assert [r.event.value for r in record.reports] == ['splice_refused']
    np.testing.assert_allclose(end_pose(loop)[:2], [SPLICE_GOAL.x, SPLICE_GOAL.y], atol=1e-9)
    position, angle = final_errors(record, end_pose(loop))
    assert position < GOAL_TOL_M and angle < GOAL_TOL_RAD


def run_kick(planner, plan, max_recoveries):
    """Kick the passive link at KICK_AT_S; run to 1 s past the last motion's end."""
    loop = loop_for(planner, plan, tracking_error_m=KICK_TRACKING_BOUND_M, settle_s=100.0,
                    max_recoveries=max_recoveries)
    loop.run([], KICK_AT_S + 2.0, kicks=[(KICK_AT_S, KICK)])
    return loop, loop.run_to_end(1.0)


def test_a_kicked_link_is_recovered_by_a_plan_from_the_measured_state(planner, first_plan):
    """Tracking lost after the kick: one recovery; the robot ends at the goal."""
    loop, record = run_kick(planner, first_plan, max_recoveries=3)
    assert [r.event.value for r in record.reports] == ['recovery']
    assert 'tracking error' in record.reports[0].reason
    assert record.reports[0].stamp_t == pytest.approx(KICK_AT_S, abs=0.1)
    position, angle = final_errors(record, end_pose(loop))
    assert position < GOAL_TOL_M
    assert angle < 2.0 * GOAL_TOL_RAD


def test_without_recovery_the_kicked_link_ends_off_the_goal(planner, first_plan):
    """The same kick with no recovery allowed: reported, and the link ends far off."""
    loop, record = run_kick(planner, first_plan, max_recoveries=0)
    assert [r.event.value for r in record.reports] == ['recovery_failed']
    assert 'limit of 0 recovery plans' in record.reports[0].reason
    _, angle = final_errors(record, end_pose(loop))
    assert angle > 3.0 * GOAL_TOL_RAD


def test_a_recovery_with_no_feasible_plan_holds_and_nothing_crashes(planner, first_plan):
    """A kick mid-motion from which no plan exists: failures reported, the hold goes on."""
    loop = loop_for(planner, first_plan, tracking_error_m=KICK_TRACKING_BOUND_M,
                    settle_s=100.0, max_recoveries=2, recovery_interval_s=0.2)
    record = loop.run([], 6.0, kicks=[(4.0, (0.0, 0.0, 0.5))])
    record = loop.run_to_end(0.5)
    events = [r.event.value for r in record.reports]
    assert events == ['recovery_failed'] * 3
    assert all('no feasible plan' in r.reason for r in record.reports[:2])
    assert 'limit of 2' in record.reports[2].reason
    assert record.modes[-1] is Mode.HOLDING
    assert np.all(np.isfinite(record.forces[-1]))
