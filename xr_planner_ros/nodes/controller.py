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
Controller node: dynamic feedback linearisation at a fixed rate.

Subscribes ``reference`` (latched) and ``joint_states``; publishes one
effort per active joint on ``controller/commands`` (std_msgs/Float64MultiArray,
the ros2_control effort-controller convention, in the robot's active-joint
order) and ``/diagnostics``. The robot is the URDF chain of
``robot_description`` or ``robot.urdf_file``, else the PPR robot of
``robot.*``; ``joint_states`` and the reference must name exactly its
joints (a message naming others is refused with the reason, and counted on
``/diagnostics``). The reference's joint samples are turned into the
passive-axis reference the control law tracks.

Reference time is counted from the reference's ``header.stamp`` (the
planner's timeline); tracking begins at the first control instant whose
effort acts at or after it (the instant plus the measured command latency,
zero in lockstep). During a
motion or its hold a reference is taken as the re-planning policy says
(:func:`~xr_planner_ros.core.replanning.classify_reference`): one that starts
in the future and meets the running reference there is spliced in (the
switch is made at its stamp), one that starts in the past (up to
``controller.replan_max_age_s``) is a re-plan from the measured state and is
tracked at once, its time counted from its stamp. The measurement the
planner re-plans from, the latest joint state with the compensator carried
to its instant, is published on ``controller/compensator`` at
``controller.measurement_rate_hz`` (see
:mod:`~xr_planner_ros.nodes.replan_messages`). With
``controller.lockstep`` every ``joint_states`` message is answered at once
(deterministic runs with the plant's lockstep mode, the handshake of
:mod:`xr_planner_ros.core.lockstep`), otherwise a timer runs
at ``controller.rate_hz``. Loop statistics on ``/diagnostics`` are always
measured on the steady (wall) clock: in lockstep they are the simulation's
throughput.

In wall time with ``controller.actuation_lead_s > 0`` each command is also
published as a timed command on ``controller/effort_trajectory``
(trajectory_msgs/JointTrajectory, one point with the efforts; its stamp is
the control instant plus the lead, the instant the plant applies them; see
:mod:`xr_planner_ros.core.actuation`), and the controller predicts the
robot to that instant through the efforts it sent. ``joint_states`` and
commands are read newest-first (a queue of one) in wall time.

