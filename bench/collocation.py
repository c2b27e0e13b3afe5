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
Physical minimum-time benchmark: direct collocation of the full PPR dynamics.

Minimum-time rest-to-rest motion of ``M(q) q'' = rhs`` (``docs`` method
note, section 1) under the planner's limits and boundary poses: states
``(q, q')``, forces ``f`` piecewise linear, free ``T``, Hermite-Simpson
collocation (CasADi Opti + IPOPT). Position, velocity, acceleration and
force limits hold at every node and midpoint. The planner's ``|rho| >=
rho_min`` is left out: it is an artefact of the flat parametrisation, so
this optimum is a lower bound for every flatness plan (IPOPT finds a local
optimum; the problem has several, so by default every guess is tried and the
shortest converged T kept: the paper-mode plan time-scaled to a few T, then
straight lines). Each solution is checked by re-integrating its forces with
``solve_ivp`` and the package's own model.

    python bench/collocation.py [--config PATH] [--winding exact|any|both]
                                [--nodes N] [--json] [--cold] [--first]
                                [--max-turns K] [--save FILE]

``--save FILE`` writes the kept solution as JSON, the input of ``xr-plan
--plot DIR --optimum FILE``: with one winding a single object ``{"winding",
"T", "turns", "success", "status", "nodes", "t": [...], "q": [[x, y,
theta], ...], "qd": [...], "f": [[f1, f2], ...]}`` (SI units, radians; the
forces are linear between the nodes ``t``); with ``--winding both`` an
object keyed by winding, ``{"exact": {...}, "any": {...}}``, each value as
above. ``T`` is null when IPOPT did not converge.
"""

import argparse
from dataclasses import asdict, dataclass
import json
import math
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.resources import default_config_path

DEFAULT_NODES = 100
T_BOUNDS = (0.1, 60.0)              # free final time [s]
MAX_TURNS = 2                       # 'any' winding: k in -MAX_TURNS..MAX_TURNS
REGULAR_SIGNS = (-1.0, 1.0)         # --regular: rho kept negative, then positive
REGULAR_RHO_FLOOR = 1e-3            # --regular: |rho| bound when limits.rho_min is 0
WINDINGS = ('exact', 'any')
PAPER_METHOD = 'scan'               # the certified paper-mode optimum
WARM_T_FACTORS = (1.0, 0.5, 2.0)    # T guesses relative to the warm-start plan's T
COLD_T_GUESSES = (1.0, 5.0, 20.0)   # T guesses of a straight-line start [s]
IPOPT_MAX_ITER = 3000
IPOPT_TOL = 1e-8
# A smaller MUMPS pivot tolerance than IPOPT's 1e-6 avoids the delayed pivots (and
# 10x slower factorisations) seen from far-off guesses; expand: SX evaluation.
MUMPS_PIVTOL = 1e-8
IPOPT_OPTIONS = {'print_time': False, 'expand': True, 'ipopt.print_level': 0,
                 'ipopt.sb': 'yes', 'ipopt.max_iter': IPOPT_MAX_ITER, 'ipopt.tol': IPOPT_TOL,
                 'ipopt.mumps_pivtol': MUMPS_PIVTOL}
SUCCESS_STATUSES = ('Solve_Succeeded', 'Solved_To_Acceptable_Level')
VERIFY_METHOD = 'DOP853'
VERIFY_RTOL = 1e-11
VERIFY_ATOL = 1e-11
VERIFY_SAMPLES_PER_INTERVAL = 20
HS_MIDPOINT_WEIGHT = 4.0            # Simpson: (f_k + 4 f_mid + f_k+1) / 6
HS_SIMPSON_DIVISOR = 6.0
HS_MIDPOINT_SLOPE = 8.0             # x_mid = mean + dt / 8 (f_k - f_k+1)
N_Q = 3                             # x, y, theta
N_ACTIVE = 2                        # x, y (and f1, f2)
TURN = 2.0 * math.pi
ATTEMPT_FIELDS = ('turns', 'guess', 'T_guess', 'status', 'iterations', 'T', 'wall_time_s')


@dataclass(frozen=True)
class Verification:
    """
    Re-integration of the solved forces with the package model.

    Attributes
    ----------
    position_error : float
        ``|(x, y)(T) - goal|`` [m].
    angle_error : float
        ``|theta(T) - (theta_goal + 2 pi k)|`` [rad].
    velocity_error : float
        Largest ``|q'(T)|`` component [m/s or rad/s].
    violations : dict
        Worst relative excess per limit over dense samples (``|v| / limit - 1``;
        positions relative to the range width); negative is a margin.
    max_violation : float
        Largest positive excess (0 when every limit holds).
    worst_constraint : str
        Limit with the largest excess.
    integrator_ok : bool
        Whether ``solve_ivp`` reached ``T``.

    """

    position_error: float
    angle_error: float
    velocity_error: float
    violations: dict
    max_violation: float
    worst_constraint: str
    integrator_ok: bool


@dataclass(frozen=True)
class CollocationResult:
    """
    Minimum-time collocation result (the physical lower bound).

    Attributes
    ----------
    T : float
        Optimal motion time [s] (NaN when no attempt converged).
    success : bool
        Whether IPOPT converged.
    winding : str
        ``'exact'`` or ``'any'``.
    turns : int
        ``k`` in ``theta(T) = theta_goal + 2 pi k``.
    nodes : int
        Collocation intervals.
    status : str
        IPOPT return status of the kept solution.
    iterations : int
        IPOPT iterations of the kept solution.
    solve_time_s : float
        Wall time of every IPOPT call of this result (all guesses and turns) [s].
    attempts : int
        IPOPT calls made.
    cold : bool
        Whether the guesses were straight lines instead of the paper-mode plan.
    candidates : tuple
        ``(k, T, status)`` of each turn count tried (its best attempt).
    attempt_log : tuple
        ``(k, guess, T_guess, status, iterations, T, wall_time_s)`` of every
        IPOPT call.
    verification : Verification
        Re-integration errors and limit excesses.
    t : numpy.ndarray
        Node times [s], ``(N + 1,)``.
    q, qd : numpy.ndarray
        Positions and velocities at the nodes, ``(N + 1, 3)``.
    f : numpy.ndarray
        Forces at the nodes (linear in between) [N], ``(N + 1, 2)``.

    """

    T: float
    success: bool
    winding: str
    turns: int
    nodes: int
    status: str
    iterations: int
    solve_time_s: float
    attempts: int
    cold: bool
    candidates: tuple
    attempt_log: tuple
    verification: Verification
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    f: np.ndarray

    def summary(self):
        """Return the scalar fields as a JSON-ready dict (no samples)."""
        skip = ('t', 'q', 'qd', 'f', 'verification', 'candidates', 'attempt_log')
        out = {k: v for k, v in asdict(self).items() if k not in skip}
        out['T'] = _finite_or_none(self.T)
        out['candidates'] = [{'turns': k, 'T': _finite_or_none(T), 'status': s}
                             for k, T, s in self.candidates]
        out['attempt_log'] = [dict(zip(ATTEMPT_FIELDS, row)) for row in self.attempt_log]
        out['verification'] = asdict(self.verification)
        return out

    def solution(self):
        """Return the kept solution as the JSON-ready dict of ``--save``."""
        return {'winding': self.winding, 'T': _finite_or_none(self.T), 'turns': self.turns,
                'success': self.success, 'status': self.status, 'nodes': self.nodes,
                't': self.t.tolist(), 'q': self.q.tolist(), 'qd': self.qd.tolist(),
                'f': self.f.tolist()}


@dataclass(frozen=True)
class _Attempt:
    """One IPOPT call: its guess, status, figures and the (possibly unconverged) iterate."""

    guess: str
    T_guess: float
    success: bool
    status: str
    iterations: int
    wall_time_s: float
    T: float
    X: np.ndarray
    U: np.ndarray


@dataclass(frozen=True)
class _Transcription:
    """The Opti problem of one turn count and its decision variables."""

    opti: ca.Opti
    X: ca.MX
    U: ca.MX
    T: ca.MX


def _finite_or_none(value):
    """Return a float, or None for NaN (JSON has no NaN)."""
    return float(value) if math.isfinite(value) else None


def casadi_dynamics(params):
    """
    Build the state derivative of the PPR robot as a CasADi function.

    ``M(q) q'' = rhs`` is solved in closed form: the two carriage rows give
    ``x''`` and ``y''`` in terms of ``theta''``, which the passive row (the
    Schur complement ``I - (m3 d)^2 (s^2 / mx + c^2 / my)`` > 0) then fixes.

    Parameters
    ----------
    params : PPRParameters
        Robot parameters.

    Returns
    -------
    casadi.Function
        ``(z[6], f[2]) -> z'[6]`` with ``z = (q, q')``.

    """
    z, f = ca.SX.sym('z', 2 * N_Q), ca.SX.sym('f', N_ACTIVE)
    mx, my = params.m1 + params.m2 + params.m3, params.m2 + params.m3
    md, inertia, g0 = params.m3 * params.d, params.I3 + params.m3 * params.d ** 2, params.g0
    c, s, w = ca.cos(z[2]), ca.sin(z[2]), z[5]
    rhs_x = f[0] + md * c * w ** 2
    rhs_y = f[1] + md * s * w ** 2 - my * g0
    rhs_th = -md * g0 * c
    schur = inertia - md ** 2 * (s ** 2 / mx + c ** 2 / my)
    theta_dd = (rhs_th + md * s * rhs_x / mx - md * c * rhs_y / my) / schur
    x_dd = (rhs_x + md * s * theta_dd) / mx
    y_dd = (rhs_y - md * c * theta_dd) / my
    return ca.Function('ppr_dynamics', [z, f], [ca.vertcat(z[N_Q:], x_dd, y_dd, theta_dd)])


def _hermite_simpson(dynamics, X, U, dt):
    """Return the defects, midpoint states, node and midpoint state derivatives."""
    n = X.shape[1] - 1
    D = dynamics.map(n + 1)(X, U)
    U_mid = 0.5 * (U[:, :-1] + U[:, 1:])
    X_mid = 0.5 * (X[:, :-1] + X[:, 1:]) + dt / HS_MIDPOINT_SLOPE * (D[:, :-1] - D[:, 1:])
    D_mid = dynamics.map(n)(X_mid, U_mid)
    defects = X[:, 1:] - X[:, :-1] - dt / HS_SIMPSON_DIVISOR * (
        D[:, :-1] + HS_MIDPOINT_WEIGHT * D_mid + D[:, 1:])
    return defects, X_mid, D, D_mid


def _add_limits(opti, states, derivatives, limits):
    """Bound positions, velocities and accelerations of the active joints."""
    lo, hi = np.array(limits.position_min), np.array(limits.position_max)
    for k in range(N_ACTIVE):
        opti.subject_to(opti.bounded(lo[k], states[k, :], hi[k]))
    opti.subject_to(opti.bounded(-limits.velocity, states[N_Q:N_Q + N_ACTIVE, :],
                                 limits.velocity))
    opti.subject_to(opti.bounded(-limits.acceleration,
                                 derivatives[N_Q:N_Q + N_ACTIVE, :], limits.acceleration))


def _add_regularity(opti, states, derivatives, params, sign, rho_min):
    """
    Keep ``sign * rho >= rho_min``: the CP acceleration never passes zero.

    ``rho = c x'' + s (y'' + g0) - K theta'^2`` is the CP acceleration (plus
    gravity) along the link; the forces are continuous, so ``rho`` is, and a
    fixed sign is exactly what a flatness plan needs (``|rho| >= rho_min``
    on one branch).
    """
    K = (params.I3 + params.m3 * params.d ** 2) / (params.m3 * params.d)
    theta, theta_d = states[2, :], states[N_Q + 2, :]
    x_dd, y_dd = derivatives[N_Q, :], derivatives[N_Q + 1, :]
    rho = ca.cos(theta) * x_dd + ca.sin(theta) * (y_dd + params.g0) - K * theta_d ** 2
    opti.subject_to(sign * rho >= rho_min)


def _rest_state(pose, theta):
    """Return ``(x, y, theta, 0, 0, 0)`` for a pose with a chosen angle."""
    return np.array([pose.x, pose.y, theta, 0.0, 0.0, 0.0])


def build_problem(config, nodes, theta_goal, regular_sign=None):
    """
    Transcribe the minimum-time problem for one goal angle.

    Parameters
    ----------
    config : PlannerConfig
        Robot, limits, start and goal.
    nodes : int
        Collocation intervals.
    theta_goal : float
        Final link angle (goal angle plus whole turns) [rad].
    regular_sign : float, optional
        +1 or -1: keep ``rho`` on that side of ``+-rho_min`` (see
        :func:`_add_regularity`); None: no regularity constraint.

    Returns
    -------
    _Transcription
        The Opti problem and its variables.

    """
    opti = ca.Opti()
    X, U, T = opti.variable(2 * N_Q, nodes + 1), opti.variable(N_ACTIVE, nodes + 1), \
        opti.variable()
    defects, X_mid, D, D_mid = _hermite_simpson(casadi_dynamics(config.robot), X, U,
                                                T / nodes)
    opti.minimize(T)
    opti.subject_to(ca.vec(defects) == 0)
    opti.subject_to(opti.bounded(T_BOUNDS[0], T, T_BOUNDS[1]))
    opti.subject_to(opti.bounded(-config.limits.force, U, config.limits.force))
    _add_limits(opti, X, D, config.limits)
    _add_limits(opti, X_mid, D_mid, config.limits)
    if regular_sign is not None:
        rho_min = max(config.limits.rho_min, REGULAR_RHO_FLOOR)
        for states, derivatives in ((X, D), (X_mid, D_mid)):
            _add_regularity(opti, states, derivatives, config.robot, regular_sign, rho_min)
    opti.subject_to(X[:, 0] == _rest_state(config.start, config.start.theta))
    opti.subject_to(X[:, -1] == _rest_state(config.goal, theta_goal))
    opti.solver('ipopt', IPOPT_OPTIONS)
    return _Transcription(opti=opti, X=X, U=U, T=T)


def warm_guess(plan, robot, nodes, T_guess, theta_goal):
    """
    Guess from a flatness plan, time-scaled to ``T_guess``.

    The plan is sampled at ``s T_plan`` on the collocation grid ``s``; a
    linear ramp takes its final angle to ``theta_goal`` (another turn
    count); forces follow from the model's inverse dynamics.

    Returns
    -------
    tuple
        ``('warm', T_guess, X (6, N + 1), U (2, N + 1))``.

    """
    table, T_plan = plan.table(), plan.result.T
    s = np.linspace(0.0, 1.0, nodes + 1)
    scale = T_plan / T_guess
    sample = [np.array([np.interp(s * T_plan, table.t, col) for col in arr.T])
              for arr in (table.q, table.qd, table.qdd)]
    q, qd, qdd = sample[0], sample[1] * scale, sample[2] * scale ** 2
    shift = theta_goal - table.q[-1, 2]
    q[2] += shift * s
    qd[2] += shift / T_guess
    forces = robot.inverse_dynamics(q, qd, qdd).forces
    return 'warm', T_guess, np.vstack([q, qd]), forces


def cold_guess(config, nodes, T_guess, theta_goal):
    """Guess a straight line in ``q`` at constant speed, zero forces."""
    a = _rest_state(config.start, config.start.theta)[:N_Q]
    b = _rest_state(config.goal, theta_goal)[:N_Q]
    s = np.linspace(0.0, 1.0, nodes + 1)
    q = a[:, None] + (b - a)[:, None] * s
    qd = np.repeat(((b - a) / T_guess)[:, None], nodes + 1, axis=1)
    return 'cold', T_guess, np.vstack([q, qd]), np.zeros((N_ACTIVE, nodes + 1))


def _solve_once(problem, guess):
    """Run IPOPT from one guess; never raises on non-convergence."""
    label, T0, X0, U0 = guess
    opti = problem.opti
    opti.set_initial(problem.T, T0)
    opti.set_initial(problem.X, X0)
    opti.set_initial(problem.U, U0)
    start = time.perf_counter()
    try:
        opti.solve_limited()
    except RuntimeError as exc:
        error = f'error: {exc}'.splitlines()[0]
    else:
        error = 'error: no return status'
    wall = time.perf_counter() - start
    stats = opti.stats()
    status = stats.get('return_status', error)
    values = [np.atleast_2d(opti.debug.value(v)) for v in (problem.X, problem.U)]
    return _Attempt(guess=label, T_guess=float(T0), success=status in SUCCESS_STATUSES,
                    status=status, iterations=int(stats.get('iter_count', 0)), wall_time_s=wall,
                    T=float(opti.debug.value(problem.T)), X=values[0], U=values[1])


def _guesses(config, plan, robot, nodes, theta_goal, cold, multistart):
    """Yield the initial guesses to try, in order: warm ones, then straight lines."""
    warm = not cold and plan is not None and plan.result.feasible
    if warm:
        for factor in WARM_T_FACTORS:
            yield warm_guess(plan, robot, nodes, factor * plan.result.T, theta_goal)
    if multistart or not warm:
        for T_guess in COLD_T_GUESSES:
            yield cold_guess(config, nodes, T_guess, theta_goal)


def _solve_turns(config, nodes, turns, plan, cold, multistart, regular=False):
    """
    Solve for one turn count from several guesses.

    Returns every attempt, and the shortest converged one (else the last).
    With ``multistart`` every guess is tried (the problem has local optima);
    otherwise the first converged guess is kept. With ``regular``, both
    signs of ``rho`` are tried.
    """
    theta_goal = config.goal.theta + TURN * turns
    robot = PPRRobot(config.robot)
    attempts = []
    for sign in REGULAR_SIGNS if regular else (None,):
        problem = build_problem(config, nodes, theta_goal, sign)
        for guess in _guesses(config, plan, robot, nodes, theta_goal, cold, multistart):
            attempts.append(_solve_once(problem, guess))
            if attempts[-1].success and not multistart:
                break
    converged = [a for a in attempts if a.success]
    return attempts, min(converged, key=lambda a: a.T) if converged else attempts[-1]


def verify(config, T, f_nodes, theta_goal):
    """
    Re-integrate piecewise-linear forces with the package model.

    Parameters
    ----------
    config : PlannerConfig
        Robot, limits, start and goal.
    T : float
        Motion time [s].
    f_nodes : numpy.ndarray
        Forces at evenly spaced nodes, ``(2, N + 1)``.
    theta_goal : float
        Final angle the solution was asked to reach [rad].

    Returns
    -------
    Verification
        Final errors and limit excesses at dense samples.

    """
    robot = PPRRobot(config.robot)
    t_nodes = np.linspace(0.0, T, f_nodes.shape[1])

    def forces(t):
        return [np.interp(t, t_nodes, row) for row in f_nodes]

    def rhs(t, z):
        return np.concatenate([z[N_Q:], robot.forward_dynamics(z[:N_Q], z[N_Q:], forces(t))])

    t_eval = np.linspace(0.0, T, (f_nodes.shape[1] - 1) * VERIFY_SAMPLES_PER_INTERVAL + 1)
    sol = solve_ivp(rhs, (0.0, T), _rest_state(config.start, config.start.theta),
                    method=VERIFY_METHOD, t_eval=t_eval, rtol=VERIFY_RTOL, atol=VERIFY_ATOL)
    z, end = sol.y, sol.y[:, -1]
    acc = np.array([robot.forward_dynamics(z[:N_Q, i], z[N_Q:, i], forces(t))
                    for i, t in enumerate(sol.t)]).T
    violations = _violations(config.limits, z, acc, np.array(forces(sol.t)))
    worst = max(violations, key=violations.get)
    return Verification(
        position_error=float(np.hypot(end[0] - config.goal.x, end[1] - config.goal.y)),
        angle_error=float(abs(end[2] - theta_goal)),
        velocity_error=float(np.max(np.abs(end[N_Q:]))),
        violations=violations, max_violation=max(0.0, violations[worst]),
        worst_constraint=worst, integrator_ok=bool(sol.success and sol.t[-1] == T))


def _violations(limits, z, acc, forces):
    """Worst relative excess of every limit over the samples."""
    lo, hi = np.array(limits.position_min), np.array(limits.position_max)
    out = {}
    for k, name in enumerate(('x', 'y')):
        excess = np.maximum(lo[k] - z[k], z[k] - hi[k]) / (hi[k] - lo[k])
        out[f'position_{name}'] = float(np.max(excess))
        out[f'velocity_{name}'] = float(np.max(np.abs(z[N_Q + k])) / limits.velocity - 1.0)
        out[f'acceleration_{name}'] = float(np.max(np.abs(acc[k])) / limits.acceleration - 1.0)
        out[f'force_{name}'] = float(np.max(np.abs(forces[k])) / limits.force - 1.0)
    return out


def paper_plan(config, winding):
    """Return the paper-mode (flatness, ``scan``) plan of the configured task."""
    return Planner(config).plan(config.start, config.goal, method=PAPER_METHOD,
                                winding=winding)


def _turn_range(winding, max_turns):
    """Turn counts to try: 0 for ``exact``, ``-max..max`` for ``any``."""
    if winding == 'exact':
        return (0,)
    if winding == 'any':
        return tuple(range(-max_turns, max_turns + 1))
    raise ValueError(f"winding must be 'exact' or 'any', got {winding!r}")


def solve_minimum_time(config, winding, nodes=DEFAULT_NODES, warm_start_plan=None,
                       cold=False, max_turns=MAX_TURNS, multistart=True, regular=False):
    """
    Minimum-time rest-to-rest motion of the full dynamics (collocation).

    Parameters
    ----------
    config : PlannerConfig
        Robot, limits, start and goal.
    winding : str
        ``'exact'`` (``theta(T) = theta_goal``) or ``'any'`` (best ``k`` in
        ``-max_turns..max_turns`` for ``theta_goal + 2 pi k``).
    nodes : int
        Collocation intervals.
    warm_start_plan : Plan, optional
        Flatness plan to start from; the paper-mode plan of the same winding
        is computed when omitted (unless ``cold``).
    cold : bool
        Start from straight lines instead.
    max_turns : int
        Largest ``|k|`` tried for ``'any'``.
    multistart : bool
        Try every guess (warm ones and straight lines) and keep the shortest
        converged T; otherwise stop at the first converged guess.
    regular : bool
        Add the flatness planner's regularity condition (``rho`` keeps one
        sign, ``|rho| >= rho_min``): the optimum of every regular smooth
        motion, the fair bound for a flatness plan. Without it the optimum
        may switch the sign of ``rho`` by a force jump (bang-bang), which no
        flat trajectory can.

    Returns
    -------
    CollocationResult
        The best converged solution (or the last failed attempt), verified.

    """
    turn_counts = _turn_range(winding, max_turns)
    if warm_start_plan is None and not cold:
        warm_start_plan = paper_plan(config, winding)
    runs = {k: _solve_turns(config, nodes, k, warm_start_plan, cold, multistart, regular)
            for k in turn_counts}
    best_k, best = _pick({k: kept for k, (_, kept) in runs.items()})
    theta_goal = config.goal.theta + TURN * best_k
    all_attempts = [a for attempts, _ in runs.values() for a in attempts]
    candidates = tuple((k, kept.T if kept.success else math.nan, kept.status)
                       for k, (_, kept) in runs.items())
    q, qd = best.X[:N_Q].T, best.X[N_Q:].T
    return CollocationResult(
        T=best.T if best.success else math.nan, success=best.success, winding=winding,
        turns=best_k, nodes=nodes, status=best.status, iterations=best.iterations,
        solve_time_s=sum(a.wall_time_s for a in all_attempts), attempts=len(all_attempts),
        cold=cold, candidates=candidates, attempt_log=_attempt_log(runs),
        verification=verify(config, best.T, best.U, theta_goal),
        t=np.linspace(0.0, best.T, nodes + 1), q=q, qd=qd, f=best.U.T)


def _attempt_log(runs):
    """Flatten every attempt of every turn count to ``ATTEMPT_FIELDS`` tuples."""
    return tuple((k, a.guess, a.T_guess, a.status, a.iterations, a.T, a.wall_time_s)
                 for k, (attempts, _) in runs.items() for a in attempts)


def _pick(kept):
    """Return ``(k, attempt)``: the shortest converged T, else the failure of k=0."""
    converged = [(a.T, k) for k, a in kept.items() if a.success]
    k = min(converged)[1] if converged else (0 if 0 in kept else next(iter(kept)))
    return k, kept[k]


def _row(result, plan):
    """Return the table/JSON figures of one result against its paper-mode plan."""
    row = result.summary()
    T_paper = plan.result.T if plan is not None else math.nan
    row['T_paper'] = _finite_or_none(T_paper)
    row['turns_paper'] = plan.result.turns if plan is not None else None
    ratio = T_paper / result.T if result.success else math.nan
    row['ratio_paper_opt'] = _finite_or_none(ratio)
    return row


def print_table(rows):
    """Print one line per winding."""
    print(f"{'winding':8} {'k':>3} {'nodes':>5} {'T_opt [s]':>10} {'status':16} "
          f"{'iter':>5} {'solve s':>8} {'|dp| m':>8} {'|dth| rad':>9} {'|v(T)|':>8} "
          f"{'max viol':>9} {'worst':15} {'T_paper':>9} {'k_p':>3} {'ratio':>6}")
    for r in rows:
        v = r['verification']
        print(f"{r['winding']:8} {r['turns']:3d} {r['nodes']:5d} {_fmt(r['T'], '.4f'):>10} "
              f"{r['status'][:16]:16} {r['iterations']:5d} {r['solve_time_s']:8.2f} "
              f"{v['position_error']:8.1e} {v['angle_error']:9.1e} "
              f"{v['velocity_error']:8.1e} {v['max_violation']:9.1e} "
              f"{v['worst_constraint']:15} {_fmt(r['T_paper'], '.4f'):>9} "
              f"{_fmt(r['turns_paper'], 'd'):>3} {_fmt(r['ratio_paper_opt'], '.2f'):>6}")
    for r in rows:
        tried = ', '.join(f"k={c['turns']}: {_fmt(c['T'], '.4f')} ({c['status']})"
                          for c in r['candidates'])
        print(f"{r['winding']}: {r['attempts']} IPOPT call(s); {tried}")


def _fmt(value, spec):
    """Format a number, or '-' for None."""
    return '-' if value is None else format(value, spec)


def save_solutions(path, results, both):
    """
    Write the kept solutions as JSON (the ``--save`` format of the module docstring).

    Parameters
    ----------
    path : str
        Output file.
    results : list of CollocationResult
        One result per winding solved.
    both : bool
        Write an object keyed by winding instead of the single solution.

    """
    doc = ({r.winding: r.solution() for r in results} if both else results[0].solution())
    with open(path, 'w', encoding='utf-8') as stream:
        json.dump(doc, stream)
        stream.write('\n')


def main(argv=None):
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--config', default=str(default_config_path()))
    parser.add_argument('--winding', choices=WINDINGS + ('both',), default='both')
    parser.add_argument('--nodes', type=int, default=DEFAULT_NODES)
    parser.add_argument('--max-turns', type=int, default=MAX_TURNS)
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--cold', action='store_true', help='straight-line initial guess')
    parser.add_argument('--first', action='store_true',
                        help='keep the first converged guess instead of the best of all')
    parser.add_argument('--regular', action='store_true',
                        help='add the flatness regularity condition (rho keeps one sign)')
    parser.add_argument('--save', metavar='FILE',
                        help='write the kept solution(s) as JSON (for xr-plan --optimum)')
    args = parser.parse_args(argv)
    config = load_planner_config(args.config)
    rows, results = [], []
    for winding in WINDINGS if args.winding == 'both' else (args.winding,):
        plan = paper_plan(config, winding)
        result = solve_minimum_time(config, winding, nodes=args.nodes, warm_start_plan=plan,
                                    cold=args.cold, max_turns=args.max_turns,
                                    multistart=not args.first, regular=args.regular)
        rows.append(_row(result, plan))
        results.append(result)
    if args.save:
        save_solutions(args.save, results, args.winding == 'both')
    if args.json:
        print(json.dumps({'config': args.config, 'nodes': args.nodes, 'cold': args.cold,
                          'regular': args.regular, 'results': rows}, indent=2))
    else:
        print_table(rows)


if __name__ == '__main__':
    main()
