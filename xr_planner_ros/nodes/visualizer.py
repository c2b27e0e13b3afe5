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
"""

from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .conversions import (joint_positions, marker_array_message, planar_path_message,
                          reference_from_message, to_ns)
from .declared_parameters import DeclaredParameters
from .qos import PLANNED_PATH_QOS, REFERENCE_QOS, STATE_QOS, VISUALIZATION_QOS
from .runner import exit_with, spin_node
from ..core.model import PPRRobot
from ..core.parameter_files import robot_parameters
from ..core.parameter_table import NODE_PARAMS
from ..core.reference import EXTENDED_NAMES
from ..core.visual import planned_paths, RateGate, RobotGeometry, Trace

NODE_NAME = 'visualizer'
WARN_PERIOD_S = 5.0


class VisualizerNode(Node):
    """Thin adapter from joint states and references to markers and paths."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.params = DeclaredParameters(self, NODE_PARAMS[NODE_NAME])
        robot = PPRRobot(robot_parameters(self.params.values))
        self.joint_names = robot.joint_names
        # Columns of the robot's joints in a reference (x, y, theta, xi).
        self.reference_columns = [EXTENDED_NAMES.index(name) for name in robot.joint_names]
        self.geometry = RobotGeometry.of(robot)
        self.gate = RateGate(self.params['visualizer.rate_hz'])
        self.trace = Trace(self.params['visualizer.executed_path_length'])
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
        return frame_id or self.params['frame_id']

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
        self.markers_pub.publish(marker_array_message(self.geometry.parts(state.q), frame,
                                                      state.stamp_ns))
        if self.trace.enabled:
            self.trace.append(state.stamp_ns, state.q)
            paths = self.trace.paths(self.geometry.K)
            self.executed_pub.publish(planar_path_message(paths.axis, frame, state.stamp_ns))
            self.executed_cp_pub.publish(planar_path_message(paths.cp, frame, state.stamp_ns))

    def _on_reference(self, msg):
        try:
            received = reference_from_message(msg)
        except ValueError as exc:
            self.get_logger().warn(f'ignoring reference: {exc}',
                                   throttle_duration_sec=WARN_PERIOD_S)
            return
        reference = received.reference
        paths = planned_paths(self.geometry.K, received.start_ns, reference.t,
                              reference.value[:, self.reference_columns])
        frame = self._frame(msg.header.frame_id)
        stamp_ns = to_ns(msg.header.stamp)
        self.planned_pub.publish(planar_path_message(paths.axis, frame, stamp_ns))
        self.planned_cp_pub.publish(planar_path_message(paths.cp, frame, stamp_ns))
        self.trace.clear()


def main(args=None):
    """Entry point: ``ros2 run xr_planner_ros visualizer``."""
    exit_with(spin_node(NODE_NAME, VisualizerNode, args=args))


if __name__ == '__main__':
    main()
