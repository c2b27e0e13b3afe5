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
A lockstep loop of planner policy, controller and plant, in one process (no ROS).

What the planner, controller and plant nodes do, in their order, on one
simulated clock: the plant is measured, the policy looks for lost tracking,
goals arrive, plans are made (at once) and delivered ``plan_delay_s`` of
simulated time later (the time a plan takes), the controller steps and the
plant integrates one period under the held force.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from xr_planner_ros.core.controller import DFLController
from xr_planner_ros.core.flatness import Pose2D
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.plant import Plant
from xr_planner_ros.core.reference import flat_from_compensated_state, SampledReference
from xr_planner_ros.core.replanning import Measured, PlanJob, PlanKind, ReplanPolicy

RATE_HZ = 200.0
START_DELAY_S = 0.1


@dataclass
class LoopRecord:
    """What a run did: events, the controller's outputs and the plant's path."""

    reports: list = field(default_factory=list)
    refusals: list = field(default_factory=list)
    t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qd: list = field(default_factory=list)
    forces: list = field(default_factory=list)
    modes: list = field(default_factory=list)
    flat: list = field(default_factory=list)
    desired_flat: list = field(default_factory=list)
    position_error: list = field(default_factory=list)
    switches: list = field(default_factory=list)
    flat_jumps: list = field(default_factory=list)
    final_q: np.ndarray = None
    policy: ReplanPolicy = None

    def events(self, name):
        """Return the reports of one event kind."""
        return [r for r in self.reports if r.event.value == name]


