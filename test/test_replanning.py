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

"""Re-planning policy and the controller's splice API, in milliseconds (no loop)."""

import math

import numpy as np
import pytest

from scipy.integrate import solve_ivp

from xr_planner_ros.core.controller import ControllerSettings, DFLController, Mode
from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.model import PPRParameters, PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.parameter_table import default_values, REPLAN_PARAMS
from xr_planner_ros.core.plant import Plant
from xr_planner_ros.core.reference import SampledReference
from xr_planner_ros.core.replanning import (GoalStatus, held_start, Measured, Motion, PlanJob,
                                            PlanKind, ReplanEvent, ReplanPolicy,
                                            ReplanSettings)
from xr_planner_ros.core.result import PlannerMode

ROBOT = PPRRobot(PPRParameters.uniform_bar(2.0, 1.5, 1.0, 1.0))
GOAL = Pose2D(1.5, 2.0, math.pi / 4.0)
OTHER = Pose2D(2.0, 1.0, 0.0)
DT = 0.005


def line_reference(duration=4.0, speed=0.25):
    """Return a reference moving along x at a constant rate, xi constant (API tests only)."""
    t = np.linspace(0.0, duration, 41)
    value = np.column_stack([0.5 + speed * t, np.ones_like(t), np.zeros_like(t),
                             np.full_like(t, -0.1)])
    rate = np.column_stack([np.full_like(t, speed), np.zeros((t.size, 3))])
    return SampledReference(t, value, rate, np.zeros_like(value))


def policy_with_motion(settings=None, start_t=0.0):
    """Return a policy that has published the line reference at ``start_t``."""
    policy = ReplanPolicy(settings or ReplanSettings.defaults(), ROBOT.link)
    policy.published(PlanJob(PlanKind.FROM_REST, GOAL), line_reference(), start_t)
    return policy


def measured(t, q, qd=(0.25, 0.0, 0.0)):
    """Return a measurement with the compensator of the line reference."""
    return Measured(t=t, q=np.asarray(q, float), qd=np.asarray(qd, float), xi=-0.1, eta=0.0)


def test_a_goal_mid_motion_is_spliced_at_the_lead_from_the_reference_state():
    """Switch instant = now + expected planning time + margin; start = reference there."""
    settings = ReplanSettings.defaults(plan_time_s=0.3, plan_budget_s=0.0, splice_margin_s=0.2)
    policy = policy_with_motion(settings)
    decision = policy.on_goal(OTHER, 1.0, at_rest=False)
    job = decision.job
    assert job.kind is PlanKind.SPLICE
    assert job.start_t == pytest.approx(1.5)
    assert job.start.x == pytest.approx(0.5 + 0.25 * 1.5)
    assert job.moving.rates == pytest.approx((0.25, 0.0, 0.0))
    assert (job.moving.xi, job.moving.eta) == pytest.approx((-0.1, 0.0))
    assert policy.in_flight is job


def test_the_lead_follows_the_longest_recent_plan():
    """A plan that took longer than expected lengthens the next splice's lead."""
    settings = ReplanSettings.defaults(plan_time_s=0.3, splice_margin_s=0.2)
    policy = policy_with_motion(settings)
    job = policy.on_goal(OTHER, 1.0, at_rest=False).job
    report = policy.finished(job, False, 'infeasible', 1.8)
    assert report.event is ReplanEvent.SPLICE_REFUSED
    assert policy.lead_s == pytest.approx(0.8 + 0.2)


def test_the_lead_covers_the_planning_budget_of_a_re_plan():
    """A splice's lead is at least the budget + margin; the budget is for re-plans only."""
    settings = ReplanSettings.defaults(plan_time_s=0.3, plan_budget_s=0.6, splice_margin_s=0.2)
    policy = policy_with_motion(settings)
    job = policy.on_goal(OTHER, 1.0, at_rest=False).job
    assert job.start_t == pytest.approx(1.0 + 0.6 + 0.2)
    config = load_planner_config()
    assert policy.job_config(job, config).fast.time_budget_s == 0.6
    from_rest = PlanJob(PlanKind.FROM_REST, GOAL)
    assert policy.job_config(from_rest, config).fast.time_budget_s == 0.0
    assert policy.job_config(from_rest, config).mode is config.mode


def test_a_plan_from_rest_does_not_set_the_lead_of_budgeted_re_plans():
    """A long first plan (no budget) says nothing of re-plans; without a budget it does."""
    for budget, lead in ((0.5, 0.5 + 0.2), (0.0, 4.0 + 0.2)):
        policy = ReplanPolicy(ReplanSettings.defaults(plan_budget_s=budget, splice_margin_s=0.2),
                              ROBOT.link)
        job = policy.on_goal(GOAL, 0.0, at_rest=True).job
        assert job.kind is PlanKind.FROM_REST
        policy.finished(job, True, '', 4.0)
        assert policy.lead_s == pytest.approx(lead)


