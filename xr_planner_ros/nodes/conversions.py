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

"""Conversions between ROS messages and the core's plain types."""

from dataclasses import dataclass
import math

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose2D as Pose2DMsg, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..core.flatness import Pose2D
from ..core.model import PPRRobot
from ..core.reference import EXTENDED_NAMES, SampledReference
from ..core.units import NS_PER_S
from ..core.visual import PlanarPath, Shape

# The compensator state's column in a reference, after the robot's joints.
XI_NAME = EXTENDED_NAMES[-1]
LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR, 'stale': DiagnosticStatus.STALE}
# A goal's quaternion may differ from unit norm by this much, and its z axis
# may tilt from the plane's normal by this angle [rad] (hand-typed four-digit
# quaternions stay well inside; a 3-D orientation does not).
QUATERNION_NORM_TOLERANCE = 1e-3
QUATERNION_TILT_TOLERANCE_RAD = 1e-3
MARKER_TYPES = {Shape.BOX: Marker.CUBE, Shape.SPHERE: Marker.SPHERE}


def to_ns(stamp):
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def time_msg(ns):
    """``builtin_interfaces/Time`` from nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def duration_msg(seconds):
    """``builtin_interfaces/Duration`` from seconds."""
    ns = int(round(seconds * NS_PER_S))
    return Duration(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def duration_s(duration):
    """Seconds of a ``builtin_interfaces/Duration``."""
    return duration.sec + duration.nanosec * 1e-9


def pose_from_pose2d(msg):
    """Core pose from ``geometry_msgs/Pose2D`` (raises ValueError on NaN)."""
    return Pose2D(float(msg.x), float(msg.y), float(msg.theta))


def yaw_from_quaternion(q):
    """Yaw [rad] of a quaternion (rotation about z), of any non-zero norm."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y),
                      q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)


def pose_from_pose_stamped(msg):
    """Core pose from ``geometry_msgs/PoseStamped``, yaw from the quaternion."""
    p, q = msg.pose.position, msg.pose.orientation
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not math.isfinite(norm) or norm < 1e-9:
        raise ValueError('pose orientation is not a valid quaternion')
    return Pose2D(float(p.x), float(p.y), yaw_from_quaternion(q))


def planar_yaw(q, norm_tolerance=QUATERNION_NORM_TOLERANCE,
               tilt_tolerance_rad=QUATERNION_TILT_TOLERANCE_RAD):
    """
    Yaw [rad] of a unit quaternion that rotates about z only.

    Raises
    ------
    ValueError
        If a component is not finite, the norm is not 1 within
        ``norm_tolerance``, or the rotation tilts z by more than
        ``tilt_tolerance_rad`` (not a planar orientation); the message says which.

    """
    values = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f'orientation has non-finite components {values}')
    norm = math.sqrt(sum(v * v for v in values))
    if abs(norm - 1.0) > norm_tolerance:
        raise ValueError(f'orientation is not a unit quaternion: norm {norm:.6g} '
                         f'(allowed 1 +- {norm_tolerance:g})')
    # The rotated z axis leans from z by 2 asin(|(x, y)| / norm).
    tilt = 2.0 * math.asin(min(1.0, math.hypot(q.x, q.y) / norm))
    if tilt > tilt_tolerance_rad:
        raise ValueError(f'orientation is not planar: it tilts the z axis by '
                         f'{math.degrees(tilt):.4g} deg (allowed {tilt_tolerance_rad:g} rad); '
                         'a goal may only rotate about z')
    return yaw_from_quaternion(q)


def goal_from_pose_stamped(msg, frame_id):
    """
    Core goal pose from a ``geometry_msgs/PoseStamped`` (RViz's 2D Goal Pose, nav2).

    An empty ``header.frame_id`` means ``frame_id``; ``position.z`` is ignored.

    Raises
    ------
    ValueError
        If the frame is another one, the orientation is not a planar unit
        quaternion (:func:`planar_yaw`), or a coordinate is not finite.

    """
    frame = msg.header.frame_id
    if frame and frame != frame_id:
        raise ValueError(f"goal_pose is in frame '{frame}', the planner plans in "
                         f"'{frame_id}' (parameter frame_id)")
    p = msg.pose.position
    return Pose2D(float(p.x), float(p.y), planar_yaw(msg.pose.orientation))


def pose2d_message(pose):
    """``geometry_msgs/Pose2D`` of a core pose."""
    return Pose2DMsg(x=float(pose.x), y=float(pose.y), theta=float(pose.theta))


