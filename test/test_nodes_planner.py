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
The planner node in-process: goals, the ``plan`` and ``cancel`` services, the reference.

Each test builds a fresh planner (wall clock, parameter file plus
overrides) and a probe node in a namespace of its own. Without
``joint_states`` the planner plans from ``task.start``; a test that needs
a current state publishes one from the probe.
"""

from dataclasses import dataclass
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Quaternion
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import Log
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from test_nodes_harness import (assert_ros_isolated, CONFIG_FILE, goal_message, make_node,
                                make_probe, PAPER_GOAL, PAPER_START, rest_state_message,
                                seconds, stamp_ns, StatusLog, TopicLog, unique_namespace,
                                wait_until)
from trajectory_msgs.msg import JointTrajectory

from xr_planner_ros.core.flatness import Pose2D as CorePose
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.replanning import PlanJob, PlanKind
from xr_planner_ros.nodes.conversions import duration_s, time_msg, to_ns, yaw_from_quaternion
from xr_planner_ros.nodes.planner import PlannerNode
from xr_planner_ros.nodes.qos import CLOCK_QOS, REFERENCE_QOS, STATE_QOS

STARTUP_TIMEOUT_S = 20.0
PLAN_TIMEOUT_S = 30.0
SERVICE_TIMEOUT_S = 30.0
# A dense scan takes seconds: long enough to preempt or cancel it mid-way.
SLOW_SCAN_STEP_S = 0.002
# A cancelled plan should stop within this time of the cancel reply (generous here).
CANCEL_LATENCY_LIMIT_S = 2.0
SLOW_PLAN_TIMEOUT_S = 120.0
# Time to wait before concluding that a message is not coming.
ABSENCE_GRACE_S = 0.5
PAPER_T_APPROX_S = 16.28
PAPER_T_TOL_S = 0.05
T_MATCH_TOL_S = 1e-6
POSE_TOL_M = 1e-9
YAW_TOL_RAD = 1e-9
GOAL_POINT_TOL = 1e-9
START_DELAY_S = 0.5
STATE_PERIOD_S = 0.05
# Feasible alternatives to the paper's task (checked with the core planner).
SECOND_GOAL = (2.0, 2.0, math.pi / 4.0)
OTHER_START = (0.4, 1.1, -0.05)
OUTSIDE_GOAL = (3.5, 2.0, math.pi / 4.0)
# An angle whose whole turns a double cannot represent (was IndexError in the search).
UNREPRESENTABLE_GOAL = (1.5, 2.0, 1e300)
TIGHT_FORCE_LIMIT_N = 1.0
CONFIGURED_FORCE_LIMIT_N = 60.0
NON_UNIT_QUATERNION_SCALE = 2.0
# The plant's simulated clock starts at 1 s; time 0 means 'no clock yet'.
SIM_START_NS = 1_000_000_000
SIM_STEP_NS = 5_000_000
CLOCK_PERIOD_S = 0.005
HANDLED_STATES = ('planned', 'refused', 'failed')
# The planner's frame: parameter frame_id of config/ppr.yaml, the URDF's root link.
PLANNER_FRAME = 'base_link'
ROSOUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
SLOW_SCAN = {'optimizer.method': 'scan', 'optimizer.scan.step': SLOW_SCAN_STEP_S}


@dataclass
class PlannerRig:
    """A planner under test and the probe that talks to it."""

    node: PlannerNode
    probe: object
    references: TopicLog
    status: StatusLog
    plan_client: object
    cancel_client: object

    def send_goal(self, pose):
        """Publish a goal on ``goal``."""
        self.probe.goal_pub.publish(goal_message(pose))

    def set(self, name, value):
        """Set one parameter of the planner at run time; return the result."""
        return self.node.set_parameters([Parameter(name, value=value)])[0]

    def status_entry(self, state, timeout_s, since=0):
        """Wait for a planner status in ``state``; return ``(level, message, values)``."""
        return self.status.wait_for_value('state', state, timeout_s, since)

    def wait_until_idle(self, timeout_s):
        """Wait until the planner's worker has nothing running or queued."""
        wait_until(lambda: not self.node.worker.busy, timeout_s, 'the plan worker to be idle')


