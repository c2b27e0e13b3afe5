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
Visualizer node: the robot and its plan as RViz and Foxglove draw them.

Topics (relative): subscribes ``joint_states`` and ``reference`` (latched);
publishes ``robot_markers`` (visualization_msgs/MarkerArray: carriages,
passive link, centre of percussion), ``planned_path`` and
``planned_cp_path`` (nav_msgs/Path of the passive axis and of the CP, latched),
``executed_path`` and ``executed_cp_path`` (nav_msgs/Path of the states since
the latest plan). Markers and executed paths carry the frame and stamp of the
``joint_states`` they show (the ``frame_id`` parameter when the states have
none); planned paths carry the reference's.

The robot is the URDF chain of ``robot_description`` or ``robot.urdf_file``,
else the PPR robot of ``robot.*``: ``joint_states`` and the reference name
its joints, and are drawn at the passive axis they put the link at. For a
chain the markers are the passive link and the CP (the carriages are the
PPR robot's; the arm's links are not drawn).
"""

from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .conversions import (axis_samples, joint_positions, marker_array_message,
                          planar_path_message, reference_from_message, to_ns)
from .declared_parameters import DeclaredParameters
from .qos import PLANNED_PATH_QOS, REFERENCE_QOS, STATE_QOS, VISUALIZATION_QOS
from .runner import exit_with, spin_node
from ..core.loop_settings import configured_robot, VisualizerNodeSettings
from ..core.model import PPRRobot
from ..core.parameter_table import NODE_PARAMS
from ..core.visual import planned_paths, RateGate, RobotGeometry, Trace

NODE_NAME = 'visualizer'
WARN_PERIOD_S = 5.0
# The parts a chain's markers show (the others are the PPR robot's carriages).
CHAIN_PARTS = ('passive_link', 'cp')
# Columns of the passive-axis pose (x, y, theta) in a reference's samples.
AXIS_POSE = slice(0, 3)


class VisualizerNode(Node):
    """Thin adapter from joint states and references to markers and paths."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.params = DeclaredParameters(self, NODE_PARAMS[NODE_NAME],
                                         check=VisualizerNodeSettings.from_values)
        self.settings = VisualizerNodeSettings.from_values(self.params.values)
        self.robot = configured_robot(self.params.values)
        self.joint_names = self.robot.joint_names
        self.geometry = _geometry(self.robot)
        self.parts = None if isinstance(self.robot, PPRRobot) else CHAIN_PARTS
        self.gate = RateGate(self.settings.rate_hz)
        self.trace = Trace(self.settings.executed_path_length)
        self.markers_pub = self.create_publisher(MarkerArray, 'robot_markers',
                                                 VISUALIZATION_QOS)
        self.planned_pub = self.create_publisher(Path, 'planned_path', PLANNED_PATH_QOS)
        self.planned_cp_pub = self.create_publisher(Path, 'planned_cp_path', PLANNED_PATH_QOS)
        if self.trace.enabled:
            self.executed_pub = self.create_publisher(Path, 'executed_path', VISUALIZATION_QOS)
            self.executed_cp_pub = self.create_publisher(Path, 'executed_cp_path',
                                                         VISUALIZATION_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_state, STATE_QOS)
        self.create_subscription(JointTrajectory, 'reference', self._on_reference,
                                 REFERENCE_QOS)

    def _frame(self, frame_id):
        """Return the message's frame, or the configured one when it has none."""
        return frame_id or self.settings.frame_id

    def _on_state(self, msg):
        try:
            state = joint_positions(msg, self.joint_names)
        except ValueError as exc:
            self.get_logger().warn(f'ignoring joint_states: {exc}',
                                   throttle_duration_sec=WARN_PERIOD_S)
            return
        if not self.gate.due(state.stamp_ns):
            return
        frame = self._frame(state.frame_id)
        pose = axis_samples(self.robot, state.q).q[0]
        parts = [part for part in self.geometry.parts(pose)
                 if self.parts is None or part.name in self.parts]
        self.markers_pub.publish(marker_array_message(parts, frame, state.stamp_ns))
        if self.trace.enabled:
            self.trace.append(state.stamp_ns, pose)
            paths = self.trace.paths(self.geometry.K)
            self.executed_pub.publish(planar_path_message(paths.axis, frame, state.stamp_ns))
            self.executed_cp_pub.publish(planar_path_message(paths.cp, frame, state.stamp_ns))

    def _on_reference(self, msg):
        try:
            received = reference_from_message(msg, self.robot)
        except ValueError as exc:
            self.get_logger().warn(f'ignoring reference: {exc}',
                                   throttle_duration_sec=WARN_PERIOD_S)
            return
        reference = received.reference
        paths = planned_paths(self.geometry.K, received.start_ns, reference.t,
                              reference.value[:, AXIS_POSE])
        frame = self._frame(msg.header.frame_id)
        stamp_ns = to_ns(msg.header.stamp)
        self.planned_pub.publish(planar_path_message(paths.axis, frame, stamp_ns))
        self.planned_cp_pub.publish(planar_path_message(paths.cp, frame, stamp_ns))
        self.trace.clear()


def _geometry(robot):
    """
    Return what the markers need of the robot.

    A chain's passive link is drawn as a bar twice the length from its joint
    to its centre of mass (a uniform bar, as in the package's URDFs).
    """
    if isinstance(robot, PPRRobot):
        return RobotGeometry.of(robot)
    return RobotGeometry(K=float(robot.K), l3=2.0 * float(robot.passive_offset))


def main(args=None):
    """Entry point: ``ros2 run xr_planner_ros visualizer``."""
    exit_with(spin_node(NODE_NAME, VisualizerNode, args=args))


if __name__ == '__main__':
    main()
