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
Read a planar ``X_(n-1) R_p`` chain from a URDF, and check it is one.

The URDF is parsed with ``yourdfpy``; this module reduces it to what planar
planning needs and rejects, with the reason, what it cannot plan for:

- the chain is planar: every joint origin rotates about z only, revolute
  axes are along +-z, prismatic axes lie in the x-y plane;
- it has exactly two active joints (prismatic or revolute, any order and
  geometry) and ends in a revolute joint that is passive
  (``<limit effort="0">``);
- every link moved by a joint has an ``<inertial>`` block (links fixed to it
  by fixed joints may omit theirs: they are massless frames).

Links joined by fixed joints form one rigid body: their masses, centres of
mass and inertias are merged. The base body (the root link and what is
fixed to it) does not move.
"""

from dataclasses import dataclass
import enum
import io
import math
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

# Tolerance of the planarity checks (rotation and axis components).
PLANAR_TOL = 1e-9
# A passive link whose centre of mass is this close to its axis has no
# centre of percussion (K = I / (m d) + d is unbounded).
MIN_COM_DISTANCE = 1e-9
TWO_PI = 2.0 * math.pi
MOVING_TYPES = ('revolute', 'continuous', 'prismatic')


class UrdfError(ValueError):
    """A URDF that cannot be read, or is not a planar X_(n-1) R_p chain."""


class JointKind(enum.Enum):
    """Joint type of the planar chain."""

    PRISMATIC = 'P'
    REVOLUTE = 'R'


@dataclass(frozen=True)
class PlanarJoint:
    """
    One moving joint, in the frame of its parent body.

    Attributes
    ----------
    name : str
        URDF joint name.
    kind : JointKind
        Prismatic or revolute.
    origin : tuple of float
        ``(x, y, yaw)`` of the joint frame in the parent body frame [m, rad].
    sign : float
        Revolute: +1 for an axis along +z, -1 along -z (1 for prismatic).
    direction : tuple of float
        Prismatic: unit axis ``(ux, uy)`` in the joint frame.
    lower, upper : float
        Joint range [m or rad]; infinite for a continuous joint.
    velocity, effort : float
        URDF ``<limit>`` bounds [m/s or rad/s, N or N m]; effort 0 is passive.

    """

    name: str
    kind: JointKind
    origin: tuple
    sign: float = 1.0
    direction: tuple = (1.0, 0.0)
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = 0.0

    @property
    def active(self):
        """Whether the joint is actuated (effort limit above 0)."""
        return self.effort > 0.0

    @property
    def bounded(self):
        """Whether the joint has a finite range."""
        return math.isfinite(self.lower) and math.isfinite(self.upper)


@dataclass(frozen=True)
class PlanarBody:
    """
    A rigid body moved by one joint (its links merged).

    Attributes
    ----------
    name : str
        Name of the joint's child link.
    mass : float
        Total mass [kg].
    com : tuple of float
        Centre of mass ``(x, y)`` in the body frame [m].
    inertia : float
        Inertia about the z axis through the centre of mass [kg m^2].

    """

    name: str
    mass: float
    com: tuple
    inertia: float


@dataclass(frozen=True)
class ChainDescription:
    """
    A validated planar chain: two active joints, then the passive one.

    Attributes
    ----------
    name : str
        URDF robot name.
    joints : tuple of PlanarJoint
        The three moving joints, base to tip.
    bodies : tuple of PlanarBody
        The body each joint moves.

    """

    name: str
    joints: tuple
    bodies: tuple

    @property
    def kinds(self):
        """Type string of the chain, e.g. ``'RRR'`` or ``'PPR'``."""
        return ''.join(j.kind.value for j in self.joints)

    @property
    def passive_offset(self):
        """Distance ``d`` from the passive axis to the last link's centre of mass [m]."""
        return math.hypot(*self.bodies[2].com)

    @property
    def K(self):
        """Distance from the passive axis to the centre of percussion, ``I/(m d) + d`` [m]."""
        body, d = self.bodies[2], self.passive_offset
        return (body.inertia + body.mass * d ** 2) / (body.mass * d)


def load_chain_description(source):
    """
    Read and validate a planar chain.

    Parameters
    ----------
    source : str or pathlib.Path
        A URDF file path, or the URDF text itself (a string that starts
        with ``<``, as in the ROS ``robot_description`` parameter).

    Returns
    -------
    ChainDescription
        The validated chain.

    Raises
    ------
    UrdfError
        When the file cannot be read or parsed, or the robot is not a
        planar chain of two active joints and a passive revolute one.

    """
    text = _read_text(source)
    robot = _parse(text)
    return _describe(robot)


