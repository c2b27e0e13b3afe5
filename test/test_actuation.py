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
Timed actuation and the wall-time loop's timing, without ROS.

The schedule of timed efforts, the starvation watchdog and the latency
estimator, then the closed loop on a simulated wall clock: each command
reaches the plant after a random transport delay, control steps come late
at random and stall once, and the plant applies each effort from its
stated instant (timed actuation) or on arrival. With timed actuation the
loop tracks as in lockstep; on arrival it does not.
"""

import itertools
import math

import numpy as np
import pytest

from xr_planner_ros.core.actuation import (EffectGrid, EffortSchedule, START_AHEAD_S,
                                           StarvationWatchdog)
from xr_planner_ros.core.controller import (ControllerSettings, DFLController,
                                            LatencyEstimator, Mode)
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.plant import Plant
from xr_planner_ros.core.reference import SampledReference
from xr_planner_ros.core.units import NS_PER_S

PAPER_T = 16.3846
PERIOD_S = 0.005
LEAD_S = 0.02
HOLD_S = 1.0
SEED = 3
# Transport from controller to plant, and from plant to controller [s].
COMMAND_DELAY_S = (0.001, 0.015)
STATE_DELAY_S = (0.0005, 0.004)
# The control timer's first grid instant: the motion's first step comes
# START_AHEAD_S before the one acting at its start [s].
FIRST_TICK_S = -LEAD_S - START_AHEAD_S
# Mean delay of a timer callback after its grid instant [s].
CALLBACK_DELAY_S = 0.0015
# A control step comes this much late with this probability, and one stalls.
LATE_PROBABILITY = 0.03
LATE_S = 0.006
STALL_AT_S = 6.0
STALL_S = 0.06
PREVIEW_STEPS = 8
GOAL_POSITION_TOL_M = 1e-3
GOAL_ANGLE_TOL_RAD = math.radians(0.1)
# Largest tracking error with timed commands, through the late steps and the stall [m].
TIMED_TRACKING_M = 0.01
BARE_WORSE_FACTOR = 20.0
PREVIEW_GAIN_FACTOR = 5.0
GRID_GAIN_FACTOR = 5.0


def test_schedule_holds_each_effort_from_its_instant_to_the_next():
    schedule = EffortSchedule(2)
    schedule.add(1.0, [1.0, 2.0])
    schedule.add(2.0, [3.0, 4.0])
    assert np.array_equal(schedule.in_effect(0.5), [0.0, 0.0])
    assert np.array_equal(schedule.in_effect(1.0), [1.0, 2.0])
    assert np.array_equal(schedule.in_effect(2.5), [3.0, 4.0])
    segments = schedule.segments(0.5, 3.0)
    assert [(s.start, s.end) for s in segments] == [(0.5, 1.0), (1.0, 2.0), (2.0, 3.0)]
    assert [s.efforts.tolist() for s in segments] == [[0, 0], [1, 2], [3, 4]]
    assert schedule.segments(1.0, 1.0) == []


def test_a_new_command_supersedes_those_not_yet_in_effect():
    schedule = EffortSchedule(1)
    schedule.add(1.0, [1.0])
    schedule.add(3.0, [3.0])
    schedule.add(2.0, [2.0])
    assert len(schedule) == 2
    assert schedule.in_effect(3.5).tolist() == [2.0]


def test_the_last_effort_is_released_after_the_hold():
    schedule = EffortSchedule(1, hold_s=0.1)
    schedule.add(1.0, [5.0])
    assert schedule.in_effect(1.05).tolist() == [5.0]
    assert schedule.in_effect(1.2).tolist() == [0.0]
    segments = schedule.segments(1.0, 1.3)
    assert [(s.start, s.efforts[0]) for s in segments] == [(1.0, 5.0), (pytest.approx(1.1), 0.0)]


def test_before_the_first_entry_the_given_effort_acts():
    schedule = EffortSchedule(1)
    schedule.add(1.0, [1.0])
    first = schedule.segments(0.0, 2.0, before=[7.0])[0]
    assert (first.start, first.end, first.efforts.tolist()) == (0.0, 1.0, [7.0])


def test_forgetting_keeps_the_effort_in_effect():
    schedule = EffortSchedule(1)
    for k in range(5):
        schedule.add(float(k), [float(k)])
    schedule.forget_before(2.5)
    assert len(schedule) == 3
    assert schedule.in_effect(2.6).tolist() == [2.0]


def test_the_watchdog_counts_only_the_time_the_loop_ran():
    watchdog = StarvationWatchdog(PERIOD_S)
    watchdog.stepped(0.0)
    assert watchdog.stepped(0.3) == pytest.approx(PERIOD_S)
    watchdog.state_received()
    for k in range(1, 21):
        starved = watchdog.stepped(0.3 + k * PERIOD_S)
    assert starved == pytest.approx(20 * PERIOD_S)


def test_the_latency_estimate_is_the_median_and_ignores_a_stall():
    estimator = LatencyEstimator()
    for k in range(20):
        sent = 0.01 * k
        delay = 0.040 if k == 7 else 0.004
        estimator.sent(sent, [float(k), 0.0])
        estimator.measured(sent + delay, [float(k - 1), 0.0])
        estimator.measured(sent + delay + 0.001, [float(k), 0.0])
    assert estimator.samples == 20
    assert estimator.estimate == pytest.approx(0.004)


def test_a_latency_above_the_limit_is_no_sample():
    estimator = LatencyEstimator(max_latency=0.05)
    estimator.sent(0.0, [1.0])
    estimator.measured(0.2, [0.0])
    estimator.measured(0.21, [1.0])
    assert estimator.samples == 0 and estimator.estimate == 0.0


def test_the_grid_puts_each_effect_a_lead_after_its_nominal_instant():
    """Callbacks late by less than a period act on the grid; a later one takes the next point."""
    grid = EffectGrid(origin_ns=1000, period_ns=10)
    assert grid.effect_ns(1003, 25) == 1025
    assert grid.effect_ns(1019, 25) == 1035
    assert grid.effect_ns(1031, 25) == 1055, 'a callback a period late has the next point'
    assert grid.effect_ns(1032, 25) is None, 'the step after it has none'
    assert grid.effect_ns(1040, 25) == 1065


def test_a_lead_shorter_than_the_delay_acts_at_the_next_instant_not_passed():
    """An effect instant in the past is no effect instant: the next grid one is taken."""
    assert EffectGrid(origin_ns=0, period_ns=10).effect_ns(7, 2) == 12


def test_taken_instants_are_skipped():
    """After a motion's first command (acting at its start) the points before it are taken."""
    grid = EffectGrid(origin_ns=0, period_ns=10)
    grid.take(47)
    assert grid.effect_ns(12, 30) is None
    assert grid.effect_ns(21, 30) == 50


