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
Draw the visualizer's messages of a recorded run, top-down, as a PNG.

Reads ``<namespace>/reference`` and ``<namespace>/joint_states`` from a bag
(``xr-demo --out DIR`` writes ``DIR/bag``; ``--run DIR`` runs the lockstep
demo first), turns them into the messages the ``visualizer`` node publishes
(``planned_path``, ``planned_cp_path``, ``executed_path``,
``executed_cp_path``, ``robot_markers``) with the same functions, and draws
those messages with matplotlib:

    .venv/bin/python scripts/render_markers.py --run /tmp/xr_run --out markers.png
"""

import argparse
import math
from pathlib import Path
import subprocess
import sys

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker

from xr_planner_ros.bag.storage import BagSource
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_values, robot_parameters
from xr_planner_ros.core.parameter_table import FRAME_PARAMS, ROBOT_PARAMS, VISUALIZER_PARAMS
from xr_planner_ros.core.reference import EXTENDED_NAMES
from xr_planner_ros.core.units import NS_PER_S
from xr_planner_ros.core.visual import planned_paths, RateGate, RobotGeometry, Trace
from xr_planner_ros.nodes.conversions import (joint_positions, marker_array_message,
                                              planar_path_message, reference_from_message)
from xr_planner_ros.nodes.visualizer import NODE_NAME
from xr_planner_ros.resources import default_config_path
FIGURE_SIZE = (7.5, 6.5)
DPI = 120
SNAPSHOTS = 7
# Opacity of the first and the last snapshot of the robot: later is stronger.
SNAPSHOT_ALPHA = (0.25, 1.0)
MARGIN_M = 0.35
PATH_STYLES = {
    'planned_path': {'color': 'tab:blue', 'linestyle': '--', 'linewidth': 1.6,
                     'label': 'planned_path (passive axis)'},
    'planned_cp_path': {'color': 'tab:red', 'linestyle': '--', 'linewidth': 1.6,
                        'label': 'planned_cp_path (CP)'},
    'executed_path': {'color': 'tab:blue', 'linewidth': 3.5, 'alpha': 0.3,
                      'label': 'executed_path'},
    'executed_cp_path': {'color': 'tab:red', 'linewidth': 3.5, 'alpha': 0.3,
                         'label': 'executed_cp_path'},
}


def messages_of(bag, namespace, parameters):
    """
    Messages the visualizer publishes for the recorded run.

    Returns
    -------
    dict
        ``planned_path``, ``planned_cp_path``, ``executed_path``,
        ``executed_cp_path`` (the last of each) and ``robot_markers`` (a
        list of ``(stamp_ns, MarkerArray)``), plus ``reference``.

    """
    values = load_values(parameters, ROBOT_PARAMS + FRAME_PARAMS + VISUALIZER_PARAMS,
                         NODE_NAME)
    robot = PPRRobot(robot_parameters(values))
    geometry = RobotGeometry.of(robot)
    columns = [EXTENDED_NAMES.index(name) for name in robot.joint_names]
    prefix = namespace.rstrip('/')
    out = {'robot_markers': []}
    with BagSource(bag) as source:
        for recorded in source.messages([f'{prefix}/reference']):
            reference = deserialize_message(recorded.data, JointTrajectory)
        received = reference_from_message(reference)
        frame = reference.header.frame_id or values['frame_id']
        paths = planned_paths(geometry.K, received.start_ns, received.reference.t,
                              received.reference.value[:, columns])
        out['planned_path'] = planar_path_message(paths.axis, frame, received.start_ns)
        out['planned_cp_path'] = planar_path_message(paths.cp, frame, received.start_ns)
        out['reference'] = received
        gate = RateGate(values['visualizer.rate_hz'])
        trace = Trace(values['visualizer.executed_path_length'])
        for recorded in source.messages([f'{prefix}/joint_states']):
            state = joint_positions(deserialize_message(recorded.data, JointState),
                                    robot.joint_names)
            if state.stamp_ns < received.start_ns or not gate.due(state.stamp_ns):
                continue
            state_frame = state.frame_id or values['frame_id']
            out['robot_markers'].append((state.stamp_ns, marker_array_message(
                geometry.parts(state.q), state_frame, state.stamp_ns)))
            trace.append(state.stamp_ns, state.q)
        executed = trace.paths(geometry.K)
        out['executed_path'] = planar_path_message(executed.axis, frame, state.stamp_ns)
        out['executed_cp_path'] = planar_path_message(executed.cp, frame, state.stamp_ns)
    return out


def snapshot_markers(markers, start_ns, duration_s, count):
    """Return ``(t, MarkerArray)`` nearest ``count`` evenly spaced instants of ``[0, T]``."""
    stamps = np.array([stamp for stamp, _ in markers])
    chosen = []
    for t in np.linspace(0.0, duration_s, count):
        index = int(np.argmin(np.abs(stamps - (start_ns + t * NS_PER_S))))
        chosen.append(((stamps[index] - start_ns) / NS_PER_S, markers[index][1]))
    return chosen


def yaw_of(orientation):
    """Yaw of a quaternion about z."""
    return 2.0 * math.atan2(orientation.z, orientation.w)


def draw_marker(axes, marker, alpha):
    """Draw one CUBE (top view: a rotated rectangle) or SPHERE (a disc)."""
    from matplotlib.patches import Circle, Rectangle
    from matplotlib.transforms import Affine2D
    p = marker.pose.position
    colour = (marker.color.r, marker.color.g, marker.color.b)
    if marker.type == Marker.SPHERE:
        axes.add_patch(Circle((p.x, p.y), marker.scale.x / 2.0, color=colour, alpha=alpha,
                              zorder=4))
        return
    width, height = marker.scale.x, marker.scale.y
    box = Rectangle((-width / 2.0, -height / 2.0), width, height, facecolor=colour,
                    edgecolor='black', linewidth=0.4, alpha=alpha, zorder=3)
    box.set_transform(Affine2D().rotate(yaw_of(marker.pose.orientation))
                      .translate(p.x, p.y) + axes.transData)
    axes.add_patch(box)


def draw_path(axes, path, style):
    """Draw a ``nav_msgs/Path`` as a line through its poses."""
    xy = np.array([(pose.pose.position.x, pose.pose.position.y) for pose in path.poses])
    axes.plot(xy[:, 0], xy[:, 1], zorder=2, **style)
    return xy


def render(out, path, snapshots=SNAPSHOTS):
    """Draw the messages of :func:`messages_of` to ``path`` (PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    figure = Figure(figsize=FIGURE_SIZE, dpi=DPI)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    points = [draw_path(axes, out[name], style) for name, style in PATH_STYLES.items()]
    received = out['reference']
    chosen = snapshot_markers(out['robot_markers'], received.start_ns,
                              received.reference.duration, snapshots)
    for index, (t, markers) in enumerate(chosen):
        alpha = float(np.interp(index, [0, len(chosen) - 1], SNAPSHOT_ALPHA))
        for marker in markers.markers:
            draw_marker(axes, marker, alpha)
        cp = markers.markers[-1].pose.position
        axes.annotate(f'{t:.1f} s', (cp.x, cp.y), xytext=(6, 4), textcoords='offset points',
                      fontsize=7)
    frame = out['planned_path'].header.frame_id
    every = np.vstack(points + [[(m.pose.position.x, m.pose.position.y)
                                 for _, array in chosen for m in array.markers]])
    low, high = every.min(axis=0) - MARGIN_M, every.max(axis=0) + MARGIN_M
    axes.set_xlim(low[0], high[0])
    axes.set_ylim(low[1], high[1])
    axes.set_aspect('equal')
    axes.grid(True, linewidth=0.3)
    axes.set_xlabel(f'x [m] ({frame})')
    axes.set_ylabel(f'y [m] ({frame})')
    axes.set_title(f'robot_markers at {len(chosen)} instants of T = '
                   f'{received.reference.duration:.3f} s, with the paths', fontsize=10)
    axes.legend(loc='upper left', fontsize=7)
    figure.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    return Path(path)


def run_demo(folder):
    """Run the lockstep demo with a bag in ``folder``; return the bag's path."""
    command = [sys.executable, '-m', 'xr_planner_ros.demo', '--out', str(folder)]
    subprocess.run(command, check=True)
    return Path(folder) / 'bag'


def main(argv=None):
    """Command line: ``--bag BAG`` or ``--run DIR``, ``--out PNG``."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--bag', help='recorded run (xr-demo --out DIR writes DIR/bag)')
    source.add_argument('--run', metavar='DIR', help='run xr-demo --out DIR first')
    parser.add_argument('--namespace', default='/xr_demo', help='namespace of the run')
    parser.add_argument('--params', default=None,
                        help='ROS parameter file (default: the installed config/ppr.yaml)')
    parser.add_argument('--snapshots', type=int, default=SNAPSHOTS,
                        help='robot drawn at this many instants')
    parser.add_argument('--out', default='docs/figures/markers.png', help='PNG to write')
    args = parser.parse_args(argv)
    bag = run_demo(args.run) if args.run else args.bag
    out = messages_of(bag, args.namespace, args.params or default_config_path())
    print(render(out, args.out, args.snapshots))
    return 0


if __name__ == '__main__':
    sys.exit(main())
