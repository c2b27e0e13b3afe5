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

"""High-level planning API: a task in, a checked minimum-time plan out."""

from dataclasses import dataclass, replace
import math
import time

import numpy as np

from .constraints import ConstraintChecker, FINAL_PRECISION
from .flatness import FlatTrajectoryBatch, RestToRestTask
from .free_mode import fast_minimum_time, METHOD_NAME as FAST_METHOD
from .model import PPRRobot
from .paper_mode import evaluate_fixed, minimum_time
from .result import Method, PlannerMode, PlanResult, Status

# Samples of a published or exported trajectory: evenly spaced, plus dense
# samples around each near-singular instant.
EXPORT_UNIFORM = 801
EXPORT_LOCAL = 41
SAME_POSE_TOL = 1e-9
# Largest |angle| of a start or goal pose: up to a million turns a double
# still resolves the angle to 1e-9 rad (SAME_POSE_TOL); beyond, whole turns
# cannot be represented (at 1e17 rad one ulp is 16 rad).
MAX_TURNS = 1_000_000
MAX_ANGLE_RAD = 2.0 * math.pi * MAX_TURNS


@dataclass(frozen=True)
class TrajectoryTable:
    """
    A plan sampled at increasing times (one row per instant).

    Attributes
    ----------
    t : numpy.ndarray
        Times from the start [s], strictly increasing, ``(N,)``.
    q, qd, qdd : numpy.ndarray
        ``(x, y, theta)`` and derivatives, ``(N, 3)``.
    forces : numpy.ndarray
        Feed-forward forces ``(f1, f2)`` [N], ``(N, 2)``.
    passive_residual : numpy.ndarray
        Passive-joint residual [N m], ``(N,)``.
    rho, xi, eta, sigma1, sigma2 : numpy.ndarray
        Regularity index and compensator reference, ``(N,)``.
    flat : numpy.ndarray
        CP outputs and derivatives 0..4, ``(N, 5, 2)``.
    joints, joint_rates, joint_accels : numpy.ndarray
        Every joint of the robot (URDF order, the passive one last),
        ``(N, 3)``; equal to ``q``, ``qd``, ``qdd`` for the PPR robot.
        ``forces`` are then the active joints' efforts [N or N m].

    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    forces: np.ndarray
    passive_residual: np.ndarray
    rho: np.ndarray
    xi: np.ndarray
    eta: np.ndarray
    sigma1: np.ndarray
    sigma2: np.ndarray
    flat: np.ndarray
    joints: np.ndarray
    joint_rates: np.ndarray
    joint_accels: np.ndarray


@dataclass(frozen=True)
class Plan:
    """
    A planned motion: the search result and, when feasible, its trajectory.

    Attributes
    ----------
    result : PlanResult
        The named search result.
    task : RestToRestTask
        The task that was planned, with the boundary accelerations of the
        plan (in fast mode, those the search chose).
    robot : PPRRobot or ChainRobot
        The robot model used.

    """

    result: PlanResult
    task: RestToRestTask
    robot: PPRRobot

    @property
    def trajectory(self):
        """Return the flat trajectory at the plan's T (one-row batch), with its shape."""
        shape = np.asarray(self.result.shape, dtype=float)[None] if self.result.shape else None
        return FlatTrajectoryBatch(self.robot.link, self.task, [self.result.T], shape=shape)

    def table(self, n_uniform=EXPORT_UNIFORM, n_local=EXPORT_LOCAL):
        """Sample the plan, dense near near-singular instants."""
        batch = self.trajectory
        grid = np.unique(batch.sample_grid(n_uniform, n_local)[0])
        return self._table(batch, grid)

    def evaluate(self, times):
        """Exact state at given times [s] (clipped to ``[0, T]``), theta on its branch."""
        times = np.clip(np.atleast_1d(np.asarray(times, dtype=float)), 0.0, self.result.T)
        batch = self.trajectory
        dense = batch.sample_grid(EXPORT_UNIFORM, EXPORT_LOCAL)[0]
        grid, inverse = np.unique(np.concatenate([dense, times / self.result.T]),
                                  return_inverse=True)
        table = self._table(batch, grid)
        pick = inverse[dense.size:]
        return TrajectoryTable(**{name: getattr(table, name)[pick]
                                  for name in TrajectoryTable.__dataclass_fields__})

    def _table(self, batch, grid):
        state = batch.state(grid[None, :])
        comp = batch.compensator(state)
        dynamics = self.robot.inverse_dynamics(state.q, state.qd, state.qdd, state.direction)
        joints = self.robot.joint_states(state.q[:, 0], state.qd[:, 0], state.qdd[:, 0])
        return TrajectoryTable(
            t=state.t[0], q=state.q[:, 0].T, qd=state.qd[:, 0].T, qdd=state.qdd[:, 0].T,
            forces=dynamics.forces[:, 0].T, passive_residual=dynamics.passive_residual[0],
            rho=state.rho[0], xi=comp.xi[0], eta=comp.eta[0], sigma1=comp.sigma1[0],
            sigma2=comp.sigma2[0], flat=state.flat[:, :, 0].transpose(2, 0, 1),
            joints=joints[0].T, joint_rates=joints[1].T, joint_accels=joints[2].T)