@pytest.fixture
def start_planner(ros_isolation, ros_context, spinning):
    """Return a function ``(label, overrides)`` that starts a planner rig."""
    def start(label, overrides=None):
        assert_ros_isolated(ros_isolation)
        namespace = unique_namespace(label)
        probe = spinning(make_probe(ros_context, namespace))
        rig = PlannerRig(
            node=None, probe=probe,
            references=TopicLog(probe, JointTrajectory, 'reference', REFERENCE_QOS),
            status=StatusLog(probe, 'planner', 'planner'),
            plan_client=probe.create_client(GetPlan, 'plan'),
            cancel_client=probe.create_client(Trigger, 'cancel'))
        rig.node = spinning(make_node(ros_context, PlannerNode, namespace, overrides))
        wait_until(lambda: probe.goal_pub.get_subscription_count(), STARTUP_TIMEOUT_S,
                   'the planner to subscribe to goal')
        return rig
    return start


@pytest.fixture(scope='module')
def core_planner():
    """Return the core planner with the parameter file (the node's own configuration)."""
    return Planner(load_planner_config(CONFIG_FILE))


def quaternion(yaw, scale=1.0):
    """Quaternion of a rotation by ``yaw`` about z, times ``scale``."""
    return Quaternion(z=scale * math.sin(yaw / 2.0), w=scale * math.cos(yaw / 2.0))


def pose_stamped(pose, orientation=None):
    """``PoseStamped`` at ``(x, y, yaw)``; ``orientation`` replaces the yaw's quaternion."""
    msg = PoseStamped()
    msg.header.frame_id = 'world'
    msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.orientation = orientation if orientation is not None else quaternion(pose[2])
    return msg


def call(client, request, timeout_s=SERVICE_TIMEOUT_S):
    """Call a service from the test thread (the executor spins the reply in)."""
    assert client.wait_for_service(timeout_sec=timeout_s), f'{client.srv_name} not available'
    future = client.call_async(request)
    wait_until(future.done, timeout_s, f'the reply of {client.srv_name}')
    return future.result()


def request_plan(rig, start, goal):
    """Call ``plan`` with two ``PoseStamped``; return the ``Path``."""
    return call(rig.plan_client, GetPlan.Request(start=start, goal=goal, tolerance=0.0)).plan


def path_pose(pose_stamped_msg):
    """``(x, y, yaw)`` of one path pose."""
    p = pose_stamped_msg.pose
    return p.position.x, p.position.y, yaw_from_quaternion(p.orientation)


def path_duration_s(path):
    """Last pose stamp minus the first, in seconds."""
    return seconds(stamp_ns(path.poses[-1]) - stamp_ns(path.poses[0]))


def assert_pose(actual, expected, what):
    """Position within ``POSE_TOL_M`` and yaw within ``YAW_TOL_RAD``."""
    assert actual[:2] == pytest.approx(expected[:2], abs=POSE_TOL_M), what
    assert actual[2] == pytest.approx(expected[2], abs=YAW_TOL_RAD), what


def planned_T(core_planner, start, goal):
    """Minimum time of a task according to the core planner."""
    result = core_planner.plan(CorePose(*start), CorePose(*goal)).result
    assert result.feasible, result.message
    return result.T


def zero_quaternion_start(position=(9.0, 9.0)):
    """Return a GetPlan start meaning 'from the current state' (all-zero quaternion)."""
    return pose_stamped((*position, 0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))


def reference_end(msg):
    """``(x, y, theta)`` of the last point of a reference."""
    return tuple(msg.points[-1].positions[:3])


def test_plan_service_returns_the_path_from_start_to_goal(start_planner, core_planner):
    """GetPlan: a Path from the start to the goal, stamps increasing over T; nothing runs."""
    rig = start_planner('plan_service')
    path = request_plan(rig, pose_stamped(PAPER_START), pose_stamped(PAPER_GOAL))

    assert len(path.poses) > 2
    assert path.header.frame_id == PLANNER_FRAME
    assert_pose(path_pose(path.poses[0]), PAPER_START, 'first pose is the start')
    assert_pose(path_pose(path.poses[-1]), PAPER_GOAL, 'last pose is the goal')
    stamps = np.array([stamp_ns(pose) for pose in path.poses])
    assert np.all(np.diff(stamps) > 0), 'pose stamps must increase strictly'
    duration = path_duration_s(path)
    print(f'GetPlan: {len(path.poses)} poses over {duration:.6f} s')
    assert duration == pytest.approx(PAPER_T_APPROX_S, abs=PAPER_T_TOL_S)
    assert duration == pytest.approx(planned_T(core_planner, PAPER_START, PAPER_GOAL),
                                     abs=T_MATCH_TOL_S)
    assert not rig.references.messages, 'a plan query must not publish a reference'


