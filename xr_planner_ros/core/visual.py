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
What the visualizer and the bag report draw, as plain geometry: robot parts, paths.

Positions are in the frame of the URDF's root link. For the PPR robot
(:class:`~xr_planner_ros.core.model.PPRRobot`, joints ``x, y, theta``) the
parts sit where the visuals of ``urdf/ppr.urdf`` sit, so markers and a
RobotModel display coincide: the x carriage at ``(x, 0)``, the y carriage at
``(x, y)``, the passive link from the axis ``(x, y)`` along ``theta``, and
the centre of percussion (CP) at ``(x, y) + K (cos theta, sin theta)``, the
flat output the controller tracks.

For a URDF chain (:class:`~xr_planner_ros.core.robots.chain.ChainRobot`)
the same drawing follows from the chain's forward kinematics: one bar per
active body from its joint to the next joint, the passive link from the
passive axis along the planning angle ``theta``, and the CP. The chain's
description has no link lengths, only centres of mass: the passive link is
drawn as a uniform bar, twice as long as its centre-of-mass offset ``d``.
"""

from collections import deque
from dataclasses import dataclass
import enum

import numpy as np

from .robots.chain import ChainRobot
from .units import NS_PER_S

# Sizes [m] of the URDF's visuals (x and y carriage boxes, the link's cross-section).
X_CARRIAGE_SIZE = (0.2, 0.1, 0.05)
Y_CARRIAGE_SIZE = (0.1, 0.2, 0.05)
LINK_WIDTH = 0.03
CP_DIAMETER = 0.06
# RGBA colours of the parts.
X_CARRIAGE_COLOUR = (0.45, 0.45, 0.5, 1.0)
Y_CARRIAGE_COLOUR = (0.25, 0.4, 0.8, 1.0)
LINK_COLOUR = (0.95, 0.6, 0.1, 1.0)
CP_COLOUR = (0.85, 0.1, 0.1, 1.0)
# Colours of a chain's active bodies, base first (they repeat for longer chains).
ACTIVE_LINK_COLOURS = (X_CARRIAGE_COLOUR, Y_CARRIAGE_COLOUR)
# A uniform bar's length is twice its centre-of-mass offset.
UNIFORM_BAR_LENGTH_PER_OFFSET = 2.0


class Shape(enum.Enum):
    """Primitive a part is drawn with."""

    BOX = 'box'
    SPHERE = 'sphere'


@dataclass(frozen=True)
class Part:
    """
    One drawn part of the robot.

    Attributes
    ----------
    name : str
        What it is (``x_carriage``, ``y_carriage``, ``passive_link``, ``cp``).
    shape : Shape
        Primitive.
    position : tuple of float
        Centre ``(x, y, z)`` [m].
    yaw : float
        Rotation about z [rad].
    size : tuple of float
        Extent along the part's own axes ``(x, y, z)`` [m].
    colour : tuple of float
        RGBA in ``[0, 1]``.

    """

    name: str
    shape: Shape
    position: tuple
    yaw: float
    size: tuple
    colour: tuple


@dataclass(frozen=True)
class RobotGeometry:
    """
    What the drawing needs of the robot.

    Attributes
    ----------
    K : float
        Passive axis to centre of percussion [m].
    l3 : float
        Length of the passive link [m].
    chain : ChainRobot or None
        The URDF chain whose kinematics place the parts; None for the PPR
        robot, whose joints ``x, y, theta`` are the passive-axis pose.

    """

    K: float
    l3: float
    chain: ChainRobot = None

    @classmethod
    def of(cls, robot):
        """Geometry of a :class:`~xr_planner_ros.core.model.PPRRobot` or a ChainRobot."""
        if isinstance(robot, ChainRobot):
            return cls(K=float(robot.K),
                       l3=UNIFORM_BAR_LENGTH_PER_OFFSET * float(robot.passive_offset),
                       chain=robot)
        return cls(K=float(robot.K), l3=float(robot.params.l3))

    def axis_poses(self, q):
        """
        Passive-axis pose of joint positions.

        Parameters
        ----------
        q : array_like
            ``(3,)`` or ``(N, 3)`` joint positions (URDF order, passive last).

        Returns
        -------
        numpy.ndarray
            ``(3,)`` or ``(N, 3)``: axis ``x, y`` and the link angle ``theta``.

        """
        q = np.asarray(q, dtype=float)
        if self.chain is None:
            return q.copy()
        joints = np.moveaxis(q, -1, 0)
        kinematics = self.chain.chain
        axis = kinematics.axis_position(joints[:2])
        theta = kinematics.passive_angle(joints)
        return np.moveaxis(np.concatenate([axis, np.asarray(theta)[None]]), 0, -1)

    def arm_points(self, q):
        """
        Return the arm as a polyline: each joint, the passive axis, the passive link's tip.

        Parameters
        ----------
        q : array_like
            ``(3,)`` or ``(N, 3)`` joint positions.

        Returns
        -------
        numpy.ndarray
            ``(P, 2)`` or ``(N, P, 2)`` points [m], base first; for the PPR
            robot the x carriage ``(x, 0)``, the axis ``(x, y)`` and the tip.

        """
        q = np.asarray(q, dtype=float)
        pose = self.axis_poses(q)
        tip = pose[..., :2] + self.l3 * np.stack(
            [np.cos(pose[..., 2]), np.sin(pose[..., 2])], axis=-1)
        if self.chain is None:
            joints = [np.stack([q[..., 0], np.zeros_like(q[..., 0])], axis=-1),
                      q[..., :2]]
        else:
            frames = self.chain.chain.frames(np.moveaxis(q, -1, 0)[:2], count=2)
            joints = [np.stack(np.broadcast_arrays(*point), axis=-1)
                      * np.ones(q.shape[:-1] + (1,)) for point in frames.points]
        return np.stack(joints + [tip], axis=-2)

    def paths(self, stamps_ns, q):
        """
        Return the paths of the passive axis and of the CP from stamped joint positions.

        Parameters
        ----------
        stamps_ns : array_like
            ``(N,)`` absolute times [ns].
        q : array_like
            ``(N, 3)`` joint positions (URDF order, passive last).

        Returns
        -------
        AxisAndCP
            Both paths, headed along the link.

        """
        poses = self.axis_poses(np.asarray(q, dtype=float).reshape(-1, 3))
        return axis_and_cp_paths(self.K, stamps_ns, poses)

    def parts(self, q):
        """
        Return the parts at joint positions ``q`` (URDF order, passive last).

        Returns
        -------
        tuple of Part
            PPR: x carriage, y carriage, passive link, CP. Chain: one bar per
            active body (named after its URDF link), passive link, CP.

        """
        if self.chain is None:
            return self._ppr_parts(q)
        points = self.arm_points(q)
        bodies = self.chain.description.bodies
        parts = []
        for index in range(len(points) - 2):
            parts.append(_bar(bodies[index].name, points[index], points[index + 1],
                              ACTIVE_LINK_COLOURS[index % len(ACTIVE_LINK_COLOURS)]))
        x, y, theta = (float(v) for v in self.axis_poses(q))
        return tuple(parts) + self._link_and_cp(x, y, theta)

    def _link_and_cp(self, x, y, theta):
        """Passive link from the axis along ``theta``, and the CP."""
        c, s = np.cos(theta), np.sin(theta)
        half = self.l3 / 2.0
        cp = cp_positions(self.K, np.array([x, y, theta]))
        return (
            Part('passive_link', Shape.BOX, (x + half * c, y + half * s, 0.0), theta,
                 (self.l3, LINK_WIDTH, LINK_WIDTH), LINK_COLOUR),
            Part('cp', Shape.SPHERE, (float(cp[0]), float(cp[1]), 0.0), theta,
                 (CP_DIAMETER,) * 3, CP_COLOUR),
        )

    def _ppr_parts(self, q):
        """Carriages of the PPR robot at ``q = (x, y, theta)``, link and CP."""
        x, y, theta = (float(v) for v in q)
        return (
            Part('x_carriage', Shape.BOX, (x, 0.0, 0.0), 0.0, X_CARRIAGE_SIZE,
                 X_CARRIAGE_COLOUR),
            Part('y_carriage', Shape.BOX, (x, y, 0.0), 0.0, Y_CARRIAGE_SIZE,
                 Y_CARRIAGE_COLOUR),
        ) + self._link_and_cp(x, y, theta)


def _bar(name, start, end, colour):
    """Return a box from ``start`` to ``end`` (a point-like box when they coincide)."""
    (x0, y0), (x1, y1) = (float(v) for v in start), (float(v) for v in end)
    length = float(np.hypot(x1 - x0, y1 - y0))
    yaw = float(np.arctan2(y1 - y0, x1 - x0)) if length > 0.0 else 0.0
    return Part(name, Shape.BOX, ((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0), yaw,
                (max(length, LINK_WIDTH), LINK_WIDTH, LINK_WIDTH), colour)


def cp_positions(K, q):
    """
    Centre of percussion of joint positions.

    Parameters
    ----------
    K : float
        Passive axis to CP [m].
    q : numpy.ndarray
        ``(3,)`` or ``(N, 3)``: ``x, y, theta``.

    Returns
    -------
    numpy.ndarray
        ``(2,)`` or ``(N, 2)``: ``x + K cos theta, y + K sin theta``.

    """
    q = np.asarray(q, dtype=float)
    theta = q[..., 2]
    return np.stack([q[..., 0] + K * np.cos(theta), q[..., 1] + K * np.sin(theta)], axis=-1)


@dataclass(frozen=True)
class PlanarPath:
    """
    Stamped planar poses.

    Attributes
    ----------
    stamps_ns : numpy.ndarray
        ``(N,)`` int64 absolute times [ns].
    xy : numpy.ndarray
        ``(N, 2)`` positions [m].
    yaw : numpy.ndarray
        ``(N,)`` headings [rad] (the link angle).

    """

    stamps_ns: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray


@dataclass(frozen=True)
class AxisAndCP:
    """The path of the passive axis and the path of the CP over the same instants."""

    axis: PlanarPath
    cp: PlanarPath


def axis_and_cp_paths(K, stamps_ns, q):
    """
    Paths of the passive axis and of the CP from joint positions.

    Parameters
    ----------
    K : float
        Passive axis to CP [m].
    stamps_ns : array_like
        ``(N,)`` absolute times [ns].
    q : array_like
        ``(N, 3)`` ``x, y, theta``.

    Returns
    -------
    AxisAndCP
        Both paths, headed along the link.

    """
    q = np.asarray(q, dtype=float).reshape(-1, 3)
    stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    if stamps.size != q.shape[0]:
        raise ValueError(f'{stamps.size} stamps for {q.shape[0]} positions')
    yaw = q[:, 2].copy()
    return AxisAndCP(axis=PlanarPath(stamps, q[:, :2].copy(), yaw),
                     cp=PlanarPath(stamps, cp_positions(K, q), yaw))


def planned_paths(K, start_ns, t, q):
    """
    Axis and CP paths of a plan that starts at ``start_ns``.

    Parameters
    ----------
    K : float
        Passive axis to CP [m].
    start_ns : int
        Absolute start of the plan [ns].
    t : array_like
        ``(N,)`` times from the start [s].
    q : array_like
        ``(N, 3)`` planned ``x, y, theta``.

    Returns
    -------
    AxisAndCP
        Pose ``i`` is stamped ``start_ns + t[i]``.

    """
    offsets = np.rint(np.asarray(t, dtype=float) * NS_PER_S).astype(np.int64)
    return axis_and_cp_paths(K, int(start_ns) + offsets, q)


class RateGate:
    """
    Lets through at most one stamp per period, in the stamps' own time.

    Message stamps (simulated time in lockstep) decide, not the wall clock,
    so a run draws the same frames however fast it goes. A stamp earlier
    than the last one let through (time jumped back) starts afresh.
    """

    def __init__(self, rate_hz):
        if not rate_hz > 0.0:
            raise ValueError(f'rate must be positive, got {rate_hz}')
        self.period_ns = int(round(NS_PER_S / rate_hz))
        self.last_ns = None

    def due(self, stamp_ns):
        """Whether ``stamp_ns`` is let through (and then remembered)."""
        if self.last_ns is not None and 0 <= stamp_ns - self.last_ns < self.period_ns:
            return False
        self.last_ns = stamp_ns
        return True


class Trace:
    """The last ``length`` joint positions with their stamps (the executed path)."""

    def __init__(self, length):
        if length < 0:
            raise ValueError(f'trace length must be >= 0, got {length}')
        self.length = length
        self.stamps = deque(maxlen=length)
        self.positions = deque(maxlen=length)

    @property
    def enabled(self):
        """Whether anything is kept."""
        return self.length > 0

    def append(self, stamp_ns, q):
        """Keep one state (the oldest goes when full)."""
        if self.enabled:
            self.stamps.append(int(stamp_ns))
            self.positions.append(np.asarray(q, dtype=float)[:3].copy())

    def clear(self):
        """Forget everything (a new plan starts a new executed path)."""
        self.stamps.clear()
        self.positions.clear()

    def paths(self, K, geometry=None):
        """
        Axis and CP paths of what is kept.

        The kept positions are passive-axis poses, or, with ``geometry``
        (a :class:`RobotGeometry`), joint positions it maps to them.
        """
        q = np.array(self.positions, dtype=float).reshape(-1, 3)
        stamps = np.array(self.stamps, dtype=np.int64)
        if geometry is not None:
            return geometry.paths(stamps, q)
        return axis_and_cp_paths(K, stamps, q)