def test_a_plan_from_a_held_robot_runs_in_the_recovery_mode_to_the_end():
    """``replan.recovery_mode`` reaches the job's configuration, the budget does not."""
    settings = ReplanSettings.defaults(recovery_mode='fast', plan_budget_s=0.4)
    policy = policy_with_motion(settings)
    now = policy.motions[-1].end_t + settings.settle_s + 0.1
    job = policy.check(held_measurement(now))
    assert job.from_held_robot
    base = load_planner_config()
    config = policy.job_config(job, base)
    assert config.mode is PlannerMode.FAST and config.fast.time_budget_s == 0.0
    assert config.limits.rho_min == settings.held_rho_min > base.limits.rho_min
    splice = policy.on_goal(OTHER, 1.0, at_rest=False).job
    assert policy.job_config(splice, base).limits == base.limits, 'only corrections'


def test_a_recovery_from_a_moving_robot_has_the_budget():
    """Its reference starts at the measurement: it is planned within the budget."""
    policy = policy_with_motion(ReplanSettings.defaults(plan_budget_s=0.4))
    job = policy.check(measured(1.0, (0.5 + 0.25 * 1.0 + 0.5, 1.0, 0.0)))
    assert job.kind is PlanKind.RECOVERY and not job.from_held_robot
    assert policy.budget_s(job) == 0.4


def test_the_goal_status_is_active_until_reached_after_settling():
    """A goal is active while it is planned, run and settled; then reached, at the goal."""
    settings = ReplanSettings.defaults()
    policy = ReplanPolicy(settings, ROBOT.link)
    assert policy.goal_status is GoalStatus.NONE
    job = policy.on_goal(GOAL, 0.0, at_rest=True).job
    assert policy.goal_status is GoalStatus.ACTIVE
    policy.finished(job, True, '', 0.5)
    policy.published(job, line_reference(), 1.0)
    end = policy.motions[-1].end_t
    at_goal = (1.5, 1.0, 0.0)
    assert policy.check(measured(end + 0.5 * settings.settle_s, at_goal, (0, 0, 0))) is None
    assert policy.goal_status is GoalStatus.ACTIVE, 'still settling'
    assert policy.check(measured(end + settings.settle_s, at_goal, (0, 0, 0))) is None
    assert policy.goal_status is GoalStatus.REACHED


def test_the_goal_status_is_given_up_at_the_recovery_limit_or_without_a_plan():
    """Off the goal with no recovery left, a fresh goal with no plan, a cancelled plan."""
    settings = ReplanSettings.defaults(max_recoveries=0)
    policy = policy_with_motion(settings)
    off = measured(policy.motions[-1].end_t + settings.settle_s, (1.4, 1.0, 0.0), (0, 0, 0))
    assert policy.check(off).event is ReplanEvent.RECOVERY_FAILED
    assert policy.goal_status is GoalStatus.GIVEN_UP
    policy = ReplanPolicy(settings, ROBOT.link)
    job = policy.on_goal(GOAL, 0.0, at_rest=True).job
    policy.finished(job, False, 'infeasible', 0.5)
    assert policy.goal_status is GoalStatus.GIVEN_UP
    job = policy.on_goal(OTHER, 1.0, at_rest=True).job
    policy.cancelled(job)
    assert policy.goal_status is GoalStatus.GIVEN_UP


def test_the_last_recovery_found_infeasible_gives_the_goal_up_at_once():
    """No check is needed to learn it: the recovery limit is reached with that failure."""
    settings = ReplanSettings.defaults(max_recoveries=1)
    policy = policy_with_motion(settings)
    job = policy.check(measured(1.0, (0.5 + 0.25 + 0.5, 1.0, 0.0)))
    report = policy.finished(job, False, 'infeasible', 1.2)
    assert report.event is ReplanEvent.RECOVERY_FAILED
    assert 'last recovery plan' in report.reason
    assert policy.goal_status is GoalStatus.GIVEN_UP


def test_a_goal_equal_to_the_current_target_is_ignored_with_the_reason():
    """The same pose (angle modulo a turn) is reported, not planned."""
    policy = policy_with_motion()
    decision = policy.on_goal(Pose2D(GOAL.x, GOAL.y, GOAL.theta + 2.0 * math.pi), 1.0, False)
    assert decision.job is None
    assert decision.report.event is ReplanEvent.SPLICE_REFUSED
    assert 'equals the current target' in decision.report.reason
    assert policy.in_flight is None