class Planner:
    """
    Plans minimum-time rest-to-rest motions for one robot and configuration.

    Parameters
    ----------
    config : PlannerConfig
        Typed configuration (see :func:`~.parameter_files.load_planner_config`).

    """

    def __init__(self, config):
        self.config = config
        self.robot = PPRRobot(config.robot) if config.chain is None else config.chain

    def task(self, start, goal, moving=None):
        """
        Build the task from a start to rest at the goal.

        Parameters
        ----------
        start, goal : Pose2D
            Start and goal poses.
        moving : MovingStart, optional
            Rates and compensator state of a start in motion; without it
            the start is at rest with the configured ``boundary.xi_s``,
            ``boundary.eta_s``.

        Returns
        -------
        RestToRestTask
            The task.

        """
        b = self.config.boundary
        if moving is None:
            return RestToRestTask(start=start, goal=goal, xi_s=b.xi_s, xi_g=b.xi_g,
                                  eta_s=b.eta_s, eta_g=b.eta_g)
        if moving.xi is None:
            return RestToRestTask(start=start, goal=goal, xi_s=b.xi_s, xi_g=b.xi_g,
                                  eta_s=b.eta_s, eta_g=b.eta_g, start_rates=moving.rates)
        return RestToRestTask(start=start, goal=goal, xi_s=moving.xi, xi_g=b.xi_g,
                              eta_s=moving.eta, eta_g=b.eta_g, start_rates=moving.rates,
                              start_measured=True)

    def checker(self, task, winding=None, mode=None, precision=FINAL_PRECISION):
        """Constraint checker of a task, with the safety margin of the mode."""
        mode = PlannerMode(mode or self.config.mode)
        margin = (self.config.fast.safety_margin if mode is PlannerMode.FAST
                  else self.config.optimizer.safety_margin)
        return ConstraintChecker(self.robot, task, self.config.limits,
                                 winding or self.config.winding, self.config.sampling,
                                 safety_margin=margin, precision=precision)

    def plan(self, start, goal, method=None, winding=None, T=None, rng=None, cancel=None,
             mode=None, moving=None, clock=time.perf_counter):
        """
        Plan a minimum-time motion, or check a given T.

        Parameters
        ----------
        start, goal : Pose2D
            Start and goal poses.
        method : Method or str, optional
            Overrides the configured method.
        winding : Winding or str, optional
            Overrides the configured winding.
        T : float, optional
            Evaluate this motion time instead of optimising.
        rng : numpy.random.Generator, optional
            Randomness; defaults to one seeded with ``optimizer.seed``.
        cancel : threading.Event, optional
            Stops the search when set (status ``cancelled``).
        mode : PlannerMode or str, optional
            Overrides the configured mode. Fast mode has one method (its
            swarm and polish) and cannot evaluate a given T.
        moving : MovingStart, optional
            The start's rates and compensator state when it is in motion
            (the plan then continues its flat outputs up to order 3, and
            a start with ``|rho| < limits.rho_min`` is refused).
        clock : callable, optional
            ``() -> seconds``, the clock of ``optimizer.fast.time_budget_s``.

        Returns
        -------
        Plan
            The result, with the trajectory when feasible.

        Raises
        ------
        ValueError
            For input that cannot be planned at all (an angle beyond
            ``MAX_ANGLE_RAD``, start equal to goal, rho = 0 at an end, a
            non-positive T).

        """
        check_pose('start', start)
        check_pose('goal', goal)
        mode = PlannerMode(mode or self.config.mode)
        task = self.task(start, goal, moving)
        if task.starts_at_rest and _same_pose(start, goal):
            raise ValueError('start equals goal: there is no motion to plan')
        checker = self.checker(task, winding, mode)
        settings = self.config.optimizer
        if method is not None:
            settings = replace(settings, method=Method(method))
        _check_mode_arguments(mode, method, T)
        outside = self._outside_joint_range(start, goal, checker.safety_margin)
        if outside is None and moving is not None:
            outside = self._irregular_start(task)
        rng = np.random.default_rng(self.config.seed) if rng is None else rng
        if outside is not None:
            result = _rejected(outside, settings, checker, mode)
        elif T is not None:
            result = evaluate_fixed(checker, T)
        elif mode is PlannerMode.FAST:
            result = fast_minimum_time(checker, settings, self.config.fast, rng, cancel, clock)
        else:
            result = minimum_time(checker, settings, rng=rng, cancel=cancel)
        if result.xi_s is not None:
            task = replace(task, xi_s=result.xi_s, xi_g=result.xi_g)
        return Plan(result=result, task=task, robot=self.robot)

    def _irregular_start(self, task):
        """Return the :class:`RangeViolation` of a start too near the singularity, or None."""
        rho = task.xi_s + self.robot.link.g0 * math.sin(task.start.theta)
        rho_min = self.config.limits.rho_min
        if abs(rho) >= rho_min and rho != 0.0:
            return None
        return RangeViolation(constraint='rho',
                              message=f'the start has |rho| = {abs(rho):.3g} m/s^2, below '
                                      f'limits.rho_min = {rho_min:g} m/s^2: the link angle '
                                      'is not determined by the flat outputs there')

    def _outside_joint_range(self, start, goal, margin=0.0):
        """
        Return the :class:`RangeViolation` of an end pose, or None.

        With a safety margin the range shrinks by that fraction of its half
        width at both ends, as the constraint check does.
        """
        lim = self.config.limits
        units = getattr(self.robot, 'joint_units', ('m',) * len(lim.position_min))
        for label, pose in (('start', start), ('goal', goal)):
            active = self.robot.joint_trajectory(pose.as_array())
            if not np.all(np.isfinite(active)):
                return RangeViolation(
                    constraint='reachability',
                    message=f'{label} axis position ({pose.x:g}, {pose.y:g}) m is out of the '
                            'arm\'s reach')
            for name, value, lo, hi, unit in zip(self.robot.active_joint_names, active,
                                                 lim.position_min, lim.position_max, units):
                if not (math.isfinite(lo) and math.isfinite(hi)):
                    continue
                keep = margin * (hi - lo) / 2.0
                if lo + keep <= value <= hi - keep:
                    continue
                where = f'outside the joint range [{lo:g}, {hi:g}] {unit}'
                if getattr(self.robot, 'branch', None) is not None:
                    where += (f' on the inverse-kinematics branch robot.branch='
                              f'{self.robot.branch} (the sign of det J)')
                if lo <= value <= hi:
                    where = (f'within the {100.0 * margin:g} % safety margin of the joint range '
                             f'[{lo:g}, {hi:g}] {unit} (a plan keeps to [{lo + keep:g}, '
                             f'{hi - keep:g}] {unit}; lower the safety margin to reach it)')
                return RangeViolation(constraint=f'position_{name}',
                                      message=f'{label} {name}={float(value):g} {unit} is {where}')
        return None


