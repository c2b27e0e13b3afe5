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

import math

import numpy as np
import pytest

from xr_planner_ros.core.actuation import EffortSchedule, StarvationWatchdog
from xr_planner_ros.core.controller import (ControllerSettings, DFLController,
                                            LatencyEstimator, Mode)
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.plant import Plant
from xr_planner_ros.core.reference import SampledReference

PAPER_T = 16.3846
PERIOD_S = 0.005
LEAD_S = 0.02
HOLD_S = 1.0
SEED = 3
# Transport from controller to plant, and from plant to controller [s].
COMMAND_DELAY_S = (0.001, 0.015)
STATE_DELAY_S = (0.0005, 0.004)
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


@pytest.fixture(scope='module')
def plan():
    """Return the paper's plan evaluated at T = 16.3846 s."""
    config = load_planner_config()
    return Planner(config).plan(config.start, config.goal, T=PAPER_T)


def wall_clock_loop(plan, timed, rng, late_probability=LATE_PROBABILITY, stall=True,
                    preview_steps=0):
    """
    Track the plan on a simulated wall clock; return the errors (max tracking, final, angle).

    Commands reach the plant after a random delay, in the order sent (as
    DDS delivers them); states reach the controller after another delay.
    With ``timed`` the plant holds each effort from its stated instant (the
    control instant plus the lead; a late one from its arrival) and each
    preview point from its own, else from its arrival, and the controller
    predicts with the measured latency. The plant integrates the whole time.
    """
    robot = plan.robot
    reference = SampledReference.from_table(plan.table())
    controller = DFLController(robot, ControllerSettings.defaults())
    controller.start(reference)
    plant = Plant(robot, robot.joint_positions(plan.task.start.as_array()))
    applied = EffortSchedule(robot.active_count)
    latency = LatencyEstimator()
    lead = LEAD_S if timed else 0.0
    t = -lead
    plant_t = t
    measured = plant.measure()
    states = [(t, t, measured)]
    in_flight = []
    last_arrival = t
    errors = []
    stalled = not stall
    while t < reference.duration + HOLD_S:
        for arrival, effect, efforts, preview in sorted(in_flight, key=lambda c: c[0]):
            if arrival > t:
                continue
            for segment in applied.segments(plant_t, arrival):
                plant.step(segment.efforts, segment.duration)
            plant_t = max(plant_t, arrival)
            state = plant.measure()
            states.append((arrival + rng.uniform(*STATE_DELAY_S), arrival, state))
            applied.add(max(effect, arrival), efforts)
            for index, ahead in enumerate(preview, start=1):
                applied.add(effect + index * PERIOD_S, ahead)
        in_flight = [c for c in in_flight if c[0] > t]
        seen = [s for s in states if s[0] <= t]
        for _, stamp, state in seen[-3:]:
            if not timed:
                latency.measured(stamp, state.forces)
        _, stamp, state = seen[-1]
        controller.observe(stamp, state.q, state.qd, None if timed else state.forces,
                           max_interval=1.5 * PERIOD_S)
        step_lead = lead if timed else latency.estimate
        output = controller.step(t, state.q, state.qd, PERIOD_S, measured_t=min(stamp, t),
                                 latency=step_lead, preview_steps=preview_steps)
        if output.mode is Mode.TRACKING:
            errors.append(output.position_error_m)
        latency.sent(t, output.forces)
        arrival = max(t + rng.uniform(*COMMAND_DELAY_S), last_arrival)
        in_flight.append((arrival, t + lead, output.forces, output.preview))
        last_arrival = arrival
        t += PERIOD_S + (LATE_S if rng.random() < late_probability else 0.0)
        if not stalled and t > STALL_AT_S:
            t, stalled = t + STALL_S, True
    for segment in applied.segments(plant_t, t):
        plant.step(segment.efforts, segment.duration)
    final = robot.to_axis(plant.q, plant.qd).q
    goal = plan.task.goal.as_array()
    return (max(errors), float(np.hypot(*(final[:2] - goal[:2]))),
            abs(math.remainder(float(final[2] - goal[2]), 2.0 * math.pi)))


@pytest.fixture(scope='module')
def loop_run(plan):
    """Return ``(timed, seed, preview_steps) -> wall_clock_loop(...)``, each run once."""
    runs = {}

    def run(timed, seed, preview_steps=0):
        key = (timed, seed, preview_steps)
        if key not in runs:
            runs[key] = wall_clock_loop(plan, timed, np.random.default_rng(seed),
                                        preview_steps=preview_steps)
        return runs[key]
    return run


@pytest.mark.parametrize('seed', [SEED, SEED + 1])
def test_with_timed_commands_the_loop_holds_in_wall_time(loop_run, seed):
    """Random transport, late steps and one stall: the goal within 1 mm and 0.1 deg."""
    tracking, position, angle = loop_run(True, seed, PREVIEW_STEPS)
    assert tracking < TIMED_TRACKING_M, tracking
    assert position < GOAL_POSITION_TOL_M and angle < GOAL_ANGLE_TOL_RAD, (position, angle)


def test_commands_that_act_on_arrival_track_far_worse(loop_run):
    """The same timing with bare commands and the measured latency: errors many times larger."""
    timed, bare = loop_run(True, SEED, PREVIEW_STEPS), loop_run(False, SEED)
    assert bare[0] > BARE_WORSE_FACTOR * timed[0], (bare, timed)


def test_the_preview_carries_the_loop_over_late_steps(loop_run):
    """Without preview points a late step holds a stale effort: a larger tracking error."""
    with_preview, without = loop_run(True, SEED, PREVIEW_STEPS), loop_run(True, SEED, 0)
    assert without[0] > PREVIEW_GAIN_FACTOR * with_preview[0], (without, with_preview)