def test_a_clock_that_goes_back_does_not_stop_the_steps():
    """Instants taken further ahead than a prediction reaches are forgotten."""
    grid = EffectGrid(origin_ns=0, period_ns=5 * 10 ** 6)
    assert grid.effect_ns(10 ** 10, 0) == 10 ** 10
    assert grid.effect_ns(10 ** 9, 0) == 10 ** 9, 'the clock went back 9 s'


def test_a_motion_that_ends_within_the_preview_ends_it_with_the_hold(plans):
    """The last points: the law's trend up to the end, then the hold's effort from the end on."""
    plan = plans['fast']
    robot = plan.robot
    reference = SampledReference.from_table(plan.table())
    controller = DFLController(robot, ControllerSettings.defaults())
    controller.start(reference)
    T = reference.duration
    t = T - 2.5 * PERIOD_S - LEAD_S
    end = reference.at(T)
    q = robot.joint_positions(reference.at(t + LEAD_S).value[:3])
    output = controller.step(t, q, np.zeros_like(q), PERIOD_S, latency=LEAD_S,
                             preview_steps=PREVIEW_STEPS)
    offsets = [point.offset_s for point in output.preview]
    assert offsets[:-1] == pytest.approx([PERIOD_S, 2 * PERIOD_S])
    assert offsets[-1] == pytest.approx(T - t - LEAD_S, abs=1e-12)
    rest = robot.joint_positions(end.value[:3])
    held = controller._hold(rest, np.zeros_like(rest)).forces
    np.testing.assert_allclose(output.preview[-1].efforts, held)
    after = controller.step(T - LEAD_S, q, np.zeros_like(q), PERIOD_S, latency=LEAD_S,
                            preview_steps=PREVIEW_STEPS)
    assert after.mode is Mode.HOLDING and after.preview == ()