def check_pose(label, pose):
    """
    Reject a pose the search cannot represent.

    Parameters
    ----------
    label : str
        ``start`` or ``goal``, for the message.
    pose : Pose2D
        The pose to check.

    Raises
    ------
    ValueError
        If the angle exceeds ``MAX_ANGLE_RAD``: its whole turns cannot be
        represented (:class:`Pose2D` itself rejects non-finite values).

    """
    if abs(pose.theta) > MAX_ANGLE_RAD:
        raise ValueError(f'{label} theta={pose.theta:g} rad is beyond +/-{MAX_ANGLE_RAD:.6g} rad '
                         f'({MAX_TURNS} turns): its turns cannot be represented to '
                         f'{SAME_POSE_TOL:g} rad')


def _check_mode_arguments(mode, method, T):
    """Reject argument combinations the mode cannot honour."""
    if T is not None and not (math.isfinite(T) and T > 0.0):
        raise ValueError(f'T must be positive and finite, got {T}')
    if mode is not PlannerMode.FAST:
        return
    if T is not None:
        raise ValueError('fast mode chooses T with the path shape; a given T can only be '
                         'checked in paper mode')
    if method is not None and Method(method) is not Method.PSO:
        raise ValueError(f'fast mode searches with its own swarm and polish; method '
                         f'{Method(method).value!r} is for paper mode')


def _same_pose(a, b):
    """Whether two poses coincide (angles modulo a turn)."""
    dtheta = math.remainder(a.theta - b.theta, 2.0 * math.pi)
    return (abs(a.x - b.x) <= SAME_POSE_TOL and abs(a.y - b.y) <= SAME_POSE_TOL
            and abs(dtheta) <= SAME_POSE_TOL)


@dataclass(frozen=True)
class MovingStart:
    """
    What a plan from a moving state needs beyond the start pose.

    Attributes
    ----------
    rates : tuple of float
        ``(x', y', theta')`` [m/s, m/s, rad/s].
    xi, eta : float or None
        Compensator state: the CP's acceleration along the link [m/s^2]
        and its rate [m/s^3]. None: free, as for a start at rest (the
        configured ``boundary.xi_s``, ``boundary.eta_s``; fast mode chooses
        ``xi_s``): the effort may step at the start, as it does from rest.

    """

    rates: tuple
    xi: float = None
    eta: float = None


@dataclass(frozen=True)
class RangeViolation:
    """An end pose outside a joint range: the constraint and a sentence."""

    constraint: str
    message: str


def _rejected(violation, settings, checker, mode):
    """Return an infeasible result for a task rejected before any search."""
    method = FAST_METHOD if mode is PlannerMode.FAST else Method(settings.method).value
    return PlanResult.not_planned(status=Status.INFEASIBLE, method=method, checker=checker,
                                  mode=mode.value, message=f'infeasible: {violation.message}',
                                  binding=violation.constraint)
