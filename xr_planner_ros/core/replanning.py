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
Re-planning policy: splicing new goals into a motion, and recovering lost tracking.

The planner node feeds :class:`ReplanPolicy` with goals, plan outcomes and
measurements; the policy says what to plan, from which state, when the new
reference starts, and which event to report. It holds no ROS objects: its
times are seconds on the node's clock (any origin, the same for all calls).

*Splice.* A goal that arrives while a reference is running (or after its
end with the robot not yet at rest) is planned from the state of that reference at a
switch instant ``now + lead``, where ``lead`` is the expected planning time
(the largest of ``replan.plan_time_s``, ``replan.plan_budget_s`` and the
longest of the recent re-plans) plus ``replan.splice_margin_s``. Every
splice (and a plan after a motion, a recovery from a moving robot) is
searched within ``replan.plan_budget_s`` in fast mode, so that it is ready
by its switch instant. The state is the reference's pose, rates and
compensator ``(xi, eta)`` there, so the new plan continues the flat outputs
up to order 3 (position, velocity, ``xi``, ``eta``). A plan that is
infeasible, or ready after its switch instant, is refused and the running
motion goes on; its goal is then planned from rest at the motion's end.
A goal whose switch instant would come after the motion's end (nothing
left to splice into), or that arrives while a motion of its own waits for
its start (it replaces that one), is planned so too: it starts
``replan.splice_margin_s`` after the end (*after the motion*).

