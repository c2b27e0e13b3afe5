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
goal_pose into the planner, and the visualizer's markers and paths, in-process.

Each test builds a planner and a visualizer (parameter file, wall clock)
and a probe in a namespace of its own. The probe sends goals on
``goal_pose`` as RViz does and, where a test needs them, ``joint_states``.
"""

from dataclasses import dataclass
import math
import os
import subprocess

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.msg import Path
import pytest
from sensor_msgs.msg import JointState
from test_nodes_harness import (assert_ros_isolated, interrupt, make_node, make_probe,
                                node_process_command, PAPER_GOAL, PAPER_START,
                                rest_state_message, start_process, stamp_ns, StatusLog,
                                TopicLog, unique_namespace, wait_until, write_override_file)
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from xr_planner_ros.core.visual import cp_positions
from xr_planner_ros.nodes.conversions import (duration_s, reference_from_message, to_ns,
                                              yaw_from_quaternion)
from xr_planner_ros.nodes.planner import PlannerNode
from xr_planner_ros.nodes.qos import (GOAL_QOS, PLANNED_PATH_QOS, REFERENCE_QOS, STATE_QOS,
                                      VISUALIZATION_QOS)
from xr_planner_ros.nodes.visualizer import VisualizerNode

STARTUP_TIMEOUT_S = 20.0
PLAN_TIMEOUT_S = 60.0
MESSAGE_TIMEOUT_S = 20.0
FRAME = 'base_link'
UNIFORM_BAR_K = 2.0 / 3.0
POSE_TOL = 1e-9
INLINE = {'planner.separate_process': False}
# joint_states 1 s apart: each passes the visualizer's 20 Hz gate.
STATE_STEP_NS = 1_000_000_000
FIRST_STATE_NS = 7_000_000_000
MARKER_NAMESPACES = ['x_carriage', 'y_carriage', 'passive_link', 'cp']
PROCESS_TIMEOUT_S = 30.0
EXIT_BAD_CONFIGURATION = 2


@dataclass
class Rig:
    """Planner, visualizer and the probe's publishers and logs."""

    probe: object
    planner: PlannerNode
    visualizer: VisualizerNode
    goal_pose_pub: object
    state_pub: object
    references: TopicLog
    planned: TopicLog
    planned_cp: TopicLog
    markers: TopicLog
    executed: TopicLog
    executed_cp: TopicLog
    status: StatusLog

    def send_goal_pose(self, pose, frame=FRAME, orientation=None):
        """Publish a ``PoseStamped`` goal as RViz's 2D Goal Pose tool does."""
        msg = PoseStamped()
        msg.header.frame_id = frame
        msg.header.stamp = self.probe.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
        msg.pose.orientation = orientation if orientation is not None else Quaternion(
            z=math.sin(pose[2] / 2.0), w=math.cos(pose[2] / 2.0))
        self.goal_pose_pub.publish(msg)

    def wait_drawn(self, states, timeout_s=MESSAGE_TIMEOUT_S):
        """
        Wait until the visualizer has drawn ``states`` joint states.

        ``executed_cp_path`` is its last message per state: once it is here
        the visualizer is idle, and the test may end without stopping the
        executor in the middle of a callback.
        """
        self.executed_cp.wait_for_count(states, timeout_s)

    def wait_planned(self, references=1, timeout_s=PLAN_TIMEOUT_S):
        """Wait for ``planned_cp_path``, the visualizer's last message per reference."""
        return self.planned_cp.wait_for_count(references, timeout_s)


@pytest.fixture
def start_rig(ros_isolation, ros_context, spinning):
    """Return a function ``(label)`` that starts a planner and a visualizer with a probe."""
    def start(label):
        assert_ros_isolated(ros_isolation)
        namespace = unique_namespace(label)
        probe = spinning(make_probe(ros_context, namespace))
        rig = Rig(
            probe=probe, planner=None, visualizer=None,
            goal_pose_pub=probe.create_publisher(PoseStamped, 'goal_pose', GOAL_QOS),
            state_pub=probe.create_publisher(JointState, 'joint_states', STATE_QOS),
            references=TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS),
            planned=TopicLog(probe, Path, 'planned_path', PLANNED_PATH_QOS),
            planned_cp=TopicLog(probe, Path, 'planned_cp_path', PLANNED_PATH_QOS),
            markers=TopicLog(probe, MarkerArray, 'robot_markers', VISUALIZATION_QOS),
            executed=TopicLog(probe, Path, 'executed_path', VISUALIZATION_QOS),
            executed_cp=TopicLog(probe, Path, 'executed_cp_path', VISUALIZATION_QOS),
            status=StatusLog(probe, 'planner', 'planner'))
        rig.planner = spinning(make_node(ros_context, PlannerNode, namespace, INLINE))
        rig.visualizer = spinning(make_node(ros_context, VisualizerNode, namespace))
        wait_until(lambda: rig.goal_pose_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
                   'the planner to subscribe to goal_pose')
        wait_until(lambda: rig.state_pub.get_subscription_count() >= 2, STARTUP_TIMEOUT_S,
                   'the planner and the visualizer to subscribe to joint_states')
        return rig
    return start