def reference_message(table, start_ns, frame_id, joint_names=None):
    """
    Build the latched reference from a sampled plan.

    Joints are ``x, y, theta`` and the compensator state ``xi``: positions
    ``(x, y, theta, xi)``, velocities ``(x', y', theta', eta)``,
    accelerations ``(x'', y'', theta'', sigma1)``; effort holds the
    feed-forward forces ``(f1, f2)`` and zeros for ``theta`` and ``xi``.
    With ``joint_names`` (a URDF chain's joints, the passive one last) the
    joints are the chain's own (``table.joints`` and their rates), then
    ``xi``; for the PPR robot they are the same ``x, y, theta``.
    """
    msg = JointTrajectory()
    msg.header.stamp = time_msg(start_ns)
    msg.header.frame_id = frame_id
    if joint_names is None:
        msg.joint_names = list(EXTENDED_NAMES)
        q, qd, qdd = table.q, table.qd, table.qdd
    else:
        msg.joint_names = list(joint_names) + [EXTENDED_NAMES[-1]]
        q, qd, qdd = table.joints, table.joint_rates, table.joint_accels
    value = np.column_stack([q, table.xi])
    rate = np.column_stack([qd, table.eta])
    accel = np.column_stack([qdd, table.sigma1])
    effort = np.column_stack([table.forces, np.zeros((table.t.size, 2))])
    for i in increasing_at_ns(table.t):
        msg.points.append(JointTrajectoryPoint(
            positions=value[i].tolist(), velocities=rate[i].tolist(),
            accelerations=accel[i].tolist(), effort=effort[i].tolist(),
            time_from_start=duration_msg(table.t[i])))
    return msg


def increasing_at_ns(t):
    """
    Return the indices of the sample times that increase once rounded to nanoseconds.

    ``time_from_start`` has nanosecond resolution: a sample closer than that
    to the one before (the planner's dense grid near a singular instant can
    place two 1e-13 s apart) would repeat its time; it is left out.
    """
    kept, last_ns = [], None
    for i, ns in enumerate(np.round(np.asarray(t, dtype=float) * NS_PER_S).astype(np.int64)):
        if last_ns is None or ns > last_ns:
            kept.append(i)
            last_ns = ns
    return kept


@dataclass(frozen=True)
class ReceivedReference:
    """A reference taken from a message: absolute start time and the axis samples."""

    start_ns: int
    reference: SampledReference


@dataclass(frozen=True)
class AxisSamples:
    """Passive-axis coordinates ``(x, y, theta)`` and rates of joint samples, ``(N, 3)``."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def axis_samples(robot, q, qd=None, qdd=None):
    """
    Passive-axis state of joint samples (rows in ``robot.joint_names`` order).

    Missing rates are zero. Rows here, ``robot.to_axis`` takes columns; the
    identity for the PPR robot, and for ``robot`` None (the PPR robot's
    joints).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qd, qdd = (np.zeros_like(q) if a is None else np.atleast_2d(np.asarray(a, dtype=float))
               for a in (qd, qdd))
    if robot is None:
        return AxisSamples(q=q, qd=qd, qdd=qdd)
    axis = robot.to_axis(q.T, qd.T, qdd.T)
    return AxisSamples(q=np.asarray(axis.q, dtype=float).T,
                       qd=np.asarray(axis.qd, dtype=float).T,
                       qdd=np.asarray(axis.qdd, dtype=float).T)


def _columns(names, wanted, what):
    """Return the indices of ``wanted`` in ``names``; ValueError names missing and extra ones."""
    missing = [name for name in wanted if name not in names]
    extra = [name for name in names if name not in wanted]
    if missing or extra or len(set(names)) != len(names):
        details = [f'missing {missing}' if missing else '',
                   f'extra {extra}' if extra else '',
                   'repeated names' if len(set(names)) != len(names) else '']
        raise ValueError(f'{what} must name the joints {list(wanted)}, got {list(names)} '
                         f'({", ".join(d for d in details if d)})')
    return [names.index(name) for name in wanted]


def reference_from_message(msg, robot=None):
    """
    Rebuild the sampled reference from a ``JointTrajectory``.

    The message names the robot's joints (``robot.joint_names``, the
    passive one last) and ``xi``; the samples are turned into passive-axis
    coordinates ``(x, y, theta, xi)`` (:func:`axis_samples`). Without
    ``robot``, the PPR robot's joints.

    Raises
    ------
    ValueError
        If joints are missing or extra, arrays do not match, or times do not
        increase; the message says which.

    """
    names = list(msg.joint_names)
    joints = tuple((robot or PPRRobot).joint_names)
    order = _columns(names, joints + (XI_NAME,), 'the reference')
    if len(msg.points) < 2:
        raise ValueError('reference has fewer than two points')
    t = np.array([duration_s(p.time_from_start) for p in msg.points])
    arrays = []
    for field in ('positions', 'velocities', 'accelerations'):
        rows = [getattr(p, field) for p in msg.points]
        if any(len(row) != len(names) for row in rows):
            raise ValueError(f'reference {field} do not match joint_names')
        arrays.append(np.asarray(rows, dtype=float)[:, order])
    forces = None
    active = len((robot or PPRRobot).active_joint_names)
    if all(len(p.effort) == len(names) for p in msg.points):
        forces = np.asarray([p.effort for p in msg.points], dtype=float)[:, order[:active]]
    count = len(joints)
    axis = axis_samples(robot, *(a[:, :count] for a in arrays))
    value, rate, accel = (np.column_stack([a, full[:, count]])
                          for a, full in zip((axis.q, axis.qd, axis.qdd), arrays))
    return ReceivedReference(start_ns=to_ns(msg.header.stamp),
                             reference=SampledReference(t, value, rate, accel, forces=forces))