def test_a_goal_flood_keeps_one_job_in_flight_and_the_last_goal_wins():
    """100 goals in 1 s: each replaces the one in flight; only the last is delivered."""
    policy = policy_with_motion()
    jobs = [policy.on_goal(Pose2D(1.0 + 0.01 * k, 1.5, 0.0), 0.01 * k, False).job
            for k in range(100)]
    assert policy.in_flight is jobs[-1]
    for stale in jobs[:-1]:
        policy.cancelled(stale)
    assert policy.in_flight is jobs[-1]
    report = policy.finished(jobs[-1], True, '', 1.0)
    assert report.event is ReplanEvent.SPLICE
    assert report.goal == Pose2D(1.99, 1.5, 0.0)


def test_a_goal_at_rest_after_the_motion_is_planned_from_rest():
    """Nothing runs any more and the robot is still: today's plan from rest."""
    policy = policy_with_motion()
    assert policy.on_goal(OTHER, 10.0, at_rest=True).job.kind is PlanKind.FROM_REST
    assert ReplanPolicy(ReplanSettings.defaults(), ROBOT.link).on_goal(OTHER, 0.0,
                                                                       True).job.kind is \
        PlanKind.FROM_REST


def test_without_a_measured_state_or_before_the_motion_a_goal_is_planned_from_rest():
    """No joint_states, or a motion that has not begun with the robot still: from rest."""
    policy = policy_with_motion(start_t=1.0)
    assert policy.on_goal(OTHER, 2.0, at_rest=True, measured=False).job.kind is \
        PlanKind.FROM_REST
    assert policy.on_goal(GOAL.__class__(0.0, 0.0, 0.0), 0.5, at_rest=True).job.kind is \
        PlanKind.FROM_REST
    policy = policy_with_motion(start_t=1.0)
    assert policy.on_goal(OTHER, 1.5, at_rest=True).job.kind is PlanKind.SPLICE


def test_a_late_plan_is_refused_and_a_timely_one_spliced():
    """Ready after its switch instant: refused with the reason; before: a splice."""
    policy = policy_with_motion()
    job = policy.on_goal(OTHER, 1.0, at_rest=False).job
    late = policy.finished(job, True, '', job.start_t + 0.01)
    assert late.event is ReplanEvent.SPLICE_REFUSED and 'after its switch instant' in late.reason
    assert late.level == 'warn'
    job = policy.on_goal(OTHER, 2.0, at_rest=False).job
    assert policy.finished(job, True, '', 2.1).event is ReplanEvent.SPLICE


def test_a_goal_whose_switch_would_come_after_the_end_starts_from_the_motion_goal():
    """Nothing left to splice into: planned from rest at the motion's end, to start after it."""
    settings = ReplanSettings.defaults(plan_time_s=3.0, splice_margin_s=0.2)
    policy = policy_with_motion(settings)
    job = policy.on_goal(OTHER, 2.0, at_rest=False).job
    assert job.kind is PlanKind.AFTER_MOTION and job.moving is None
    assert (job.start.x, job.start.y) == pytest.approx((0.5 + 0.25 * 4.0, 1.0))
    assert job.start_t == pytest.approx(2.0 + 3.2)
    assert policy.finished(job, True, '', 4.0) is None, 'no re-planning event: a new motion'
    early = policy_with_motion(ReplanSettings.defaults(plan_time_s=1.9, splice_margin_s=0.2))
    job = early.on_goal(OTHER, 2.0, at_rest=False).job
    assert job.kind is PlanKind.AFTER_MOTION
    assert job.start_t == pytest.approx(4.0 + 0.2), 'at least the margin after the end'


@pytest.mark.parametrize('late', [False, True])
def test_a_refused_splice_is_planned_from_the_end_of_the_motion(late):
    """Infeasible from the switch state, or too late: the motion goes on, then the goal."""
    policy = policy_with_motion()
    job = policy.on_goal(OTHER, 1.0, at_rest=False).job
    ready_t = job.start_t + 0.01 if late else 1.2
    report = policy.finished(job, late, 'infeasible', ready_t)
    assert report.event is ReplanEvent.SPLICE_REFUSED and 'from its end' in report.reason
    after = policy.check(measured(ready_t + 0.01, (0.5 + 0.25 * (ready_t + 0.01), 1.0, 0.0)))
    assert after.kind is PlanKind.AFTER_MOTION and after.goal == OTHER
    assert after.start_t >= policy.motions[-1].end_t
    policy.cancelled(after)
    policy.finished(policy.on_goal(OTHER, 1.3, at_rest=False).job, False, 'infeasible', 1.4)
    newer = Pose2D(1.0, 1.5, 0.2)
    policy.on_goal(newer, 1.5, at_rest=False)
    assert policy.in_flight.goal == newer, 'a newer goal replaces the one waiting'
    policy.cancelled(policy.in_flight)
    assert policy.check(measured(1.6, (0.5 + 0.25 * 1.6, 1.0, 0.0))) is None


