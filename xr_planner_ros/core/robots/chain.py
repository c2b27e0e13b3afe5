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
Kinematics and dynamics of a planar chain, and its planning interface.

:class:`PlanarChain` works in joint coordinates ``q = (q1, q2, q3)`` (two
active joints, then the passive one): forward kinematics of the passive
axis ``k(q_a)``, its Jacobian and ``Jdot qdot``, and the dynamics
``M(q) q'' + h(q, q') = (tau1, tau2, 0)`` of the whole chain, the passive
link included.

:class:`ChainRobot` works in the planning coordinates ``(x, y, theta)`` of
the passive axis (``theta``: direction from the axis to the passive link's
centre of mass), like :class:`~xr_planner_ros.core.model.PPRRobot`: inverse
kinematics on the branch of the start configuration (closed form for the
four two-joint planar chains PP, RR, PR, RP), joint rates and accelerations
from the axis motion, and the active torques with the passive residual.

Every function is vectorised: joint or axis quantities are stacked on a
leading component axis, any trailing batch shape.

Dynamics by virtual power: with ``F_i = m_i (a_ci + (0, g0))`` the force
and ``I_i alpha_i`` the moment of body ``i`` about its centre of mass, the
generalised force of joint ``j`` is ``sum_(i >= j) F_i . dc_i/dq_j +
I_i alpha_i dphi_i/dq_j``: ``e_j . sum F_i`` for a prismatic joint along
``e_j``, and ``s_j sum (cross(c_i - o_j, F_i) + I_i alpha_i)`` for a
revolute joint at ``o_j`` with axis sign ``s_j``.
"""

import dataclasses
from dataclasses import dataclass
import math

import numpy as np

from ..model import AxisState, DynamicsResult, JointMotion, JointRange, PassiveLink
from .urdf import JointKind

TWO_PI = 2.0 * math.pi
# The active joints must move the passive axis in two directions somewhere:
# an identically singular chain (e.g. a revolute joint on the passive axis) is
# rejected at construction when |det J| stays below this in a whole turn.
DEGENERATE_DET = 1e-12
REACHABILITY = 'reachability'
SINGULARITY = 'singularity'


@dataclass(frozen=True)
class Frames:
    """
    Positions of a chain's bodies, component first.

    Attributes
    ----------
    angles : list of tuple
        ``(cos phi_i, sin phi_i)`` of every body frame.
    origins : list of tuple
        ``(x, y)`` of every body frame origin [m].
    points : list of tuple
        World position of every joint frame origin [m].
    directions : list of tuple
        World direction ``e_j`` of every prismatic joint (None for revolute).

    """

    angles: list
    origins: list
    points: list
    directions: list


@dataclass(frozen=True)
class IKSolution:
    """
    Active joint positions of passive-axis positions.

    Attributes
    ----------
    position : numpy.ndarray
        ``(q1, q2)``, ``(2, ...)``; NaN where the axis is out of reach.
        Revolute joints lie in the turn centred on their range.
    reach : numpy.ndarray
        Normalised reach ``(...)``: at most 1 where the axis can be reached,
        1 on the reach boundary (0 for a PP chain, which reaches everywhere).

    """

    position: np.ndarray
    reach: np.ndarray


def _rotate(c, s, x, y):
    """Rotate ``(x, y)`` by the angle of ``(c, s)``."""
    return c * x - s * y, s * x + c * y


def _cross(ax, ay, bx, by):
    """Return the z component of ``a x b``."""
    return ax * by - ay * bx


def _solve_spd3(m, r):
    """Solve ``m x = r`` for a symmetric positive-definite 3x3 ``m`` (Cholesky, floats)."""
    l11 = math.sqrt(m[0][0])
    l21, l31 = m[1][0] / l11, m[2][0] / l11
    l22 = math.sqrt(m[1][1] - l21 * l21)
    l32 = (m[2][1] - l31 * l21) / l22
    l33 = math.sqrt(m[2][2] - l31 * l31 - l32 * l32)
    y1 = r[0] / l11
    y2 = (r[1] - l21 * y1) / l22
    y3 = (r[2] - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    return ((y1 - l21 * x2 - l31 * x3) / l11, x2, x3)


def _cos_sin(angle):
    """Return ``(cos, sin)`` of an angle: Python floats for a float, else arrays."""
    if isinstance(angle, float):
        return math.cos(angle), math.sin(angle)
    return np.cos(angle), np.sin(angle)


def _single(*vectors):
    """
    Return one state's joint vectors as lists of Python floats, or None for a batch.

    A single state is computed in Python floats: the same arithmetic, without
    the per-operation cost of NumPy scalars (the loop calls it every step).
    """
    if all(np.ndim(v) == 1 for v in vectors):
        return [np.asarray(v, dtype=float).tolist() for v in vectors]
    return None


class PlanarChain:
    """
    Joint-space kinematics and dynamics of a validated planar chain.

    Parameters
    ----------
    description : ChainDescription
        The chain (see :func:`~.urdf.load_chain_description`).
    g0 : float
        Gravity component in the plane, acting along -y [m/s^2].

    """

    def __init__(self, description, g0=0.0):
        self.description = description
        self.joints = description.joints
        self.bodies = description.bodies
        self.g0 = float(g0)
        yaw = [j.origin[2] for j in self.joints]
        self.origin_yaw = [(math.cos(a), math.sin(a)) for a in yaw]

    def frames(self, q, count=3):
        """
        Body frames of joint positions ``q`` (``count`` joints, component first).

        Returns
        -------
        Frames
            Body angles and origins, joint points and prismatic directions;
            ``points`` has one more entry: the frame of joint ``count``
            (the passive axis when ``count`` is 2).

        """
        c, s, px, py = 1.0, 0.0, 0.0, 0.0
        frames = Frames(angles=[], origins=[], points=[], directions=[])
        for index in range(count + 1):
            if index == len(self.joints):
                break
            joint = self.joints[index]
            rx, ry = _rotate(c, s, joint.origin[0], joint.origin[1])
            ox, oy = px + rx, py + ry
            frames.points.append((ox, oy))
            if index == count:
                break
            yc, ys = self.origin_yaw[index]
            jc, js = c * yc - s * ys, s * yc + c * ys
            if joint.kind is JointKind.REVOLUTE:
                angle = joint.sign * q[index]
                qc, qs = _cos_sin(angle)
                c, s = jc * qc - js * qs, js * qc + jc * qs
                px, py = ox, oy
                frames.directions.append(None)
            else:
                ex, ey = _rotate(jc, js, *joint.direction)
                c, s = jc, js
                px, py = ox + q[index] * ex, oy + q[index] * ey
                frames.directions.append((ex, ey))
            frames.angles.append((c, s))
            frames.origins.append((px, py))
        return frames

    def motion(self, frames, qd, qdd, count=3):
        """
        Velocities and accelerations along the frames (a forward recursion).

        Returns
        -------
        list of tuple
            Per body ``(omega, alpha, (ax, ay))``: angular rate and
            acceleration and the acceleration of its origin; then, for the
            frame of joint ``count``, ``(vx, vy, ax, ay)``.

        """
        w = al = vx = vy = ax = ay = 0.0
        px, py = 0.0, 0.0
        out = []
        for index in range(count + 1):
            if index == len(self.joints):
                break
            ox, oy = frames.points[index]
            rx, ry = ox - px, oy - py
            ovx, ovy = vx - w * ry, vy + w * rx
            oax, oay = ax - al * ry - w * w * rx, ay + al * rx - w * w * ry
            if index == count:
                out.append((ovx, ovy, oax, oay))
                break
            joint = self.joints[index]
            if joint.kind is JointKind.REVOLUTE:
                w, al = w + joint.sign * qd[index], al + joint.sign * qdd[index]
                vx, vy, ax, ay = ovx, ovy, oax, oay
            else:
                ex, ey = frames.directions[index]
                dx, dy = frames.origins[index][0] - ox, frames.origins[index][1] - oy
                rate, accel = qd[index], qdd[index]
                vx, vy = ovx - w * dy + rate * ex, ovy + w * dx + rate * ey
                ax = oax - al * dy - w * w * dx - 2.0 * w * rate * ey + accel * ex
                ay = oay + al * dx - w * w * dy + 2.0 * w * rate * ex + accel * ey
            px, py = frames.origins[index]
            out.append((w, al, (ax, ay)))
        return out

    def body_loads(self, frames, motion, count=3, gravity=True):
        """
        Per body: centre of mass ``(x, y)``, force ``F_i`` and moment ``I_i alpha_i``.

        The force includes gravity (``m_i (a_ci + (0, g0))``) when ``gravity``.
        """
        g0 = self.g0 if gravity else 0.0
        loads = []
        for index in range(count):
            body = self.bodies[index]
            c, s = frames.angles[index]
            rx, ry = _rotate(c, s, *body.com)
            px, py = frames.origins[index]
            w, al, (ax, ay) = motion[index]
            acx = ax - al * ry - w * w * rx
            acy = ay + al * rx - w * w * ry
            loads.append(((px + rx, py + ry), (body.mass * acx, body.mass * (acy + g0)),
                          body.inertia * al))
        return loads

    def generalised_forces(self, frames, loads, joints=3):
        """Generalised force of the first ``joints`` joints from the body loads."""
        fx = fy = moment = 0.0
        suffix = [None] * len(loads)
        for index in range(len(loads) - 1, -1, -1):
            (cx, cy), (bx, by), torque = loads[index]
            fx, fy = fx + bx, fy + by
            moment = moment + _cross(cx, cy, bx, by) + torque
            suffix[index] = (fx, fy, moment)
        out = []
        for index in range(joints):
            fx, fy, moment = suffix[index]
            joint = self.joints[index]
            if joint.kind is JointKind.REVOLUTE:
                ox, oy = frames.points[index]
                out.append(joint.sign * (moment - _cross(ox, oy, fx, fy)))
            else:
                ex, ey = frames.directions[index]
                out.append(ex * fx + ey * fy)
        return out

    def inverse_dynamics(self, q, qd, qdd, gravity=True):
        """
        Generalised forces ``M(q) q'' + h(q, q')`` of all three joints.

        Parameters
        ----------
        q, qd, qdd : array_like
            Joint positions, rates and accelerations, ``(3, ...)``.
        gravity : bool
            Include the in-plane gravity.

        Returns
        -------
        numpy.ndarray
            ``(tau1, tau2, passive residual)``, ``(3, ...)``.

        """
        single = _single(q, qd, qdd)
        if single is not None:
            q, qd, qdd = single
        frames = self.frames(q)
        loads = self.body_loads(frames, self.motion(frames, qd, qdd), gravity=gravity)
        forces = self.generalised_forces(frames, loads)
        if single is not None:
            return np.array(forces)
        return np.stack(np.broadcast_arrays(*forces))

    def mass_matrix(self, q):
        """
        Mass matrix ``M(q)``, ``(..., 3, 3)`` (symmetric positive definite).

        ``M = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i`` with the Jacobians of
        each body's centre of mass (``Jv_i``) and angle (``Jw_i``): a
        revolute joint ``j`` moves the centre as ``s_j perp(c_i - o_j)`` and
        turns the body by ``s_j``; a prismatic one moves it along ``e_j``.
        """
        single = _single(q)
        q = np.asarray(q, dtype=float)
        entries = self._mass_entries(self.frames(q if single is None else single[0]))
        shape = q.shape[1:]
        if single is not None:
            return np.array(entries, dtype=float)
        return np.moveaxis(np.array([[np.broadcast_to(e, shape) for e in row]
                                     for row in entries]), (0, 1), (-2, -1))

    def _mass_entries(self, frames):
        """Entries ``M_jk`` (nested lists) of the mass matrix at the given frames."""
        entries = [[0.0] * 3 for _ in range(3)]
        for index in range(3):
            body, (c, s) = self.bodies[index], frames.angles[index]
            rx, ry = _rotate(c, s, *body.com)
            px, py = frames.origins[index]
            cx, cy = px + rx, py + ry
            moved = []
            for j in range(index + 1):
                joint = self.joints[j]
                if joint.kind is JointKind.REVOLUTE:
                    ox, oy = frames.points[j]
                    moved.append((j, -joint.sign * (cy - oy), joint.sign * (cx - ox),
                                  joint.sign))
                else:
                    moved.append((j, *frames.directions[j], 0.0))
            for a, (j, ax, ay, aw) in enumerate(moved):
                for k, bx, by, bw in moved[a:]:
                    entries[j][k] = entries[j][k] + body.mass * (ax * bx + ay * by) \
                        + body.inertia * aw * bw
        for j in range(3):
            for k in range(j):
                entries[j][k] = entries[k][j]
        return entries

    def forward_dynamics(self, q, qd, effort):
        """
        Joint accelerations of active efforts ``(tau1, tau2)`` (passive joint free).

        Returns
        -------
        numpy.ndarray
            ``q''``, ``(3, ...)``.

        """
        effort = np.asarray(effort, dtype=float)
        single = _single(q, qd)
        if single is not None:
            q, qd = single
            frames = self.frames(q)
            zero = [0.0, 0.0, 0.0]
            loads = self.body_loads(frames, self.motion(frames, qd, zero))
            bias = self.generalised_forces(frames, loads)
            rhs = (float(effort[0]) - bias[0], float(effort[1]) - bias[1], -bias[2])
            return np.array(_solve_spd3(self._mass_entries(frames), rhs))
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        bias = self.inverse_dynamics(q, qd, np.zeros_like(q))
        rhs = np.stack([effort[0], effort[1], np.zeros_like(effort[0])]) - bias
        mass = self.mass_matrix(q)
        solved = np.linalg.solve(mass, np.moveaxis(rhs, 0, -1)[..., None])[..., 0]
        return np.moveaxis(solved, -1, 0)

    def axis_position(self, q_active):
        """Forward kinematics ``k(q_a)`` of the passive axis, ``(2, ...)``."""
        return np.stack(np.broadcast_arrays(*self.frames(q_active, count=2).points[2]))

    def jacobian_entries(self, frames):
        """``((J11, J12), (J21, J22))`` of the frames of the active joints (``count=2``)."""
        kx, ky = frames.points[2]
        columns = []
        for index in range(2):
            joint = self.joints[index]
            if joint.kind is JointKind.REVOLUTE:
                ox, oy = frames.points[index]
                columns.append((-joint.sign * (ky - oy), joint.sign * (kx - ox)))
            else:
                columns.append(frames.directions[index])
        (a, c), (b, d) = columns
        return (a, b), (c, d)

    def jacobian(self, q_active, frames=None):
        """Jacobian ``dk/dq_a``, ``(2, 2, ...)`` (rows x, y; columns q1, q2)."""
        frames = self.frames(q_active, count=2) if frames is None else frames
        (a, b), (c, d) = self.jacobian_entries(frames)
        shape = np.broadcast(a, b, c, d, np.asarray(q_active[0])).shape
        return np.array([np.broadcast_to(v, shape) for v in (a, b, c, d)]).reshape(
            (2, 2) + shape)

    def jdot_qdot(self, q_active, qd_active):
        """``Jdot q_a'``: acceleration of the passive axis at ``q_a'' = 0``, ``(2, ...)``."""
        frames = self.frames(q_active, count=2)
        zero = np.zeros_like(np.asarray(qd_active[0], dtype=float))
        _, _, ax, ay = self.motion(frames, qd_active, (zero, zero), count=2)[2]
        return np.stack(np.broadcast_arrays(ax, ay))

    def passive_angle(self, q):
        """Planning angle ``theta`` (axis to the last centre of mass) of joint positions."""
        frames = self.frames(q)
        c, s = frames.angles[2]
        com = self.bodies[2].com
        return np.arctan2(s, c) + math.atan2(com[1], com[0])


class ChainRobot:
    """
    A planar chain as the planner sees it: passive-axis coordinates.

    Parameters
    ----------
    description : ChainDescription
        The validated chain.
    g0 : float
        Gravity component in the plane [m/s^2].
    branch : int
        Sign of ``det J`` of the inverse-kinematics branch (+1 or -1); the
        plan stays on it (the sign can only change through a singularity).
        For an RRR arm with ``q2`` measured from link 1 this is the sign of
        ``sin q2``. Ignored for a PP chain (one solution).

    """

    def __init__(self, description, g0=0.0, branch=1):
        if branch not in (1, -1):
            raise ValueError(f'robot.branch must be 1 or -1, got {branch!r}')
        self.description = description
        self.chain = PlanarChain(description, g0)
        self.branch = int(branch)
        joints = description.joints
        self.joint_names = tuple(j.name for j in joints)
        self.active_joint_names = self.joint_names[:2]
        self.active_count = len(self.active_joint_names)
        self.kinds = description.kinds[:2]
        self.active_revolute = tuple(j.kind is JointKind.REVOLUTE for j in joints[:2])
        # theta = offset + sum of the revolute joints' signed angles (passive included).
        com = description.bodies[2].com
        self._theta_offset = sum(j.origin[2] for j in joints) + math.atan2(com[1], com[0])
        self._angle_signs = tuple(j.sign if j.kind is JointKind.REVOLUTE else 0.0
                                  for j in joints)
        self.effort_labels = tuple('force' if k == 'P' else 'torque' for k in self.kinds)
        self.joint_units = tuple('m' if k == 'P' else 'rad' for k in self.kinds)
        self.extra_constraints = () if self.kinds == 'PP' else (REACHABILITY, SINGULARITY)
        body = description.bodies[2]
        d = description.passive_offset
        self.passive_mass, self.passive_offset = body.mass, d
        self.passive_inertia = body.inertia
        self.passive_sign = joints[2].sign
        self.link = PassiveLink(K=description.K, g0=float(g0))
        self._centre = [0.0 if not j.bounded else 0.5 * (j.lower + j.upper) for j in joints]
        self._setup_ik()

    @property
    def K(self):
        """Distance from the passive axis to the centre of percussion [m]."""
        return self.link.K

    @property
    def g0(self):
        """Gravity component in the plane [m/s^2]."""
        return self.link.g0

    def _setup_ik(self):
        """Constants of the closed-form inverse kinematics of the chain type."""
        j1, j2, j3 = self.description.joints
        t1, t2, t3 = (np.array(j.origin[:2]) for j in (j1, j2, j3))
        g1, g2 = j1.origin[2], j2.origin[2]
        self._ik = {'t1': t1, 'g1': g1, 'g2': g2}
        if self.kinds == 'RR':
            a, b = t2, t3
            self._ik.update(A=float(np.hypot(*a)), B=float(np.hypot(*b)),
                            ang_a=math.atan2(a[1], a[0]), ang_b=math.atan2(b[1], b[0]))
            degenerate = min(self._ik['A'], self._ik['B'])
        elif self.kinds == 'PR':
            e1 = _rot_vec(g1, j1.direction)
            self._ik.update(e1=e1, P0=t1 + _rot_vec(g1, t2), B=float(np.hypot(*t3)),
                            ang_t3=math.atan2(t3[1], t3[0]))
            degenerate = self._ik['B']
        elif self.kinds == 'RP':
            u = _rot_vec(g2, j2.direction)
            a = t2 + _rot_vec(g2, t3)
            self._ik.update(u=u, a=a)
            degenerate = math.inf
        else:
            e1 = _rot_vec(g1, j1.direction)
            e2 = _rot_vec(g1 + g2, j2.direction)
            self._ik.update(e1=e1, e2=e2,
                            P0=t1 + _rot_vec(g1, t2) + _rot_vec(g1 + g2, t3))
            degenerate = abs(_cross(*e1, *e2))
        if degenerate < DEGENERATE_DET:
            raise ValueError(f'{self.description.name}: the active joints '
                             f'{", ".join(self.active_joint_names)} cannot move the passive '
                             'axis in two directions (det J = 0 everywhere)')

    def _wrap(self, index, angle):
        """Return a revolute joint's angle in the turn centred on its range."""
        centre = self._centre[index]
        return centre + np.remainder(angle - centre + math.pi, TWO_PI) - math.pi

    def inverse_kinematics(self, x, y):
        """
        Active joint positions that put the passive axis at ``(x, y)``.

        Returns
        -------
        IKSolution
            Joint positions on the robot's branch, and the normalised reach.

        """
        ik, joints = self._ik, self.description.joints
        s1, s2 = joints[0].sign, joints[1].sign
        wx, wy = x - ik['t1'][0], y - ik['t1'][1]
        with np.errstate(invalid='ignore', divide='ignore'):
            if self.kinds == 'RR':
                A, B = ik['A'], ik['B']
                cos_beta = (wx * wx + wy * wy - A * A - B * B) / (2.0 * A * B)
                reach = cos_beta * cos_beta
                inside = np.where(reach <= 1.0, cos_beta, np.nan)
                beta = self.branch * s1 * s2 * np.arccos(inside)
                q2 = s2 * (beta - ik['g2'] - ik['ang_b'] + ik['ang_a'])
                v_angle = ik['ang_a'] + np.arctan2(B * np.sin(beta), A + B * cos_beta)
                q1 = s1 * (np.arctan2(wy, wx) - v_angle - ik['g1'])
            elif self.kinds == 'PR':
                (ex, ey), B = ik['e1'], ik['B']
                px, py = x - ik['P0'][0], y - ik['P0'][1]
                along, across = ex * px + ey * py, _cross(ex, ey, px, py)
                reach = (across / B) ** 2
                root = np.sqrt(np.where(reach <= 1.0, B * B - across * across, np.nan))
                q1 = along - self.branch * s2 * root
                rx, ry = px - q1 * ex, py - q1 * ey
                q2 = s2 * (np.arctan2(ry, rx) - ik['ang_t3'] - ik['g1'] - ik['g2'])
            elif self.kinds == 'RP':
                (ux, uy), (ax, ay) = ik['u'], ik['a']
                length_sq = wx * wx + wy * wy
                across = _cross(ux, uy, ax, ay)
                reach = across * across / length_sq
                root = np.sqrt(np.where(reach <= 1.0, length_sq - across * across, np.nan))
                q2 = -(ux * ax + uy * ay) - self.branch * s1 * root
                vx, vy = ax + q2 * ux, ay + q2 * uy
                q1 = s1 * (np.arctan2(wy, wx) - np.arctan2(vy, vx) - ik['g1'])
            else:
                (e1x, e1y), (e2x, e2y) = ik['e1'], ik['e2']
                px, py = x - ik['P0'][0], y - ik['P0'][1]
                det = _cross(e1x, e1y, e2x, e2y)
                q1 = _cross(px, py, e2x, e2y) / det
                q2 = _cross(e1x, e1y, px, py) / det
                reach = np.zeros(np.shape(q1))
        q = [q1, q2]
        for index in range(2):
            if joints[index].kind is JointKind.REVOLUTE:
                q[index] = self._wrap(index, q[index])
        return IKSolution(position=np.stack(np.broadcast_arrays(*q)),
                          reach=np.asarray(reach, dtype=float))

    def joint_trajectory(self, q):
        """Active joint positions ``(2, ...)`` of passive-axis positions ``(3, ...)``."""
        return self.inverse_kinematics(q[0], q[1]).position

    def joint_positions(self, q):
        """
        All three joint positions ``(3, ...)``: active ones and the passive joint angle.

        The passive angle is the one for which :meth:`to_axis` gives
        ``theta`` back exactly, whole turns included.
        """
        active = self.joint_trajectory(q)
        passive = self.passive_sign * (q[2] - self._link_angle(active))
        return np.concatenate([active, np.asarray(passive, dtype=float)[None]])

    def scaled(self, mass_factor):
        """
        Return the robot with every link's mass and inertia times a factor.

        The kinematics, ``K`` (a ratio of inertia to mass moment) and the
        limits are unchanged: a model mismatch of the masses only.
        """
        bodies = tuple(dataclasses.replace(b, mass=b.mass * mass_factor,
                                           inertia=b.inertia * mass_factor)
                       for b in self.description.bodies)
        description = dataclasses.replace(self.description, bodies=bodies)
        return ChainRobot(description, g0=self.g0, branch=self.branch)

    def to_axis(self, q, qd, qdd=None):
        """
        Passive-axis state of a joint state.

        ``(x, y) = k(q_a)``, ``(x', y') = J q_a'``, ``(x'', y'') = J q_a'' +
        Jdot q_a'``; ``theta`` is the sum of the revolute joints' signed
        angles plus the fixed offsets, so its rates are the sums of the
        revolute rates.

        Parameters
        ----------
        q, qd : array_like
            Joint positions and rates, ``(3, ...)`` (URDF order).
        qdd : array_like, optional
            Joint accelerations, ``(3, ...)``.

        Returns
        -------
        AxisState
            ``(x, y, theta)`` and derivatives, and ``det J``.

        """
        vectors = (q, qd) if qdd is None else (q, qd, qdd)
        single = _single(*vectors)
        if single is None:
            vectors = [np.asarray(v, dtype=float) for v in vectors]
            stack = _stack
        else:
            vectors, stack = single, np.array
        q, qd = vectors[:2]
        chain = self.chain
        frames = chain.frames(q[:2], count=2)
        (j11, j12), (j21, j22) = chain.jacobian_entries(frames)
        kx, ky = frames.points[2]
        theta = self._link_angle(q[:2]) + self.passive_sign * q[2]
        position = stack([kx + 0.0 * theta, ky + 0.0 * theta, theta])
        rate = stack([j11 * qd[0] + j12 * qd[1], j21 * qd[0] + j22 * qd[1],
                      self._angle_rate(qd)])
        accel = None
        if qdd is not None:
            qdd = vectors[2]
            _, _, bx, by = chain.motion(frames, qd[:2], (0.0 * qd[0], 0.0 * qd[0]),
                                        count=2)[2]
            accel = stack([j11 * qdd[0] + j12 * qdd[1] + bx, j21 * qdd[0] + j22 * qdd[1] + by,
                           self._angle_rate(qdd)])
        det = j11 * j22 - j12 * j21
        return AxisState(q=position, qd=rate, qdd=accel,
                         det=np.asarray(det * np.ones_like(theta)))

    def _link_angle(self, q_active):
        """``theta`` at a zero passive joint angle, continuous in the joint angles."""
        return self._theta_offset + sum(self._angle_signs[i] * q_active[i] for i in range(2))

    def _angle_rate(self, rates):
        """``theta'`` (or ``theta''``) of joint rates (or accelerations)."""
        return sum(self._angle_signs[i] * rates[i] for i in range(3))

    def joint_accelerations(self, q, qd, axis_qdd):
        """
        Joint accelerations that give passive-axis accelerations.

        ``q_a'' = J^-1 ((x'', y'') - Jdot q_a')`` and the passive joint's
        acceleration from ``theta''``. The caller keeps ``|det J|`` away from
        zero (the controller faults near a singularity).

        Parameters
        ----------
        q, qd : array_like
            Joint positions and rates, ``(3, ...)``.
        axis_qdd : array_like
            ``(x'', y'', theta'')``, ``(3, ...)``.

        Returns
        -------
        numpy.ndarray
            Joint accelerations, ``(3, ...)``.

        """
        single = _single(q, qd, axis_qdd)
        if single is None:
            q, qd, axis_qdd = (np.asarray(v, dtype=float) for v in (q, qd, axis_qdd))
            stack = _stack
        else:
            (q, qd, axis_qdd), stack = single, np.array
        chain = self.chain
        frames = chain.frames(q[:2], count=2)
        (j11, j12), (j21, j22) = chain.jacobian_entries(frames)
        zero = 0.0 * qd[0]
        _, _, bx, by = chain.motion(frames, qd[:2], (zero, zero), count=2)[2]
        rx, ry = axis_qdd[0] - bx, axis_qdd[1] - by
        det = j11 * j22 - j12 * j21
        a1, a2 = (j22 * rx - j12 * ry) / det, (j11 * ry - j21 * rx) / det
        passive = self.passive_sign * (axis_qdd[2] - self._angle_signs[0] * a1
                                       - self._angle_signs[1] * a2)
        return stack([a1, a2, passive])

    def active_efforts(self, q, qd, qdd):
        """Active efforts ``(2, ...)`` of a joint motion (the passive residual dropped)."""
        return self.chain.inverse_dynamics(q, qd, qdd)[:2]

    def free_passive_efforts(self, q, qd, qdd_active):
        """
        Active efforts that give active accelerations with the passive joint free.

        The passive joint's equation ``M_pa q_a'' + M_pp q_p'' + h_p = 0``
        gives its acceleration; the efforts are then the active rows of
        ``M q'' + h``.

        Parameters
        ----------
        q, qd : array_like
            Joint positions and rates, length 3.
        qdd_active : array_like
            Active joint accelerations, length 2.

        Returns
        -------
        numpy.ndarray
            Active efforts, length 2.

        """
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        zero = np.zeros(3)
        locked = self.chain.inverse_dynamics(q, qd, np.array([qdd_active[0], qdd_active[1],
                                                              0.0]))
        passive = self.chain.inverse_dynamics(q, zero, np.array([0.0, 0.0, 1.0]),
                                              gravity=False)
        return locked[:2] - passive[:2] * (locked[2] / passive[2])

    def reduced_inertia(self, q, qd):
        """
        Effort per unit active joint acceleration with the passive joint free.

        The Schur complement ``M_aa - M_ap M_pa / M_pp`` of the passive joint
        in the joint mass matrix (paper Eq. 8); ``(2, 2)`` for one state.
        """
        mass = self.chain.mass_matrix(q)
        return mass[:2, :2] - np.outer(mass[:2, 2], mass[2, :2]) / mass[2, 2]

    def forward_dynamics(self, q, qd, forces):
        """Joint accelerations ``(3, ...)`` under active efforts (passive joint free)."""
        return self.chain.forward_dynamics(q, qd, forces)

    def joint_mass_matrix(self, q):
        """Return the joint-space mass matrix ``M(q)``, ``(..., 3, 3)``."""
        return self.chain.mass_matrix(q)

    def static_efforts(self, q):
        """Return the active efforts that hold the chain at rest at ``q`` (gravity)."""
        q = np.asarray(q, dtype=float)
        zero = np.zeros_like(q)
        return self.chain.inverse_dynamics(q, zero, zero)[:2]

    def active_limits(self):
        """Return the URDF position range of the active joints (the end stops)."""
        joints = self.description.joints[:2]
        return JointRange(lower=np.array([j.lower for j in joints], dtype=float),
                          upper=np.array([j.upper for j in joints], dtype=float))

    def motion(self, q, qd, qdd, direction=None):
        """
        Joint-space motion along a passive-axis motion.

        Parameters
        ----------
        q, qd, qdd : numpy.ndarray
            ``(x, y, theta)`` and derivatives, ``(3, ...)``; ``theta`` may be
            NaN when ``direction`` is given.
        direction : numpy.ndarray, optional
            ``(cos theta, sin theta)``, ``(2, ...)``.

        Returns
        -------
        JointMotion
            Active positions, rates, accelerations and efforts, the passive
            residual, reach and ``det J``.

        """
        c, s = (np.cos(q[2]), np.sin(q[2])) if direction is None else direction
        ik = self.inverse_kinematics(q[0], q[1])
        chain = self.chain
        frames = chain.frames(ik.position, count=2)
        (j11, j12), (j21, j22) = chain.jacobian(ik.position, frames)
        det = j11 * j22 - j12 * j21
        with np.errstate(invalid='ignore', divide='ignore'):
            rate = ((j22 * qd[0] - j12 * qd[1]) / det, (j11 * qd[1] - j21 * qd[0]) / det)
            zero = np.zeros_like(rate[0])
            bias = chain.motion(frames, rate, (zero, zero), count=2)[2]
            rx, ry = qdd[0] - bias[2], qdd[1] - bias[3]
            accel = ((j22 * rx - j12 * ry) / det, (j11 * ry - j21 * rx) / det)
        moving = chain.motion(frames, rate, accel, count=2)
        loads = chain.body_loads(frames, moving, count=2)
        m, d = self.passive_mass, self.passive_offset
        theta_d, theta_dd = qd[2], qdd[2]
        arm_x, arm_y = d * c, d * s
        acx = qdd[0] - theta_dd * arm_y - theta_d * theta_d * arm_x
        acy = qdd[1] + theta_dd * arm_x - theta_d * theta_d * arm_y
        force = (m * acx, m * (acy + chain.g0))
        moment = self.passive_inertia * theta_dd
        loads.append(((q[0] + arm_x, q[1] + arm_y), force, moment))
        effort = chain.generalised_forces(frames, loads, joints=2)
        residual = self.passive_sign * (_cross(arm_x, arm_y, *force) + moment)
        return JointMotion(position=ik.position, velocity=np.stack(rate),
                           acceleration=np.stack(accel),
                           effort=np.stack(np.broadcast_arrays(*effort)),
                           passive_residual=residual, reach=ik.reach, det=det)

    def joint_states(self, q, qd, qdd):
        """
        Positions, rates and accelerations of all three joints along a motion.

        Parameters
        ----------
        q, qd, qdd : numpy.ndarray
            ``(x, y, theta)`` and derivatives, ``(3, N)`` at increasing times.

        Returns
        -------
        tuple of numpy.ndarray
            Joint positions, rates and accelerations, ``(3, N)`` each;
            revolute positions are continuous along the samples.

        """
        motion = self.motion(q, qd, qdd)
        positions = self.joint_positions(q)
        positions[:2] = motion.position
        revolute = [j.kind is JointKind.REVOLUTE for j in self.description.joints]
        for index, is_revolute in enumerate(revolute):
            if is_revolute:
                positions[index] = np.unwrap(positions[index], axis=-1)
        omega = sum(self.description.joints[i].sign * motion.velocity[i]
                    for i in range(2) if revolute[i])
        alpha = sum(self.description.joints[i].sign * motion.acceleration[i]
                    for i in range(2) if revolute[i])
        rates = np.concatenate([motion.velocity, [self.passive_sign * (qd[2] - omega)]])
        accels = np.concatenate([motion.acceleration,
                                 [self.passive_sign * (qdd[2] - alpha)]])
        return positions, rates, accels

    def joint_space(self, samples):
        """Joint-space motion of a :class:`~xr_planner_ros.core.flatness.StateSamples`."""
        return self.motion(samples.q, samples.qd, samples.qdd, samples.direction)

    def inverse_dynamics(self, q, qd, qdd, direction=None):
        """Active efforts ``(2, ...)`` and the passive residual of a passive-axis motion."""
        result = self.motion(q, qd, qdd, direction)
        return DynamicsResult(forces=result.effort, passive_residual=result.passive_residual)


def _rot_vec(angle, vector):
    """Return a 2-vector rotated by ``angle``."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array(_rotate(c, s, float(vector[0]), float(vector[1])))


def _stack(components):
    """Stack components of a batch (broadcast to one shape) on a leading axis."""
    return np.stack(np.broadcast_arrays(*components))
