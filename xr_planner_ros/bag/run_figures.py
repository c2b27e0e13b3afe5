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
PNG figures of a recorded run (``report --plot DIR``); matplotlib is imported lazily.

Figures use matplotlib's object API (no pyplot), so nothing global is changed
in the calling process. Joint names, units and the arm drawing come from the
run's robot (:class:`~.run_data.RunRobot`); splices and recoveries of
``planner/replan_events`` are vertical lines with labels on the time plots
and marks on the path.
"""

from pathlib import Path
from typing import List, Sequence

import numpy as np

from .run_data import ReplanKind, RunData
from .storage import NANOSECONDS_PER_SECOND

ARM_SNAPSHOTS = 8
"""How many instants of the arm are drawn along the path."""

FIGURE_DPI = 110
TRACKING_FILE = 'tracking.png'
ERROR_FILE = 'tracking_error.png'
FORCES_FILE = 'forces.png'
PATH_FILE = 'path.png'
TIME_LABEL = 'time since reference start [s]'
EVENT_STYLE = {
    ReplanKind.SPLICE: {'color': 'tab:green', 'linestyle': '--'},
    ReplanKind.SPLICE_REFUSED: {'color': 'tab:olive', 'linestyle': ':'},
    ReplanKind.RECOVERY: {'color': 'tab:purple', 'linestyle': '--'},
    ReplanKind.RECOVERY_FAILED: {'color': 'tab:red', 'linestyle': ':'},
}
EVENT_LINE_WIDTH = 1.2
EVENT_LABEL_SIZE = 7
LIMIT_STYLE = {'linestyle': ':', 'linewidth': 1.0}


def _figure(rows: int = 1, height_in: float = 3.2):
    from matplotlib.figure import Figure
    figure = Figure(figsize=(8.0, height_in * rows), dpi=FIGURE_DPI, layout='constrained')
    return figure, figure.subplots(rows, 1, squeeze=False)[:, 0]


def _seconds(run: RunData, stamps_ns) -> np.ndarray:
    return (np.asarray(stamps_ns, dtype=np.int64) - run.time_origin_ns) / NANOSECONDS_PER_SECOND


def _save(figure, path: Path) -> Path:
    figure.savefig(path)
    return path


def mark_events(run: RunData, axes: Sequence) -> None:
    """Draw each replanning event as a vertical line; label it on the first axis."""
    for event in run.events:
        time_s = float(_seconds(run, [event.stamp_ns])[0])
        style = EVENT_STYLE[event.kind]
        for axis in axes:
            axis.axvline(time_s, linewidth=EVENT_LINE_WIDTH, **style)
        axes[0].annotate(event.kind.value, (time_s, 1.0), xycoords=('data', 'axes fraction'),
                         rotation=90, va='top', ha='right', fontsize=EVENT_LABEL_SIZE,
                         color=style['color'])


def plot_tracking(run: RunData, path: Path) -> Path:
    """Plot reference against actual joint positions over time, one row per joint."""
    joints = run.robot.joint_names
    figure, axes = _figure(len(joints))
    state_time = _seconds(run, run.states.stamps_ns)
    track_time = _seconds(run, run.tracking.stamps_ns)
    for index, (axis, joint) in enumerate(zip(axes, joints)):
        axis.plot(state_time, run.states.positions[:, index], linewidth=2.5, label='actual')
        axis.plot(track_time, run.tracking.reference_joints[:, index], '--', label='reference')
        axis.set_ylabel(f'{joint} [{run.robot.joint_units[index]}]')
        axis.grid(True)
    mark_events(run, axes)
    axes[0].legend(loc='best')
    axes[0].set_title(f'Reference and actual joint positions ({run.robot.name})')
    axes[-1].set_xlabel(TIME_LABEL)
    return _save(figure, path)


def plot_tracking_error(run: RunData, path: Path) -> Path:
    """Plot the passive axis's position error and the link-angle error over time."""
    figure, axes = _figure(2)
    time_s = _seconds(run, run.tracking.stamps_ns)
    axes[0].plot(time_s, run.tracking.position_error_m)
    axes[0].set_ylabel('passive axis error [m]')
    axes[1].plot(time_s, run.tracking.angle_error_rad)
    axes[1].set_ylabel('link angle error [rad]')
    axes[1].set_xlabel(TIME_LABEL)
    axes[0].set_title('Tracking error')
    for axis in axes:
        axis.grid(True)
    mark_events(run, axes)
    return _save(figure, path)