def test_a_goal_replaces_a_motion_that_waits_for_its_start():
    """Not spliced into a waiting motion: planned after the one that runs; restored if refused."""
    settings = ReplanSettings.defaults(plan_time_s=3.0, splice_margin_s=0.2)
    policy = policy_with_motion(settings)
    waiting = policy.on_goal(OTHER, 2.0, at_rest=False).job
    assert policy.finished(waiting, True, '', 2.5) is None
    policy.published(waiting, line_reference(), waiting.start_t)
    assert policy.on_goal(OTHER, 2.9, at_rest=False).report is not None, 'its goal: ignored'
    newer = Pose2D(1.0, 1.5, 0.2)
    job = policy.on_goal(newer, 3.0, at_rest=False).job
    assert job.kind is PlanKind.AFTER_MOTION
    assert (job.start.x, job.start.y) == pytest.approx((1.5, 1.0)), 'from the running end'
    assert len(policy.motions) == 1
    policy.finished(job, False, 'infeasible', 3.5)
    assert policy.motions[-1].start_t == pytest.approx(waiting.start_t), 'given back'


def test_a_preempted_splice_defers_nothing():
    """A splice that ends after a newer goal took over: its goal is not planned later."""
    policy = policy_with_motion()
    old = policy.on_goal(OTHER, 1.0, at_rest=False).job
    newer = Pose2D(1.0, 1.5, 0.2)
    policy.on_goal(newer, 1.1, at_rest=False)
    policy.finished(old, False, 'infeasible', 1.2)
    policy.cancelled(policy.in_flight)
    assert policy.check(measured(1.3, (0.5 + 0.25 * 1.3, 1.0, 0.0))) is None


def test_a_reference_after_the_motion_may_start_while_its_last_steps_run():
    """Tracking still, but the motion ends before the new start: no refusal."""
    controller = tracking_controller(line_reference())
    assert controller.start_refusal()
    assert controller.start_refusal(3.9)
    assert controller.start_refusal(4.1) == ''


def test_a_tracking_error_above_the_bound_asks_for_a_plan_from_the_measured_state():
    """The recovery job starts at the measurement, with its rates and compensator."""
    policy = policy_with_motion(ReplanSettings.defaults(tracking_error_m=0.05))
    assert policy.check(measured(1.0, (0.75 + 0.04, 1.0, 0.0))) is None
    job = policy.check(measured(1.0, (0.75 + 0.06, 1.0, 0.0), qd=(0.3, 0.0, 0.1)))
    assert job.kind is PlanKind.RECOVERY
    assert job.start_t == 1.0 and job.start.x == pytest.approx(0.81)
    assert job.moving.rates == (0.3, 0.0, 0.1)
    assert 'tracking error' in job.reason
    assert policy.check(measured(1.1, (2.0, 1.0, 0.0))) is None, 'one plan in flight'


def test_recoveries_are_limited_per_goal_and_spaced():
    """At most max_recoveries, recovery_interval_s apart; the next is reported as failed."""
    settings = ReplanSettings.defaults(max_recoveries=2, recovery_interval_s=0.5)
    policy = policy_with_motion(settings)
    off = (3.0, 1.0, 0.0)
    reports = []
    for t in np.arange(0.0, 3.0, DT):
        found = policy.check(measured(t, off))
        if isinstance(found, PlanJob):
            reports.append(policy.finished(found, False, 'no plan', t + 0.1))
        elif found is not None:
            reports.append(found)
    assert [r.event for r in reports] == [ReplanEvent.RECOVERY_FAILED] * 3
    assert 'no feasible plan' in reports[0].reason
    assert reports[1].stamp_t >= reports[0].stamp_t + 0.1 + 0.5
    assert 'it was the last recovery plan' in reports[1].reason
    assert 'limit of 2 recovery plans' in reports[2].reason
    assert reports[2].level == 'error'
    policy.published(PlanJob(PlanKind.FROM_REST, OTHER), line_reference(), 5.0)
    assert isinstance(policy.check(measured(5.0, off)), PlanJob), 'a new goal resets the count'


def test_off_the_goal_after_the_motion_asks_for_a_recovery_after_settling():
    """After T + settle_s a pose off the goal by more than the tolerance is lost."""
    policy = policy_with_motion(ReplanSettings.defaults(settle_s=1.0, goal_tolerance_m=1e-3))
    end = (0.5 + 0.25 * 4.0, 1.0, 0.0)
    assert policy.check(measured(4.5, (end[0] + 0.01, 1.0, 0.0))) is None, 'settling'
    assert policy.check(measured(5.5, end, qd=(0, 0, 0))) is None, 'on the goal'
    job = policy.check(measured(5.5, (end[0], 1.0, 0.01), qd=(0, 0, 0.01)))
    assert job.kind is PlanKind.RECOVERY and 'off the goal' in job.reason


