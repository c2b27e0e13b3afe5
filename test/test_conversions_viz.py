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
Message conversions of goal_pose and of the visualizer, without a running graph.

PoseStamped goals (yaw, frame, bad quaternions), joint positions by name,
markers and paths.
"""

import math

from geometry_msgs.msg import PoseStamped, Quaternion
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker

from xr_planner_ros.core.model import PPRParameters, PPRRobot
from xr_planner_ros.core.visual import PlanarPath, RobotGeometry
from xr_planner_ros.nodes.conversions import (goal_from_pose_stamped, joint_positions,
                                              marker_array_message, planar_path_message,
                                              planar_yaw, pose2d_message,
                                              QUATERNION_NORM_TOLERANCE,
                                              QUATERNION_TILT_TOLERANCE_RAD, time_msg, to_ns,
                                              yaw_from_quaternion)

FRAME = 'base_link'
YAW_TOL = 1e-12
STAMP_NS = 12_345_678_901
ROBOT = PPRRobot(PPRParameters.uniform_bar(2.0, 1.5, 1.0, 1.0))


def about_z(yaw, scale=1.0):
    """Quaternion of a rotation by ``yaw`` about z, times ``scale``."""
    return Quaternion(x=0.0, y=0.0, z=scale * math.sin(yaw / 2.0),
                      w=scale * math.cos(yaw / 2.0))


def tilted(yaw, tilt):
    """Rotation by ``yaw`` about z, then by ``tilt`` about x (a 3-D orientation)."""
    qz = np.array([math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)])
    qx = np.array([math.cos(tilt / 2.0), math.sin(tilt / 2.0), 0.0, 0.0])
    w1, x1, y1, z1 = qz
    w2, x2, y2, z2 = qx
    return Quaternion(w=w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                      x=w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                      y=w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                      z=w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def goal_pose(x, y, orientation, frame=FRAME):
    """``PoseStamped`` of a goal."""
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = x, y
    msg.pose.orientation = orientation
    return msg


@pytest.mark.parametrize('yaw', [0.0, 0.3, math.pi / 4.0, 2.0, -2.9, math.pi])
def test_yaw_of_a_rotation_about_z(yaw):
    """The yaw comes back, also for -q (the same rotation)."""
    assert planar_yaw(about_z(yaw)) == pytest.approx(
        math.atan2(math.sin(yaw), math.cos(yaw)), abs=YAW_TOL)
    negated = about_z(yaw, scale=-1.0)
    assert math.remainder(planar_yaw(negated) - yaw, 2.0 * math.pi) == \
        pytest.approx(0.0, abs=YAW_TOL)


def test_goal_from_pose_stamped_in_the_planner_frame():
    """Position and yaw of RViz's 2D Goal Pose; position.z is ignored."""
    msg = goal_pose(1.5, 2.0, about_z(math.pi / 4.0))
    msg.pose.position.z = 0.7
    goal = goal_from_pose_stamped(msg, FRAME)
    assert (goal.x, goal.y) == (1.5, 2.0)
    assert goal.theta == pytest.approx(math.pi / 4.0, abs=YAW_TOL)
    back = pose2d_message(goal)
    assert (back.x, back.y, back.theta) == (goal.x, goal.y, goal.theta)


def test_an_empty_frame_means_the_planner_frame():
    """``ros2 topic pub`` without a header: the goal is taken in the planner's frame."""
    goal = goal_from_pose_stamped(goal_pose(1.0, 2.0, about_z(0.5), frame=''), FRAME)
    assert goal.theta == pytest.approx(0.5, abs=YAW_TOL)


def test_a_goal_in_another_frame_is_refused_with_both_frames():
    """No TF lookup: a goal in another frame is refused, naming both frames."""
    with pytest.raises(ValueError, match="frame 'map'.*'base_link'"):
        goal_from_pose_stamped(goal_pose(1.0, 2.0, about_z(0.5), frame='map'), FRAME)


def test_hand_typed_four_digit_quaternion_is_accepted():
    """Accept z = 0.3827, w = 0.9239 (45 deg to four digits): inside the norm tolerance."""
    yaw = planar_yaw(Quaternion(z=0.3827, w=0.9239))
    assert yaw == pytest.approx(math.pi / 4.0, abs=1e-3)


@pytest.mark.parametrize('orientation, reason', [
    (about_z(0.5, scale=2.0), 'not a unit quaternion: norm 2'),
    (Quaternion(x=0.0, y=0.0, z=0.0, w=0.0), 'not a unit quaternion: norm 0'),
    (about_z(0.5, scale=1.0 + 2.0 * QUATERNION_NORM_TOLERANCE), 'not a unit quaternion'),
    (tilted(0.5, math.radians(30.0)), 'not planar: it tilts the z axis by 30 deg'),
    (tilted(0.5, 2.0 * QUATERNION_TILT_TOLERANCE_RAD), 'not planar'),
    (Quaternion(x=1.0, y=0.0, z=0.0, w=0.0), 'not planar: it tilts the z axis by 180 deg'),
    (Quaternion(x=0.0, y=0.0, z=math.nan, w=1.0), 'non-finite'),
])
def test_bad_quaternions_are_refused_with_the_reason(orientation, reason):
    """Non-unit, non-planar and non-finite orientations: ValueError saying which."""
    with pytest.raises(ValueError, match=reason):
        goal_from_pose_stamped(goal_pose(1.0, 2.0, orientation), FRAME)