def _read_text(source):
    """Return the URDF text of a path, or the text itself."""
    if isinstance(source, str) and source.lstrip().startswith('<'):
        return source
    try:
        return Path(source).read_text(encoding='utf-8')
    except OSError as exc:
        raise UrdfError(f'cannot read URDF {source}: {exc.strerror}') from exc


def _parse(text):
    """Parse a URDF text with ``yourdfpy`` (no meshes are loaded)."""
    import yourdfpy
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise UrdfError(f'URDF cannot be parsed: {exc}') from exc
    if root.tag != 'robot':
        raise UrdfError(f'URDF must have a <robot> root element, found <{root.tag}>')
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(text.encode('utf-8')), build_scene_graph=False,
                                  build_collision_scene_graph=False, load_meshes=False,
                                  load_collision_meshes=False)
    except Exception as exc:  # the parser raises lxml, KeyError, ValueError...
        raise UrdfError(f'URDF cannot be parsed: {exc}') from exc
    if urdf.robot is None or not urdf.robot.links:
        raise UrdfError('URDF has no links')
    return urdf.robot


def _describe(robot):
    """Walk the kinematic tree from its root and reduce it to a planar chain."""
    links = {link.name: link for link in robot.links}
    children = {}
    for joint in robot.joints:
        if joint.parent not in links or joint.child not in links:
            raise UrdfError(f'joint {joint.name} connects unknown links '
                            f'{joint.parent!r} and {joint.child!r}')
        children.setdefault(joint.parent, []).append(joint)
    roots = set(links) - {joint.child for joint in robot.joints}
    if len(roots) != 1:
        raise UrdfError(f'URDF must have one root link, found {sorted(roots)}')
    bodies = [_BodyBuilder('base')]
    moving = []
    stack = [(roots.pop(), 0, np.eye(4))]
    while stack:
        link_name, body, pose = stack.pop()
        bodies[body].add(links[link_name], pose)
        for joint in children.get(link_name, ()):
            frame = pose @ np.asarray(joint.origin if joint.origin is not None else np.eye(4))
            if joint.type == 'fixed':
                stack.append((joint.child, body, frame))
                continue
            if joint.type not in MOVING_TYPES:
                raise UrdfError(f'joint {joint.name} is {joint.type}: only revolute, '
                                'continuous, prismatic and fixed joints make a planar chain')
            if bodies[body].moving_child is not None:
                raise UrdfError(f'the chain branches: joints {bodies[body].moving_child} and '
                                f'{joint.name} both move from body {bodies[body].name}')
            if links[joint.child].inertial is None:
                raise UrdfError(f'link {joint.child} (moved by joint {joint.name}) has no '
                                '<inertial> block: the dynamics need its mass and inertia')
            bodies[body].moving_child = joint.name
            moving.append(_planar_joint(joint, frame))
            bodies.append(_BodyBuilder(joint.child))
            stack.append((joint.child, len(bodies) - 1, np.eye(4)))
    chain = ChainDescription(name=robot.name, joints=tuple(moving),
                             bodies=tuple(b.body() for b in bodies[1:]))
    _check_chain(chain)
    return chain


class _BodyBuilder:
    """Collects the links of one rigid body (mass, centre of mass, inertia of each)."""

    def __init__(self, name):
        self.name = name
        self.parts = []
        self.moving_child = None

    def add(self, link, pose):
        """Add a link whose frame is at ``pose`` in the body frame."""
        inertial = link.inertial
        if inertial is None or inertial.mass is None:
            return
        frame = pose @ np.asarray(inertial.origin if inertial.origin is not None
                                  else np.eye(4))
        _check_planar_rotation(frame[:3, :3], f'inertial frame of link {link.name}')
        rotation = frame[:3, :3]
        inertia = rotation @ np.asarray(inertial.inertia, dtype=float) @ rotation.T
        mass = float(inertial.mass)
        if not (math.isfinite(mass) and mass >= 0.0):
            raise UrdfError(f'link {link.name}: mass must be finite and >= 0, got {mass}')
        self.parts.append((mass, frame[:2, 3].astype(float), float(inertia[2, 2])))

    def body(self):
        """Return the merged :class:`PlanarBody` (inertia about its centre of mass)."""
        mass = sum(part[0] for part in self.parts)
        if not mass > 0.0:
            raise UrdfError(f'link {self.name} has no mass: every moving body needs one')
        com = sum(part[0] * part[1] for part in self.parts) / mass
        if len(self.parts) == 1:
            com = self.parts[0][1]
        # Parallel axis theorem about the merged centre of mass.
        inertia = sum(izz + m * float((c - com) @ (c - com)) for m, c, izz in self.parts)
        if inertia < 0.0:
            raise UrdfError(f'link {self.name}: negative inertia about z ({inertia:g})')
        return PlanarBody(name=self.name, mass=mass, com=(float(com[0]), float(com[1])),
                          inertia=inertia)