def test_a_published_motion_takes_over_at_its_start_and_drops_superseded_ones():
    """motion_at follows the switch instants; a new splice drops later waiting ones."""
    policy = policy_with_motion()
    first = policy.motions[0]
    policy.published(PlanJob(PlanKind.SPLICE, OTHER), line_reference(), 2.0)
    policy.published(PlanJob(PlanKind.SPLICE, OTHER), line_reference(), 3.0)
    assert policy.motion_at(1.9) is first and policy.motion_at(2.5).start_t == 2.0
    policy.published(PlanJob(PlanKind.SPLICE, GOAL), line_reference(), 1.5)
    assert [m.start_t for m in policy.motions] == [0.0, 1.5]


def test_settings_reject_negative_values():
    """A negative time or a negative recovery limit is refused with its name."""
    with pytest.raises(ValueError, match='replan.splice_margin_s'):
        ReplanSettings.defaults(splice_margin_s=-1.0)
    with pytest.raises(ValueError, match='replan.max_recoveries'):
        ReplanSettings.defaults(max_recoveries=-1)
    values = {**default_values(REPLAN_PARAMS), 'replan.splice_margin_s': 0.4,
              'replan.max_recoveries': 5, 'other': 1}
    assert ReplanSettings.from_values(values).splice_margin_s == 0.4


def tracking_controller(reference):
    """Return a controller on the paper's robot tracking ``reference`` from its start."""
    from xr_planner_ros.core.model import PPRParameters, PPRRobot
    controller = DFLController(PPRRobot(PPRParameters.uniform_bar(2.0, 1.5, 1.0, 1.0)),
                               ControllerSettings.defaults())
    controller.start(reference)
    return controller


def shifted(reference, t0):
    """Return the part of ``reference`` from ``t0`` on, as a reference of its own."""
    times = np.concatenate([[t0], reference.t[reference.t > t0]])
    states = [reference.at(t) for t in times]
    return SampledReference(times - t0, [s.value for s in states], [s.rate for s in states],
                            [s.accel for s in states])


def test_the_controller_switches_at_the_instant_without_a_jump():
    """Before the switch the old reference runs; at it the new one, time and compensator on."""
    old = line_reference()
    controller = tracking_controller(old)
    q, qd = np.array([0.5, 1.0, 0.0]), np.array([0.25, 0.0, 0.0])
    controller.step(0.0, q, qd, DT)
    new = shifted(old, 1.0)
    controller.splice(new, 1.0, now_t=0.0)
    assert controller.splice_refusal(new, 1.0, 0.0) == ''
    controller.step(0.995, q, qd, DT)
    assert controller.reference is old
    before = controller.compensator
    controller.step(1.0, q, qd, DT)
    assert controller.reference is new and controller.reference_offset == 1.0
    assert controller.mode is Mode.TRACKING
    np.testing.assert_allclose(controller.goal_joints, new.at(new.duration).value[:3])
    assert controller.compensator.xi == pytest.approx(before.xi, abs=1e-3)


def test_the_controller_refuses_a_splice_that_would_jump_or_comes_too_late():
    """A start off the running reference, a switch in the past, no motion: reasons."""
    old = line_reference()
    controller = tracking_controller(old)
    new = shifted(old, 1.0)
    assert 'away from the running reference' in controller.splice_refusal(new, 1.2, 0.0)
    assert 'in the past' in controller.splice_refusal(new, 1.0, 1.0)
    with pytest.raises(ValueError, match='would jump'):
        controller.splice(new, 1.5, 0.0)
    idle = DFLController(controller.robot, ControllerSettings.defaults())
    assert 'no motion to splice into' in idle.splice_refusal(new, 1.0, 0.0)
    with pytest.raises(ValueError, match='needs a motion'):
        idle.adopt(new, 0.0)


def test_a_later_splice_is_checked_against_the_waiting_one():
    """Two splices in a row: the second continues the first, which keeps its switch."""
    old = line_reference()
    controller = tracking_controller(old)
    first = shifted(old, 1.0)
    controller.splice(first, 1.0, 0.0)
    second = shifted(first, 1.0)
    controller.splice(second, 2.0, 0.5)
    q, qd = np.array([0.5, 1.0, 0.0]), np.array([0.25, 0.0, 0.0])
    controller.step(1.0, q, qd, DT)
    assert controller.reference is first
    controller.step(2.0, q, qd, DT)
    assert controller.reference is second and controller.reference_offset == 2.0


def test_adopt_keeps_the_compensator_and_places_the_reference_in_time():
    """A re-plan from the measured state: reference t = 0 at the measurement instant."""
    old = line_reference()
    controller = tracking_controller(old)
    controller.xi, controller.eta = -0.2, 0.05
    new = shifted(old, 0.5)
    controller.adopt(new, 0.5)
    assert controller.compensator.xi == -0.2 and controller.compensator.eta == 0.05
    assert controller.reference is new and controller.reference_offset == 0.5