def path_message(table, start_ns, frame_id):
    """``nav_msgs/Path`` of the axis position and link yaw, stamped with plan times."""
    stamps = [start_ns + int(round(t * NS_PER_S)) for t in table.t]
    path = PlanarPath(stamps_ns=np.array(stamps, dtype=np.int64), xy=table.q[:, :2],
                      yaw=table.q[:, 2])
    return planar_path_message(path, frame_id, start_ns)


def planar_path_message(path, frame_id, stamp_ns):
    """``nav_msgs/Path`` of a :class:`~xr_planner_ros.core.visual.PlanarPath`."""
    msg = Path()
    msg.header.stamp = time_msg(stamp_ns)
    msg.header.frame_id = frame_id
    for stamp, (x, y), theta in zip(path.stamps_ns, path.xy, path.yaw):
        pose = PoseStamped()
        pose.header.stamp = time_msg(stamp)
        pose.header.frame_id = frame_id
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.z = math.sin(theta / 2.0)
        pose.pose.orientation.w = math.cos(theta / 2.0)
        msg.poses.append(pose)
    return msg


def marker_array_message(parts, frame_id, stamp_ns):
    """
    ``visualization_msgs/MarkerArray`` of robot parts, one marker each.

    Each part is its own namespace (``ns`` = the part's name, ``id`` 0), so
    that a display can hide one, and a new array replaces the last.
    """
    stamp = time_msg(stamp_ns)
    msg = MarkerArray()
    for part in parts:
        marker = Marker(ns=part.name, id=0, type=MARKER_TYPES[part.shape],
                        action=Marker.ADD)
        marker.header.stamp = stamp
        marker.header.frame_id = frame_id
        x, y, z = part.position
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = x, y, z
        marker.pose.orientation.z = math.sin(part.yaw / 2.0)
        marker.pose.orientation.w = math.cos(part.yaw / 2.0)
        marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in part.size)
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = \
            (float(v) for v in part.colour)
        msg.markers.append(marker)
    return msg


def joint_state_message(q, qd, effort, stamp_ns, joint_names):
    """
    ``sensor_msgs/JointState`` of every joint of the robot.

    ``joint_names`` are the robot's (URDF order, the passive joint last);
    ``effort`` holds the active joints' efforts, the passive joint's is 0.
    """
    msg = JointState()
    msg.header.stamp = time_msg(stamp_ns)
    msg.name = list(joint_names)
    msg.position = [float(v) for v in q]
    msg.velocity = [float(v) for v in qd]
    passive = len(joint_names) - len(effort)
    msg.effort = [float(f) for f in effort] + [0.0] * passive
    return msg


@dataclass(frozen=True)
class MeasuredState:
    """Joint state taken from a message (``effort``: active efforts, or None)."""

    stamp_ns: int
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray = None


def state_from_joint_state(msg, robot=None):
    """
    Take the robot's joint positions and rates from a ``JointState`` by name.

    The message must name exactly the robot's joints (``robot.joint_names``;
    without ``robot`` the PPR robot's); positions and rates come in that
    order, ``effort`` holds the active joints' efforts (None when the
    message has none, or a non-finite one: "not measured").

    Raises
    ------
    ValueError
        If a joint is missing, extra or repeated, a position or velocity is
        missing, or a value is not finite; the message says which.

    """
    robot = robot or PPRRobot
    names = list(msg.name)
    index = _columns(names, tuple(robot.joint_names), 'joint_states')
    if len(msg.position) != len(names) or len(msg.velocity) != len(names):
        raise ValueError('joint_states need a position and a velocity for every joint')
    q = np.array([msg.position[i] for i in index])
    qd = np.array([msg.velocity[i] for i in index])
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise ValueError('joint_states contain non-finite values')
    effort = None
    if len(msg.effort) == len(names):
        effort = np.array([msg.effort[i] for i in index[:len(robot.active_joint_names)]])
        if not np.all(np.isfinite(effort)):
            effort = None     # "not measured": the observer then uses the last command
    return MeasuredState(stamp_ns=to_ns(msg.header.stamp), q=q, qd=qd, effort=effort)


