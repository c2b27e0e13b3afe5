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
Planner node: goals in, latched minimum-time references out.

Topics (relative): subscribes ``goal_pose`` (geometry_msgs/PoseStamped, as
RViz's 2D Goal Pose tool and nav2 send it; frame ``frame_id`` or empty),
``goal`` (geometry_msgs/Pose2D, the older form), ``joint_states`` (where the
robot is, for plans from rest) and ``controller/compensator`` (the
controller's measurement, state and compensator of one instant, which
tracking is checked on and re-plans start from; sensor_msgs/JointState, see
:mod:`~xr_planner_ros.nodes.replan_messages`); publishes ``reference``
(trajectory_msgs/JointTrajectory, latched), ``planner/replan_events``
(diagnostic_msgs/DiagnosticStatus) and ``/diagnostics``.

Re-planning (:class:`~xr_planner_ros.core.replanning.ReplanPolicy`): a goal
that arrives mid-motion is spliced in at a switch instant ahead (the
reference is stamped with it); lost tracking is recovered by a plan from
the measured state (stamped with the measurement's instant). Each splice,
refusal, recovery and failed recovery goes to the log,
``planner/replan_events`` and ``/diagnostics``. Services: ``plan`` (nav_msgs/GetPlan, a
query that does not execute) and ``cancel`` (std_srvs/Trigger).

Every ``plan`` request is answered: requests wait in a first-in first-out
queue of :data:`PLAN_QUEUE_SIZE` (the running one included) and are planned
in order; one that finds the queue full gets an empty Path at once, and the
reason goes to the log and ``/diagnostics``. Each waiting request holds one
thread of the executor's pool (every other callback runs in the spinning
thread, see :class:`~xr_planner_ros.nodes.lean_executor.LeanExecutor`),
so the pool has :data:`RESERVED_THREADS` more than the queue, for the
refusals. At shutdown the waiting requests are released with an empty Path.

GetPlan's ``tolerance`` is not used: a plan ends exactly at the goal (the
rest-to-rest motion is planned to that pose), or there is none and the
reason is reported. A non-zero tolerance is logged once as ignored.
"""

import enum
import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Pose2D as Pose2DMsg, PoseStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from .conversions import (axis_samples, diagnostic_array, goal_from_pose_stamped, path_message,
                          pose2d_message, pose_from_pose2d, pose_from_pose_stamped,
                          reference_from_message, reference_message, state_from_joint_state,
                          time_msg, to_ns)
from .declared_parameters import DeclaredParameters
from .plan_process import InlineSolver, ProcessSolver
from .plan_worker import PlanRequest, PlanWorker
from .qos import DIAGNOSTICS_QOS, GOAL_QOS, REFERENCE_QOS, STATE_QOS
from .replan_messages import (COMPENSATOR_TOPIC, controller_mode_of, measurement_from_message,
                              REPLAN_EVENTS_TOPIC, replan_event_status)
from .lean_executor import BlockingCallbackGroup
from .runner import exit_with, spin_node
from ..core.loop_settings import PlannerNodeSettings
from ..core.parameter_table import NODE_PARAMS
from ..core.planner import Planner
from ..core.replanning import (may_publish, Measured, PlanJob, PlanKind, ReplanEvent,
                               ReplanPolicy, Report)
from ..core.result import Status
from ..core.units import NS_PER_S

NODE_NAME = 'planner'
# Longest wait of a plan request for its answer [s]; every job ends well
# before (cancel, the solver's watchdog), this only bounds a fault.
SERVICE_WAIT_S = 600.0
# Plan requests answered or waiting at one time (the running one included).
PLAN_QUEUE_SIZE = 8
# Pool threads beyond the queue: the refusals.
RESERVED_THREADS = 1
PLANNER_THREADS = PLAN_QUEUE_SIZE + RESERVED_THREADS
# Requests the service's reader keeps before they are taken (a burst of
# many clients must reach the callback to be answered or refused); the
# rest of the profile is that of services (reliable, volatile).
PLAN_REQUEST_DEPTH = 4 * PLAN_QUEUE_SIZE
# Replan events kept for a late subscriber (the recorder) and a burst of them.
REPLAN_EVENTS_QOS = QoSProfile(depth=100)
# The /diagnostics value that counts each re-planning event.
EVENT_COUNTERS = {ReplanEvent.SPLICE: 'splices', ReplanEvent.SPLICE_REFUSED: 'splices_refused',
                  ReplanEvent.RECOVERY: 'recoveries',
                  ReplanEvent.RECOVERY_FAILED: 'recoveries_failed'}
# Order of the diagnostic levels, to report the worse of two.
LEVEL_ORDER = ('ok', 'warn', 'error')
TOLERANCE_IGNORED = ('GetPlan tolerance is ignored: a plan ends exactly at the goal '
                     '(logged once)')


class PlannerState(enum.Enum):
    """What the planner is doing, as reported on ``/diagnostics``."""

    IDLE = 'idle'
    PLANNING = 'planning'
    PLANNED = 'planned'
    FAILED = 'failed'
    CANCELLED = 'cancelled'
    REFUSED = 'refused'


class PlannerNode(Node):
    """Thin adapter from goals and plan requests to the core planner."""

    def __init__(self, **kwargs):
        super().__init__('planner', **kwargs)
        self.params = DeclaredParameters(self, NODE_PARAMS[NODE_NAME],
                                         check=PlannerNodeSettings.from_values)
        self.settings = PlannerNodeSettings.from_values(self.params.values)
        self.planner = Planner(self.settings.config)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.latest_state = None
        self.latest_state_ns = None
        self.measurement = None
        self.policy = ReplanPolicy(self.settings.replan, self.planner.robot.link)
        self.controller_mode = None
        self.controller_mode_ns = None
        self._policy_lock = threading.Lock()
        # Held from a policy decision to the submission of its job: jobs reach
        # the worker in the order they were decided, so an older decision
        # never preempts a newer one.
        self._decide_lock = threading.Lock()
        self._clock_origin_ns = None
        self.replan_status = {counter: 0 for counter in EVENT_COUNTERS.values()}
        self.status = {'state': PlannerState.IDLE.value}
        # Goals and plan queries run on workers of their own (a query never
        # preempts a goal), each with its own solver.
        # The query child starts at the first GetPlan (most runs never ask).
        if self.settings.separate_process:
            self.solvers = {'goal': ProcessSolver(), 'query': ProcessSolver(start_now=False)}
        else:
            self.solvers = {'goal': InlineSolver(), 'query': InlineSolver()}
        self.worker = PlanWorker()
        self.query_worker = PlanWorker(preempt=False)
        self._plan_slots = threading.BoundedSemaphore(PLAN_QUEUE_SIZE)
        self._waiting = set()
        self._waiting_lock = threading.Lock()
        self._closing = False
        self.reference_pub = self.create_publisher(JointTrajectory, 'reference', REFERENCE_QOS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     DIAGNOSTICS_QOS)
        self.replan_pub = self.create_publisher(DiagnosticStatus, REPLAN_EVENTS_TOPIC,
                                                REPLAN_EVENTS_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_state, STATE_QOS)
        self.create_subscription(JointState, COMPENSATOR_TOPIC, self._on_measurement,
                                 STATE_QOS)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 DIAGNOSTICS_QOS)
        self.create_subscription(Pose2DMsg, 'goal', self._on_goal, GOAL_QOS)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal_pose, GOAL_QOS)
        self.create_service(GetPlan, 'plan', self._on_get_plan,
                            qos_profile=QoSProfile(depth=PLAN_REQUEST_DEPTH),
                            callback_group=BlockingCallbackGroup())
        self.create_service(Trigger, 'cancel', self._on_cancel)
        self.create_timer(self.settings.diagnostics_period_s, self._publish_status,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def cancel_pending(self):
        """Shutdown has begun: answer waiting plan requests (empty) and cancel every job."""
        self._closing = True
        with self._waiting_lock:
            for finished in self._waiting:
                finished.set()
        for worker in (self.worker, self.query_worker):
            worker.cancel()
        for solver in self.solvers.values():
            solver.begin_close()

    def destroy_node(self):
        """Cancel pending work, stop the workers and their solvers, then go."""
        self.cancel_pending()
        self.worker.stop()
        self.query_worker.stop()
        for solver in self.solvers.values():
            solver.close()
        return super().destroy_node()

    def _on_parameters_set(self, parameters):
        if self.params.refresh(parameters):
            self.settings = PlannerNodeSettings.from_values(self.params.values)
            self.planner = Planner(self.settings.config)
            with self._policy_lock:
                self.policy.settings = self.settings.replan

    def _on_state(self, msg):
        try:
            self.latest_state = state_from_joint_state(msg, self.planner.robot)
        except ValueError as exc:
            self.get_logger().warn(f'ignoring joint_states: {exc}', throttle_duration_sec=5.0)
            return
        self.latest_state_ns = self._now_ns()

    def _on_measurement(self, msg):
        try:
            self.measurement = measurement_from_message(msg, self.planner.robot)
        except ValueError as exc:
            self.get_logger().warn(f'ignoring {COMPENSATOR_TOPIC}: {exc}',
                                   throttle_duration_sec=5.0)
            return
        self._check_tracking()

    def _on_diagnostics(self, msg):
        mode = controller_mode_of(msg, self.get_namespace())
        if mode is not None:
            self.controller_mode = mode
            self.controller_mode_ns = to_ns(msg.header.stamp)

    def _mode_t(self):
        """Return the policy-clock time of the controller's latest mode report (None if none)."""
        stamp = self.controller_mode_ns
        return None if not stamp else self._clock_s(stamp)

    def _measurement(self):
        """Return the controller's latest measurement (None: none, or stale)."""
        measurement = self.measurement
        if measurement is None:
            return None
        state = measurement.state
        if self._now_ns() - state.stamp_ns > self.settings.state_timeout_s * NS_PER_S:
            return None
        axis = axis_samples(self.planner.robot, state.q, state.qd)
        return Measured(t=self._clock_s(state.stamp_ns), q=axis.q[0], qd=axis.qd[0],
                        xi=measurement.compensator.xi, eta=measurement.compensator.eta)

    def _check_tracking(self):
        """Ask the policy whether tracking is lost, and act on its answer."""
        with self._decide_lock:
            before = self.policy.goal_status
            self._act_on(self._due_check())
            if self.policy.goal_status is not before:
                self._publish_status()

    def _due_check(self):
        """Return the policy's answer on the latest state (needs the compensator of about now)."""
        measured = self._measurement()
        if measured is None:
            return None
        with self._policy_lock:
            return self.policy.check(measured, self.controller_mode)

    def _act_on(self, found):
        """Report a policy event, or plan its job (None: nothing to do)."""
        if isinstance(found, Report):
            self._replan_event(found)
        elif found is not None:
            self._submit_job(found, found.start)

    def _on_goal(self, msg):
        try:
            goal = pose_from_pose2d(msg)
            now_ns = self._now_ns()
            if now_ns == 0:
                raise ValueError('the clock has not started (use_sim_time without /clock yet '
                                 'and no joint_states): cannot stamp a reference')
        except ValueError as exc:
            self._report(PlannerState.REFUSED, reason=str(exc))
            return
        with self._decide_lock:
            self._decide_goal(goal, now_ns)

    def _decide_goal(self, goal, now_ns):
        """Ask the policy how to plan a goal, then plan or report it (decide lock held)."""
        with self._policy_lock:
            decision = self.policy.on_goal(goal, self._clock_s(now_ns), self._at_rest(),
                                           measured=self._state_fresh(now_ns),
                                           controller_mode=self.controller_mode,
                                           robot=self._measurement(),
                                           mode_t=self._mode_t())
        if decision.report is not None:
            self._replan_event(decision.report)
            return
        job = decision.job
        try:
            start = self._start_pose() if job.kind is PlanKind.FROM_REST else job.start
        except ValueError as exc:
            with self._policy_lock:
                self.policy.cancelled(job)
            self._report(PlannerState.REFUSED, reason=str(exc))
            return
        self._submit_job(job, start)

    def _submit_job(self, job, start):
        """Plan a policy job on the goal worker; its outcome goes to :meth:`_job_done`."""
        goal = job.goal

        def done(outcome):
            if outcome is None:
                with self._policy_lock:
                    self.policy.cancelled(job)
                return
            self._job_done(job, outcome)

        kind = '' if job.kind is PlanKind.FROM_REST else f'{job.kind.value} '
        self._submit(self.worker, self.solvers['goal'], start, goal,
                     f'{kind}goal ({goal.x:g}, {goal.y:g}, {goal.theta:g})', done,
                     moving=job.moving, config=self.policy.job_config(job, self.planner.config))

    def _job_done(self, job, outcome):
        """Report the re-planning event of a finished job and publish its reference."""
        plan = outcome.plan
        feasible = plan is not None and plan.result.feasible
        reason = outcome.error or (plan.result.message if plan is not None else '')
        message = reference_message(outcome.table, 0, self.settings.frame_id,
                                    plan.robot.joint_names) if feasible else None
        now_ns = self._now_ns()
        # One critical section from the plan's end to its record as published:
        # a tracking check in between would judge the robot against the old
        # motions (and plan a recovery toward the old goal).
        with self._policy_lock:
            report = self.policy.finished(job, feasible, reason, self._clock_s(now_ns),
                                          mode=plan.result.mode if plan is not None else None)
            if may_publish(feasible, report):
                start_ns = self._start_ns(job, now_ns)
                message.header.stamp = time_msg(start_ns)
                self._publish(self.reference_pub, message)
                self.policy.published(job, reference_from_message(message, plan.robot).reference,
                                      self._clock_s(start_ns))
        if report is not None:
            self._replan_event(report)

    def _start_ns(self, job, now_ns):
        """Return the stamp of a finished job's reference: its start time."""
        soonest_ns = now_ns + int(self.settings.start_delay_s * NS_PER_S)
        if job.kind is PlanKind.FROM_REST:
            return soonest_ns
        if job.kind is PlanKind.AFTER_MOTION:
            # From rest at the end of a motion: a plan ready late starts later.
            return max(self._clock_ns(job.start_t), soonest_ns)
        return self._clock_ns(job.start_t)

    def _replan_event(self, report):
        """Log a re-planning event, publish it and keep it for ``/diagnostics``."""
        stamp_ns = self._clock_ns(report.stamp_t)
        self.replan_status[EVENT_COUNTERS[report.event]] += 1
        self.replan_status.update({'replan_event': report.event.value,
                                   'replan_reason': report.reason,
                                   'replan_level': report.level,
                                   'replan_stamp_ns': stamp_ns})
        if not self.context.ok():
            return
        line = f'{report.event.value}: {report.reason}'
        # rclpy's logger takes one severity per call site.
        if report.level == 'error':
            self.get_logger().error(line)
        elif report.level == 'warn':
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)
        self._publish(self.replan_pub, replan_event_status(report, stamp_ns,
                                                           self.get_namespace()))
        self._publish_status()

    def _state_fresh(self, now_ns):
        """Whether the latest joint_states are recent enough to know the robot's motion."""
        return self.latest_state is not None and (now_ns - self.latest_state_ns) <= \
            self.settings.state_timeout_s * NS_PER_S

    def _at_rest(self):
        """Whether the latest state shows the robot at rest (no state: assumed at rest)."""
        if self.latest_state is None:
            return True
        speed = float(np.max(np.abs(self.latest_state.qd)))
        return speed <= self.settings.rest_velocity_tol

    def _clock_s(self, ns):
        """Seconds since the first stamp the policy saw (keeps float precision)."""
        if self._clock_origin_ns is None:
            self._clock_origin_ns = int(ns)
        return (int(ns) - self._clock_origin_ns) / NS_PER_S

    def _clock_ns(self, t):
        """ROS time [ns] of policy time ``t`` [s]."""
        return self._clock_origin_ns + int(round(t * NS_PER_S))

    def _on_goal_pose(self, msg):
        try:
            goal = goal_from_pose_stamped(msg, self.settings.frame_id)
        except ValueError as exc:
            self._report(PlannerState.REFUSED, reason=f'goal_pose: {exc}')
            return
        self._on_goal(pose2d_message(goal))

    def _on_get_plan(self, request, response):
        """Answer at once if the queue is full, else when the request's turn has come."""
        if request.tolerance:
            self.get_logger().warning(TOLERANCE_IGNORED, once=True)
        if not self._plan_slots.acquire(blocking=False):
            self._report(PlannerState.REFUSED,
                         reason=f'plan service: {PLAN_QUEUE_SIZE} requests are queued or '
                                'running; request refused (empty path)')
            response.plan = self._empty_path()
            return response
        try:
            return self._answer_plan(request, response)
        finally:
            self._plan_slots.release()

    def _answer_plan(self, request, response):
        try:
            goal = pose_from_pose_stamped(request.goal)
            start = self._request_start(request.start)
        except ValueError as exc:
            self._report(PlannerState.REFUSED, reason=str(exc))
            response.plan = self._empty_path()
            return response
        finished = threading.Event()
        box = {}

        def deliver(outcome):
            box['outcome'] = outcome
            finished.set()

        with self._waiting_lock:
            if self._closing:
                response.plan = self._empty_path()
                return response
            self._waiting.add(finished)
        try:
            self._submit(self.query_worker, self.solvers['query'], start, goal,
                         'plan service', deliver)
            finished.wait(SERVICE_WAIT_S)
        finally:
            with self._waiting_lock:
                self._waiting.discard(finished)
        outcome = box.get('outcome')
        response.plan = self._path_of(outcome) if outcome and outcome.plan else self._empty_path()
        return response

    def _on_cancel(self, request, response):
        cancelled = [worker.cancel() for worker in (self.worker, self.query_worker)]
        response.success = any(cancelled)
        response.message = 'cancelled the running plan' if response.success else \
            'no plan was running'
        self.get_logger().info(response.message)
        return response

    def _submit(self, worker, solver, start, goal, label, done, moving=None, config=None):
        """Queue a planning job; a newer job on the same worker preempts an older one."""
        config = self.planner.config if config is None else config

        def run(cancel):
            return solver.solve(config, start, goal, cancel, moving)

        def finish(outcome):
            # The reference goes out before the status says planned: who waits
            # for the status finds the reference there.
            done(outcome)
            if outcome is None:
                # Also called by a submission that drops this queued job,
                # with the decide lock held: nothing here may take it.
                if not worker.busy:
                    self._report(PlannerState.CANCELLED, reason=f'{label} cancelled')
                return
            # A job due at once (a late plan tried again, a refused goal
            # planned from the motion's end) starts now, and the status goes
            # from this job's planning to the next one's: who waits for the
            # planner to be idle never sees it idle in between.
            with self._decide_lock:
                due = self._due_check()
                self._record_outcome(outcome, publish=not isinstance(due, PlanJob))
                self._act_on(due)

        self._report(PlannerState.PLANNING, reason=label)
        preempted = worker.submit(PlanRequest(run=run, done=finish, label=label))
        for old in preempted:
            self.get_logger().info(f'{label} preempts {old}')

    def _record_outcome(self, outcome, publish=True):
        """Log and report the result of one job (``publish``: on ``/diagnostics`` too)."""
        if outcome is None:
            return
        if outcome.error:
            self._report(PlannerState.FAILED, reason=outcome.error, publish=publish)
            return
        result = outcome.plan.result
        if result.status is Status.CANCELLED:
            self._report(PlannerState.CANCELLED, result=result, reason='cancelled',
                         publish=publish)
        elif result.feasible:
            self._report(PlannerState.PLANNED, result=result, publish=publish)
        else:
            self._report(PlannerState.FAILED, result=result, reason=result.message,
                         publish=publish)

    def _path_of(self, outcome):
        if not outcome.plan.result.feasible:
            return self._empty_path()
        return path_message(outcome.table, self._now_ns(), self.settings.frame_id)

    def _empty_path(self):
        path = Path()
        path.header.stamp = self.get_clock().now().to_msg()
        path.header.frame_id = self.settings.frame_id
        return path

    def _start_pose(self):
        """Start from the latest state if fresh and at rest, else the configured start."""
        if self.latest_state is None:
            return self.planner.config.start
        age_s = (self._now_ns() - self.latest_state_ns) / NS_PER_S
        if age_s > self.settings.state_timeout_s:
            raise ValueError(f'joint_states are stale ({age_s:.3f} s old): refusing to plan '
                             'from an unknown state')
        speed = float(np.max(np.abs(self.latest_state.qd)))
        if speed > self.settings.rest_velocity_tol:
            raise ValueError(f'the robot is moving (|velocity| up to {speed:.3g}): plans '
                             'start at rest')
        q = axis_samples(self.planner.robot, self.latest_state.q).q[0]
        return type(self.planner.config.start)(float(q[0]), float(q[1]), float(q[2]))

    def _request_start(self, pose_stamped):
        """Resolve a GetPlan start; an all-zero quaternion means 'from the current state'."""
        o = pose_stamped.pose.orientation
        if o.x == o.y == o.z == o.w == 0.0:
            return self._start_pose()
        return pose_from_pose_stamped(pose_stamped)

    def _report(self, state, result=None, reason='', publish=True):
        """Log the state and keep it for ``/diagnostics`` (``publish``: publish it now)."""
        status = {'state': state.value, 'reason': reason}
        if result is not None:
            status.update({'T': result.T, 'mode': result.mode, 'method': result.method,
                           'winding': result.winding, 'safety_margin': result.safety_margin,
                           'solve_time_s': result.wall_time_s, 'turns': result.turns,
                           'binding_constraint': result.binding_constraint,
                           'evaluations': result.evaluations})
        self.status = status
        if not self.context.ok():
            return  # shutting down: the log could not reach /rosout, nor the status anyone
        logger = self.get_logger()
        if state in (PlannerState.FAILED, PlannerState.REFUSED):
            logger.error(f'{state.value}: {reason}')
        elif state is PlannerState.PLANNED:
            logger.info(f'planned: {result.message} ({1e3 * result.wall_time_s:.1f} ms)')
        else:
            logger.info(f'{state.value}: {reason}')
        if publish:
            self._publish_status()

    def _publish_status(self):
        state = self.status['state']
        level = {'failed': 'error', 'refused': 'warn', 'cancelled': 'warn'}.get(state, 'ok')
        message = self.status.get('reason') or state
        if state == PlannerState.PLANNED.value:
            message = f'planned T={self.status["T"]:.6f} s'
        replan = dict(self.replan_status)
        if 'replan_event' in replan:
            message = f'{message}; {replan["replan_event"]}: {replan["replan_reason"]}'
            level = max(level, replan.pop('replan_level'), key=LEVEL_ORDER.index)
        now_ns = self._now_ns()
        # Whether a goal can be stamped now (under sim time: /clock or a state arrived).
        clock = {'clock_started': str(now_ns != 0).lower(),
                 'goal_status': self.policy.goal_status.value}
        self._publish(self.diagnostics_pub, diagnostic_array(
            now_ns, f'{self.get_name()}: planner', self.get_namespace(), level,
            message, {**self.status, **replan, **clock}))

    def _publish(self, publisher, message):
        """Publish unless the context is down (jobs may end during shutdown)."""
        if not self.context.ok():
            return
        try:
            publisher.publish(message)
        except RuntimeError:
            if self.context.ok():
                raise

    def _now_ns(self):
        """
        Node time; under sim time before ``/clock`` arrives, the latest state's stamp.

        A reference stamped from a clock still at 0 would start before the
        simulation does.
        """
        now = self.get_clock().now().nanoseconds
        if now == 0 and self.latest_state is not None:
            return self.latest_state.stamp_ns
        return now


def main(args=None):
    """Entry point: ``ros2 run xr_planner_ros planner``."""
    exit_with(spin_node(NODE_NAME, PlannerNode, args=args, threads=PLANNER_THREADS))


if __name__ == '__main__':
    main()