def test_a_kick_changes_the_plant_rates_and_a_bad_one_is_refused():
    """The test hook adds to the joint rates; the wrong length raises with the reason."""
    from xr_planner_ros.core.model import PPRParameters, PPRRobot
    plant = Plant(PPRRobot(PPRParameters.uniform_bar(2.0, 1.5, 1.0, 1.0)), [0.5, 1.0, 0.0])
    plant.kick([0.0, 0.0, 1.5])
    assert plant.qd.tolist() == [0.0, 0.0, 1.5]
    with pytest.raises(ValueError, match='3 finite joint rate changes'):
        plant.kick([1.0])


def test_motion_end_and_state():
    """A motion's end is its start plus the reference duration."""
    motion = Motion(reference=line_reference(), start_t=2.0, goal=GOAL)
    assert motion.end_t == 6.0
    assert motion.at(3.0).value[0] == pytest.approx(0.75)


def test_classify_reference_by_mode_and_start():
    """Tracking: future start -> splice (or refuse); past start -> adopt up to the age limit."""
    from xr_planner_ros.core.replanning import classify_reference, ReferenceAction
    old = line_reference()
    controller = tracking_controller(old)
    new = shifted(old, 1.0)

    def action(start_t, now_t, reference=new):
        return classify_reference(controller, reference, start_t, now_t, 1e-6, 0.05, 2.0)

    assert action(1.0, 0.5).action is ReferenceAction.SPLICE
    refused = action(1.2, 0.5)
    assert refused.action is ReferenceAction.REFUSE and 'splice refused' in refused.reason
    assert action(0.5, 1.0).action is ReferenceAction.ADOPT
    old_plan = action(0.5, 3.0)
    assert old_plan.action is ReferenceAction.REFUSE and 'up to 2 s ago' in old_plan.reason
    assert action(None, None).action is ReferenceAction.START
    after_end = action(4.2, 3.5, reference=line_reference())
    assert after_end.action is ReferenceAction.START, 'a reference after the motion starts anew'
    controller.mode = Mode.HOLDING
    assert action(5.0, 4.5).action is ReferenceAction.START
    assert action(4.49, 4.5).action is ReferenceAction.START
    assert action(4.0, 4.5).action is ReferenceAction.ADOPT


def test_settings_have_no_defaults_of_their_own():
    """The parameter table is the one home of the defaults of both loop settings."""
    from dataclasses import fields, MISSING
    from xr_planner_ros.core.parameter_table import CONTROLLER_PARAMS
    for cls in (ControllerSettings, ReplanSettings):
        assert all(f.default is MISSING for f in fields(cls)), cls.__name__
    assert ReplanSettings.defaults() == ReplanSettings.from_values(default_values(REPLAN_PARAMS))
    assert ControllerSettings.defaults().poles == tuple(
        default_values(CONTROLLER_PARAMS)['controller.poles'])


HELD_RATE = 0.02
HELD_LEAD_S = 0.7


def held_measurement(t, theta=0.3, theta_d=HELD_RATE):
    """Return a robot held at (1.5, 2.0) with its link turning at ``theta_d``."""
    return Measured(t=t, q=np.array([1.5, 2.0, theta]), qd=np.array([0.0, 0.0, theta_d]),
                    xi=0.0, eta=0.0)


def test_a_held_link_in_the_plane_turns_at_a_constant_rate():
    """g0 = 0: theta advances by omega t, the axis stays; the compensator is left free."""
    pose, moving = held_start(ROBOT.link, held_measurement(0.0), HELD_LEAD_S)
    assert (pose.x, pose.y) == (1.5, 2.0)
    assert pose.theta == pytest.approx(0.3 + HELD_RATE * HELD_LEAD_S, abs=1e-12)
    assert moving.rates == pytest.approx((0.0, 0.0, HELD_RATE), abs=1e-12)
    assert moving.xi is None and moving.eta is None


def test_a_held_link_under_gravity_swings_as_a_pendulum():
    """g0 != 0: the prediction agrees with an independent integration of K theta'' = -cos g0."""
    robot = PPRRobot(PPRParameters.uniform_bar(2.0, 1.5, 1.0, 1.0, g0=9.81))
    link = robot.link
    pose, moving = held_start(link, held_measurement(0.0, theta=-1.0, theta_d=0.5), 1.3)
    exact = solve_ivp(lambda t, y: [y[1], -link.g0 * math.cos(y[0]) / link.K],
                      (0.0, 1.3), [-1.0, 0.5], rtol=1e-12, atol=1e-12).y[:, -1]
    assert pose.theta == pytest.approx(exact[0], abs=1e-6)
    assert moving.rates[2] == pytest.approx(exact[1], abs=1e-6)


