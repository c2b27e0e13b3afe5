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
PNG figures of a plan, in the spirit of the paper's Fig. 5-10.

:func:`write_plan_figures` is what ``xr-plan --plot DIR`` calls;
:func:`write_comparison_figures` draws the plan beside others (the plan of
the other mode, the collocation optimum read by :func:`load_optima` from a
``bench/collocation.py --save`` file). Matplotlib is imported lazily, inside
the functions that draw, and only its object-oriented API with the Agg
canvas is used: importing this module needs no matplotlib, and no global
backend is switched.
"""

from dataclasses import dataclass
import json
import math
from pathlib import Path

import numpy as np

FIGURE_SIZE = (7.0, 4.5)
TALL_FIGURE_SIZE = (7.0, 7.5)
SQUARE_FIGURE_SIZE = (6.5, 6.5)
DPI = 110
BAR_INSTANTS = 15
PEAK_GRID_POINTS = 1500
LIMIT_STYLE = {'color': 'tab:red', 'linestyle': '--', 'linewidth': 1.0}
PLAN_T_STYLE = {'color': 'black', 'linestyle': ':', 'linewidth': 1.2}
FEASIBLE_SHADE = {'color': 'tab:green', 'alpha': 0.35, 'linewidth': 0.0}
FEASIBLE_EDGE = {'color': 'tab:green', 'linewidth': 1.5}
WINDING_STYLE = {'color': 'tab:gray', 'linewidth': 3.0, 'alpha': 0.6}
# Floor of the log-scale plots, so that exact zeros stay drawable.
LOG_FLOOR = 1e-12
# Vertical range of the peak-vs-T plot: decades shown below and above the limit.
PEAK_DECADES_BELOW = 2
PEAK_DECADES_ABOVE = 6
COMPARISON_FIGURES = ('compare_forces.png', 'compare_theta.png', 'compare_link_path.png')
COMPARE_FIGURE_SIZE = (7.0, 6.0)
LINK_PANEL_SIZE = (4.2, 4.6)
COMPARE_SNAPSHOTS = 9
SERIES_COLORS = {'paper': 'tab:blue', 'fast': 'tab:orange', 'optimum': 'tab:green'}
SERIES_NAMES = {'paper': 'paper mode', 'fast': 'fast mode', 'optimum': 'optimum (collocation)'}
MARGIN_STYLE = {'linestyle': ':', 'linewidth': 1.0}
SNAPSHOT_STYLE = {'linewidth': 1.2}
# Grey levels of the first and last link snapshot (1 is white): later is darker.
SNAPSHOT_SHADES = (0.75, 0.15)
LEGEND_COLUMNS = 2
PATH_PADDING = 0.1                  # [m] around the drawn link positions
WINDINGS = ('exact', 'any')
OPTIMUM_KEYS = ('winding', 'T', 'turns', 't', 'q', 'f')
# Tolerance of t[0] = 0 and t[-1] = T in an optimum file, relative to T.
OPTIMUM_TIME_RTOL = 1e-6


def write_plan_figures(plan, planner, out_dir):
    """
    Write every figure of a feasible plan as a PNG file.

    Parameters
    ----------
    plan : Plan
        A plan with a finite motion time (``plan.result.T``).
    planner : Planner
        The planner that made it (limits, T range, constraint checker).
    out_dir : str or pathlib.Path
        Folder for the figures; created when missing.

    Returns
    -------
    list of pathlib.Path
        The written files, in a fixed order.

    Raises
    ------
    ValueError
        If the plan has no trajectory (its T is not finite).

    """
    if not math.isfinite(plan.result.T):
        raise ValueError('cannot plot a plan without a trajectory (T is not finite)')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = plan.table()
    limits = planner.config.limits
    robot = plan.robot
    drawers = (
        ('cp_outputs.png', lambda fig: _draw_cp_outputs(fig, table)),
        ('positions.png', lambda fig: _draw_joint_series(fig, table, 'positions', robot)),
        ('passive_link_path.png', lambda fig: _draw_link_path(fig, plan, table)),
        ('velocities.png', lambda fig: _draw_joint_series(fig, table, 'velocities', robot)),
        ('accelerations.png',
         lambda fig: _draw_joint_series(fig, table, 'accelerations', robot)),
        ('forces.png', lambda fig: _draw_forces(fig, table, limits.force, robot)),
        ('rho.png', lambda fig: _draw_rho(fig, table, limits.rho_min)),
        ('peak_vs_T.png', lambda fig: _draw_peak_vs_T(fig, plan, planner)),
    )
    written = []
    for name, draw in drawers:
        path = out / name
        _save(draw, path, _figure_size(name))
        written.append(path)
    return written


def _figure_size(name):
    """Return the size of a figure: stacked panels are tall, the x-y path square."""
    if name in ('positions.png', 'velocities.png', 'accelerations.png'):
        return TALL_FIGURE_SIZE
    if name == 'passive_link_path.png':
        return SQUARE_FIGURE_SIZE
    return FIGURE_SIZE


def _save(draw, path, size, metadata=None):
    """Create an Agg figure, let ``draw`` fill it, and write it to ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=size, dpi=DPI, layout='constrained')
    FigureCanvasAgg(fig)
    draw(fig)
    fig.savefig(path, format='png', metadata=metadata)