@pytest.fixture(scope='module')
def plans():
    """Return the paper's plan at T = 16.3846 s and the fast-mode plan of the same task."""
    config = load_planner_config()
    planner = Planner(config)
    return {'paper': planner.plan(config.start, config.goal, T=PAPER_T),
            'fast': planner.plan(config.start, config.goal, mode='fast')}


def tick_times(rng, end_s, late_probability, stall):
    """
    Call times of the control timer's callbacks, as rcl makes them.

    Each is its grid instant plus a random delay (now and then a large
    one); a callback never starts before the one before it, and a stall
    leaves one callback at its end for all the grid instants it covered.
    """
    previous = -math.inf
    for k in itertools.count():
        nominal = FIRST_TICK_S + k * PERIOD_S
        t = nominal + rng.exponential(CALLBACK_DELAY_S) + \
            (LATE_S if rng.random() < late_probability else 0.0)
        if stall and STALL_AT_S <= t < STALL_AT_S + STALL_S:
            t = STALL_AT_S + STALL_S
        if t <= previous:
            continue
        if t > end_s:
            return
        previous = t
        yield t


def wall_clock_loop(plan, timed, rng, late_probability=LATE_PROBABILITY, stall=True,
                    preview_steps=0, on_grid=True):
    """
    Track the plan on a simulated wall clock; return the errors (max tracking, final, angle).

    The control steps come at :func:`tick_times`. Commands reach the plant
    after a random delay, in the order sent (as DDS delivers them); states
    reach the controller after another delay. With ``timed`` the plant
    holds each effort from its stated instant (a lead after its step's grid
    instant, :class:`EffectGrid`, or with ``on_grid=False`` after its call)
    and each preview point from its own, else from its arrival, and the
    controller predicts with the measured latency. The plant integrates the
    whole time.
    """
    robot = plan.robot
    reference = SampledReference.from_table(plan.table())
    controller = DFLController(robot, ControllerSettings.defaults())
    controller.start(reference)
    plant = Plant(robot, robot.joint_positions(plan.task.start.as_array()))
    applied = EffortSchedule(robot.active_count)
    latency = LatencyEstimator()
    grid = EffectGrid(round(FIRST_TICK_S * NS_PER_S), round(PERIOD_S * NS_PER_S))
    plant_t = FIRST_TICK_S
    states = [(plant_t, plant_t, plant.measure())]
    in_flight = []
    last_arrival = plant_t
    errors = []
    for t in tick_times(rng, reference.duration + HOLD_S, late_probability, stall):
        lead = LEAD_S if timed else latency.estimate
        if timed and on_grid:
            effect_ns = grid.effect_ns(round(t * NS_PER_S), round(LEAD_S * NS_PER_S))
            if effect_ns is None or effect_ns + START_AHEAD_S * NS_PER_S <= 0:
                continue
            if effect_ns < 0:
                effect_ns = 0
                grid.take(effect_ns)
            lead = effect_ns / NS_PER_S - t
        elif t + lead < 0.0:
            continue
        for arrival, effect, efforts, preview in sorted(in_flight, key=lambda c: c[0]):
            if arrival > t:
                continue
            for segment in applied.segments(plant_t, arrival):
                plant.step(segment.efforts, segment.duration)
            plant_t = max(plant_t, arrival)
            state = plant.measure()
            states.append((arrival + rng.uniform(*STATE_DELAY_S), arrival, state))
            applied.add(max(effect, arrival), efforts)
            for point in preview:
                applied.add(effect + point.offset_s, point.efforts)
        in_flight = [c for c in in_flight if c[0] > t]
        seen = [s for s in states if s[0] <= t]
        for _, stamp, state in seen[-3:]:
            if not timed:
                latency.measured(stamp, state.forces)
        _, stamp, state = seen[-1]
        controller.observe(stamp, state.q, state.qd, None if timed else state.forces,
                           max_interval=1.5 * PERIOD_S)
        output = controller.step(t, state.q, state.qd, PERIOD_S, measured_t=min(stamp, t),
                                 latency=lead, preview_steps=preview_steps)
        if output.mode is Mode.TRACKING:
            errors.append(output.position_error_m)
        latency.sent(t, output.forces)
        arrival = max(t + rng.uniform(*COMMAND_DELAY_S), last_arrival)
        in_flight.append((arrival, t + lead, output.forces, output.preview))
        last_arrival = arrival
    for segment in applied.segments(plant_t, t):
        plant.step(segment.efforts, segment.duration)
    final = robot.to_axis(plant.q, plant.qd).q
    goal = plan.task.goal.as_array()
    return (max(errors), float(np.hypot(*(final[:2] - goal[:2]))),
            abs(math.remainder(float(final[2] - goal[2]), 2.0 * math.pi)))