def test_a_held_robot_off_the_goal_is_recovered_from_its_state_ahead():
    """After the motion, held with the link turning: the recovery starts a lead ahead."""
    settings = ReplanSettings.defaults(plan_time_s=0.5, splice_margin_s=0.2,
                                       held_lead_factor=1.5)
    policy = policy_with_motion(settings)
    end = policy.motions[-1].end_t
    now = end + settings.settle_s + 0.1
    job = policy.check(held_measurement(now))
    assert job.kind is PlanKind.RECOVERY
    lead = 1.5 * 0.5 + 0.2
    assert job.start_t == pytest.approx(now + lead)
    assert job.start.theta == pytest.approx(0.3 + HELD_RATE * lead)
    assert job.moving.rates == pytest.approx((0.0, 0.0, HELD_RATE))
    assert 'from the held robot' in job.reason


def test_a_slow_axis_mid_motion_is_no_held_robot():
    """Tracking lost while the controller tracks: recovered from the measurement, at once."""
    policy = policy_with_motion()
    job = policy.check(held_measurement(1.0), controller_mode=Mode.TRACKING)
    assert job.kind is PlanKind.RECOVERY and job.start_t == pytest.approx(1.0)
    assert not job.from_held_robot


def test_a_moving_robot_is_recovered_from_its_measurement():
    """Tracking lost mid-motion with the axis moving: the recovery starts at the measurement."""
    policy = policy_with_motion()
    off_m = 2.0 * policy.settings.tracking_error_m
    job = policy.check(measured(1.0, (0.5 + 0.25 + off_m, 1.0, 0.0)))
    assert job.kind is PlanKind.RECOVERY
    assert job.start_t == pytest.approx(1.0)
    assert job.moving.rates == pytest.approx((0.25, 0.0, 0.0))


@pytest.mark.parametrize('mode', [Mode.READY, Mode.RECOVERING, Mode.FAULT])
def test_a_controller_out_of_its_motion_voids_it_the_same_goal_is_planned_again(mode):
    """After a fault the old motion's timeline means nothing: the goal is planned, from rest."""
    policy = policy_with_motion()
    decision = policy.on_goal(GOAL, 1.0, at_rest=True, controller_mode=mode)
    assert decision.job is not None and decision.job.kind is PlanKind.FROM_REST
    assert policy.motions == []


def test_a_mode_report_older_than_the_motion_start_voids_nothing():
    """The controller said ready before the motion started: the motion stands, a goal splices."""
    policy = policy_with_motion(start_t=1.0)
    decision = policy.on_goal(OTHER, 2.0, at_rest=False, controller_mode=Mode.READY, mode_t=0.9)
    assert decision.job.kind is PlanKind.SPLICE
    assert policy.motions


def test_a_late_recovery_from_a_held_robot_is_not_published():
    """Ready after its switch instant: reported as failed, nothing published, tried again."""
    settings = ReplanSettings.defaults(plan_time_s=0.5, splice_margin_s=0.2)
    policy = policy_with_motion(settings)
    now = policy.motions[-1].end_t + settings.settle_s + 0.1
    job = policy.check(held_measurement(now))
    ready_t = job.start_t + 0.1
    report = policy.finished(job, True, '', ready_t)
    assert report.event is ReplanEvent.RECOVERY_FAILED
    assert 'after its start: not published' in report.reason
    # The latest state is older than the moment the plan was ready.
    retry = policy.check(held_measurement(ready_t - 0.005))
    assert retry is not None, 'a plan that came late is tried again at once'
    assert retry.start_t - retry.submitted_t > ready_t - job.submitted_t, \
        'with a lead longer than the late plan took'


def test_a_goal_for_a_held_robot_with_a_turning_link_starts_ahead():
    """The controller holds after a fault, the link turns: planned from the held state."""
    settings = ReplanSettings.defaults(plan_time_s=0.5, splice_margin_s=0.2,
                                       held_lead_factor=1.0)
    policy = policy_with_motion(settings)
    job = policy.on_goal(OTHER, 2.0, at_rest=False, controller_mode=Mode.RECOVERING,
                         robot=held_measurement(1.95)).job
    assert job.kind is PlanKind.FROM_HOLD
    assert job.start_t == pytest.approx(2.7)
    assert job.start.theta == pytest.approx(0.3 + HELD_RATE * 0.75)
    assert policy.finished(job, True, '', 2.5) is None
    late = policy.on_goal(GOAL, 3.0, at_rest=False, controller_mode=Mode.READY,
                          robot=held_measurement(3.0)).job
    assert policy.finished(late, True, '', 4.0).event is ReplanEvent.SPLICE_REFUSED