def plot_forces(run: RunData, path: Path, limits: Sequence[float]) -> Path:
    """Plot the commanded effort of each active joint over time with its limit."""
    figure, axes = _figure(1, height_in=3.6)
    axis = axes[0]
    robot = run.robot
    colours = [f'C{index}' for index in range(len(robot.active_joint_names))]
    if run.commands is not None:
        time_s = _seconds(run, run.commands.stamps_ns)
        for index, name in enumerate(robot.active_joint_names):
            axis.plot(time_s, run.commands.forces[:, index], color=colours[index],
                      label=f'{name} [{robot.effort_units[index]}]')
    for colour, limit in zip(colours, limits):
        for bound in (limit, -limit):
            axis.axhline(bound, color=colour, **LIMIT_STYLE)
    mark_events(run, axes)
    axis.set_title('Commanded efforts (dotted: limits)'
                   if run.commands is not None else 'No controller/commands in the bag')
    axis.set_xlabel(TIME_LABEL)
    axis.set_ylabel('effort [N or N m]' if len(set(robot.effort_units)) > 1
                    else f'effort [{robot.effort_units[0]}]')
    axis.grid(True)
    if run.commands is not None:
        axis.legend(loc='best')
    return _save(figure, path)


def _arm(axis, points, style: str, **style_options) -> None:
    """Draw one arm polyline; the passive link (last segment) thicker, its tip a dot."""
    axis.plot(points[:-1, 0], points[:-1, 1], style, **style_options)
    axis.plot(points[-2:, 0], points[-2:, 1], style,
              **dict(style_options, linewidth=2 * style_options.get('linewidth', 1.0)))
    axis.plot(points[-1, 0], points[-1, 1], 'o', markersize=3, color=style_options.get('color'))


def plot_path(run: RunData, path: Path) -> Path:
    """Plot the passive axis's path in the plane with the arm at several instants."""
    figure, axes = _figure(1, height_in=6.0)
    axis = axes[0]
    geometry = run.robot.geometry
    actual = geometry.axis_poses(run.states.positions).reshape(-1, 3)
    axis.plot(actual[:, 0], actual[:, 1], linewidth=2.5, label='actual passive axis path')
    axis.plot(run.tracking.reference[:, 0], run.tracking.reference[:, 1], '--',
              label='reference passive axis path')
    arms = geometry.arm_points(run.states.positions).reshape(len(actual), -1, 2)
    axis.plot(arms[:, -1, 0], arms[:, -1, 1], ':', label='passive link tip')
    for index in np.linspace(0, len(actual) - 1, ARM_SNAPSHOTS).astype(int):
        _arm(axis, arms[index], '-', color='black', linewidth=1.0)
    _arm(axis, geometry.arm_points(run.references[-1].goal), '--', color='red', linewidth=1.0)
    for event in run.events:
        index = min(int(np.searchsorted(run.states.stamps_ns, event.stamp_ns)), len(actual) - 1)
        axis.plot(actual[index, 0], actual[index, 1], 'x', markersize=8,
                  color=EVENT_STYLE[event.kind]['color'])
        axis.annotate(event.kind.value, actual[index, :2], fontsize=EVENT_LABEL_SIZE,
                      color=EVENT_STYLE[event.kind]['color'])
    axis.set_aspect('equal', adjustable='datalim')
    axis.set_xlabel('x [m]')
    axis.set_ylabel('y [m]')
    axis.set_title(f'{run.robot.name}: passive axis path and arm '
                   f'(passive link l = {geometry.l3:g} m; red: goal)')
    axis.grid(True)
    axis.legend(loc='best')
    return _save(figure, path)


def write_plots(run: RunData, out_dir, limits: Sequence[float]) -> List[Path]:
    """
    Write all figures of ``run`` into ``out_dir`` (created if needed); return their paths.

    ``limits`` holds one effort limit per active joint.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [plot_tracking(run, out_dir / TRACKING_FILE),
            plot_tracking_error(run, out_dir / ERROR_FILE),
            plot_forces(run, out_dir / FORCES_FILE, limits),
            plot_path(run, out_dir / PATH_FILE)]