Watchdogs: no new joint_states over ``controller.state_timeout_s`` (in wall
time, of the loop's own running time: a stall of this process does not
count; in lockstep, on the node clock), or none for
``controller.wall_state_timeout_s`` on the steady clock (simulated time
stops with a dead lockstep plant), send the controller to fault; fresh
states start its recovery (see
:class:`~xr_planner_ros.core.controller.Mode`). ``/diagnostics`` and the
steady watchdog run on the steady clock, so they go on when sim time stops.
In lockstep a fault publishes no command of its own: each command steps the
plant once, and an extra one would make a resumed plant step twice per state.
A lockstep plant that comes back with the next step (it was only paused, or
this process was starved: simulated time stood still, the robot did not
move) lets the controller resume as if there had been no fault; one that
restarted or skipped time makes it recover.
"""

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from .conversions import (axis_samples, command_message, diagnostic_array,
                          reference_from_message, state_from_joint_state, timed_effort_message)
from .declared_parameters import DeclaredParameters
from .qos import COMMAND_QOS, DIAGNOSTICS_QOS, loop_qos, REFERENCE_QOS, STATE_QOS
from .replan_messages import COMPENSATOR_TOPIC, measurement_message
from .runner import exit_with, spin_node
from .scheduling import loop_thread_priority
from ..core.actuation import (EffectGrid, START_AHEAD_S, StarvationWatchdog,
                              TIMED_COMMAND_TOPIC)
from ..core.controller import DFLController, LatencyEstimator, Mode, stale_reason
from ..core.lockstep import Answer, ControllerLockstep
from ..core.loop_settings import configured_robot, ControllerNodeSettings
from ..core.loop_timing import LoopTimer, RateLimiter
from ..core.parameter_table import NODE_PARAMS
from ..core.replanning import classify_reference, ReferenceAction
from ..core.units import NS_PER_S

NODE_NAME = 'controller'
# The steady watchdog looks this many times per wall_state_timeout_s.
WATCHDOG_CHECKS_PER_TIMEOUT = 4
# Without timed commands the observer uses consecutive states only: at most this
# many control periods apart (the plant publishes one per command; a longer gap
# means one was dropped, and its reported effort was not the only one).
OBSERVED_PERIODS = 1.5
# Refused joint_states are logged at most this often [s] (all are counted).
REFUSAL_LOG_PERIOD_S = 5.0
MODE_LEVELS = {Mode.FAULT: 'error', Mode.RECOVERING: 'warn'}
MODE_MESSAGES = {
    Mode.FAULT: '{mode}: {reason}; commanding zero force',
    Mode.RECOVERING: '{mode} from fault ({reason}): holding the position, not ready yet',
    Mode.READY: '{mode} for a new goal: at rest after recovering from fault ({reason})',
}


@dataclass
class TrackingStats:
    """Tracking error of the current motion."""

    max_position_error_m: float = 0.0
    last_position_error_m: float = float('nan')
    last_angle_error_rad: float = float('nan')
    min_abs_rho: float = float('inf')
    rho_limited_steps: int = 0
    saturated_steps: int = 0

    def update(self, output):
        """Fold one control output in."""
        if output.mode is not Mode.TRACKING:
            if output.mode is Mode.HOLDING:
                self.last_position_error_m = output.position_error_m
                self.last_angle_error_rad = output.angle_error_rad
            return
        self.max_position_error_m = max(self.max_position_error_m, output.position_error_m)
        self.last_position_error_m = output.position_error_m
        self.last_angle_error_rad = output.angle_error_rad
        self.min_abs_rho = min(self.min_abs_rho, abs(output.rho))
        self.rho_limited_steps += int(output.rho_limited)
        self.saturated_steps += int(output.saturated)


class ControllerNode(Node):
    """Thin adapter around :class:`~xr_planner_ros.core.controller.DFLController`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.params = DeclaredParameters(self, NODE_PARAMS[NODE_NAME],
                                         check=ControllerNodeSettings.from_values)
        self.settings = ControllerNodeSettings.from_values(self.params.values)
        self.robot = configured_robot(self.params.values)
        self.controller = DFLController(self.robot, self.settings.law)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        if self.settings.lockstep and not self.get_parameter('use_sim_time').value:
            raise ValueError('controller.lockstep needs use_sim_time: true (the lockstep plant '
                             'publishes the simulated /clock)')
        self.period_s = self.settings.period_s
        self.zero_effort = np.zeros(len(self.robot.active_joint_names))
        self.state = None
        self.state_received_ns = None
        self.state_received_steady_ns = None
        self.pending = None
        self.active_start_ns = None
        self.last_output = None
        self.last_command = None
        self.lockstep = ControllerLockstep(self.period_s)
        self.rejection = ''
        self.refused_states = 0
        self.state_refusal = ''
        self.stats = TrackingStats()
        self.loop = LoopTimer()
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.latency = LatencyEstimator()
        self.origin_ns = self._now_ns()
        self.command_pub = self.create_publisher(Float64MultiArray, 'controller/commands',
                                                 COMMAND_QOS)
        # Declared in every mode (one interface); used with timed actuation only.
        self.timed_pub = self.create_publisher(JointTrajectory, TIMED_COMMAND_TOPIC,
                                               COMMAND_QOS)
        self.starvation = StarvationWatchdog(self.period_s)
        self.compensator_pub = self.create_publisher(JointState, COMPENSATOR_TOPIC, STATE_QOS)
        self.measurement_due = RateLimiter(NS_PER_S / self.settings.measurement_rate_hz,
                                           slack_ns=NS_PER_S * self.period_s / 2)
        self.replans = {'splices': 0, 'replans_adopted': 0}
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     DIAGNOSTICS_QOS)
        self.create_subscription(JointTrajectory, 'reference', self._on_reference,
                                 REFERENCE_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_state,
                                 loop_qos(self.settings.lockstep))
        self.effect_grid = None
        if not self.settings.lockstep:
            origin_ns = self._now_ns()
            timer = self.create_timer(self.period_s, self._on_timer)
            self.effect_grid = EffectGrid(origin_ns, timer.timer_period_ns)
        self.create_timer(self.settings.diagnostics_period_s, self._publish_diagnostics,
                          clock=self.steady)
        self.create_timer(self.settings.wall_state_timeout_s / WATCHDOG_CHECKS_PER_TIMEOUT,
                          self._watchdog, clock=self.steady)

    @property
    def thread_priority(self):
        """``SCHED_FIFO`` priority for this node's process (0 in lockstep: simulated time)."""
        return loop_thread_priority(self.settings)

    def _on_parameters_set(self, parameters):
        if self.params.refresh(parameters):
            self.settings = ControllerNodeSettings.from_values(self.params.values)
            self.controller.update_settings(self.settings.law)

    def _on_reference(self, msg):
        try:
            received = reference_from_message(msg, self.robot)
            if self._replace_motion(received):
                return
            self._check_reference(received)
        except ValueError as exc:
            self.rejection = str(exc)
            self.get_logger().error(f'rejected reference: {exc}')
            return
        self.rejection = ''
        self.pending = received
        self.get_logger().info(
            f'reference accepted: {received.reference.duration:.4f} s, starts in '
            f'{(received.start_ns - self._now_ns()) / NS_PER_S:.3f} s')

    def _replace_motion(self, received):
        """Splice or adopt a reference into the motion; False: it starts from rest."""
        start_t = self._step_time(received.start_ns)
        now_t = self._step_time(self._loop_now_ns())
        s = self.settings
        decision = classify_reference(self.controller, received.reference, start_t, now_t,
                                      s.splice_tolerance, s.past_tolerance_s,
                                      s.replan_max_age_s)
        if decision.action is ReferenceAction.REFUSE:
            raise ValueError(decision.reason)
        if decision.action is ReferenceAction.START:
            return False
        if decision.action is ReferenceAction.SPLICE:
            self.controller.splice(received.reference, start_t, now_t, s.splice_tolerance)
            self.replans['splices'] += 1
            what = f'spliced: switches in {start_t - now_t:.3f} s'
        else:
            self.controller.adopt(received.reference, start_t)
            self.replans['replans_adopted'] += 1
            what = f're-plan from the measured state adopted ({now_t - start_t:.3f} s old)'
        self.rejection = ''
        self.pending = None
        self.get_logger().info(f'reference {what}: {received.reference.duration:.4f} s')
        return True

    def _check_reference(self, received):
        """
        Reject a reference that starts in the past, or now away from the robot.

        One that starts later is checked against the robot at its start
        (a plan from a held robot starts where the robot will be then).
        """
        late_s = (self._loop_now_ns() - received.start_ns) / NS_PER_S
        if late_s > self.settings.past_tolerance_s:
            raise ValueError(f'it starts {late_s:.3f} s in the past')
        if late_s >= -self.period_s:
            self._check_start(received)

    def _check_start(self, received):
        """Reject a reference whose start is away from the robot (at the passive axis)."""
        if self.state is None:
            return
        first = received.reference.at(0.0)
        here = axis_samples(self.robot, self.state.q, self.state.qd)
        q, qd = here.q[0], here.qd[0]
        distance = float(np.hypot(*(first.value[:2] - q[:2])))
        angle = abs(float(first.value[2] - q[2]))
        if distance > self.settings.start_tolerance_m or \
                angle > self.settings.start_tolerance_rad:
            raise ValueError(f'it does not start where the robot is ({distance:.4f} m, '
                             f'{angle:.4f} rad away)')
        rate_gap = float(np.max(np.abs(first.rate[:3] - qd[:3])))
        if rate_gap > self.settings.start_rate_tolerance:
            raise ValueError(f'it does not start with the robot\'s rates ({rate_gap:.4f} m/s '
                             'or rad/s away)')

    def _on_state(self, msg):
        try:
            state = state_from_joint_state(msg, self.robot)
        except ValueError as exc:
            self._refuse_state(str(exc))
            return
        continuous = self.settings.lockstep and self.lockstep.continues(state.stamp_ns)
        self.state = state
        self.state_received_ns = self._now_ns()
        self.state_received_steady_ns = self.steady.now().nanoseconds
        self.starvation.state_received()
        if self.controller.states_returned(continuous):
            what = 'the lockstep plant is back with the next step (simulated time stood ' \
                'still): resumed' if continuous else 'joint_states are back: holding the ' \
                'position'
            self._mode_changed(f'{what} (after: {self.controller.fault_reason})')
        if state.effort is not None and not self.settings.timed_actuation:
            self.latency.measured(self._seconds(state.stamp_ns), state.effort)
        if self.active_start_ns is not None and \
                (state.effort is not None or self.settings.timed_actuation):
            self._observe(state)
        if self.settings.lockstep:
            self._control_lockstep()

    def _observe(self, state):
        """
        Feed the disturbance observer one state.

        With timed commands the controller knows every effort that acted
        since the previous state; otherwise only the one the plant reports,
        so the states must be consecutive.
        """
        t = (state.stamp_ns - self.active_start_ns) / NS_PER_S
        if self.settings.timed_actuation:
            self.controller.observe(t, state.q, state.qd)
        else:
            self.controller.observe(t, state.q, state.qd, state.effort,
                                    max_interval=OBSERVED_PERIODS * self.period_s)

    def _refuse_state(self, reason):
        """Count a refused joint_states message; log it (throttled) and report the first."""
        self.refused_states += 1
        first = reason != self.state_refusal
        self.state_refusal = reason
        self.get_logger().warn(f'ignoring joint_states: {reason}',
                               throttle_duration_sec=REFUSAL_LOG_PERIOD_S)
        if first:
            self._publish_diagnostics()

    def _on_timer(self):
        now_ns = self._now_ns()
        steady_ns = self.steady.now().nanoseconds
        self.loop.tick(steady_ns)
        self.starvation.stepped(steady_ns / NS_PER_S)
        self._watchdog()
        self._control(now_ns)

    def _watchdog(self):
        """
        Fault on stale joint_states: too long without one, and on the steady clock.

        In wall time the first limit counts only the time the loop ran
        (:class:`~xr_planner_ros.core.actuation.StarvationWatchdog`): after a
        stall of this process the state in its queue is old through no fault
        of the plant. In lockstep it is the node clock's (simulated) age.
        """
        if self.state is None:
            return
        age_s = (self._now_ns() - self.state_received_ns) / NS_PER_S \
            if self.settings.lockstep else self.starvation.starved_s
        reason = stale_reason(
            age_s, (self.steady.now().nanoseconds - self.state_received_steady_ns) / NS_PER_S,
            self.settings.state_timeout_s, self.settings.wall_state_timeout_s)
        if reason and self.controller.states_stale(reason):
            self.get_logger().error(f'fault: {reason}; commanding zero force')
            self._publish_diagnostics()

    def _control_lockstep(self):
        """Answer the latest state as the lockstep handshake says (step, resend or ignore)."""
        now = self.steady.now().nanoseconds
        answer = self.lockstep.receive(self.state.stamp_ns, now,
                                       can_resend=self.last_command is not None)
        if answer is Answer.RESEND:
            self.command_pub.publish(self.last_command)
        elif answer is Answer.STEP:
            self.loop.tick(now)
            self._control(self.state.stamp_ns)

    def _control(self, now_ns):
        """One control step at time ``now_ns`` with the latest state."""
        effect_ns = self._effect_ns(now_ns)
        if effect_ns is None:
            return
        if self.pending is not None and self._starts_now(effect_ns) and \
                self._activate_pending() and self.settings.timed_actuation:
            effect_ns = max(effect_ns, self.active_start_ns)
            self.effect_grid.take(effect_ns)
        efforts = self.zero_effort if self.state is None else self._step(now_ns, effect_ns)
        if self.settings.timed_actuation:
            self.timed_pub.publish(timed_effort_message(
                efforts, self.robot.active_joint_names, effect_ns, self._preview()))
        else:
            self.latency.sent(self._seconds(now_ns), efforts)
        self.last_command = command_message(efforts, self.robot.active_joint_names)
        self.command_pub.publish(self.last_command)

    def _effect_ns(self, now_ns):
        """
        Instant the effort of a step at ``now_ns`` acts from; None: this step sends nothing.

        With timed commands, on the timer's grid
        (:class:`~xr_planner_ros.core.actuation.EffectGrid`); otherwise now
        plus the lead (zero in lockstep, the measured latency otherwise).
        """
        if self.settings.timed_actuation:
            return self.effect_grid.effect_ns(now_ns, self._lead_ns())
        return now_ns + self._lead_ns()

    def _starts_now(self, effect_ns):
        """
        Whether the pending reference starts with this step, whose effort acts at ``effect_ns``.

        With timed commands, at the step whose effort would act less than
        ``START_AHEAD_S`` (at least a period) before the start: its effort
        then acts at the start exactly, as a plan that starts with an
        acceleration (fast mode) needs, and the steps until then send
        nothing. Otherwise at the first step whose effort acts at or after
        the start.
        """
        start_ns = self.pending.start_ns
        if self.settings.timed_actuation:
            ahead_ns = max(int(START_AHEAD_S * NS_PER_S), self.effect_grid.period_ns)
            return effect_ns + ahead_ns > start_ns
        return effect_ns >= start_ns

    def _publish_measurement(self, now_ns):
        """Send the latest state with the compensator of this step, carried to its stamp."""
        if not self.measurement_due.due(now_ns):
            return
        compensator = self.controller.compensator.carried(
            (self.state.stamp_ns - now_ns) / NS_PER_S)
        self.compensator_pub.publish(measurement_message(self.state, compensator,
                                                         self.robot.joint_names))

    def _step(self, now_ns, effect_ns):
        """
        Efforts of one control-law step at ``now_ns``, acting at ``effect_ns``.

        Zero, and a fault, if not finite.
        """
        origin = self.active_start_ns or now_ns
        t = (now_ns - origin) / NS_PER_S
        measured_t = (self.state.stamp_ns - origin) / NS_PER_S
        latency = (effect_ns - now_ns) / NS_PER_S
        mode = self.controller.mode
        self._publish_measurement(now_ns)
        preview_steps = self.settings.preview_steps if self.settings.timed_actuation else 0
        output = self.controller.step(t, self.state.q, self.state.qd, self.period_s,
                                      measured_t=min(measured_t, t), latency=latency,
                                      preview_steps=preview_steps)
        if self.controller.mode is Mode.READY and mode is Mode.RECOVERING:
            self._mode_changed('at rest: ready for a new goal')
        self.stats.update(output)
        self.last_output = output
        if np.all(np.isfinite(output.forces)):
            return output.forces
        self.controller.fault('the control law diverged (non-finite force)')
        self.get_logger().error('fault: the control law diverged (non-finite force); '
                                'commanding zero force')
        return self.zero_effort

    def _preview(self):
        """Return the expected efforts after this step's (none unless tracking, finite)."""
        output = self.last_output
        if self.state is None or output is None or \
                not all(np.all(np.isfinite(point.efforts)) for point in output.preview):
            return ()
        return output.preview

    def _lead_ns(self):
        """
        Time from a control instant to its effort acting [ns].

        Zero in lockstep; the actuation lead with timed commands; else the
        measured command latency.
        """
        if self.settings.lockstep:
            return 0
        if self.settings.timed_actuation:
            return int(round(self.settings.actuation_lead_s * NS_PER_S))
        return int(self.latency.estimate * NS_PER_S)

    def _activate_pending(self):
        """
        Start the pending reference, unless a motion is under way or the robot moved.

        Its time is counted from its stamp, so the controller and the planner
        share one timeline (see :meth:`_starts_now` for the step it starts
        with). Return whether it started.
        """
        pending, self.pending = self.pending, None
        try:
            refusal = self.controller.start_refusal(self._step_time(pending.start_ns))
            if refusal:
                raise ValueError(refusal)
            self._check_start(pending)
        except ValueError as exc:
            self.rejection = str(exc)
            self.get_logger().error(f'rejected reference at its start: {exc}')
            return False
        self.controller.start(pending.reference)
        self.active_start_ns = pending.start_ns
        self.stats = TrackingStats()
        self._publish_diagnostics()
        return True

    def _step_time(self, stamp_ns):
        """Return ``stamp_ns`` on the controller's time scale (None before any motion)."""
        if self.active_start_ns is None:
            return None
        return (stamp_ns - self.active_start_ns) / NS_PER_S

    def _mode_changed(self, what):
        """Log a recovery step and report it at once."""
        self.get_logger().warn(f'{self.controller.mode.value}: {what}')
        self._publish_diagnostics()

    def _publish_diagnostics(self):
        controller = self.controller
        mode = controller.mode
        level = MODE_LEVELS.get(mode, 'warn' if self.rejection else 'ok')
        summary = self.loop.summary()
        hold = controller.hold_point
        values = {'mode': mode.value, **self.stats.__dict__,
                  **summary.as_dict(prefix='loop_'), 'rejected_reference': self.rejection,
                  'latency_ms': 1e3 * self.latency.estimate,
                  'disturbance_n': ' '.join(f'{f:.4g}' for f in controller.correction),
                  'poles': ' '.join(f'{p:.4g}' for p in controller.poles),
                  'fault_reason': controller.fault_reason, 'faults': controller.faults,
                  'hold_point': '' if hold is None else ' '.join(f'{v:.6g}' for v in hold),
                  'refused_joint_states': self.refused_states,
                  'joint_states_refusal': self.state_refusal,
                  'joints': ' '.join(self.robot.joint_names), **self.replans}
        template = MODE_MESSAGES.get(mode, '{mode}')
        message = template.format(mode=mode.value, reason=controller.fault_reason)
        if self.rejection:
            message = f'{message}; {self.rejection}'
        self.diagnostics_pub.publish(diagnostic_array(
            self._now_ns(), f'{self.get_name()}: controller', self.get_namespace(), level,
            message, values))

    def _now_ns(self):
        return self.get_clock().now().nanoseconds

    def _loop_now_ns(self):
        """
        Time the control loop runs on.

        In lockstep the states' stamps drive the loop, and the node clock may
        not have received ``/clock`` yet: the latest stamp is then the time.
        """
        now = self._now_ns()
        if self.settings.lockstep and self.state is not None:
            now = max(now, self.state.stamp_ns)
        return now

    def _seconds(self, ns):
        """Seconds since the node started (keeps float precision)."""
        return (ns - self.origin_ns) / NS_PER_S


def main(args=None):
    """Entry point: ``ros2 run xr_planner_ros controller``."""
    exit_with(spin_node(NODE_NAME, ControllerNode, args=args))


if __name__ == '__main__':
    main()