@dataclass(frozen=True)
class JointPositions:
    """Joint positions taken from a ``JointState`` by name, with its header."""

    stamp_ns: int
    frame_id: str
    q: np.ndarray


def joint_positions(msg, names):
    """
    Positions of the joints ``names`` of a ``JointState``, in that order.

    Velocities and efforts are not needed (e.g. joint_state_publisher's GUI).

    Raises
    ------
    ValueError
        If a joint or its position is missing or not finite.

    """
    have = list(msg.name)
    missing = [name for name in names if name not in have]
    if missing:
        raise ValueError(f'joint_states must name {tuple(names)}, got {have}')
    if len(msg.position) != len(have):
        raise ValueError('joint_states need a position for every joint')
    q = np.array([msg.position[have.index(name)] for name in names], dtype=float)
    if not np.all(np.isfinite(q)):
        raise ValueError(f'joint_states positions are not finite: {q.tolist()}')
    return JointPositions(stamp_ns=to_ns(msg.header.stamp), frame_id=msg.header.frame_id, q=q)


def command_message(forces, joints):
    """``Float64MultiArray`` of efforts, ordered like the ``joints`` names (the active ones)."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='joints', size=len(joints), stride=len(joints))]
    msg.data = [float(f) for f in forces]
    return msg


def efforts_from_command(msg, joints):
    """
    Return the efforts of a command message, one per name of ``joints``.

    Raises
    ------
    ValueError
        If the message holds another number of efforts, or a non-finite one.

    """
    data = np.asarray(msg.data, dtype=float)
    if data.shape != (len(joints),) or not np.all(np.isfinite(data)):
        raise ValueError(f'command must hold {len(joints)} finite efforts (for '
                         f'{", ".join(joints)}), got {list(msg.data)}')
    return data


@dataclass(frozen=True)
class TimedEfforts:
    """Efforts of one point of a timed command and the node-clock instant they act from."""

    effect_ns: int
    efforts: np.ndarray


def timed_effort_message(forces, joints, effect_ns, preview=()):
    """
    ``JointTrajectory`` of a timed command: the efforts, acting from ``effect_ns``.

    The header stamp is the effect time; ``joint_names`` are the active
    joints, in the order of the efforts. Each
    :class:`~xr_planner_ros.core.actuation.PreviewPoint` is one more point,
    its ``offset_s`` after the first.
    """
    msg = JointTrajectory()
    msg.header.stamp = time_msg(effect_ns)
    msg.joint_names = list(joints)
    msg.points = [_effort_point(forces, 0.0)] + [_effort_point(point.efforts, point.offset_s)
                                                 for point in preview]
    return msg


def _effort_point(efforts, offset_s):
    """One ``JointTrajectoryPoint`` with efforts only, ``offset_s`` from the stamp."""
    return JointTrajectoryPoint(effort=[float(f) for f in efforts],
                                time_from_start=duration_msg(offset_s))


def timed_efforts_from_message(msg, joints):
    """
    Return the :class:`TimedEfforts` of a timed command's points, checked against ``joints``.

    Raises
    ------
    ValueError
        If it names other joints, holds no point, points out of time order,
        or an effort of another count or not finite.

    """
    if list(msg.joint_names) != list(joints):
        raise ValueError(f'timed command must name the active joints {list(joints)}, got '
                         f'{list(msg.joint_names)}')
    if not msg.points:
        raise ValueError('timed command holds no point')
    stamp_ns = to_ns(msg.header.stamp)
    points = []
    for point in msg.points:
        efforts = np.asarray(point.effort, dtype=float)
        if efforts.shape != (len(joints),) or not np.all(np.isfinite(efforts)):
            raise ValueError(f'timed command must hold {len(joints)} finite efforts per '
                             f'point (for {", ".join(joints)}), got {list(point.effort)}')
        effect_ns = stamp_ns + int(round(duration_s(point.time_from_start) * NS_PER_S))
        if points and effect_ns <= points[-1].effect_ns:
            raise ValueError('timed command points must be in increasing time order')
        points.append(TimedEfforts(effect_ns=effect_ns, efforts=efforts))
    return points


def diagnostic_array(stamp_ns, name, hardware_id, level, message, values):
    """``DiagnosticArray`` with one status; ``level`` is one of :data:`LEVELS`."""
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=_format(v)) for k, v in values.items()]
    msg = DiagnosticArray()
    msg.header.stamp = time_msg(stamp_ns)
    msg.status = [status]
    return msg


def _format(value):
    """Text of a diagnostic value."""
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)