def _stacked(fig, rows, title):
    """Return ``rows`` axes sharing the time axis, titled, the last one labelled."""
    axes = fig.subplots(rows, 1, sharex=True)
    fig.suptitle(title)
    axes[-1].set_xlabel('t [s]')
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return axes


def _draw_cp_outputs(fig, table):
    """Draw the flat outputs (centre of percussion) against time, as in Fig. 5."""
    ax = fig.subplots()
    ax.plot(table.t, table.flat[:, 0, 0], label='y1 = x + K cos(theta)')
    ax.plot(table.t, table.flat[:, 0, 1], label='y2 = y + K sin(theta)')
    ax.set_title('Flat outputs: centre-of-percussion position')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('position [m]')
    ax.grid(True, alpha=0.3)
    ax.legend()


JOINT_SERIES = {
    'positions': ('Joint positions', 'q', ('x [m]', 'y [m]', 'theta [rad]')),
    'velocities': ('Joint velocities', 'qd', ("x' [m/s]", "y' [m/s]", "theta' [rad/s]")),
    'accelerations': ('Joint accelerations', 'qdd',
                      ("x'' [m/s^2]", "y'' [m/s^2]", "theta'' [rad/s^2]")),
}


# A URDF chain's joints: table field and unit suffix of each kind.
CHAIN_SERIES = {'positions': ('joints', ('m', 'rad'), ''),
                'velocities': ('joint_rates', ('m/s', 'rad/s'), "'"),
                'accelerations': ('joint_accels', ('m/s^2', 'rad/s^2'), "''")}


def _chain(robot):
    """Return the URDF chain description of a robot, or None for the PPR."""
    return getattr(robot, 'description', None)


def _draw_joint_series(fig, table, kind, robot=None):
    """Draw the joints (x, y, theta for the PPR) or their rates, one axis each."""
    title, field, labels = JOINT_SERIES[kind]
    chain = _chain(robot)
    if chain is not None:
        field, units, mark = CHAIN_SERIES[kind]
        labels = tuple(f'{j.name}{mark} [{units[j.kind.value == "R"]}]' for j in chain.joints)
        title = f'{title} ({chain.kinds} chain, passive {chain.joints[2].name} relative)'
    values = getattr(table, field)
    for column, (ax, label) in enumerate(zip(_stacked(fig, len(labels), title), labels)):
        ax.plot(table.t, values[:, column])
        ax.set_ylabel(label)


def _link_length(robot):
    """Drawn length of the passive link: ``l3``, or twice ``d`` for a URDF chain."""
    return 2.0 * robot.passive_offset if _chain(robot) is not None else robot.params.l3


def _draw_arm(ax, robot, instants):
    """Draw a URDF chain's active links (base, joints, passive axis) at the instants."""
    frames = robot.chain.frames(instants.joints[:, :2].T, count=2)
    count = instants.t.size
    path = np.stack([np.zeros((2, count))] + [
        np.stack([np.broadcast_to(c, (count,)) for c in point]) for point in frames.points])
    for i in range(instants.t.size):
        ax.plot(path[:, 0, i], path[:, 1, i], color='tab:green', linewidth=1.0, marker='.',
                alpha=0.6, label='arm (base to passive axis)' if i == 0 else None)