def test_plan_service_zero_quaternion_start_uses_the_configured_start(start_planner):
    """GetPlan: an all-zero start quaternion without joint_states means task.start."""
    rig = start_planner('plan_configured_start')
    path = request_plan(rig, zero_quaternion_start(), pose_stamped(PAPER_GOAL))
    assert path.poses, 'expected a plan from task.start'
    assert_pose(path_pose(path.poses[0]), PAPER_START, 'path starts at task.start')
    assert_pose(path_pose(path.poses[-1]), PAPER_GOAL, 'path ends at the goal')


def test_plan_service_zero_quaternion_start_uses_the_current_state(start_planner,
                                                                   core_planner):
    """GetPlan: an all-zero start quaternion means the latest joint_states at rest."""
    rig = start_planner('plan_current_state')
    state_pub = rig.probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    rig.probe.create_timer(STATE_PERIOD_S, lambda: state_pub.publish(rest_state_message(
        OTHER_START, rig.probe.get_clock().now().nanoseconds)))
    wait_until(lambda: rig.node.latest_state is not None, STARTUP_TIMEOUT_S,
               'the planner to receive joint_states')

    path = request_plan(rig, zero_quaternion_start(), pose_stamped(PAPER_GOAL))
    assert path.poses, 'expected a plan from the current state'
    assert_pose(path_pose(path.poses[0]), OTHER_START, 'path starts at the current state')
    assert_pose(path_pose(path.poses[-1]), PAPER_GOAL, 'path ends at the goal')
    assert path_duration_s(path) == pytest.approx(
        planned_T(core_planner, OTHER_START, PAPER_GOAL), abs=T_MATCH_TOL_S)


@pytest.mark.parametrize('goal, reason', [
    (pose_stamped((math.nan, 2.0, 0.0)), 'must be finite'),
    (pose_stamped(OUTSIDE_GOAL), 'outside the joint range'),
    (pose_stamped(PAPER_GOAL, orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)),
     'not a valid quaternion'),
], ids=['nan_goal', 'outside_joint_range', 'zero_quaternion_goal'])
def test_plan_service_answers_an_empty_path_to_a_bad_request(start_planner, goal, reason):
    """GetPlan: invalid or infeasible requests get an empty Path; the node keeps answering."""
    rig = start_planner('plan_bad_request')
    path = request_plan(rig, pose_stamped(PAPER_START), goal)
    assert not path.poses, 'a bad request must get an empty Path'
    level, message, _ = rig.status.wait_for(lambda level, message, values: reason in message,
                                            STARTUP_TIMEOUT_S, reason)
    assert level in (DiagnosticStatus.WARN, DiagnosticStatus.ERROR)

    path = request_plan(rig, pose_stamped(PAPER_START), pose_stamped(PAPER_GOAL))
    assert path.poses, 'the planner must still answer a valid request'
    assert_pose(path_pose(path.poses[-1]), PAPER_GOAL, 'path ends at the goal')


def test_plan_service_gives_the_reason_for_a_state_angle_beyond_a_million_turns(
        start_planner):
    """A GetPlan from a current state at 1e300 rad: empty Path, reason (was IndexError)."""
    rig = start_planner('plan_unrepresentable_start')
    state_pub = rig.probe.create_publisher(JointState, 'joint_states', STATE_QOS)
    rig.probe.create_timer(STATE_PERIOD_S, lambda: state_pub.publish(rest_state_message(
        UNREPRESENTABLE_GOAL, rig.probe.get_clock().now().nanoseconds)))
    wait_until(lambda: rig.node.latest_state is not None, STARTUP_TIMEOUT_S,
               'the planner to receive joint_states')

    path = request_plan(rig, zero_quaternion_start(), pose_stamped(PAPER_GOAL))
    assert not path.poses, 'an unrepresentable start must get an empty Path'
    level, message, _ = rig.status.wait_for(
        lambda level, message, values: 'turns cannot be represented' in message,
        STARTUP_TIMEOUT_S, 'the reason')
    assert level == DiagnosticStatus.ERROR
    assert 'start theta=1e+300 rad' in message and 'IndexError' not in message