def pose_of(pose_stamped):
    """``(x, y, yaw)`` of a path pose."""
    p = pose_stamped.pose
    return p.position.x, p.position.y, yaw_from_quaternion(p.orientation)


def test_goal_pose_gives_a_reference_and_the_planned_paths(start_rig):
    """A 2D Goal Pose: reference to the goal; planned_path and planned_cp_path of it."""
    rig = start_rig('goal_pose')
    rig.send_goal_pose(PAPER_GOAL)
    reference = rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    assert reference.header.frame_id == FRAME
    assert tuple(reference.points[-1].positions[:3]) == pytest.approx(PAPER_GOAL, abs=POSE_TOL)

    planned = rig.planned.wait_for_count(1, MESSAGE_TIMEOUT_S)
    planned_cp = rig.wait_planned()
    start_ns = to_ns(reference.header.stamp)
    for path in (planned, planned_cp):
        assert path.header.frame_id == FRAME
        assert to_ns(path.header.stamp) == start_ns
        assert len(path.poses) == len(reference.points)
        assert all(pose.header.frame_id == FRAME for pose in path.poses)
        for pose, point in zip(path.poses, reference.points):
            assert stamp_ns(pose) == start_ns + round(duration_s(point.time_from_start) * 1e9)
    assert pose_of(planned.poses[0]) == pytest.approx(PAPER_START, abs=POSE_TOL)
    assert pose_of(planned.poses[-1]) == pytest.approx(PAPER_GOAL, abs=POSE_TOL)
    cp_goal = cp_positions(UNIFORM_BAR_K, PAPER_GOAL)
    assert pose_of(planned_cp.poses[-1])[:2] == pytest.approx(tuple(cp_goal), abs=POSE_TOL)
    received = reference_from_message(reference).reference
    middle = len(received.t) // 2
    assert pose_of(planned_cp.poses[middle])[:2] == pytest.approx(
        tuple(cp_positions(UNIFORM_BAR_K, received.value[middle, :3])), abs=POSE_TOL)


def test_planned_paths_are_latched_for_a_late_subscriber(start_rig):
    """A late RViz still gets planned_path (TRANSIENT_LOCAL)."""
    rig = start_rig('latched_paths')
    rig.send_goal_pose(PAPER_GOAL)
    rig.wait_planned()
    late = TopicLog(rig.probe, Path, 'planned_path', PLANNED_PATH_QOS)
    path = late.wait_for_count(1, MESSAGE_TIMEOUT_S)
    assert pose_of(path.poses[-1]) == pytest.approx(PAPER_GOAL, abs=POSE_TOL)


@pytest.mark.parametrize('frame, orientation, reason', [
    ('map', None, "goal_pose: goal_pose is in frame 'map', the planner plans in 'base_link'"),
    (FRAME, Quaternion(x=0.7071068, y=0.0, z=0.0, w=0.7071068), 'not planar'),
    (FRAME, Quaternion(z=0.0, w=2.0), 'not a unit quaternion'),
], ids=['other_frame', 'tilted', 'not_unit'])
def test_bad_goal_pose_is_refused_with_the_reason(start_rig, frame, orientation, reason):
    """Refused on /diagnostics with the reason, no reference; the next goal is planned."""
    rig = start_rig('bad_goal_pose')
    rig.send_goal_pose(PAPER_GOAL, frame=frame, orientation=orientation)
    level, message, _ = rig.status.wait_for_value('state', 'refused', PLAN_TIMEOUT_S)
    assert level == DiagnosticStatus.WARN
    assert reason in message

    rig.send_goal_pose(PAPER_GOAL, frame='')
    reference = rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    assert len(rig.references.messages) == 1, 'the bad goal must not give a reference'
    assert tuple(reference.points[-1].positions[:3]) == pytest.approx(PAPER_GOAL, abs=POSE_TOL)
    rig.wait_planned()


def send_state(rig, pose, stamp, frame=''):
    """Publish a rest state with a header frame."""
    msg = rest_state_message(pose, stamp)
    msg.header.frame_id = frame
    rig.state_pub.publish(msg)


def test_robot_markers_follow_the_frame_and_stamp_of_joint_states(start_rig):
    """Markers at the state's pose, its stamp, its frame (frame_id when it has none)."""
    rig = start_rig('markers')
    pose = (1.0, 2.0, math.pi / 6.0)
    send_state(rig, pose, FIRST_STATE_NS)
    markers = rig.markers.wait_for_count(1, MESSAGE_TIMEOUT_S)
    assert [m.ns for m in markers.markers] == MARKER_NAMESPACES
    for marker in markers.markers:
        assert marker.header.frame_id == FRAME
        assert to_ns(marker.header.stamp) == FIRST_STATE_NS
        assert marker.action == Marker.ADD
    cp = markers.markers[-1].pose.position
    assert (cp.x, cp.y) == pytest.approx(tuple(cp_positions(UNIFORM_BAR_K, pose)))

    send_state(rig, pose, FIRST_STATE_NS + STATE_STEP_NS, frame='odom')
    markers = rig.markers.wait_for_count(2, MESSAGE_TIMEOUT_S)
    assert {m.header.frame_id for m in markers.markers} == {'odom'}
    assert {to_ns(m.header.stamp) for m in markers.markers} == \
        {FIRST_STATE_NS + STATE_STEP_NS}
    rig.wait_drawn(2)