class ReplanLoop:
    """
    Lockstep loop with goals at given times and kicks of the plant.

    Parameters
    ----------
    planner : Planner
        Plans every job (its robot is the controller's model).
    plant_robot : PPRRobot
        The plant's robot (mismatch allowed).
    controller_settings : ControllerSettings
        The controller's gains.
    replan_settings : ReplanSettings
        The policy's limits.
    plan_delay_s : float
        Simulated time between a goal (or a recovery) and its plan's delivery.

    """

    def __init__(self, planner, plant_robot, controller_settings, replan_settings,
                 plan_delay_s=0.05, rate_hz=RATE_HZ):
        self.planner = planner
        self.controller = DFLController(planner.robot, controller_settings)
        self.policy = ReplanPolicy(replan_settings, planner.robot.link)
        start = planner.config.start
        self.plant = Plant(plant_robot, start.as_array(), substeps=2)
        self.plan_delay_s = plan_delay_s
        self.dt = 1.0 / rate_hz
        self.origin = None
        self.pending_start = None
        self.deliveries = []
        self.k = 0
        self.record = LoopRecord(policy=self.policy)

    def run(self, goals, duration_s, kicks=()):
        """
        Run ``duration_s`` more of simulated time.

        Parameters
        ----------
        goals : sequence of (float, Pose2D)
            Arrival times and goals.
        duration_s : float
            Length of the run.
        kicks : sequence of (float, array_like)
            Times and joint-rate changes applied to the plant.

        Returns
        -------
        LoopRecord
            What happened.

        """
        goals, kicks = sorted(goals, key=lambda g: g[0]), sorted(kicks, key=lambda k: k[0])
        for _ in range(int(round(duration_s / self.dt))):
            now = self.k * self.dt
            self.k += 1
            while kicks and kicks[0][0] <= now:
                self.plant.kick(kicks.pop(0)[1])
            measured = self.plant.measure()
            self._recover_if_lost(now, measured)
            while goals and goals[0][0] <= now:
                self._goal(goals.pop(0)[1], now, measured)
            self._deliver(now)
            self._step(now, measured)
        self.record.final_q = self.plant.q.copy()
        return self.record

    def _recover_if_lost(self, now, measured):
        compensator = self.controller.compensator
        found = self.policy.check(Measured(now, measured.q, measured.qd, compensator.xi,
                                           compensator.eta))
        if found is None:
            return
        if hasattr(found, 'event'):
            self.record.reports.append(found)
            return
        self._plan(found, now)

    def _goal(self, goal, now, measured):
        at_rest = float(np.max(np.abs(measured.qd))) <= 1e-3
        decision = self.policy.on_goal(goal, now, at_rest)
        if decision.report is not None:
            self.record.reports.append(decision.report)
            return
        self.deliveries = [d for d in self.deliveries if d[1].kind is PlanKind.RECOVERY]
        self._plan(decision.job, now)

    def _plan(self, job, now):
        try:
            if job.kind is PlanKind.FROM_REST:
                plan = self.planner.plan(self._rest_start(), job.goal)
            else:
                plan = self.planner.plan(job.start, job.goal, moving=job.moving)
        except ValueError as exc:
            plan = exc
        self.deliveries.append((now + self.plan_delay_s, job, plan))

    def _rest_start(self):
        return Pose2D(*(float(v) for v in self.plant.q))

    def _deliver(self, now):
        due = [d for d in self.deliveries if d[0] <= now + 1e-12]
        self.deliveries = [d for d in self.deliveries if d[0] > now + 1e-12]
        for _, job, plan in due:
            feasible = not isinstance(plan, ValueError) and plan.result.feasible
            reason = str(plan) if isinstance(plan, ValueError) else plan.result.message
            report = self.policy.finished(job, feasible, reason, now)
            if report is not None:
                self.record.reports.append(report)
            if not feasible or (report is not None and report.level != 'ok'):
                continue
            reference = SampledReference.from_table(plan.table())
            self._hand_over(job, reference, now)

    def _hand_over(self, job, reference, now):
        if job.kind in (PlanKind.FROM_REST, PlanKind.AFTER_MOTION):
            start_t = now + START_DELAY_S
            if job.kind is PlanKind.AFTER_MOTION:
                start_t = max(job.start_t, start_t)
            self.pending_start = (start_t, reference)
            self.policy.published(job, reference, start_t)
            return
        try:
            if job.kind is PlanKind.SPLICE:
                self.controller.splice(reference, job.start_t - self.origin, now - self.origin)
            else:
                self.controller.adopt(reference, job.start_t - self.origin)
        except ValueError as exc:
            self.record.refusals.append(str(exc))
            return
        self.policy.published(job, reference, job.start_t)

    def start(self, plan, start_t=0.0):
        """Start the first motion (a plan from rest) at ``start_t``, as the planner would."""
        reference = SampledReference.from_table(plan.table())
        self.pending_start = (start_t, reference)
        self.policy.published(PlanJob(PlanKind.FROM_REST, plan.task.goal), reference, start_t)

    @property
    def now(self):
        """Return the simulated time of the next step [s]."""
        return self.k * self.dt

    def run_to_end(self, after_s):
        """Run until ``after_s`` past the end of the last published motion."""
        return self.run([], self.policy.motions[-1].end_t + after_s - self.now)

    def _record_switch(self, t, old, old_offset):
        """Keep the jump of the reference's flat outputs 0..3 at a switch."""
        link = self.controller.link
        new = self.controller.reference.at(t - self.controller.reference_offset)
        before = old.at(t - old_offset)
        flat_new, flat_old = (flat_from_compensated_state(link, s.value[:3], s.rate[:3],
                                                          s.value[3], s.rate[3])
                              for s in (new, before))
        self.record.switches.append(len(self.record.t))
        self.record.flat_jumps.append(np.abs(flat_new - flat_old).max(axis=1))

    def _step(self, now, measured):
        if self.pending_start is not None and now >= self.pending_start[0] - 1e-12:
            start_t, reference = self.pending_start
            self.pending_start = None
            if not self.controller.start_refusal():
                self.controller.start(reference)
                self.origin = start_t
        if self.origin is None:
            self.plant.step(np.zeros(2), self.dt)
            return
        t = now - self.origin
        reference_before = self.controller.reference
        offset_before = self.controller.reference_offset
        compensator = self.controller.compensator
        self.controller.observe(t, measured.q, measured.qd, measured.forces)
        output = self.controller.step(t, measured.q, measured.qd, self.dt)
        if self.controller.reference is not reference_before:
            self._record_switch(t, reference_before, offset_before)
        link = self.controller.link
        offset = self.controller.reference_offset
        desired = self.controller.reference.at(t - offset)
        rec = self.record
        rec.t.append(now)
        rec.q.append(measured.q)
        rec.qd.append(measured.qd)
        rec.forces.append(output.forces)
        rec.modes.append(output.mode)
        rec.position_error.append(output.position_error_m)
        rec.flat.append(flat_from_compensated_state(link, measured.q, measured.qd,
                                                    compensator.xi, compensator.eta))
        rec.desired_flat.append(flat_from_compensated_state(
            link, desired.value[:3], desired.rate[:3], desired.value[3], desired.rate[3]))
        self.plant.step(output.forces, self.dt)


def scaled_robot(robot, mass_factor):
    """Return the robot with every mass and inertia times ``mass_factor`` (plant mismatch)."""
    if hasattr(robot, 'scaled'):
        return robot.scaled(mass_factor)
    return PPRRobot(robot.params.scaled(mass_factor))


def final_errors(record, goal_q):
    """Return the final position [m] and angle [rad] errors from an end pose (angle mod a turn)."""
    q = record.final_q
    return (float(np.hypot(*(q[:2] - goal_q[:2]))),
            abs(math.remainder(float(q[2] - goal_q[2]), 2.0 * math.pi)))