def test_plan_service_logs_once_that_a_tolerance_is_ignored(start_planner):
    """A GetPlan with tolerance 0.5: the same path as without, and a warning it is ignored."""
    rig = start_planner('plan_tolerance')
    logs = TopicLog(rig.probe, Log, '/rosout', ROSOUT_QOS)
    request = GetPlan.Request(start=pose_stamped(PAPER_START), goal=pose_stamped(PAPER_GOAL),
                              tolerance=0.5)
    path = call(rig.plan_client, request).plan
    assert_pose(path_pose(path.poses[-1]), PAPER_GOAL, 'the path ends exactly at the goal')
    plain = request_plan(rig, pose_stamped(PAPER_START), pose_stamped(PAPER_GOAL))
    assert len(plain.poses) == len(path.poses)
    wait_until(lambda: any('tolerance is ignored' in msg.msg and msg.level == Log.WARN
                           and msg.name.endswith('planner') for msg in logs.messages),
               STARTUP_TIMEOUT_S, 'the warning that the tolerance is ignored')


def test_plan_service_takes_the_yaw_of_a_non_unit_quaternion(start_planner):
    """GetPlan: a goal quaternion that is not normalised still means its rotation."""
    rig = start_planner('plan_non_unit_quaternion')
    goal = pose_stamped(PAPER_GOAL, orientation=quaternion(PAPER_GOAL[2],
                                                           NON_UNIT_QUATERNION_SCALE))
    path = request_plan(rig, pose_stamped(PAPER_START), goal)
    assert path.poses, 'expected a plan to the goal'
    final_yaw = path_pose(path.poses[-1])[2]
    assert final_yaw == pytest.approx(PAPER_GOAL[2], abs=YAW_TOL_RAD), \
        f'goal yaw read as {math.degrees(final_yaw):.2f} deg instead of 45 deg'


def test_second_goal_preempts_the_first(start_planner):
    """A goal sent while a plan runs cancels it; only the second goal's reference comes."""
    rig = start_planner('preemption', SLOW_SCAN)
    rig.send_goal(PAPER_GOAL)
    rig.status_entry('planning', STARTUP_TIMEOUT_S)
    assert rig.set('optimizer.method', 'pso').successful
    sent = time.monotonic()
    rig.send_goal(SECOND_GOAL)

    reference = rig.references.wait_for_count(1, SLOW_PLAN_TIMEOUT_S)
    print(f'preemption: second reference {time.monotonic() - sent:.2f} s after its goal')
    rig.wait_until_idle(SLOW_PLAN_TIMEOUT_S)
    assert reference_end(reference) == pytest.approx(SECOND_GOAL, abs=GOAL_POINT_TOL)
    time.sleep(ABSENCE_GRACE_S)
    assert len(rig.references.messages) == 1, 'the preempted plan must not be published'


# A job decided when a plan ends (a refused goal planned after the motion),
# and the goal that arrives while that decision is being made.
DUE_GOAL = (2.0, 1.0, 0.0)
# How long the late goal may run before the due job is submitted (it blocks
# on the decide lock instead, so this is the most the test waits for it).
RACE_WINDOW_S = 0.5


def test_a_goal_during_a_finished_plan_s_decision_is_not_preempted_by_it(start_planner):
    """A job decided as a plan ends reaches the worker before a goal that came meanwhile."""
    rig = start_planner('decide_order')
    node = rig.node
    late = {}

    def due_check_with_a_goal_meanwhile():
        if late:
            return None
        job = PlanJob(PlanKind.AFTER_MOTION, CorePose(*DUE_GOAL), start=CorePose(*PAPER_GOAL),
                      start_t=0.0, submitted_t=0.0)
        with node._policy_lock:
            node.policy.in_flight = job
        thread = threading.Thread(
            target=node._on_goal, args=(goal_message(SECOND_GOAL),), daemon=True)
        thread.start()
        late['thread'] = thread  # only once started: the test joins it
        thread.join(RACE_WINDOW_S)
        return job

    node._due_check = due_check_with_a_goal_meanwhile
    rig.send_goal(PAPER_GOAL)
    wait_until(lambda: 'thread' in late, PLAN_TIMEOUT_S, 'the first plan to end')
    late['thread'].join(PLAN_TIMEOUT_S)
    rig.wait_until_idle(PLAN_TIMEOUT_S)
    rig.references.wait_for_count(2, PLAN_TIMEOUT_S)
    ends = [reference_end(msg) for msg in rig.references.messages]
    assert ends[-1] == pytest.approx(SECOND_GOAL, abs=GOAL_POINT_TOL), ends
    assert not any(end == pytest.approx(DUE_GOAL, abs=GOAL_POINT_TOL) for end in ends)
    assert node.policy.in_flight is None