def test_small_tilt_inside_the_tolerance_is_accepted():
    """Numerical noise in x, y below the tilt tolerance: the yaw is kept."""
    yaw = planar_yaw(tilted(0.5, 0.5 * QUATERNION_TILT_TOLERANCE_RAD))
    assert yaw == pytest.approx(0.5, abs=1e-6)
    assert yaw == pytest.approx(yaw_from_quaternion(tilted(0.5, 0.0)), abs=1e-6)


def test_non_finite_goal_position_is_refused():
    """Refuse a NaN position (the core pose does)."""
    with pytest.raises(ValueError, match='must be finite'):
        goal_from_pose_stamped(goal_pose(math.nan, 2.0, about_z(0.0)), FRAME)


def joint_state(names, positions, frame=''):
    """``JointState`` with positions only."""
    msg = JointState(name=list(names), position=[float(v) for v in positions])
    msg.header.stamp = time_msg(STAMP_NS)
    msg.header.frame_id = frame
    return msg


def test_joint_positions_by_name_in_the_robot_order():
    """Any order and extra joints in the message; velocities not needed."""
    msg = joint_state(['theta', 'extra', 'x', 'y'], [0.3, 9.0, 1.0, 2.0], frame='odom')
    state = joint_positions(msg, ROBOT.joint_names)
    assert state.q.tolist() == [1.0, 2.0, 0.3]
    assert state.stamp_ns == STAMP_NS and state.frame_id == 'odom'


@pytest.mark.parametrize('names, positions, reason', [
    (['x', 'y'], [1.0, 2.0], 'must name'),
    (['x', 'y', 'theta'], [1.0, 2.0], 'a position for every joint'),
    (['x', 'y', 'theta'], [1.0, math.inf, 0.0], 'not finite'),
])
def test_bad_joint_states_are_refused(names, positions, reason):
    """Missing joint, missing position, non-finite value: ValueError with the reason."""
    with pytest.raises(ValueError, match=reason):
        joint_positions(joint_state(names, positions), ROBOT.joint_names)


def test_marker_array_of_the_robot_parts():
    """One marker per part, in the given frame and stamp, pose and scale of the part."""
    q = (1.5, 2.0, math.pi / 4.0)
    parts = RobotGeometry.of(ROBOT).parts(q)
    msg = marker_array_message(parts, FRAME, STAMP_NS)
    assert [m.ns for m in msg.markers] == [p.name for p in parts]
    types = {m.ns: m.type for m in msg.markers}
    assert types == {'x_carriage': Marker.CUBE, 'y_carriage': Marker.CUBE,
                     'passive_link': Marker.CUBE, 'cp': Marker.SPHERE}
    for marker, part in zip(msg.markers, parts):
        assert marker.header.frame_id == FRAME and to_ns(marker.header.stamp) == STAMP_NS
        assert marker.action == Marker.ADD
        position = marker.pose.position
        assert (position.x, position.y, position.z) == pytest.approx(part.position)
        assert yaw_from_quaternion(marker.pose.orientation) == pytest.approx(part.yaw)
        assert (marker.scale.x, marker.scale.y, marker.scale.z) == pytest.approx(part.size)
        assert marker.color.a == 1.0
    cp = msg.markers[-1].pose.position
    assert (cp.x, cp.y) == pytest.approx((1.5 + 2.0 / 3.0 * math.cos(math.pi / 4.0),
                                          2.0 + 2.0 / 3.0 * math.sin(math.pi / 4.0)))


def test_planar_path_message_keeps_stamps_positions_and_yaw():
    """Header in the frame at the given stamp; each pose its own stamp and yaw."""
    path = PlanarPath(stamps_ns=np.array([STAMP_NS, STAMP_NS + 5]),
                      xy=np.array([[0.0, 1.0], [2.0, 3.0]]), yaw=np.array([0.0, -1.0]))
    msg = planar_path_message(path, FRAME, STAMP_NS - 1)
    assert msg.header.frame_id == FRAME and to_ns(msg.header.stamp) == STAMP_NS - 1
    assert [to_ns(p.header.stamp) for p in msg.poses] == [STAMP_NS, STAMP_NS + 5]
    assert all(p.header.frame_id == FRAME for p in msg.poses)
    assert msg.poses[1].pose.position.x == 2.0 and msg.poses[1].pose.position.y == 3.0
    assert yaw_from_quaternion(msg.poses[1].pose.orientation) == pytest.approx(-1.0)
