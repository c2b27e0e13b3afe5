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

:func:`write_plan_figures` is what ``xr-plan --plot DIR`` calls. Matplotlib
is imported lazily, inside the functions that draw, and only its
object-oriented API with the Agg canvas is used: importing this module
needs no matplotlib, and no global backend is switched.
"""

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
    drawers = (
        ('cp_outputs.png', lambda fig: _draw_cp_outputs(fig, table)),
        ('positions.png', lambda fig: _draw_joint_series(fig, table, 'positions')),
        ('passive_link_path.png', lambda fig: _draw_link_path(fig, plan, table)),
        ('velocities.png', lambda fig: _draw_joint_series(fig, table, 'velocities')),
        ('accelerations.png', lambda fig: _draw_joint_series(fig, table, 'accelerations')),
        ('forces.png', lambda fig: _draw_forces(fig, table, limits.force)),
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


def _save(draw, path, size):
    """Create an Agg figure, let ``draw`` fill it, and write it to ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=size, dpi=DPI, layout='constrained')
    FigureCanvasAgg(fig)
    draw(fig)
    fig.savefig(path, format='png')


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


def _draw_joint_series(fig, table, kind):
    """Draw x, y and theta (or their rates) against time, one axis each."""
    title, field, labels = JOINT_SERIES[kind]
    values = getattr(table, field)
    for column, (ax, label) in enumerate(zip(_stacked(fig, len(labels), title), labels)):
        ax.plot(table.t, values[:, column])
        ax.set_ylabel(label)


def _draw_link_path(fig, plan, table):
    """Draw the passive bar in the x-y plane at even instants, with both paths."""
    ax = fig.subplots()
    length = plan.robot.params.l3
    instants = plan.evaluate(np.linspace(0.0, plan.result.T, BAR_INSTANTS))
    x, y, theta = instants.q[:, 0], instants.q[:, 1], instants.q[:, 2]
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


def _draw_forces(fig, table, force_limit):
    """Draw the feed-forward forces with the force limits, as in Fig. 9-10."""
    ax = fig.subplots()
    ax.plot(table.t, table.forces[:, 0], label='f1 (x carriage)')
    ax.plot(table.t, table.forces[:, 1], label='f2 (y carriage)')
    ax.axhline(force_limit, label=f'+/- limit ({force_limit:g} N)', **LIMIT_STYLE)
    ax.axhline(-force_limit, **LIMIT_STYLE)
    ax.set_title('Feed-forward forces')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('force [N]')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='lower right')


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