def test_plan_query_does_not_cancel_a_running_goal(start_planner):
    """A GetPlan query is answered while a goal plans; the goal's reference still comes."""
    rig = start_planner('query_during_goal', SLOW_SCAN)
    rig.send_goal(PAPER_GOAL)
    rig.status_entry('planning', STARTUP_TIMEOUT_S)
    assert rig.set('optimizer.method', 'pso').successful
    path = request_plan(rig, pose_stamped(PAPER_START), pose_stamped(SECOND_GOAL))
    assert path.poses, 'the query must be answered while the goal plans'
    assert_pose(path_pose(path.poses[-1]), SECOND_GOAL, 'the query ends at its own goal')

    reference = rig.references.wait_for_count(1, SLOW_PLAN_TIMEOUT_S)
    assert reference_end(reference) == pytest.approx(PAPER_GOAL, abs=GOAL_POINT_TOL)


def test_cancel_stops_a_running_plan(start_planner):
    """``cancel`` stops the running plan (no reference); a new goal is then planned."""
    rig = start_planner('cancel', SLOW_SCAN)
    rig.send_goal(PAPER_GOAL)
    rig.status_entry('planning', STARTUP_TIMEOUT_S)
    response = call(rig.cancel_client, Trigger.Request())
    cancelled_at = time.monotonic()
    assert response.success, response.message
    assert 'cancelled' in response.message

    level, _, _ = rig.status_entry('cancelled', SLOW_PLAN_TIMEOUT_S)
    cancel_latency_s = time.monotonic() - cancelled_at
    print(f'cancel: plan stopped {cancel_latency_s:.2f} s after the reply')
    assert level == DiagnosticStatus.WARN
    rig.wait_until_idle(SLOW_PLAN_TIMEOUT_S)
    time.sleep(ABSENCE_GRACE_S)
    assert not rig.references.messages, 'a cancelled plan must not be published'
    assert not call(rig.cancel_client, Trigger.Request()).success, 'nothing left to cancel'

    assert rig.set('optimizer.method', 'pso').successful
    rig.send_goal(PAPER_GOAL)
    reference = rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    assert reference_end(reference) == pytest.approx(PAPER_GOAL, abs=GOAL_POINT_TOL)
    assert cancel_latency_s <= CANCEL_LATENCY_LIMIT_S, \
        f'the plan kept running {cancel_latency_s:.1f} s after cancel replied success'


@pytest.mark.parametrize('goal, state, level, reason', [
    ((math.nan, 2.0, 0.0), 'refused', DiagnosticStatus.WARN, 'must be finite'),
    (OUTSIDE_GOAL, 'failed', DiagnosticStatus.ERROR, 'outside the joint range'),
    (PAPER_START, 'failed', DiagnosticStatus.ERROR, 'start equals goal'),
    (UNREPRESENTABLE_GOAL, 'failed', DiagnosticStatus.ERROR, 'turns cannot be represented'),
], ids=['nan', 'outside_joint_range', 'goal_equals_start', 'angle_beyond_a_million_turns'])
def test_bad_goal_is_reported_and_the_next_goal_planned(start_planner, goal, state, level,
                                                        reason):
    """A bad goal: reason on /diagnostics, no reference; the planner answers the next goal."""
    rig = start_planner('bad_goal')
    rig.send_goal(goal)
    entry_level, message, _ = rig.status_entry(state, PLAN_TIMEOUT_S)
    assert entry_level == level
    assert reason in message

    rig.send_goal(PAPER_GOAL)
    rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    assert len(rig.references.messages) == 1, 'the bad goal must not give a reference'
    assert reference_end(rig.references.last) == pytest.approx(PAPER_GOAL, abs=GOAL_POINT_TOL)


def test_infeasible_goal_is_reported_and_the_next_goal_planned(start_planner):
    """With limits.force = 1 N the goal is infeasible (ERROR); back at 60 N it is planned."""
    rig = start_planner('infeasible_goal')
    assert rig.set('limits.force', TIGHT_FORCE_LIMIT_N).successful
    rig.send_goal(PAPER_GOAL)
    level, message, _ = rig.status_entry('failed', PLAN_TIMEOUT_S)
    assert level == DiagnosticStatus.ERROR
    assert 'infeasible' in message

    assert rig.set('limits.force', CONFIGURED_FORCE_LIMIT_N).successful
    rig.send_goal(PAPER_GOAL)
    reference = rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    assert reference_end(reference) == pytest.approx(PAPER_GOAL, abs=GOAL_POINT_TOL)
    assert len(rig.references.messages) == 1


