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
Tests of the PPR model: parameter validation, K, mass matrix, dynamics.

Independent checks: the mass matrix is rebuilt from the kinetic energy of
the three bodies, the passive-joint acceleration from method.md's reduced
equation, and gravity from free fall of the y carriage and its link.
"""

import dataclasses
import math

import numpy as np
import pytest

from xr_planner_ros.core.model import PPRParameters, PPRRobot

SEED = 20260
N_RANDOM_STATES = 50
GRAVITY = 9.81
M1, M2, M3, L3 = 2.0, 1.5, 1.0, 1.0
PAPER = PPRParameters.uniform_bar(m1=M1, m2=M2, m3=M3, l3=L3)
WITH_GRAVITY = dataclasses.replace(PAPER, g0=GRAVITY)
POSITION_SPAN = 2.0
VELOCITY_SPAN = 3.0
FORCE_SPAN = 50.0
ACCELERATION_SPAN = 10.0
ATOL = 1e-10


@pytest.fixture
def rng():
    """Return a seeded generator, passed to every random draw."""
    return np.random.default_rng(SEED)


def random_states(rng, count=N_RANDOM_STATES):
    """Return random positions and velocities ``(count, 3)`` with any angle."""
    q = rng.uniform(-POSITION_SPAN, POSITION_SPAN, (count, 3))
    q[:, 2] = rng.uniform(-math.pi, math.pi, count)
    qd = rng.uniform(-VELOCITY_SPAN, VELOCITY_SPAN, (count, 3))
    return q, qd


@pytest.mark.parametrize('name, value, message', [
    ('m1', 0.0, 'robot.m1 must be positive'),
    ('m2', -1.5, 'robot.m2 must be positive'),
    ('m3', -1.0, 'robot.m3 must be positive'),
    ('l3', 0.0, 'robot.l3 must be positive'),
    ('d', -0.5, 'robot.d must be positive'),
    ('I3', -0.01, 'robot.I3 must be non-negative'),
    ('m1', math.nan, 'robot.m1 must be a finite number'),
    ('l3', math.inf, 'robot.l3 must be a finite number'),
    ('g0', math.nan, 'robot.g0 must be a finite number'),
    ('m2', '1.5', 'robot.m2 must be a finite number'),
    ('d', 1.5, 'robot.d (1.5) must not exceed robot.l3 (1.0)'),
])
def test_rejects_non_physical_parameters(name, value, message):
    """Reject a bad parameter with a message naming it."""
    with pytest.raises(ValueError, match=message.replace('(', r'\(').replace(')', r'\)')):
        dataclasses.replace(PAPER, **{name: value})


def test_accepts_the_paper_parameters():
    """Accept positive masses, d = l3 / 2 and I3 = 0 (a point mass)."""
    assert PAPER.d == pytest.approx(L3 / 2.0)
    dataclasses.replace(PAPER, I3=0.0)
    dataclasses.replace(PAPER, d=PAPER.l3)


@pytest.mark.parametrize('mass, length', [(1.0, 1.0), (0.3, 0.7), (5.0, 2.5)])
def test_uniform_bar_has_centre_of_percussion_at_two_thirds(mass, length):
    """Check K = (I3 + m d^2) / (m d) = 2 l / 3 for a uniform bar."""
    params = PPRParameters.uniform_bar(m1=M1, m2=M2, m3=mass, l3=length)
    robot = PPRRobot(params)
    by_definition = (params.I3 + mass * params.d ** 2) / (mass * params.d)
    assert robot.K == pytest.approx(2.0 * length / 3.0, rel=1e-14)
    assert robot.link.K == pytest.approx(by_definition, rel=1e-14)


def test_scaled_parameters_scale_masses_and_inertia_only():
    """Scale masses and inertia, keep lengths: K is unchanged."""
    factor = 1.01
    scaled = PAPER.scaled(factor)
    assert (scaled.m1, scaled.m2, scaled.m3, scaled.I3) == pytest.approx(
        (factor * PAPER.m1, factor * PAPER.m2, factor * PAPER.m3, factor * PAPER.I3))
    assert (scaled.l3, scaled.d, scaled.g0) == (PAPER.l3, PAPER.d, PAPER.g0)
    assert PPRRobot(scaled).K == pytest.approx(PPRRobot(PAPER).K, rel=1e-14)


def kinetic_energy_mass_matrix(params, theta):
    """
    Mass matrix from the kinetic energy of carriage x, carriage y and the link.

    The x carriage moves with ``x'``, the y carriage with ``(x', y')``, the
    link's centre of mass with ``J q'`` where ``J`` is its position Jacobian,
    and the link rotates with ``theta'``.
    """
    jacobian = np.array([[1.0, 0.0, -params.d * math.sin(theta)],
                         [0.0, 1.0, params.d * math.cos(theta)]])
    x_only = np.diag([1.0, 0.0, 0.0])
    planar = np.diag([1.0, 1.0, 0.0])
    rotation = np.diag([0.0, 0.0, 1.0])
    return (params.m1 * x_only + params.m2 * planar + params.m3 * jacobian.T @ jacobian
            + params.I3 * rotation)


def test_mass_matrix_is_symmetric_positive_definite_and_matches_kinetic_energy(rng):
    """Check M(q) = M^T, eig(M) > 0, and M equals the kinetic-energy matrix."""
    robot = PPRRobot(PAPER)
    for theta in rng.uniform(-math.pi, math.pi, N_RANDOM_STATES):
        mass = robot.mass_matrix(theta)
        np.testing.assert_allclose(mass, mass.T, atol=0.0)
        assert np.linalg.eigvalsh(mass).min() > 0.0
        np.testing.assert_allclose(mass, kinetic_energy_mass_matrix(PAPER, theta), atol=ATOL)


@pytest.mark.parametrize('params', [PAPER, WITH_GRAVITY], ids=['g0=0', 'g0=9.81'])
def test_forward_dynamics_inverts_inverse_dynamics(params, rng):
    """Map random forces to accelerations and back, with zero passive torque."""
    robot = PPRRobot(params)
    q, qd = random_states(rng)
    forces = rng.uniform(-FORCE_SPAN, FORCE_SPAN, (N_RANDOM_STATES, 2))
    for qi, qdi, fi in zip(q, qd, forces):
        qdd = robot.forward_dynamics(qi, qdi, fi)
        back = robot.inverse_dynamics(qi, qdi, qdd)
        np.testing.assert_allclose(back.forces, fi, atol=ATOL * FORCE_SPAN)
        assert abs(back.passive_residual) <= ATOL * FORCE_SPAN


def reduced_theta_acceleration(params, theta, a_x, a_y):
    """Return theta'' of method.md sec. 1: ``(s a_x - c (a_y + g0)) / K``."""
    K = PPRRobot(params).K
    return (math.sin(theta) * a_x - math.cos(theta) * (a_y + params.g0)) / K


@pytest.mark.parametrize('params', [PAPER, WITH_GRAVITY], ids=['g0=0', 'g0=9.81'])
def test_inverse_dynamics_of_reduced_motion_has_no_passive_torque(params, rng):
    """Check the passive equation: any (x'', y'') with the reduced theta'' needs no torque."""
    robot = PPRRobot(params)
    q, qd = random_states(rng)
    active = rng.uniform(-ACCELERATION_SPAN, ACCELERATION_SPAN, (N_RANDOM_STATES, 2))
    for qi, qdi, (a_x, a_y) in zip(q, qd, active):
        qdd = np.array([a_x, a_y, reduced_theta_acceleration(params, qi[2], a_x, a_y)])
        result = robot.inverse_dynamics(qi, qdi, qdd)
        assert abs(result.passive_residual) <= ATOL * FORCE_SPAN
        np.testing.assert_allclose(robot.forward_dynamics(qi, qdi, result.forces), qdd,
                                   atol=ATOL * ACCELERATION_SPAN)


def test_inverse_dynamics_is_vectorised_over_any_shape(rng):
    """Evaluate a ``(3, B, N)`` batch exactly as one state at a time."""
    robot = PPRRobot(WITH_GRAVITY)
    shape = (3, 4, 5)
    q, qd, qdd = (rng.uniform(-1.0, 1.0, shape) for _ in range(3))
    batch = robot.inverse_dynamics(q, qd, qdd)
    assert batch.forces.shape == (2,) + shape[1:]
    for b in range(shape[1]):
        for n in range(shape[2]):
            one = robot.inverse_dynamics(q[:, b, n], qd[:, b, n], qdd[:, b, n])
            np.testing.assert_allclose(batch.forces[:, b, n], one.forces, atol=ATOL)
            assert batch.passive_residual[b, n] == pytest.approx(one.passive_residual,
                                                                 abs=ATOL)


def test_gravity_free_fall_of_the_y_carriage_and_link(rng):
    """With no force at rest, the y carriage and its link fall at g0 without turning."""
    robot = PPRRobot(WITH_GRAVITY)
    for theta in rng.uniform(-math.pi, math.pi, N_RANDOM_STATES):
        qdd = robot.forward_dynamics([0.0, 0.0, theta], np.zeros(3), np.zeros(2))
        np.testing.assert_allclose(qdd, [0.0, -GRAVITY, 0.0], atol=ATOL)


def test_gravity_static_forces_hold_a_hanging_link():
    """Hold the carriages at rest with a link hanging straight down (theta = -pi/2)."""
    robot = PPRRobot(WITH_GRAVITY)
    hanging = [0.3, -0.2, -math.pi / 2.0]
    forces = robot.static_forces(hanging[2])
    assert forces[1] == pytest.approx((M2 + M3) * GRAVITY)
    np.testing.assert_allclose(robot.forward_dynamics(hanging, np.zeros(3), forces),
                               np.zeros(3), atol=ATOL)


def test_gravity_forward_dynamics_obeys_the_passive_equation(rng):
    """Check theta'' = (s x'' - c (y'' + g0)) / K for random states and forces (g0 != 0)."""
    robot = PPRRobot(WITH_GRAVITY)
    q, qd = random_states(rng)
    forces = rng.uniform(-FORCE_SPAN, FORCE_SPAN, (N_RANDOM_STATES, 2))
    for qi, qdi, fi in zip(q, qd, forces):
        x_dd, y_dd, theta_dd = robot.forward_dynamics(qi, qdi, fi)
        expected = reduced_theta_acceleration(WITH_GRAVITY, qi[2], x_dd, y_dd)
        assert theta_dd == pytest.approx(expected, abs=ATOL * ACCELERATION_SPAN)


def test_gravity_pulls_a_horizontal_link_down():
    """Check a horizontal link at rest starts turning downwards (theta'' < 0)."""
    robot = PPRRobot(WITH_GRAVITY)
    qdd = robot.forward_dynamics([0.0, 0.0, 0.0], np.zeros(3), robot.static_forces(0.0))
    assert qdd[2] < 0.0