*Recovery.* While tracking, a position error above
``replan.tracking_error_m`` or an angle error above
``replan.tracking_error_rad``, and after the motion's end plus
``replan.settle_s`` a pose off the goal by more than ``replan.goal_tolerance_m``
or ``replan.goal_tolerance_rad``, ask for a plan from the measured state (the
joints and the controller's compensator). At most ``replan.max_recoveries``
recovery plans are made per goal, at least ``replan.recovery_interval_s``
apart (from the later of the plan and its start), except after a plan from
a held robot that came after its start, which is tried again at once; the
next one is reported as failed. Nothing is checked while a published motion waits for
its start. A robot found *held* (its
passive axis slower than ``replan.held_speed_m_s``: the controller holds
the active joints after the motion or after a fault, and the link may
still turn) is predicted to a switch instant ahead, as for a splice: the
axis stays, the link moves by its own equation (:func:`held_start`), and
the recovery reference starts there. A robot found moving is re-planned
from the measurement instant (its stamp), so the reference is in the past
when it arrives: the controller joins it where it is by then, and its
error dynamics absorb what the robot moved while the plan was made.

*Controller mode.* A goal is spliced only while the controller runs a
motion or its hold. When it reports another mode (a fault, its recovery
hold, ready) the motions published before are void: the goal is planned
from the robot's state, at rest or held, and a goal equal to the old
target is planned again.

*Coalescing.* Only one plan is in flight: a goal preempts the plan in
flight (the last goal wins), and no recovery starts while a plan is in
flight. A goal equal to the current target is ignored with the reason.
"""

import collections
from dataclasses import dataclass, replace
import enum
import math

import numpy as np

from .controller import Mode, SPLICE_MODES
from .flatness import Pose2D
from .integrate import rk4_step
from .parameter_table import REPLAN_PARAMS, TableFields
from .planner import MovingStart
from .reference import passive_acceleration
from .result import PlannerMode

# Recent planning times the lead takes its longest from.
PLAN_TIME_WINDOW = 8
# Published motions remembered (the running one and those waiting to switch in).
MOTIONS_KEPT = 8
# Two goals closer than this (and angles within it modulo a turn) are the same.
SAME_GOAL_TOL = 1e-9
# The held link is predicted in RK4 steps of at most this long [s].
HELD_PREDICTION_STEP_S = 0.01


# Topic of the re-planning events, relative to the planner's namespace.
REPLAN_EVENTS_TOPIC = 'planner/replan_events'


class ReplanEvent(enum.Enum):
    """Re-planning events, the ``name`` of a ``planner/replan_events`` status."""

    SPLICE = 'splice'
    SPLICE_REFUSED = 'splice_refused'
    RECOVERY = 'recovery'
    RECOVERY_FAILED = 'recovery_failed'


# Diagnostic level of each event (contract of ``planner/replan_events``).
EVENT_LEVELS = {ReplanEvent.SPLICE: 'ok', ReplanEvent.SPLICE_REFUSED: 'warn',
                ReplanEvent.RECOVERY: 'ok', ReplanEvent.RECOVERY_FAILED: 'error'}


class PlanKind(enum.Enum):
    """What a planning job is for."""

    FROM_REST = 'from_rest'
    FROM_HOLD = 'from_hold'
    SPLICE = 'splice'
    AFTER_MOTION = 'after_motion'
    RECOVERY = 'recovery'


class GoalStatus(enum.Enum):
    """Where the latest goal stands (``goal_status`` of the planner's ``/diagnostics``)."""

    NONE = 'none'            # no goal yet
    ACTIVE = 'active'        # being planned, run, settled or recovered
    REACHED = 'reached'      # replan.settle_s after its motion, within the goal tolerance
    GIVEN_UP = 'given_up'    # no plan for it, cancelled, or the recovery limit reached


# Jobs whose reference the controller starts as a motion of its own.
FRESH_STARTS = frozenset({PlanKind.FROM_REST, PlanKind.FROM_HOLD, PlanKind.AFTER_MOTION})


@dataclass(frozen=True)
class ReplanSettings(TableFields):
    """
    Limits of the re-planning policy (``replan.*`` parameters).

    Attributes
    ----------
    plan_time_s : float
        Planning time expected before any plan has been measured [s]; the
        lead of a splice never uses less.
    plan_budget_s : float
        Fast-mode planning budget of a splice, a plan after a motion and a
        recovery from a moving robot [s]: the search stops then with the
        best plan found (0: no limit). The lead never uses less.
    splice_margin_s : float
        Added to the expected planning time: the switch instant is that much
        later than a plan is expected to be ready [s].
    tracking_error_m, tracking_error_rad : float
        Tracking errors that start a recovery while a motion runs.
    goal_tolerance_m, goal_tolerance_rad : float
        After the motion: a pose further off the goal starts a recovery.
    settle_s : float
        Time after a motion's end before the goal check applies [s].
    held_speed_m_s : float
        A passive axis slower than this is held: plans start from its
        predicted state at a switch instant ahead [m/s].
    max_recoveries : int
        Recovery plans per goal.
    recovery_mode : str
        Planning mode (``paper``, ``fast``) of recovery plans and plans
        from a held robot.
    held_rho_min : float
        Least ``|rho|`` of a plan from a held robot [m/s^2] (``limits.rho_min``
        where that is larger): corrections stay away from the law's
        singularity.
    held_lead_factor : float
        The lead of a plan from a held robot, in multiples of the longest
        recent such plan (see :attr:`ReplanPolicy.held_lead_s`).
    recovery_interval_s : float
        Least time from a recovery plan's end to the next recovery [s]: the
        error dynamics absorb the start mismatch meanwhile.

    """

    PREFIX = 'replan.'
    SPECS = REPLAN_PARAMS

    plan_time_s: float
    plan_budget_s: float
    splice_margin_s: float
    tracking_error_m: float
    tracking_error_rad: float
    goal_tolerance_m: float
    goal_tolerance_rad: float
    settle_s: float
    held_speed_m_s: float
    max_recoveries: int
    recovery_mode: str
    held_rho_min: float
    held_lead_factor: float
    recovery_interval_s: float

    def __post_init__(self):
        """Reject negative times and tolerances, and a negative recovery limit."""
        for name in ('plan_time_s', 'plan_budget_s', 'splice_margin_s', 'tracking_error_m',
                     'tracking_error_rad', 'goal_tolerance_m', 'goal_tolerance_rad',
                     'settle_s', 'held_speed_m_s', 'held_rho_min', 'recovery_interval_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'replan.{name} must be finite and >= 0, got {value}')
        if self.max_recoveries < 0:
            raise ValueError(f'replan.max_recoveries must be >= 0, got {self.max_recoveries}')
        if not (math.isfinite(self.held_lead_factor) and self.held_lead_factor >= 1.0):
            raise ValueError('replan.held_lead_factor must be finite and >= 1, got '
                             f'{self.held_lead_factor}')


@dataclass(frozen=True)
class Motion:
    """
    A reference the planner published, on the policy's clock.

    Attributes
    ----------
    reference : SampledReference
        The samples as the controller received them.
    start_t : float
        Clock time of the reference's ``t = 0`` [s].
    goal : Pose2D
        The goal it ends at.
    starts_anew : bool
        Whether the controller starts it as a motion of its own (from rest,
        from a held robot, after a motion), not as a splice or a re-plan:
        until its start it waits there, and a newer goal replaces it.

    """

    reference: object
    start_t: float
    goal: Pose2D
    starts_anew: bool = False

    @property
    def end_t(self):
        """Return the clock time of the reference's end [s]."""
        return self.start_t + self.reference.duration

    def at(self, t):
        """Return the extended state of the reference at clock time ``t`` (held at the ends)."""
        return self.reference.at(t - self.start_t)


@dataclass(frozen=True)
class Measured:
    """
    A measured state: joints and the controller's compensator at one instant.

    Attributes
    ----------
    t : float
        Clock time of the measurement [s].
    q, qd : numpy.ndarray
        ``(x, y, theta)`` and rates.
    xi, eta : float
        The controller's compensator state.

    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    xi: float
    eta: float


@dataclass(frozen=True)
class PlanJob:
    """
    What to plan: the kind, the start (pose and motion), the goal and its start time.

    ``moving`` is None for a plan from rest. ``start_t`` is the clock time of
    the new reference's ``t = 0``: the switch instant of a splice, the
    measurement instant of a recovery, unset (None) for a plan from rest
    (the node stamps it when it publishes). ``reason`` says why.
    """

    kind: PlanKind
    goal: Pose2D
    start: Pose2D = None
    moving: MovingStart = None
    start_t: float = None
    submitted_t: float = 0.0
    reason: str = ''

    @property
    def from_held_robot(self):
        """
        Whether the job plans from a held robot, predicted ahead (``replan.recovery_mode``).

        A recovery from a moving robot is planned in the configured mode:
        it must be quick, since the reference starts at the measurement.
        """
        return self.kind is PlanKind.FROM_HOLD or (
            self.kind is PlanKind.RECOVERY and self.start_t > self.submitted_t)


@dataclass(frozen=True)
class Report:
    """
    One re-planning event to report.

    Attributes
    ----------
    event : ReplanEvent
        What happened.
    reason : str
        Why, in a sentence.
    stamp_t : float
        Clock time of the switch instant (the new reference's start) [s].
    goal : Pose2D
        The goal concerned.

    """

    event: ReplanEvent
    reason: str
    stamp_t: float
    goal: Pose2D

    @property
    def level(self):
        """Return the diagnostic level of the event."""
        return EVENT_LEVELS[self.event]


@dataclass(frozen=True)
class GoalDecision:
    """The policy's answer to a goal: a job to run, or the report of why not."""

    job: PlanJob = None
    report: Report = None


def same_goal(a, b):
    """Whether two goals are the same pose (angles modulo a turn)."""
    dtheta = math.remainder(a.theta - b.theta, 2.0 * math.pi)
    return (abs(a.x - b.x) <= SAME_GOAL_TOL and abs(a.y - b.y) <= SAME_GOAL_TOL
            and abs(dtheta) <= SAME_GOAL_TOL)


def held_start(link, measured, duration):
    """
    Predict a held robot ``duration`` seconds on: its pose and :class:`MovingStart`.

    The passive axis stays where it is, at rest; the link turns by its own
    equation with the axis still (``passive_acceleration`` with no axis
    acceleration: a free rotation in a horizontal plane, a pendulum under a
    gravity component). The compensator is left free, as for a start at
    rest: the held robot's effort may step when the new motion starts (with
    ``xi`` near ``-K theta'^2`` the law would be near its singularity).

    Parameters
    ----------
    link : PassiveLink
        ``K`` and ``g0``.
    measured : Measured
        The measurement (passive-axis ``q``, ``qd``).
    duration : float
        Time from the measurement to the predicted instant [s], >= 0.

    Returns
    -------
    tuple of (Pose2D, MovingStart)
        The predicted start.

    """
    still = np.zeros(2)

    def rate(_, state):
        return np.array([state[1], passive_acceleration(link, state[0], still)])

    state = np.array([float(measured.q[2]), float(measured.qd[2])])
    steps = max(1, math.ceil(duration / HELD_PREDICTION_STEP_S))
    for _ in range(steps if duration > 0.0 else 0):
        state = rk4_step(rate, state, duration / steps).state
    theta, theta_d = float(state[0]), float(state[1])
    pose = Pose2D(float(measured.q[0]), float(measured.q[1]), theta)
    return pose, MovingStart(rates=(0.0, 0.0, theta_d))


def moving_start_of(state):
    """Return the pose and :class:`MovingStart` of an extended reference state."""
    pose = Pose2D(*(float(v) for v in state.value[:3]))
    moving = MovingStart(rates=tuple(float(v) for v in state.rate[:3]),
                         xi=float(state.value[3]), eta=float(state.rate[3]))
    return pose, moving


class ReplanPolicy:
    """
    When to splice, the switch instant, when to recover, the limits, coalescing.

    Parameters
    ----------
    settings : ReplanSettings
        The limits.
    link : PassiveLink
        The robot's passive link (the held-link prediction).

    Attributes
    ----------
    goal_status : GoalStatus
        Where the latest goal stands: active from its arrival, reached when
        :meth:`check` finds the robot on it ``replan.settle_s`` after its
        motion, given up without a plan or recovery left.

    """

    def __init__(self, settings, link):
        self.settings = settings
        self.link = link
        self.motions = []
        self.in_flight = None
        self.recoveries = 0
        self._exhausted = False
        self._quiet_until = -math.inf
        self._plan_times = collections.deque(maxlen=PLAN_TIME_WINDOW)
        self._held_plan_times = collections.deque(maxlen=PLAN_TIME_WINDOW)
        self._deferred = None
        self._replaced = None
        self._held_retry = None
        self._held_retries = 0
        self.goal_status = GoalStatus.NONE

    @property
    def expected_plan_time_s(self):
        """
        Return the planning time to expect of a re-plan [s].

        The largest of ``replan.plan_time_s``, ``replan.plan_budget_s`` and
        the recent re-plans (plans from rest too when re-plans have no
        budget: they are then searched alike).
        """
        return max([self.settings.plan_time_s, self.settings.plan_budget_s,
                    *self._plan_times])

    def budget_s(self, job):
        """
        Return the fast-mode planning budget of ``job`` [s] (0: none).

        A splice, a plan after a motion and a recovery from a moving robot
        have ``replan.plan_budget_s``: each must be ready by an instant the
        running motion sets. A plan from rest and a plan from a held robot
        (whose lead follows those plans) search to the end: a correction
        of a held robot is small, and a short search finds poor ones.
        """
        budgeted = job.kind in (PlanKind.SPLICE, PlanKind.AFTER_MOTION) or (
            job.kind is PlanKind.RECOVERY and not job.from_held_robot)
        return self.settings.plan_budget_s if budgeted else 0.0

    def job_config(self, job, config):
        """
        Return the planner configuration of ``job``.

        ``config`` with the job's fast-mode time budget; for a plan from a
        held robot, in ``replan.recovery_mode`` and with ``|rho|`` at least
        ``replan.held_rho_min``.
        """
        config = replace(config, fast=replace(config.fast, time_budget_s=self.budget_s(job)))
        if not job.from_held_robot:
            return config
        limits = replace(config.limits,
                         rho_min=max(config.limits.rho_min, self.settings.held_rho_min))
        return replace(config, mode=PlannerMode(self.settings.recovery_mode), limits=limits)

    @property
    def held_lead_s(self):
        """
        Return the lead of a plan from a held robot [s].

        Such plans run in ``replan.recovery_mode``, which may take longer than
        the others, and search to the end, which on a busy machine takes
        longer from one plan to the next: the lead is
        ``replan.held_lead_factor`` times the longest of them (and of the
        expected planning time), plus the margin. A longer lead costs only
        time: the held robot's state is predicted to the switch instant.
        """
        longest = max([self.expected_plan_time_s, *self._held_plan_times])
        return self.settings.held_lead_factor * longest + self.settings.splice_margin_s

    @property
    def lead_s(self):
        """Return the time from a goal's arrival to its switch instant [s]."""
        return self.expected_plan_time_s + self.settings.splice_margin_s

    def motion_at(self, t):
        """Return the published motion in effect at clock time ``t`` (None before any)."""
        current = None
        for motion in self.motions:
            if motion.start_t <= t or current is None:
                current = motion
        return current

    @property
    def target(self):
        """Return the goal of the latest published motion (None before any)."""
        return self.motions[-1].goal if self.motions else None

    def on_goal(self, goal, now_t, at_rest, measured=True, controller_mode=None, robot=None,
                mode_t=None):
        """
        Decide how to plan a new goal.

        Parameters
        ----------
        goal : Pose2D
            The goal.
        now_t : float
            Clock time of its arrival [s].
        at_rest : bool
            Whether the robot was measured at rest.
        measured : bool
            Whether the robot's state is known (fresh joint_states); without
            it nothing is known to be moving and the goal is planned from
            rest.
        controller_mode : Mode, optional
            The controller's latest reported mode (None: not known yet, as
            if it ran the published motions).
        mode_t : float, optional
            Clock time of that report: one older than the latest motion's
            start says nothing of that motion (default: current).
        robot : Measured, optional
            The latest measurement: a robot held but not at rest is planned
            from its predicted state at a switch instant ahead.

        Returns
        -------
        GoalDecision
            A job (it preempts any plan in flight), or a report when the
            goal is ignored.

        """
        pending = self.in_flight.goal if self.in_flight is not None else None
        if controller_mode is not None and controller_mode not in SPLICE_MODES and \
                (mode_t is None or not self.motions or mode_t >= self.motions[-1].start_t):
            self.motions = []
        for label, known in (('the current target', self.target),
                             ('the goal being planned', pending)):
            if known is not None and same_goal(goal, known):
                return GoalDecision(report=Report(
                    ReplanEvent.SPLICE_REFUSED,
                    f'goal ({goal.x:g}, {goal.y:g}, {goal.theta:g}) equals {label}: '
                    'ignored', now_t, goal))
        self._deferred = None
        self._held_retry, self._held_retries = None, 0
        if self.motions and self.motions[-1].starts_anew and self.motions[-1].start_t > now_t:
            # A motion waiting for its start is no motion to splice into: the
            # new goal replaces it, as the controller replaces its pending
            # one (it is restored if the new goal brings no plan).
            self._replaced = self.motions.pop()
        switch_t = now_t + self.lead_s
        current = self.motion_at(now_t)
        under_way = current is not None and current.start_t <= now_t < current.end_t
        if not under_way and measured and not at_rest and robot is not None and \
                self.held(robot):
            job = self._from_held(goal, robot, now_t)
        elif current is None or not measured or (at_rest and not under_way):
            job = PlanJob(PlanKind.FROM_REST, goal, submitted_t=now_t, reason='new goal')
        elif switch_t >= self.motions[-1].end_t:
            job = self._after_motion(goal, now_t)
        else:
            running = self.motion_at(switch_t)
            pose, moving = moving_start_of(running.at(switch_t))
            job = PlanJob(PlanKind.SPLICE, goal, pose, moving, switch_t, now_t,
                          reason=f'splice at {switch_t - now_t:.3f} s ahead (expected planning '
                                 f'time {self.expected_plan_time_s:.3f} s)')
        self.in_flight = job
        self.goal_status = GoalStatus.ACTIVE
        return GoalDecision(job=job)

    def _from_held(self, goal, robot, now_t):
        """Return a job for ``goal`` from the held robot predicted ``held_lead_s`` ahead."""
        switch_t = now_t + self.held_lead_s
        pose, moving = held_start(self.link, robot, switch_t - robot.t)
        return PlanJob(PlanKind.FROM_HOLD, goal, pose, moving, switch_t, now_t,
                       reason=f'new goal from the held robot, {switch_t - now_t:.3f} s ahead')

    def _after_motion(self, goal, now_t):
        """
        Return a job for ``goal`` from rest at the end of the latest motion, once it ends.

        For a goal whose switch instant would come after the motion's end
        (nothing left to splice into), and for one whose splice was refused:
        the motion runs to its end, then the robot goes on to ``goal``.
        """
        last = self.motions[-1]
        end = last.at(last.end_t).value
        start_t = max(now_t + self.lead_s, last.end_t + self.settings.splice_margin_s)
        return PlanJob(PlanKind.AFTER_MOTION, goal, Pose2D(*(float(v) for v in end[:3])),
                       None, start_t, now_t,
                       reason=f'after the motion, from rest at its goal, '
                              f'{start_t - now_t:.3f} s ahead')

    def check(self, measured, controller_mode=None):
        """
        Look for lost tracking; return a recovery job, a failure report, or None.

        The robot counts as held (a recovery from its state predicted ahead)
        when its axis is slow and the controller does not run a motion: it
        reports a hold or a fault's recovery, or (its mode unknown) the
        motion has ended. A slow axis mid-motion is a moving robot's.

        Parameters
        ----------
        measured : Measured
            The latest measurement with the controller's compensator.
        controller_mode : Mode, optional
            The controller's latest reported mode.

        Returns
        -------
        PlanJob or Report or None
            A recovery job to run, the after-motion job of a goal whose
            splice was refused, the job of a goal from a held robot planned
            again (its plan came after its start), the report that the
            recovery limit is reached (once per goal), or None when all is
            well, a plan is in flight, or a published motion has not started
            yet. It also sets :attr:`goal_status`.

        """
        if self.in_flight is not None:
            return None
        if self._held_retry is not None:
            goal, self._held_retry = self._held_retry, None
            self.in_flight = self._from_held(goal, measured, measured.t)
            return self.in_flight
        motion = self.motion_at(measured.t)
        if motion is None:
            return None
        if self._deferred is not None:
            goal, self._deferred = self._deferred, None
            self.in_flight = self._after_motion(goal, measured.t)
            return self.in_flight
        if self._exhausted or measured.t < self._quiet_until or \
                self.motions[-1].start_t > measured.t:
            return None
        reason = self._lost(motion, measured)
        if not reason:
            if measured.t >= motion.end_t + self.settings.settle_s:
                self.goal_status = GoalStatus.REACHED
            return None
        self.goal_status = GoalStatus.ACTIVE
        if self.recoveries >= self.settings.max_recoveries:
            self._exhausted = True
            self.goal_status = GoalStatus.GIVEN_UP
            return Report(ReplanEvent.RECOVERY_FAILED,
                          f'{reason}; the limit of {self.settings.max_recoveries} recovery '
                          'plans for this goal is reached: the controller holds',
                          measured.t, motion.goal)
        self.recoveries += 1
        reason = f'recovery {self.recoveries} of {self.settings.max_recoveries}: {reason}'
        running = controller_mode is Mode.TRACKING if controller_mode is not None \
            else measured.t <= motion.end_t
        if self.held(measured) and not running:
            lead = self.held_lead_s
            start_t = measured.t + lead
            pose, moving = held_start(self.link, measured, lead)
            reason = f'{reason}; from the held robot, {lead:.3f} s ahead'
        else:
            start_t = measured.t
            pose = Pose2D(*(float(v) for v in measured.q[:3]))
            moving = MovingStart(rates=tuple(float(v) for v in measured.qd[:3]),
                                 xi=float(measured.xi), eta=float(measured.eta))
        job = PlanJob(PlanKind.RECOVERY, motion.goal, pose, moving, start_t, measured.t,
                      reason=reason)
        self.in_flight = job
        return job

    def held(self, measured):
        """Return whether the measured passive axis is slower than ``replan.held_speed_m_s``."""
        speed = float(np.hypot(measured.qd[0], measured.qd[1]))
        return speed <= self.settings.held_speed_m_s

    def _lost(self, motion, measured):
        """Say why the robot is off its motion, or return ``''``."""
        s = self.settings
        q = np.asarray(measured.q, float)
        if measured.t <= motion.end_t:
            desired = motion.at(measured.t).value
            distance = float(np.hypot(*(desired[:2] - q[:2])))
            angle = abs(float(desired[2] - q[2]))
            if distance > s.tracking_error_m:
                return (f'tracking error {distance:.4g} m exceeds replan.tracking_error_m = '
                        f'{s.tracking_error_m:g} m')
            if angle > s.tracking_error_rad:
                return (f'angle error {angle:.4g} rad exceeds replan.tracking_error_rad = '
                        f'{s.tracking_error_rad:g} rad')
            return ''
        if measured.t < motion.end_t + s.settle_s:
            return ''
        end = motion.at(motion.end_t).value
        distance = float(np.hypot(*(end[:2] - q[:2])))
        angle = abs(math.remainder(float(end[2] - q[2]), 2.0 * math.pi))
        if distance > s.goal_tolerance_m or angle > s.goal_tolerance_rad:
            return (f'{distance:.4g} m and {math.degrees(angle):.4g} deg off the goal '
                    f'{motion.end_t - motion.start_t + s.settle_s:.3f} s after the motion\'s '
                    f'start (tolerance {s.goal_tolerance_m:g} m, '
                    f'{math.degrees(s.goal_tolerance_rad):g} deg)')
        return ''

    def cancelled(self, job):
        """
        Forget a job that was preempted or cancelled: it is no longer in flight.

        A job cancelled while in flight (not preempted by a newer one) gives
        its goal up, unless a motion to that goal runs or waits: it goes on.
        """
        if self.in_flight is job:
            self.in_flight = None
            if self.target is None or not same_goal(self.target, job.goal):
                self.goal_status = GoalStatus.GIVEN_UP

    def finished(self, job, feasible, reason, now_t, mode=None):
        """
        Take a finished plan; say whether it may be published and what to report.

        Parameters
        ----------
        job : PlanJob
            The job that ended.
        feasible : bool
            Whether a feasible plan came out.
        reason : str
            Why not, when not feasible.
        now_t : float
            Clock time at which the plan is ready [s].
        mode : str, optional
            The plan's mode (``paper``, ``fast``). A plan from rest in
            ``replan.recovery_mode`` is searched as plans from a held robot
            are: its time also sets their lead.

        Returns
        -------
        Report or None
            The event (None for a plan from rest or after a motion: it is
            no re-plan). The plan may be published unless the event is a
            refusal or failure. A goal that brings no plan gives back the
            motion it replaced while that one waited for its start; a
            refused splice's goal is planned from the motion's end
            (:meth:`check` returns that job).

        """
        current = self.in_flight is job
        self._record_plan_time(job, max(now_t - job.submitted_t, 0.0), mode)
        report = self._finished(job, feasible, reason, now_t, current)
        if current and not feasible and job.kind in FRESH_STARTS:
            self.goal_status = GoalStatus.GIVEN_UP
        if current and not may_publish(feasible, report) and self._replaced is not None:
            self.motions.append(self._replaced)
        if current:
            self._replaced = None
        return report

    def _record_plan_time(self, job, took, mode):
        """Add a plan's time to the windows of the leads it predicts."""
        from_rest_alike = job.kind is PlanKind.FROM_REST and mode == self.settings.recovery_mode
        if job.from_held_robot or from_rest_alike:
            self._held_plan_times.append(took)
        if not job.from_held_robot and self.budget_s(job) == self.settings.plan_budget_s:
            self._plan_times.append(took)

    def _finished(self, job, feasible, reason, now_t, current):
        """Return the report of a finished plan (see :meth:`finished`); ``current``: in flight."""
        if current:
            self.in_flight = None
        if job.kind is PlanKind.FROM_REST:
            return None
        if job.kind is PlanKind.FROM_HOLD:
            if feasible and now_t >= job.start_t:
                late = (f'the plan from the held robot was ready {now_t - job.start_t:.3f} s '
                        'after its start: not published')
                if current and self._held_retries < self.settings.max_recoveries:
                    # A timing miss: planned again at once, with a lead that
                    # now covers this plan's time.
                    self._held_retry = job.goal
                    self._held_retries += 1
                    late += (f'; planned again ({self._held_retries} of '
                             f'{self.settings.max_recoveries})')
                elif current:
                    self.goal_status = GoalStatus.GIVEN_UP
                return Report(ReplanEvent.SPLICE_REFUSED, late, job.start_t, job.goal)
            return None
        if job.kind is PlanKind.RECOVERY:
            self._quiet_until = max(now_t, job.start_t) + self.settings.recovery_interval_s
            if not feasible:
                last = ''
                if current and self.recoveries >= self.settings.max_recoveries:
                    self.goal_status = GoalStatus.GIVEN_UP
                    last = '; it was the last recovery plan for this goal'
                return Report(ReplanEvent.RECOVERY_FAILED,
                              f'{job.reason}; no feasible plan from the measured state '
                              f'({reason}): the controller holds{last}', job.start_t, job.goal)
            if job.start_t > job.submitted_t and now_t >= job.start_t:
                # A timing miss, not a robot off its plan: try again with the
                # next state (any newer than the job's measurement), with a
                # lead that now covers this plan's time.
                self._quiet_until = job.submitted_t
                late = (f'{job.reason}; the plan from the held robot was ready '
                        f'{now_t - job.start_t:.3f} s after its start: not published')
                if current and self._held_retries < self.settings.max_recoveries:
                    # It never ran: it does not count as one of the goal's recoveries.
                    self.recoveries -= 1
                    self._held_retries += 1
                    late += (f'; not counted as a recovery (timing miss {self._held_retries} '
                             f'of {self.settings.max_recoveries})')
                return Report(ReplanEvent.RECOVERY_FAILED, late, job.start_t, job.goal)
            return Report(ReplanEvent.RECOVERY, job.reason, job.start_t, job.goal)
        if job.kind is PlanKind.AFTER_MOTION:
            return None if feasible else Report(
                ReplanEvent.SPLICE_REFUSED, f'infeasible from rest at the end of the motion '
                f'({reason}): the robot stays at its goal', job.start_t, job.goal)
        if not feasible:
            self._defer(job, current)
            return Report(ReplanEvent.SPLICE_REFUSED,
                          f'infeasible from the state at the switch instant ({reason}): the '
                          'current motion goes on, then the goal is planned from its end',
                          job.start_t, job.goal)
        if now_t >= job.start_t:
            self._defer(job, current)
            return Report(ReplanEvent.SPLICE_REFUSED,
                          f'the plan was ready {now_t - job.submitted_t:.3f} s after the goal, '
                          f'{now_t - job.start_t:.3f} s after its switch instant: the current '
                          'motion goes on, then the goal is planned from its end',
                          job.start_t, job.goal)
        return Report(ReplanEvent.SPLICE, f'spliced {job.start_t - job.submitted_t:.3f} s '
                      'after the goal', job.start_t, job.goal)

    def _defer(self, job, current):
        """Plan a refused splice's goal from the motion's end, unless a newer goal came."""
        if current:
            self._deferred = job.goal

    def published(self, job, reference, start_t):
        """
        Record a published reference (the motion in effect from ``start_t``).

        Later motions not yet started are dropped: the new one supersedes
        them. A new goal (not a recovery) resets the recovery count.
        """
        kept = [m for m in self.motions if m.start_t < start_t][1 - MOTIONS_KEPT:]
        self.motions = kept + [Motion(reference=reference, start_t=start_t, goal=job.goal,
                                      starts_anew=job.kind in FRESH_STARTS)]
        if job.kind is not PlanKind.RECOVERY:
            self.recoveries = 0
            self._exhausted = False


def may_publish(feasible, report):
    """Return whether a finished plan may be published: feasible, and no refusal or failure."""
    return feasible and (report is None or report.level == 'ok')


class ReferenceAction(enum.Enum):
    """What the controller does with a reference that arrives."""

    START = 'start'
    SPLICE = 'splice'
    ADOPT = 'adopt'
    REFUSE = 'refuse'


@dataclass(frozen=True)
class ReferenceDecision:
    """The controller's answer to a reference: the action, and the reason of a refusal."""

    action: ReferenceAction
    reason: str = ''


def classify_reference(controller, reference, start_t, now_t, splice_tolerance,
                       past_tolerance_s, replan_max_age_s):
    """
    Decide how a controller takes a reference: start, splice, adopt, or refuse.

    Parameters
    ----------
    controller : DFLController
        The controller (its mode and running reference).
    reference : SampledReference
        The reference that arrived.
    start_t, now_t : float or None
        Its start and the current time on the controller's time scale (None
        when no motion has started: the reference then starts from rest).
    splice_tolerance : float
        ``controller.splice_tolerance``.
    past_tolerance_s, replan_max_age_s : float
        How far in the past a reference from rest, and a re-plan from the
        measured state, may start [s].

    Returns
    -------
    ReferenceDecision
        ``START`` (the node's checks of a reference from rest apply: no
        motion, or holding and a start in the future or only just past),
        ``SPLICE`` (tracking, a start in the future that meets the running
        reference), ``ADOPT`` (a start in the past: a re-plan from the
        measured state) or ``REFUSE`` with the reason.

    """
    if controller.mode not in SPLICE_MODES or start_t is None:
        return ReferenceDecision(ReferenceAction.START)
    holding = controller.mode is Mode.HOLDING
    if start_t > now_t:
        if holding or controller.motion_ended_by(start_t):
            return ReferenceDecision(ReferenceAction.START)
        refusal = controller.splice_refusal(reference, start_t, now_t, splice_tolerance)
        if refusal:
            return ReferenceDecision(ReferenceAction.REFUSE, f'splice refused: {refusal}')
        return ReferenceDecision(ReferenceAction.SPLICE)
    age = now_t - start_t
    if holding and age <= past_tolerance_s:
        return ReferenceDecision(ReferenceAction.START)
    if age <= replan_max_age_s:
        return ReferenceDecision(ReferenceAction.ADOPT)
    return ReferenceDecision(ReferenceAction.REFUSE,
                             f'it starts {age:.3f} s in the past (a re-plan from the measured '
                             f'state may start up to {replan_max_age_s:g} s ago)')
