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
in the calling process.
"""

from pathlib import Path
from typing import List

import numpy as np

from .report import NANOSECONDS_PER_SECOND, POSE_JOINTS, RunData

LINK_LENGTH_M = 1.0
"""Length of the passive bar drawn in the path figure (the robot's l3)."""

BAR_SNAPSHOTS = 8
"""How many instants of the bar are drawn along the path."""

FIGURE_DPI = 110
AXIS_UNITS = ('m', 'm', 'rad')
TRACKING_FILE = 'tracking.png'
ERROR_FILE = 'tracking_error.png'
FORCES_FILE = 'forces.png'
PATH_FILE = 'path.png'


def _figure(rows: int = 1, height_in: float = 3.2):
    from matplotlib.figure import Figure
    figure = Figure(figsize=(8.0, height_in * rows), dpi=FIGURE_DPI, layout='constrained')
    return figure, figure.subplots(rows, 1, squeeze=False)[:, 0]


def _seconds(run: RunData, stamps_ns) -> np.ndarray:
    return (np.asarray(stamps_ns, dtype=np.int64) - run.time_origin_ns) / NANOSECONDS_PER_SECOND


def _save(figure, path: Path) -> Path:
    figure.savefig(path)
    return path


def plot_tracking(run: RunData, path: Path) -> Path:
    """Plot reference against actual x, y and theta over time."""
    figure, axes = _figure(len(POSE_JOINTS))
    state_time = _seconds(run, run.states.stamps_ns)
    track_time = _seconds(run, run.tracking.stamps_ns)
    for axis, (index, joint) in zip(axes, enumerate(POSE_JOINTS)):
        axis.plot(state_time, run.states.positions[:, index], linewidth=2.5, label='actual')
        axis.plot(track_time, run.tracking.reference[:, index], '--', label='reference')
        axis.set_ylabel(f'{joint} [{AXIS_UNITS[index]}]')
        axis.grid(True)
    axes[0].legend(loc='best')
    axes[0].set_title('Reference and actual joint positions')
    axes[-1].set_xlabel('time since reference start [s]')
    return _save(figure, path)


def plot_tracking_error(run: RunData, path: Path) -> Path:
    """Plot position and angle tracking error over time."""
    figure, axes = _figure(2)
    time_s = _seconds(run, run.tracking.stamps_ns)
    axes[0].plot(time_s, run.tracking.position_error_m)
    axes[0].set_ylabel('x-y error [m]')
    axes[1].plot(time_s, run.tracking.angle_error_rad)
    axes[1].set_ylabel('theta error [rad]')
    axes[1].set_xlabel('time since reference start [s]')
    axes[0].set_title('Tracking error')
    for axis in axes:
        axis.grid(True)
    return _save(figure, path)


def plot_forces(run: RunData, path: Path, limit_n: float) -> Path:
    """Plot the commanded forces f1, f2 over time with the limit."""
    figure, axes = _figure(1, height_in=3.6)
    axis = axes[0]
    if run.commands is not None:
        time_s = _seconds(run, run.commands.stamps_ns)
        for index, label in enumerate(('f1', 'f2')):
            axis.plot(time_s, run.commands.forces[:, index], label=label)
    for bound in (limit_n, -limit_n):
        axis.axhline(bound, color='red', linestyle=':', linewidth=1.0)
    axis.set_title('Commanded forces (dotted: limit)'
                   if run.commands is not None else 'No controller/commands in the bag')
    axis.set_xlabel('time since reference start [s]')
    axis.set_ylabel('force [N]')
    axis.grid(True)
    if run.commands is not None:
        axis.legend(loc='best')
    return _save(figure, path)


def _bar(axis, pose, style: str, **style_options) -> None:
    x, y, theta = pose
    tip = (x + LINK_LENGTH_M * np.cos(theta), y + LINK_LENGTH_M * np.sin(theta))
    axis.plot([x, tip[0]], [y, tip[1]], style, **style_options)
    axis.plot(tip[0], tip[1], 'o', markersize=3, color=style_options.get('color'))


def plot_path(run: RunData, path: Path) -> Path:
    """Plot the carriage path in the plane with the passive bar at several instants."""
    figure, axes = _figure(1, height_in=6.0)
    axis = axes[0]
    actual = run.states.positions
    axis.plot(actual[:, 0], actual[:, 1], linewidth=2.5, label='actual carriage path')
    axis.plot(run.tracking.reference[:, 0], run.tracking.reference[:, 1], '--',
              label='reference carriage path')
    tips = actual[:, :2] + LINK_LENGTH_M * np.column_stack(
        (np.cos(actual[:, 2]), np.sin(actual[:, 2])))
    axis.plot(tips[:, 0], tips[:, 1], ':', label='bar tip')
    for index in np.linspace(0, len(actual) - 1, BAR_SNAPSHOTS).astype(int):
        _bar(axis, actual[index], '-', color='black', linewidth=1.5)
    _bar(axis, run.references[-1].goal, '--', color='red', linewidth=1.5)
    axis.set_aspect('equal', adjustable='datalim')
    axis.set_xlabel('x [m]')
    axis.set_ylabel('y [m]')
    axis.set_title(f'Path and passive link (l = {LINK_LENGTH_M:g} m; red: goal)')
    axis.grid(True)
    axis.legend(loc='best')
    return _save(figure, path)


def write_plots(run: RunData, out_dir, force_limit_n: float) -> List[Path]:
    """Write all figures of ``run`` into ``out_dir`` (created if needed); return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [plot_tracking(run, out_dir / TRACKING_FILE),
            plot_tracking_error(run, out_dir / ERROR_FILE),
            plot_forces(run, out_dir / FORCES_FILE, force_limit_n),
            plot_path(run, out_dir / PATH_FILE)]