def test_reference_message_contract(start_planner, core_planner):
    """Joints x, y, theta, xi; matching arrays; times increasing; the start in the future."""
    rig = start_planner('reference_contract')
    rig.send_goal(PAPER_GOAL)
    msg = rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    arrival_ns = rig.references.arrivals_ns[0]

    assert list(msg.joint_names) == ['x', 'y', 'theta', 'xi']
    for point in msg.points:
        assert len(point.positions) == len(point.velocities) == len(point.accelerations) \
            == len(point.effort) == len(msg.joint_names)
        assert list(point.effort[2:]) == [0.0, 0.0]
    times = np.array([duration_s(point.time_from_start) for point in msg.points])
    assert times[0] == 0.0
    assert np.all(np.diff(times) > 0.0), 'time_from_start must increase strictly'
    assert times[-1] == pytest.approx(planned_T(core_planner, PAPER_START, PAPER_GOAL),
                                      abs=T_MATCH_TOL_S)
    assert tuple(msg.points[0].positions[:3]) == pytest.approx(PAPER_START, abs=GOAL_POINT_TOL)
    assert reference_end(msg) == pytest.approx(PAPER_GOAL, abs=GOAL_POINT_TOL)
    lead_s = seconds(to_ns(msg.header.stamp) - arrival_ns)
    print(f'reference: {len(msg.points)} points, starts {lead_s:.3f} s after it arrived')
    assert 0.0 < lead_s <= START_DELAY_S, 'the reference must start in the future'


def test_reference_is_latched_reliable_with_depth_one(start_planner):
    """RELIABLE + TRANSIENT_LOCAL, depth 1: a late subscriber gets the latest reference only."""
    rig = start_planner('reference_qos')
    topic = rig.references.subscription.topic_name
    rig.send_goal(PAPER_GOAL)
    rig.references.wait_for_count(1, PLAN_TIMEOUT_S)
    rig.send_goal(SECOND_GOAL)
    latest = rig.references.wait_for_count(2, PLAN_TIMEOUT_S)

    publishers = rig.probe.get_publishers_info_by_topic(topic)
    assert [info.node_name for info in publishers] == ['planner']
    qos = publishers[0].qos_profile
    assert qos.reliability == ReliabilityPolicy.RELIABLE
    assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    own_qos = rig.node.reference_pub.qos_profile
    assert own_qos.history == HistoryPolicy.KEEP_LAST and own_qos.depth == 1

    late = TopicLog(rig.probe, JointTrajectory, 'reference', REFERENCE_QOS)
    late.wait_for_count(1, STARTUP_TIMEOUT_S)
    time.sleep(ABSENCE_GRACE_S)
    assert len(late.messages) == 1, 'depth 1: only the latest reference is kept'
    assert stamp_ns(late.last) == stamp_ns(latest)
    assert reference_end(late.last) == pytest.approx(SECOND_GOAL, abs=GOAL_POINT_TOL)


def publish_sim_clock(probe, duration_s):
    """Publish ``/clock`` from the simulation start for ``duration_s`` of wall time."""
    clock_pub = probe.create_publisher(Clock, '/clock', CLOCK_QOS)
    sim_ns, deadline = SIM_START_NS, time.monotonic() + duration_s
    while time.monotonic() < deadline:
        clock_pub.publish(Clock(clock=time_msg(sim_ns)))
        sim_ns += SIM_STEP_NS
        time.sleep(CLOCK_PERIOD_S)


def test_reference_does_not_start_before_the_sim_clock(start_planner):
    """use_sim_time, goal before any /clock: no reference may start before the clock does."""
    rig = start_planner('no_clock_yet', {'use_sim_time': True})
    rig.status.wait_for(lambda level, message, values: values.get('clock_started') == 'false',
                        PLAN_TIMEOUT_S, 'the planner to say its clock has not started')
    rig.send_goal(PAPER_GOAL)
    rig.status.wait_for(lambda level, message, values: values.get('state') in HANDLED_STATES,
                        PLAN_TIMEOUT_S, 'the goal to be handled')
    publish_sim_clock(rig.probe, ABSENCE_GRACE_S)
    since = len(rig.status.entries)
    rig.status.wait_for(lambda level, message, values: values.get('clock_started') == 'true',
                        PLAN_TIMEOUT_S, 'the planner to say its clock has started', since)
    stamps_s = [seconds(stamp_ns(msg)) for msg in rig.references.messages]
    assert all(stamp >= seconds(SIM_START_NS) for stamp in stamps_s), \
        f'reference stamped at {stamps_s} s: before the simulated clock started (1 s)'
