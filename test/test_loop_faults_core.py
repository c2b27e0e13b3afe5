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
Faults of the loop without ROS: the plant's end stops and the controller's recovery.

The plant stops its carriages at the joint ranges (position clamped,
velocity into the stop removed, each contact reported once). The
controller leaves fault when fresh states return: it holds the position it
finds, its effort ramped up from zero, and is ready for a new reference
once the robot has been at rest for ``rest_time_s``.
"""

import math

import numpy as np
import pytest

from xr_planner_ros.core.controller import (ControllerSettings, DFLController, Mode,
                                            stale_reason)
from xr_planner_ros.core.model import PPRParameters, PPRRobot
from xr_planner_ros.core.plant import PPRPlant, StopSide

ROBOT = PPRRobot(PPRParameters.uniform_bar(m1=2.0, m2=1.5, m3=1.0, l3=1.0))
POSITION_MIN = (-1.0, -1.0)
POSITION_MAX = (3.0, 3.0)
DT = 0.005
RATE_HZ = 1.0 / DT
PUSH_N = 20.0
PUSH_S = 3.0
START = (2.5, 1.0, 0.3)
ALONG_X = (1.0, 1.0, 0.0)
# Carriages moving along the link (which then does not turn).
MOVING = (0.2, 0.0, 0.0)
# Carriages and link moving, as after a stall mid-motion.
TURNING = (0.4, -0.3, 0.5)
HOLD_TOL_M = 0.01
RAMP_S = 0.5
REST_TIME_S = 0.2
REST_TOL = 1e-3
RECOVERY_LIMIT_S = 20.0
TURNING_WATCH_S = 5.0


def plant_with_stops(q0=START, qd0=(0.0, 0.0, 0.0)):
    """Return a plant of the default robot with the default joint ranges as stops."""
    return PPRPlant(ROBOT, q0, qd0, substeps=2, position_min=POSITION_MIN,
                    position_max=POSITION_MAX)


def push(plant, forces, duration_s):
    """Hold ``forces`` for ``duration_s``; return the end-stop events and the (x, y) range."""
    events, low, high = [], np.full(2, np.inf), np.full(2, -np.inf)
    for _ in range(int(round(duration_s / DT))):
        events += plant.step(forces, DT)
        low, high = np.minimum(low, plant.q[:2]), np.maximum(high, plant.q[:2])
    return events, low, high


@pytest.mark.parametrize('forces, joint, side, limit', [
    ((PUSH_N, 0.0), 0, StopSide.UPPER, POSITION_MAX[0]),
    ((-PUSH_N, 0.0), 0, StopSide.LOWER, POSITION_MIN[0]),
    ((0.0, PUSH_N), 1, StopSide.UPPER, POSITION_MAX[1]),
    ((0.0, -PUSH_N), 1, StopSide.LOWER, POSITION_MIN[1]),
], ids=['x_upper', 'x_lower', 'y_upper', 'y_lower'])
def test_a_pushed_carriage_stops_at_its_end_stop(forces, joint, side, limit):
    """
    Pushed into a stop for 3 s: never past it, stopped on it, each contact an event.

    The swinging link can pull the carriage off the stop and back (more
    than one contact); the first contact reports the speed it removed.
    """
    plant = plant_with_stops()
    events, low, high = push(plant, np.array(forces), PUSH_S)
    reached = high[joint] if side is StopSide.UPPER else low[joint]
    assert reached == limit, 'the carriage reaches the stop and never passes it'
    assert events and all((e.joint, e.side, e.position) == (joint, side, limit)
                          for e in events)
    assert abs(events[0].velocity) > 0.0
    assert math.copysign(1.0, events[0].velocity) == (1.0 if side is StopSide.UPPER
                                                      else -1.0)
    if plant.at_stop:
        assert plant.at_stop == {joint: side} and plant.q[joint] == limit


def test_a_carriage_pushed_without_a_link_rests_on_the_stop():
    """With the link along x, a push along x leaves the carriage on the stop, at rest."""
    plant = plant_with_stops(q0=(START[0], START[1], 0.0))
    events, _, high = push(plant, np.array([PUSH_N, 0.0]), PUSH_S)
    assert len(events) == 1 and high[0] == POSITION_MAX[0]
    assert plant.q[0] == POSITION_MAX[0] and plant.qd[0] == 0.0
    assert plant.at_stop == {0: StopSide.UPPER}


def test_without_stops_the_carriage_leaves_its_range():
    """The same push with no stops configured goes past 3 m (the old plant)."""
    plant = PPRPlant(ROBOT, START, substeps=2)
    events, _, high = push(plant, np.array([PUSH_N, 0.0]), PUSH_S)
    assert events == [] and high[0] > POSITION_MAX[0]


def test_a_carriage_leaves_the_stop_when_pulled_back_and_hits_it_again():
    """Away from the stop the joint is free again; a second contact is a second event."""
    plant = plant_with_stops(q0=(START[0], START[1], 0.0))
    first, _, _ = push(plant, np.array([PUSH_N, 0.0]), PUSH_S)
    push(plant, np.array([-PUSH_N, 0.0]), 0.5)
    assert plant.q[0] < POSITION_MAX[0] and plant.qd[0] < 0.0 and plant.at_stop == {}
    second, _, _ = push(plant, np.array([PUSH_N, 0.0]), PUSH_S)
    assert len(first) == 1 and len(second) == 1


def test_the_impact_keeps_the_momentum_of_the_free_joints():
    """Stopping x keeps M qd along y and theta: the impulse acts on the stopped joint only."""
    plant = plant_with_stops(q0=(POSITION_MAX[0] - 1e-4, 1.0, 0.7), qd0=(0.5, 0.2, 0.3))
    momentum_before = ROBOT.mass_matrix(plant.q[2]) @ plant.qd
    events = plant.step(np.zeros(2), 1e-3)
    assert len(events) == 1 and plant.qd[0] == 0.0
    momentum_after = ROBOT.mass_matrix(plant.q[2]) @ plant.qd
    # Free flight for the rest of the 1 ms step changes the momentum by O(dt).
    np.testing.assert_allclose(momentum_after[1:], momentum_before[1:], atol=2e-3)
    energy = 0.5 * plant.qd @ ROBOT.mass_matrix(plant.q[2]) @ plant.qd
    assert energy < 0.5 * np.array([0.5, 0.2, 0.3]) @ ROBOT.mass_matrix(0.7) @ \
        np.array([0.5, 0.2, 0.3])


@pytest.mark.parametrize('kwargs, match', [
    ({'q0': (3.5, 1.0, 0.0)}, 'outside the end stops'),
    ({'position_min': (1.0, 1.0), 'position_max': (0.0, 3.0)}, 'is above'),
    ({'position_min': (0.0,)}, 'must be 2 numbers'),
], ids=['start_outside', 'min_above_max', 'wrong_length'])
def test_bad_end_stops_are_refused(kwargs, match):
    """An initial state outside the stops, or stops that make no range, raise ValueError."""
    arguments = {'q0': START, 'position_min': POSITION_MIN, 'position_max': POSITION_MAX,
                 **kwargs}
    with pytest.raises(ValueError, match=match):
        PPRPlant(ROBOT, arguments.pop('q0'), **arguments)


def settings():
    """Return controller settings with the recovery defaults spelled out."""
    return ControllerSettings.defaults(recovery_ramp_s=RAMP_S, rest_time_s=REST_TIME_S,
                                       rest_velocity_tol=REST_TOL)


class Loop:
    """A controller and a plant stepped in lockstep; ``t`` counts from the start."""

    def __init__(self, q0, qd0):
        self.controller = DFLController(ROBOT, settings())
        self.plant = plant_with_stops(q0, qd0)
        self.k = 0
        self.outputs = []

    def run(self, duration_s, until=None):
        """Step for up to ``duration_s``; stop early when ``until(output)`` is true."""
        for _ in range(int(round(duration_s * RATE_HZ))):
            measured = self.plant.measure()
            output = self.controller.step(self.k * DT, measured.q, measured.qd, DT)
            self.outputs.append(output)
            self.plant.step(output.forces, DT)
            self.k += 1
            if until is not None and until(output):
                return output
        return self.outputs[-1]


def faulted_loop(q0=ALONG_X, qd0=MOVING):
    """Return a loop whose controller is in fault with the robot moving, as after a stall."""
    loop = Loop(q0, qd0)
    loop.controller.fault('joint_states are stale')
    return loop


def test_fault_stays_at_zero_force_until_states_return():
    """FAULT: zero force step after step; the robot coasts."""
    loop = faulted_loop()
    loop.run(0.5)
    assert all(o.mode is Mode.FAULT and not np.any(o.forces) for o in loop.outputs)
    assert loop.controller.fault_reason == 'joint_states are stale'


def test_fresh_states_lead_from_fault_through_recovering_to_ready():
    """FAULT -> RECOVERING (hold where it is, effort ramped from zero) -> READY at rest."""
    loop = faulted_loop()
    loop.run(0.1)
    assert loop.controller.states_returned()
    found = loop.plant.q[:2].copy()
    ready = loop.run(RECOVERY_LIMIT_S, until=lambda o: o.mode is Mode.READY)
    assert ready.mode is Mode.READY, f'not ready after {RECOVERY_LIMIT_S} s'
    recovering = [o for o in loop.outputs if o.mode is Mode.RECOVERING]
    np.testing.assert_allclose(loop.controller.hold_point, found, atol=1e-12)
    first = recovering[0]
    assert np.all(np.abs(first.forces) < 1e-9), 'the effort starts from zero'
    ramp_steps = int(RAMP_S * RATE_HZ)
    peaks = [np.max(np.abs(o.forces)) for o in recovering[:ramp_steps]]
    assert max(peaks[:ramp_steps // 10]) < max(peaks)
    assert np.max(np.abs(loop.plant.qd)) <= REST_TOL
    assert np.hypot(*(loop.plant.q[:2] - found)) < HOLD_TOL_M
    print(f'ready {len(recovering) * DT:.2f} s after states returned, '
          f'{1e3 * np.hypot(*(loop.plant.q[:2] - found)):.2f} mm from the hold point')


def test_ready_needs_the_full_ramp_and_the_rest_time():
    """A robot at rest when states return is ready after the ramp plus rest_time_s, not before."""
    loop = faulted_loop(qd0=(0.0, 0.0, 0.0))
    loop.controller.states_returned()
    loop.run(RECOVERY_LIMIT_S, until=lambda o: o.mode is Mode.READY)
    recovering = sum(o.mode is Mode.RECOVERING for o in loop.outputs)
    assert recovering * DT == pytest.approx(RAMP_S + REST_TIME_S, abs=2.5 * DT)


def test_a_turning_link_keeps_the_controller_recovering_with_the_carriages_held():
    """
    After a stall mid-motion: carriages held near where they were found, never ready.

    Without friction no carriage motion that keeps the link's direction can
    stop it (the centre of percussion's velocity across the link is kept):
    the link turns on and the controller stays RECOVERING. A reference may
    start then: a plan from the held robot (the node checks that it starts
    where the robot is, with its rates).
    """
    loop = faulted_loop(qd0=TURNING)
    loop.controller.states_returned()
    found = loop.plant.measure().q[:2]
    loop.run(TURNING_WATCH_S, until=lambda o: o.mode is Mode.READY)
    assert loop.controller.mode is Mode.RECOVERING
    assert loop.controller.start_refusal() == ''
    assert np.hypot(*(loop.plant.q[:2] - found)) < HOLD_TOL_M * 10
    assert np.max(np.abs(loop.plant.qd[:2])) < 0.1 * np.max(np.abs(TURNING[:2]))
    assert abs(loop.plant.qd[2]) > REST_TOL


def test_fault_from_recovering_and_ready_and_no_fault_when_idle():
    """Stale states fault every driving mode (also RECOVERING, READY), never IDLE."""
    controller = DFLController(ROBOT, settings())
    assert not controller.states_stale('stale')
    assert controller.mode is Mode.IDLE
    loop = faulted_loop(qd0=(0.0, 0.0, 0.0))
    loop.controller.states_returned()
    loop.run(0.1)
    assert loop.controller.mode is Mode.RECOVERING
    assert loop.controller.states_stale('stale again')
    assert loop.controller.mode is Mode.FAULT and loop.controller.faults == 2
    loop.controller.states_returned()
    loop.run(RECOVERY_LIMIT_S, until=lambda o: o.mode is Mode.READY)
    assert loop.controller.states_stale('stale when ready')
    assert loop.controller.mode is Mode.FAULT


def test_states_returned_outside_fault_changes_nothing():
    """states_returned is a no-op unless in FAULT."""
    controller = DFLController(ROBOT, settings())
    assert not controller.states_returned()
    assert controller.mode is Mode.IDLE


@pytest.mark.parametrize('mode, refused', [
    (Mode.IDLE, ''), (Mode.HOLDING, ''), (Mode.READY, ''),
    (Mode.TRACKING, 'a motion is in progress'), (Mode.FAULT, 'in fault (why)'),
    (Mode.RECOVERING, ''),
])
def test_start_refusal_says_when_a_reference_may_start(mode, refused):
    """A reference may start from IDLE, HOLDING, RECOVERING and READY; the others say why not."""
    controller = DFLController(ROBOT, settings())
    controller.mode, controller.fault_reason = mode, 'why'
    reason = controller.start_refusal()
    assert (refused in reason) if refused else reason == ''


@pytest.mark.parametrize('name', ['recovery_ramp_s', 'rest_velocity_tol', 'rest_time_s'])
@pytest.mark.parametrize('value', [-1.0, math.nan])
def test_recovery_settings_refuse_negative_or_nan(name, value):
    """Recovery settings must be finite and >= 0."""
    with pytest.raises(ValueError, match=name):
        ControllerSettings.defaults(**{name: value})


@pytest.mark.parametrize('sim_age, wall_age, expected', [
    (0.05, 0.5, ''),
    (0.2, 0.5, 'joint_states are stale (0.200 s old'),
    (0.0, 2.5, 'no joint_states for 2.500 s of wall-clock time'),
], ids=['fresh', 'stale_in_sim_time', 'stale_on_the_wall_clock'])
def test_stale_reason_watches_both_clocks(sim_age, wall_age, expected):
    """Stale in sim time or on the wall clock (sim time stopped): a reason; else ''."""
    reason = stale_reason(sim_age, wall_age, 0.1, 2.0)
    assert (expected in reason) if expected else reason == ''


def run_tracking(controller, plant, first_step, steps):
    """Step a tracking loop from step ``first_step``; return the commanded forces."""
    forces = []
    for k in range(first_step, first_step + steps):
        measured = plant.measure()
        controller.observe(k * DT, measured.q, measured.qd, measured.forces)
        output = controller.step(k * DT, measured.q, measured.qd, DT)
        forces.append(output.forces)
        plant.step(output.forces, DT)
    return np.array(forces)


@pytest.fixture(scope='module')
def paper_reference():
    """Return the paper's plan as a sampled reference, and its robot."""
    from xr_planner_ros.core.parameter_files import load_planner_config
    from xr_planner_ros.core.planner import Planner
    from xr_planner_ros.core.reference import SampledReference
    config = load_planner_config()
    plan = Planner(config).plan(config.start, config.goal)
    return SampledReference.from_table(plan.table()), plan


def tracking_pair(paper_reference):
    """Return a started controller and its plant at the paper task's start."""
    reference, plan = paper_reference
    controller = DFLController(plan.robot, settings())
    controller.start(reference)
    return controller, PPRPlant(plan.robot, plan.task.start.as_array(), substeps=2)


def test_a_paused_lockstep_plant_resumes_the_motion_exactly(paper_reference):
    """
    Stale on the wall clock only, then the next step: the motion goes on, bit for bit.

    A lockstep plant that pauses stops simulated time with it (the robot
    does not move), so the controller resumes with the state it had.
    """
    steps, pause_at = 400, 200
    controller, plant = tracking_pair(paper_reference)
    uninterrupted = run_tracking(controller, plant, 0, steps)
    controller, plant = tracking_pair(paper_reference)
    before = run_tracking(controller, plant, 0, pause_at)
    assert controller.states_stale('no joint_states on the wall clock')
    assert controller.mode is Mode.FAULT
    assert controller.states_returned(continuous=True)
    assert controller.mode is Mode.TRACKING and controller.faults == 1
    after = run_tracking(controller, plant, pause_at, steps - pause_at)
    np.testing.assert_array_equal(np.vstack([before, after]), uninterrupted)


def test_a_plant_that_lost_time_or_a_diverged_law_ends_in_recovery(paper_reference):
    """Not continuous, or a fault that is not resumable: RECOVERING, never the old motion."""
    controller, plant = tracking_pair(paper_reference)
    run_tracking(controller, plant, 0, 10)
    controller.states_stale('stale')
    controller.states_returned(continuous=False)
    assert controller.mode is Mode.RECOVERING
    controller, plant = tracking_pair(paper_reference)
    run_tracking(controller, plant, 0, 10)
    controller.fault('the control law diverged')
    controller.states_returned(continuous=True)
    assert controller.mode is Mode.RECOVERING


def test_a_diverged_law_leaves_a_finite_compensator(paper_reference):
    """Non-finite xi, eta at the fault: reset, so the compensator published is numbers."""
    controller, plant = tracking_pair(paper_reference)
    run_tracking(controller, plant, 0, 10)
    controller.xi, controller.eta = math.inf, math.nan
    controller.fault('the control law diverged')
    compensator = controller.compensator
    assert (compensator.xi, compensator.eta) == (0.0, 0.0)
    controller, plant = tracking_pair(paper_reference)
    run_tracking(controller, plant, 0, 10)
    before = controller.compensator
    controller.fault('joint_states are stale', resumable=True)
    assert controller.compensator == before, 'a finite compensator is kept'