def test_bad_joint_states_are_ignored_and_the_next_drawn(start_rig):
    """A state without theta draws nothing; the visualizer keeps running."""
    rig = start_rig('bad_states')
    bad = JointState(name=['x', 'y'], position=[1.0, 2.0], velocity=[0.0, 0.0])
    rig.state_pub.publish(bad)
    send_state(rig, PAPER_START, FIRST_STATE_NS)
    markers = rig.markers.wait_for_count(1, MESSAGE_TIMEOUT_S)
    assert len(rig.markers.messages) == 1
    assert to_ns(markers.markers[0].header.stamp) == FIRST_STATE_NS
    rig.wait_drawn(1)


def test_executed_path_collects_the_drawn_states(start_rig):
    """executed_path: the gated states, oldest first, stamped with the latest."""
    rig = start_rig('executed')
    stamps = [FIRST_STATE_NS + i * STATE_STEP_NS for i in range(3)]
    for i, stamp in enumerate(stamps):
        send_state(rig, (0.5 + 0.1 * i, 1.0, 0.0), stamp)
        rig.wait_drawn(i + 1)
    path = rig.executed.last
    assert path.header.frame_id == FRAME and to_ns(path.header.stamp) == stamps[-1]
    assert [stamp_ns(pose) for pose in path.poses] == stamps
    assert [pose.pose.position.x for pose in path.poses] == pytest.approx([0.5, 0.6, 0.7])


def test_visualizer_process_draws_and_exits_0_on_ctrl_c(ros_isolation, ros_context, spinning,
                                                        tmp_path):
    """``visualizer`` entry point: markers for a state, exit code 0 on SIGINT."""
    assert_ros_isolated(ros_isolation)
    namespace = unique_namespace('visualizer_process')
    probe = spinning(make_probe(ros_context, namespace))
    state_pub = probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    markers = TopicLog(probe, MarkerArray, 'robot_markers', VISUALIZATION_QOS)
    process = start_process(node_process_command('visualizer', namespace),
                            tmp_path / 'visualizer.log')
    try:
        wait_until(lambda: state_pub.get_subscription_count() or process.poll() is not None,
                   PROCESS_TIMEOUT_S, 'the visualizer process to subscribe to joint_states')
        assert process.poll() is None, (tmp_path / 'visualizer.log').read_text()
        state_pub.publish(rest_state_message(PAPER_START, FIRST_STATE_NS))
        markers.wait_for_count(1, PROCESS_TIMEOUT_S)
        assert markers.last.markers[0].header.frame_id == FRAME
    finally:
        code = interrupt(process)
    assert code == 0, (tmp_path / 'visualizer.log').read_text()


def test_visualizer_with_an_invalid_rate_exits_with_code_2(ros_isolation, tmp_path):
    """visualizer.rate_hz = 0: exit code 2 and the parameter named on stderr."""
    assert_ros_isolated(ros_isolation)
    override_file = write_override_file(tmp_path / 'invalid.yaml',
                                        {'visualizer': {'visualizer.rate_hz': 0.0}})
    command = node_process_command('visualizer', unique_namespace('visualizer_bad'),
                                   override_file)
    done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ),
                          timeout=PROCESS_TIMEOUT_S)
    assert done.returncode == EXIT_BAD_CONFIGURATION, done.stderr
    assert 'visualizer: invalid parameters' in done.stderr
    assert 'visualizer.rate_hz' in done.stderr


def test_bad_reference_is_ignored_and_the_next_drawn(start_rig):
    """A one-point reference draws no path; the planner's next reference is drawn."""
    rig = start_rig('bad_reference')
    bad_pub = rig.probe.create_publisher(JointTrajectory, 'reference', REFERENCE_QOS)
    wait_until(lambda: bad_pub.get_subscription_count() >= 2, STARTUP_TIMEOUT_S,
               'the visualizer to subscribe to reference')
    bad = JointTrajectory(joint_names=['x', 'y', 'theta', 'xi'])
    bad.points.append(reference_point())
    bad_pub.publish(bad)
    rig.references.wait_for_count(1, MESSAGE_TIMEOUT_S)

    rig.send_goal_pose(PAPER_GOAL)
    planned_cp = rig.wait_planned()
    assert len(rig.planned.messages) == 1, 'the bad reference must not give a path'
    assert len(planned_cp.poses) == len(rig.references.last.points)


def reference_point():
    """One trajectory point at rest at the paper's start."""
    return JointTrajectoryPoint(positions=[*PAPER_START, 0.0], velocities=[0.0] * 4,
                                accelerations=[0.0] * 4)