def _check_planar_rotation(rotation, what):
    """Reject a rotation that tilts the z axis (the chain would leave the plane)."""
    if abs(rotation[2, 2] - 1.0) > PLANAR_TOL:
        raise UrdfError(f'{what} rotates out of the x-y plane (only a yaw about z keeps the '
                        'chain planar)')


def _planar_joint(joint, frame):
    """Build the :class:`PlanarJoint` of a URDF joint at ``frame`` in its parent body."""
    _check_planar_rotation(frame[:3, :3], f'joint {joint.name} origin')
    origin = (float(frame[0, 3]), float(frame[1, 3]),
              math.atan2(frame[1, 0], frame[0, 0]))
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    norm = float(np.linalg.norm(axis))
    if not norm > 0.0:
        raise UrdfError(f'joint {joint.name} has a zero axis')
    axis = axis / norm
    limit = joint.limit
    if limit is None or limit.effort is None:
        raise UrdfError(f'joint {joint.name} has no <limit effort=...>: an active joint needs '
                        'its effort and velocity limits, the passive one effort="0"')
    bounds = _range(joint, limit)
    common = dict(name=joint.name, origin=origin, lower=bounds[0], upper=bounds[1],
                  velocity=_number(limit.velocity, math.inf),
                  effort=_number(limit.effort, 0.0))
    if joint.type == 'prismatic':
        if abs(axis[2]) > PLANAR_TOL:
            raise UrdfError(f'prismatic joint {joint.name}: axis {tuple(axis)} is out of the '
                            'x-y plane')
        direction = axis[:2] / np.linalg.norm(axis[:2])
        return PlanarJoint(kind=JointKind.PRISMATIC,
                           direction=(float(direction[0]), float(direction[1])), **common)
    if abs(abs(axis[2]) - 1.0) > PLANAR_TOL:
        raise UrdfError(f'revolute joint {joint.name}: axis {tuple(axis)} is not along z')
    return PlanarJoint(kind=JointKind.REVOLUTE, sign=math.copysign(1.0, axis[2]), **common)


def _number(value, default):
    """Return a float, or ``default`` when the attribute is absent."""
    return default if value is None else float(value)


def _range(joint, limit):
    """Joint range ``(lower, upper)``, infinite for a continuous joint."""
    if joint.type == 'continuous':
        return -math.inf, math.inf
    lower, upper = _number(limit.lower, 0.0), _number(limit.upper, 0.0)
    if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
        raise UrdfError(f'joint {joint.name}: range [{lower:g}, {upper:g}] is empty')
    if joint.type == 'revolute' and upper - lower > TWO_PI:
        raise UrdfError(f'joint {joint.name}: a revolute range wider than a turn '
                        f'([{lower:g}, {upper:g}] rad) is not supported; use continuous')
    return lower, upper


def _check_chain(chain):
    """Reject what is not two active joints followed by one passive revolute joint."""
    joints = chain.joints
    active = [j.name for j in joints if j.active]
    passive = [j.name for j in joints if not j.active]
    if len(active) > 2:
        raise UrdfError(f'a third active joint: {active[2]} (active joints '
                        f'{", ".join(active)}); the chain needs exactly two, then the '
                        'passive one')
    if not passive:
        raise UrdfError('no passive joint: the last joint must be revolute with '
                        '<limit effort="0">')
    if joints[-1].active or len(passive) > 1:
        raise UrdfError(f'passive joint {passive[0]} is not the last joint; the chain must '
                        'end in its only passive joint')
    if len(active) < 2:
        raise UrdfError(f'the chain has {len(active)} active joint(s) before the passive '
                        f'one; it needs exactly two')
    if joints[-1].kind is not JointKind.REVOLUTE:
        raise UrdfError(f'passive joint {joints[-1].name} must be revolute')
    for joint in joints[:2]:
        if not (joint.velocity > 0.0 and math.isfinite(joint.velocity)):
            raise UrdfError(f'active joint {joint.name} needs a positive, finite velocity '
                            'limit')
    if chain.passive_offset < MIN_COM_DISTANCE:
        raise UrdfError(f'passive link {chain.bodies[2].name}: its centre of mass is on the '
                        'passive axis, so it has no centre of percussion')