def _draw_link_path(fig, plan, table):
    """Draw the passive bar in the x-y plane at even instants, with both paths."""
    ax = fig.subplots()
    length = _link_length(plan.robot)
    instants = plan.evaluate(np.linspace(0.0, plan.result.T, BAR_INSTANTS))
    x, y, theta = instants.q[:, 0], instants.q[:, 1], instants.q[:, 2]
    if _chain(plan.robot) is not None:
        _draw_arm(ax, plan.robot, instants)
    tip_x, tip_y = x + length * np.cos(theta), y + length * np.sin(theta)
    for i in range(BAR_INSTANTS):
        ax.plot([x[i], tip_x[i]], [y[i], tip_y[i]], color='tab:gray', linewidth=1.5,
                label='passive link' if i == 0 else None)
    ax.plot(table.q[:, 0], table.q[:, 1], color='tab:blue', label='passive axis (x, y)')
    ax.plot(table.flat[:, 0, 0], table.flat[:, 0, 1], color='tab:orange',
            linestyle='--', label='centre of percussion')
    ax.plot(x[[0, -1]], y[[0, -1]], 'o', color='tab:blue')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_title(f'Passive link path ({BAR_INSTANTS} instants, T = {plan.result.T:.4f} s)')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best')


def _draw_forces(fig, table, force_limit, robot=None):
    """Draw the feed-forward forces (a chain's efforts) with their limits, as in Fig. 9-10."""
    ax = fig.subplots()
    if _chain(robot) is None:
        ax.plot(table.t, table.forces[:, 0], label='f1 (x carriage)')
        ax.plot(table.t, table.forces[:, 1], label='f2 (y carriage)')
        ax.axhline(force_limit, label=f'+/- limit ({force_limit:g} N)', **LIMIT_STYLE)
        ax.axhline(-force_limit, **LIMIT_STYLE)
        ax.set_title('Feed-forward forces')
        ax.set_ylabel('force [N]')
    else:
        for column, (label, name, unit) in enumerate(zip(
                robot.effort_labels, robot.active_joint_names, _effort_units(robot))):
            line, = ax.plot(table.t, table.forces[:, column], label=f'{label} {name}')
            bound = np.atleast_1d(force_limit)[column % np.size(force_limit)]
            ax.axhline(bound, color=line.get_color(), label=f'+/- limit ({bound:g} {unit})',
                       linestyle=':', linewidth=1.0)
            ax.axhline(-bound, color=line.get_color(), linestyle=':', linewidth=1.0)
        ax.set_title(f'Feed-forward joint efforts ({_chain(robot).kinds} chain)')
        ax.set_ylabel('force [N] / torque [N m]')
    ax.set_xlabel('t [s]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='lower right')


def _effort_units(robot):
    """Units of a chain's active efforts: N for prismatic, N m for revolute joints."""
    return tuple('N' if label == 'force' else 'N m' for label in robot.effort_labels)


def _draw_rho(fig, table, rho_min):
    """Draw the regularity index ``|rho|`` (log scale) with its lower bound."""
    ax = fig.subplots()
    ax.semilogy(table.t, np.maximum(np.abs(table.rho), LOG_FLOOR), label='|rho|')
    if rho_min > 0.0:
        ax.axhline(rho_min, label=f'rho_min ({rho_min:g} m/s^2)', **LIMIT_STYLE)
    ax.set_title('Regularity index |rho| (singular at 0)')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('|rho| [m/s^2]')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend()


def _draw_peak_vs_T(fig, plan, planner):
    """Draw the peak normalised constraint value over the T range, feasible T shaded."""
    settings = planner.config.optimizer
    T_grid = np.linspace(settings.T_min, settings.T_max, PEAK_GRID_POINTS)
    report = planner.checker(plan.task, plan.result.winding).check(T_grid)
    ax = fig.subplots()
    peak = np.maximum(report.peak, LOG_FLOOR)
    ax.semilogy(T_grid, peak, color='tab:blue', label='peak normalised constraint')
    wrong_turns = np.where(report.winding_ok, np.nan, peak)
    ax.semilogy(T_grid, wrong_turns, label='link ends with extra turns (winding)',
                **WINDING_STYLE)
    for i, (T_from, T_to) in enumerate(_feasible_spans(plan, T_grid, report.feasible)):
        ax.axvspan(T_from, T_to, label='feasible T' if i == 0 else None, **FEASIBLE_SHADE)
        ax.axvline(T_from, **FEASIBLE_EDGE)
    ax.axhline(1.0, label='limit', **LIMIT_STYLE)
    ax.axvline(plan.result.T, label=f'plan T = {plan.result.T:.4f} s', **PLAN_T_STYLE)
    ax.set_ylim(10.0 ** -PEAK_DECADES_BELOW, 10.0 ** PEAK_DECADES_ABOVE)
    ax.set_title(f'Peak constraint value against T ({plan.result.winding} winding)')
    ax.set_xlabel('T [s]')
    ax.set_ylabel('peak value / limit [-]')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(loc='upper right')


def _feasible_spans(plan, T_grid, feasible):
    """
    Return the feasible ``(T_from, T_to)`` spans: the scan's intervals, else grid runs.

    A run of feasible grid points is widened by half a grid step on each
    side, so that a run of a single point stays visible.
    """
    if plan.result.intervals:
        return [tuple(span) for span in plan.result.intervals]
    half_step = 0.5 * (T_grid[1] - T_grid[0])
    edges = np.diff(np.concatenate([[0], feasible.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(max(T_grid[a] - half_step, T_grid[0]), min(T_grid[b] + half_step, T_grid[-1]))
            for a, b in zip(starts, ends)]


@dataclass(frozen=True)
class Optimum:
    """
    A collocation optimum read from a ``bench/collocation.py --save`` file.

    Attributes
    ----------
    winding : str
        ``'exact'`` or ``'any'``.
    T : float
        Motion time [s].
    turns : int
        Net whole turns of the passive link beyond the goal angle.
    t : numpy.ndarray
        Node times [s], ``(N,)``, from 0 to ``T``.
    q : numpy.ndarray
        Positions ``x, y, theta`` at the nodes, ``(N, 3)``.
    f : numpy.ndarray
        Forces at the nodes (linear in between) [N], ``(N, 2)``.

    """

    winding: str
    T: float
    turns: int
    t: np.ndarray
    q: np.ndarray
    f: np.ndarray


@dataclass(frozen=True)
class _Series:
    """One motion of a comparison: kind (colour), label and samples."""

    kind: str
    label: str
    T: float
    t: np.ndarray
    q: np.ndarray
    f: np.ndarray


def load_optima(path):
    """
    Read the optimum file written by ``bench/collocation.py --save``.

    Parameters
    ----------
    path : str or pathlib.Path
        A single solution object, or an object keyed by winding.

    Returns
    -------
    dict
        :class:`Optimum` by winding.

    Raises
    ------
    ValueError
        With a one-line reason when the file is missing, not JSON or not a
        valid solution.

    """
    try:
        doc = json.loads(Path(path).read_text(encoding='utf-8'))
    except OSError as exc:
        raise ValueError(f'cannot read optimum file {path}: {exc.strerror or exc}') from exc
    except ValueError as exc:
        raise ValueError(f'optimum file {path} is not JSON: {exc}') from exc
    try:
        return _parse_optima(doc)
    except ValueError as exc:
        raise ValueError(f'optimum file {path}: {exc}') from exc


def pick_optimum(optima, winding):
    """Return the optimum of a winding, or raise ``ValueError`` when the file has none."""
    if winding not in optima:
        raise ValueError(f'the optimum file has no {winding!r}-winding solution (it has '
                         f'{", ".join(sorted(optima))}), but the plan is for {winding!r}')
    return optima[winding]


def _parse_optima(doc):
    """Return the optima of a parsed document by winding."""
    if not isinstance(doc, dict):
        raise ValueError('expected a JSON object')
    if 'winding' in doc:
        optimum = _parse_optimum(doc)
        return {optimum.winding: optimum}
    if not doc or not set(doc) <= set(WINDINGS):
        raise ValueError("expected a solution or an object keyed by 'exact'/'any'")
    optima = {key: _parse_optimum(value) for key, value in doc.items()}
    for key, optimum in optima.items():
        if optimum.winding != key:
            raise ValueError(f'the solution under {key!r} is for winding {optimum.winding!r}')
    return optima


def _parse_optimum(doc):
    """Check one solution object and return it as an :class:`Optimum`."""
    if not isinstance(doc, dict):
        raise ValueError('a solution must be a JSON object')
    missing = [key for key in OPTIMUM_KEYS if key not in doc]
    if missing:
        raise ValueError(f'missing {", ".join(missing)}')
    if doc['winding'] not in WINDINGS:
        raise ValueError(f"winding must be 'exact' or 'any', got {doc['winding']!r}")
    T = _number(doc['T'], 'T')
    if not T > 0.0:
        raise ValueError(f'T must be positive, got {T}')
    if isinstance(doc['turns'], bool) or not isinstance(doc['turns'], int):
        raise ValueError(f"turns must be an integer, got {doc['turns']!r}")
    t = _samples(doc['t'], 't', None)
    q, f = _samples(doc['q'], 'q', 3), _samples(doc['f'], 'f', 2)
    _check_times(t, T)
    if not q.shape[0] == f.shape[0] == t.size:
        raise ValueError(f't, q and f must have as many rows, got {t.size}, {q.shape[0]}, '
                         f'{f.shape[0]}')
    return Optimum(winding=doc['winding'], T=T, turns=doc['turns'], t=t, q=q, f=f)


def _number(value, name):
    """Return a finite float, or raise ``ValueError`` naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    return float(value)


def _samples(value, name, columns):
    """Return finite samples as an array: 1-D, or with ``columns`` columns."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{name} must be a list of numbers or of equal-length rows') from exc
    shape = '(N,)' if columns is None else f'(N, {columns})'
    wanted_ndim = 1 if columns is None else 2
    if array.ndim != wanted_ndim or (columns is not None and array.shape[1] != columns):
        raise ValueError(f'{name} must have shape {shape}, got {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must be finite')
    return array


def _check_times(t, T):
    """Require at least two increasing node times from 0 to ``T``."""
    tol = OPTIMUM_TIME_RTOL * T
    if t.size < 2 or np.any(np.diff(t) <= 0.0):
        raise ValueError('t must hold at least two increasing times')
    if abs(t[0]) > tol or abs(t[-1] - T) > tol:
        raise ValueError(f't must run from 0 to T = {T:g} s, got {t[0]:g} to {t[-1]:g} s')


def write_comparison_figures(plans, out_dir, force_limit, optimum=None):
    """
    Write the comparison figures of plans and, optionally, the optimum.

    Every figure carries its legend labels (with each T) in the PNG
    ``Description`` text, so that a reader can tell what was drawn.

    Parameters
    ----------
    plans : sequence of Plan
        At least one plan, each with a finite T (the plan, then the plan of
        the other mode); the first gives the winding and the link length.
    out_dir : str or pathlib.Path
        Folder for the figures; created when missing.
    force_limit : float
        Bound on ``|f1|``, ``|f2|`` [N].
    optimum : Optimum, optional
        Collocation optimum of the same task and winding.

    Returns
    -------
    list of pathlib.Path
        The written files, in the order of ``COMPARISON_FIGURES``.

    Raises
    ------
    ValueError
        If there is no plan, or a plan has no trajectory.

    """
    if not plans:
        raise ValueError('a comparison needs at least one plan')
    if any(not math.isfinite(plan.result.T) for plan in plans):
        raise ValueError('cannot compare a plan without a trajectory (T is not finite)')
    series = [_plan_series(plan) for plan in plans]
    if optimum is not None:
        series.append(_optimum_series(optimum))
    winding = plans[0].result.winding
    margins = {plan.result.mode: plan.result.safety_margin for plan in plans}
    length = _link_length(plans[0].robot)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metadata = {'Description': '; '.join(s.label for s in series)}
    drawers = (
        (lambda fig: _draw_compare_forces(fig, series, force_limit, margins, winding),
         COMPARE_FIGURE_SIZE),
        (lambda fig: _draw_compare_theta(fig, series, winding), COMPARE_FIGURE_SIZE),
        (lambda fig: _draw_compare_link_path(fig, series, length, winding),
         (LINK_PANEL_SIZE[0] * len(series), LINK_PANEL_SIZE[1])),
    )
    written = []
    for name, (draw, size) in zip(COMPARISON_FIGURES, drawers):
        path = out / name
        _save(draw, path, size, metadata)
        written.append(path)
    return written


def _plan_series(plan):
    """Return the densely sampled plan as a comparison series."""
    table = plan.table()
    kind = plan.result.mode
    label = f'{SERIES_NAMES[kind]}, T = {plan.result.T:.3f} s'
    return _Series(kind=kind, label=label, T=plan.result.T, t=table.t, q=table.q,
                   f=table.forces)


def _optimum_series(optimum):
    """Return the collocation optimum as a comparison series."""
    label = f"{SERIES_NAMES['optimum']}, T = {optimum.T:.3f} s"
    return _Series(kind='optimum', label=label, T=optimum.T, t=optimum.t, q=optimum.q,
                   f=optimum.f)


def _draw_compare_forces(fig, series, force_limit, margins, winding):
    """Draw f1 and f2 of every series over normalised time, with the force limits."""
    axes = fig.subplots(2, 1, sharex=True)
    fig.suptitle(f'Forces over normalised time ({winding} winding)')
    limits = np.broadcast_to(np.asarray(force_limit, dtype=float), (len(axes),))
    for column, ax in enumerate(axes):
        bound = float(limits[column])
        for s in series:
            ax.plot(s.t / s.T, s.f[:, column], color=SERIES_COLORS[s.kind], label=s.label)
        unit = '' if np.ndim(force_limit) else ' N'
        ax.axhline(bound, label=f'+/- limit ({bound:g}{unit})', **LIMIT_STYLE)
        ax.axhline(-bound, **LIMIT_STYLE)
        _draw_margin_lines(ax, bound, margins)
        ax.set_ylabel(f'f{column + 1} [N or N m]' if np.ndim(force_limit)
                      else f'f{column + 1} [N]')
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('t / T [-]')
    fig.legend(*axes[0].get_legend_handles_labels(), loc='outside lower center',
               ncols=LEGEND_COLUMNS, fontsize='small')


def _draw_margin_lines(ax, force_limit, margins):
    """Draw the reduced force bound of every mode that keeps a safety margin."""
    for kind, margin in margins.items():
        if margin > 0.0:
            bound = (1.0 - margin) * force_limit
            ax.axhline(bound, color=SERIES_COLORS[kind],
                       label=f'{SERIES_NAMES[kind]} bound ({100 * margin:g} % margin)',
                       **MARGIN_STYLE)
            ax.axhline(-bound, color=SERIES_COLORS[kind], **MARGIN_STYLE)


def _draw_compare_theta(fig, series, winding):
    """Draw theta of every series over time and over normalised time."""
    axes = fig.subplots(2, 1)
    fig.suptitle(f'Passive link angle ({winding} winding)')
    for s in series:
        color = SERIES_COLORS[s.kind]
        axes[0].plot(s.t, s.q[:, 2], color=color, label=s.label)
        axes[0].plot(s.T, s.q[-1, 2], 'o', color=color)
        axes[1].plot(s.t / s.T, s.q[:, 2], color=color)
    axes[0].set_xlabel('t [s]')
    axes[1].set_xlabel('t / T [-]')
    for ax in axes:
        ax.set_ylabel('theta [rad]')
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc='best', fontsize='small')


def _draw_compare_link_path(fig, series, length, winding):
    """Draw, one panel per series, the passive axis path and link snapshots."""
    axes = np.atleast_1d(fig.subplots(1, len(series)))
    fig.suptitle(f'Passive axis path and link at {COMPARE_SNAPSHOTS} even instants, '
                 f'light to dark ({winding} winding)')
    bars = [_snapshots(s, length) for s in series]
    limits = _common_limits(series, bars)
    for ax, s, (x, y, tip_x, tip_y) in zip(axes, series, bars):
        color = SERIES_COLORS[s.kind]
        for i, shade in enumerate(np.linspace(*SNAPSHOT_SHADES, x.size)):
            ax.plot([x[i], tip_x[i]], [y[i], tip_y[i]], color=str(shade), **SNAPSHOT_STYLE)
        ax.plot(s.q[:, 0], s.q[:, 1], color=color, label='passive axis (x, y)')
        ax.plot(x[[0, -1]], y[[0, -1]], 'o', color=color)
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_aspect('equal', adjustable='box')
        ax.set_title(s.label, fontsize='medium')
        ax.set_xlabel('x [m]')
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel('y [m]')


def _snapshots(series, length):
    """Return ``(x, y, tip_x, tip_y)`` of the link at even instants of a series."""
    times = np.linspace(0.0, series.T, COMPARE_SNAPSHOTS)
    x, y, theta = (np.interp(times, series.t, series.q[:, k]) for k in range(3))
    return x, y, x + length * np.cos(theta), y + length * np.sin(theta)


def _common_limits(series, bars):
    """Return padded ``((x_min, x_max), (y_min, y_max))`` holding every path and link."""
    xs = np.concatenate([s.q[:, 0] for s in series] + [np.r_[b[0], b[2]] for b in bars])
    ys = np.concatenate([s.q[:, 1] for s in series] + [np.r_[b[1], b[3]] for b in bars])
    return ((xs.min() - PATH_PADDING, xs.max() + PATH_PADDING),
            (ys.min() - PATH_PADDING, ys.max() + PATH_PADDING))
