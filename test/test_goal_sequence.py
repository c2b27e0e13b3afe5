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
The goal-sequence logic of ``xr-demo`` without ROS: CLI, outcomes, counts.

Outcomes are resolved from what a run saw (references, ``replan_events``,
planner log lines); these tests feed those in directly.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from xr_planner_ros.core.reference import SampledReference
from xr_planner_ros.demo import build_parser, options_from
from xr_planner_ros.goal_sequence import (check_switch_fraction, goal_lines, GoalOutcome,
                                          GoalRecord, PlannerLogLine, ReplanEvent,
                                          ReplanEventName, resolve_outcome, same_goal)

GOAL_A = (1.5, 2.0, math.radians(45.0))
GOAL_B = (1.2, 1.8, math.radians(30.0))


def straight_reference(start_ns, goal, duration=2.0):
    """Make a received reference from the origin to ``goal`` (linear, enough for the goal)."""
    t = np.linspace(0.0, duration, 5)
    value = np.outer(t / duration, [*goal, 0.0])
    zeros = np.zeros_like(value)
    return SimpleNamespace(start_ns=start_ns,
                           reference=SampledReference(t, value, zeros, zeros))


def watch_with(events=(), log=()):
    """Make a stand-in for ReplanWatch with the given events and planner log lines."""
    return SimpleNamespace(events=list(events), log=list(log))


def event(name, goal, message='why'):
    """Make a replan event naming ``goal``."""
    return ReplanEvent(name=name.value, level=0, message=message, stamp_ns=1, goal=goal)


def test_repeated_goal_options_make_a_sequence():
    """Each ``--goal`` (degrees) becomes a goal in radians; the first is ``goal``."""
    args = build_parser().parse_args(['--goal', '1.5', '2', '45', '--goal', '1.2', '1.8', '30',
                                      '--switch-fraction', '0.3'])
    options = options_from(args)
    assert options.goal == pytest.approx(GOAL_A)
    assert len(options.next_goals) == 1
    assert options.next_goals[0] == pytest.approx(GOAL_B)
    assert options.switch_fraction == 0.3


def test_one_goal_is_no_sequence():
    """A single ``--goal`` (or none) keeps today's demo: no next goals."""
    assert options_from(build_parser().parse_args(['--goal', '1', '1', '0'])).next_goals == ()
    options = options_from(build_parser().parse_args([]))
    assert options.goal is None and options.next_goals == ()


@pytest.mark.parametrize('value', [0.0, 1.0, -0.1, 2.0])
def test_switch_fraction_must_lie_inside_the_motion(value):
    """The switch fraction is strictly between 0 and 1."""
    with pytest.raises(ValueError, match='strictly between 0 and 1'):
        check_switch_fraction(value)


def test_same_goal_compares_angles_modulo_a_turn():
    """Goals match within tolerance, theta modulo 2 pi; a missing value never matches."""
    assert same_goal(GOAL_A, (GOAL_A[0], GOAL_A[1], GOAL_A[2] - 2.0 * math.pi))
    assert not same_goal(GOAL_A, GOAL_B)
    assert not same_goal(GOAL_A, (None, None, None))


def test_a_splice_event_wins_over_the_reference():
    """A goal with a reference and a splice event is 'spliced', with the event's message."""
    record = GoalRecord(goal=GOAL_B, sent_wall_s=1.0)
    refs = [straight_reference(0, GOAL_A), straight_reference(10, GOAL_B, duration=3.0)]
    resolve_outcome(record, [], refs, watch_with([event(ReplanEventName.SPLICE, GOAL_B)]))
    assert record.outcome == GoalOutcome.SPLICED.value
    assert record.reason == 'why'
    assert record.T == pytest.approx(3.0)


def test_a_refused_splice_is_reported_with_its_reason():
    """No reference to the goal, a splice_refused event for it: 'splice refused'."""
    record = GoalRecord(goal=GOAL_B, sent_wall_s=1.0)
    watch = watch_with([event(ReplanEventName.SPLICE_REFUSED, GOAL_B, 'infeasible')])
    resolve_outcome(record, [], [straight_reference(0, GOAL_A)], watch)
    assert (record.outcome, record.reason) == (GoalOutcome.SPLICE_REFUSED.value, 'infeasible')
    assert math.isnan(record.T)


def test_a_planner_refusal_in_the_log_is_the_outcome():
    """A planner that plans from rest only: its 'refused:' line after the goal was sent."""
    record = GoalRecord(goal=GOAL_B, sent_wall_s=1.0)
    later = [GoalRecord(goal=GOAL_A, sent_wall_s=5.0)]
    log = [PlannerLogLine(0.5, 'refused: too early'),
           PlannerLogLine(2.0, 'refused: the robot is moving'),
           PlannerLogLine(6.0, 'refused: belongs to the next goal')]
    resolve_outcome(record, later, [straight_reference(0, GOAL_A)], watch_with(log=log))
    assert (record.outcome, record.reason) == (GoalOutcome.REFUSED.value, 'the robot is moving')


def test_no_answer_when_nothing_was_seen():
    """Nothing about the goal: 'no answer'."""
    record = GoalRecord(goal=GOAL_B, sent_wall_s=1.0)
    resolve_outcome(record, [], [straight_reference(0, GOAL_A)], watch_with())
    assert record.outcome == GoalOutcome.NO_ANSWER.value


def test_summary_lines_name_each_goal_and_the_counts():
    """One line per goal (angle in degrees) and one with the replanning counts."""
    summary = {'goals': [{'goal': list(GOAL_A), 'outcome': 'planned', 'reason': ''},
                         {'goal': list(GOAL_B), 'outcome': 'refused', 'reason': 'moving'}],
               'replan_counts': {'splice': 0, 'recovery': 2}}
    lines = goal_lines(summary)
    assert lines[0] == 'goal 1 (1.5, 2, 45 deg): planned'
    assert lines[1] == 'goal 2 (1.2, 1.8, 30 deg): refused (moving)'
    assert lines[2] == 'replanning: splice 0, recovery 2'