def test_a_late_goal_plan_from_a_held_robot_is_planned_again_with_a_longer_lead():
    """Ready after its start: not published, and planned again at once (at most the limit)."""
    settings = ReplanSettings.defaults(plan_time_s=0.5, splice_margin_s=0.2, max_recoveries=2)
    policy = policy_with_motion(settings)
    job = policy.on_goal(OTHER, 2.0, at_rest=False, controller_mode=Mode.RECOVERING,
                         robot=held_measurement(1.95)).job
    for attempt in (1, 2):
        ready_t = job.start_t + 0.1
        report = policy.finished(job, True, '', ready_t)
        assert report.event is ReplanEvent.SPLICE_REFUSED
        assert f'planned again ({attempt} of 2)' in report.reason
        retry = policy.check(held_measurement(ready_t), controller_mode=Mode.RECOVERING)
        assert retry.kind is PlanKind.FROM_HOLD and retry.goal == OTHER
        assert retry.start_t - ready_t > ready_t - job.submitted_t
        assert retry.start.theta == pytest.approx(0.3 + HELD_RATE * (retry.start_t - ready_t))
        job = retry
    report = policy.finished(job, True, '', job.start_t + 0.1)
    assert 'planned again' not in report.reason
    assert policy.check(held_measurement(job.start_t + 0.2),
                        controller_mode=Mode.RECOVERING) is None


def test_a_new_goal_drops_a_pending_retry_from_a_held_robot():
    """The last goal wins: a late plan's retry is forgotten when a newer goal comes."""
    policy = policy_with_motion()
    job = policy.on_goal(OTHER, 2.0, at_rest=False, controller_mode=Mode.RECOVERING,
                         robot=held_measurement(1.95)).job
    policy.finished(job, True, '', job.start_t + 0.1)
    newer = policy.on_goal(GOAL, job.start_t + 0.2, at_rest=False,
                           controller_mode=Mode.RECOVERING,
                           robot=held_measurement(job.start_t + 0.2)).job
    assert newer.goal == GOAL
    policy.finished(newer, False, 'infeasible', newer.start_t - 0.1)
    assert policy.check(held_measurement(newer.start_t), controller_mode=Mode.RECOVERING) is None


def test_a_plan_from_rest_in_the_recovery_mode_sets_the_lead_from_a_held_robot():
    """A 3 s fast plan from rest: the first correction's lead covers it; a paper one does not."""
    for mode, lead in (('fast', 3.0 + 0.2), ('paper', 0.5 + 0.2)):
        settings = ReplanSettings.defaults(plan_time_s=0.5, plan_budget_s=0.5,
                                           splice_margin_s=0.2, recovery_mode='fast',
                                           held_lead_factor=1.0)
        policy = ReplanPolicy(settings, ROBOT.link)
        job = policy.on_goal(GOAL, 0.0, at_rest=True).job
        policy.finished(job, True, '', 3.0, mode=mode)
        assert policy.held_lead_s == pytest.approx(lead)
        assert policy.lead_s == pytest.approx(0.5 + 0.2)


def test_the_lead_of_a_plan_from_a_held_robot_follows_those_plans():
    """A 3 s correction plan lengthens the next correction's lead (1.5 x 3 s), not a splice's."""
    settings = ReplanSettings.defaults(plan_time_s=0.5, splice_margin_s=0.2,
                                       held_lead_factor=1.5)
    policy = policy_with_motion(settings)
    now = policy.motions[-1].end_t + settings.settle_s + 0.1
    job = policy.check(held_measurement(now))
    policy.finished(job, False, 'infeasible', now + 3.0)
    assert policy.held_lead_s == pytest.approx(1.5 * 3.0 + 0.2)
    assert policy.lead_s == pytest.approx(0.7)


def test_a_late_recovery_from_a_held_robot_does_not_count_as_a_recovery():
    """A correction that came late never ran: retried, at most max_recoveries times uncounted."""
    settings = ReplanSettings.defaults(max_recoveries=1)
    policy = policy_with_motion(settings)
    now = policy.motions[-1].end_t + settings.settle_s + 0.1
    job = policy.check(held_measurement(now))
    report = policy.finished(job, True, '', job.start_t + 0.1)
    assert 'not counted as a recovery (timing miss 1 of 1)' in report.reason
    assert policy.recoveries == 0
    retry = policy.check(held_measurement(job.start_t + 0.1))
    assert isinstance(retry, PlanJob) and retry.kind is PlanKind.RECOVERY
    report = policy.finished(retry, True, '', retry.start_t + 0.1)
    assert 'not counted' not in report.reason
    assert policy.recoveries == 1
    limit = policy.check(held_measurement(retry.start_t + 0.1))
    assert limit.event is ReplanEvent.RECOVERY_FAILED and 'limit' in limit.reason
    assert policy.goal_status is GoalStatus.GIVEN_UP