@pytest.fixture(scope='module')
def loop_run(plans):
    """Return ``(plan, timed, seed, preview_steps, on_grid) -> wall_clock_loop(...)``, run once."""
    runs = {}

    def run(plan, timed, seed, preview_steps=0, on_grid=True):
        key = (plan, timed, seed, preview_steps, on_grid)
        if key not in runs:
            runs[key] = wall_clock_loop(plans[plan], timed, np.random.default_rng(seed),
                                        preview_steps=preview_steps, on_grid=on_grid)
        return runs[key]
    return run


@pytest.mark.parametrize('plan', ['paper', 'fast'])
@pytest.mark.parametrize('seed', [SEED, SEED + 1])
def test_with_timed_commands_the_loop_holds_in_wall_time(loop_run, plan, seed):
    """Random callback delays, late steps and one stall: the goal within 1 mm and 0.1 deg."""
    tracking, position, angle = loop_run(plan, True, seed, PREVIEW_STEPS)
    assert tracking < TIMED_TRACKING_M, tracking
    assert position < GOAL_POSITION_TOL_M and angle < GOAL_ANGLE_TOL_RAD, (position, angle)


def test_commands_that_act_on_arrival_track_far_worse(loop_run):
    """The same timing with bare commands and the measured latency: errors many times larger."""
    timed, bare = loop_run('paper', True, SEED, PREVIEW_STEPS), loop_run('paper', False, SEED)
    assert bare[0] > BARE_WORSE_FACTOR * timed[0], (bare, timed)


def test_the_preview_carries_the_loop_over_late_steps(loop_run):
    """Without preview points a late step holds a stale effort: a larger tracking error."""
    with_preview = loop_run('paper', True, SEED, PREVIEW_STEPS)
    without = loop_run('paper', True, SEED, 0)
    assert without[0] > PREVIEW_GAIN_FACTOR * with_preview[0], (without, with_preview)


def test_efforts_off_the_timer_grid_track_worse(loop_run):
    """Efforts a lead after each callback act over unequal periods: the ZOH law tracks worse."""
    on_grid = loop_run('fast', True, SEED, PREVIEW_STEPS)
    off_grid = loop_run('fast', True, SEED, PREVIEW_STEPS, on_grid=False)
    assert off_grid[0] > GRID_GAIN_FACTOR * on_grid[0], (off_grid, on_grid)
    assert off_grid[2] > GRID_GAIN_FACTOR * on_grid[2], (off_grid, on_grid)
