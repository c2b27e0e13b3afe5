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
The controller's measurement for the planner, without a running graph.

The message round trip (state and compensator of one instant), bad
messages, the compensator carried in time and the rate limiter that sets
how often the measurement is sent.
"""

from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.core.controller import Compensator
from xr_planner_ros.core.loop_timing import RateLimiter
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.robots import ChainRobot, load_chain_description
from xr_planner_ros.nodes.conversions import MeasuredState
from xr_planner_ros.nodes.replan_messages import measurement_from_message, measurement_message

RRR = ChainRobot(load_chain_description(Path(__file__).resolve().parents[1] / 'urdf' / 'rrr.urdf'))
STAMP_NS = 12_345_678_901


def _state(robot, rng):
    count = len(robot.joint_names)
    return MeasuredState(stamp_ns=STAMP_NS, q=rng.normal(size=count), qd=rng.normal(size=count),
                         effort=None)


@pytest.mark.parametrize('robot', [PPRRobot, RRR],
                         ids=['ppr', 'rrr'])
def test_measurement_round_trip(robot):
    """Joints by name and the compensator come back exactly, with the state's stamp."""
    state = _state(robot, np.random.default_rng(0))
    msg = measurement_message(state, Compensator(xi=0.25, eta=-1.5), robot.joint_names)
    assert list(msg.name) == [*robot.joint_names, 'xi']
    back = measurement_from_message(msg, robot)
    assert back.state.stamp_ns == STAMP_NS
    np.testing.assert_array_equal(back.state.q, state.q)
    np.testing.assert_array_equal(back.state.qd, state.qd)
    assert back.compensator == Compensator(xi=0.25, eta=-1.5)


def test_measurement_joints_are_taken_by_name():
    """The message may list the joints in any order; xi may come anywhere."""
    state = _state(PPRRobot, np.random.default_rng(1))
    msg = measurement_message(state, Compensator(xi=1.0, eta=2.0), PPRRobot.joint_names)
    order = [3, 2, 0, 1]
    msg.name = [msg.name[i] for i in order]
    msg.position = [msg.position[i] for i in order]
    msg.velocity = [msg.velocity[i] for i in order]
    back = measurement_from_message(msg, PPRRobot)
    np.testing.assert_array_equal(back.state.q, state.q)
    assert back.compensator == Compensator(xi=1.0, eta=2.0)


@pytest.mark.parametrize('change, reason', [
    (lambda m: setattr(m, 'name', list(m.name[:-1])), "must name 'xi'"),
    (lambda m: setattr(m, 'velocity', list(m.velocity[:-1])), 'a position and a velocity'),
    (lambda m: setattr(m, 'position', [*m.position[:-1], float('nan')]), 'non-finite'),
    (lambda m: setattr(m, 'position', [float('inf'), *m.position[1:]]), 'non-finite'),
    (lambda m: setattr(m, 'name', ['q9', *m.name[1:]]), 'q9'),
])
def test_bad_measurements_are_refused_with_the_reason(change, reason):
    """A missing xi, a missing rate, a NaN or an unknown joint raise ValueError."""
    state = _state(PPRRobot, np.random.default_rng(2))
    msg = measurement_message(state, Compensator(xi=1.0, eta=2.0), PPRRobot.joint_names)
    change(msg)
    with pytest.raises(ValueError, match=reason):
        measurement_from_message(msg, PPRRobot)


def test_compensator_carried_in_time():
    """The carried xi moves by eta dt (xi' = eta), and eta stays."""
    assert Compensator(xi=1.0, eta=-2.0).carried(-0.005) == Compensator(xi=1.01, eta=-2.0)
    assert Compensator(xi=1.0, eta=-2.0).carried(0.0) == Compensator(xi=1.0, eta=-2.0)


def test_rate_limiter_keeps_its_rate_through_jittery_ticks():
    """Ticks of 5 ms with +-1 ms jitter, limited to 20 ms: every 4th, none lost."""
    rng = np.random.default_rng(3)
    ticks = 5_000_000 * np.arange(4000) + rng.integers(-1_000_000, 1_000_000, 4000)
    limiter = RateLimiter(20_000_000, slack_ns=2_500_000)
    passed = [t for t in ticks if limiter.due(int(t))]
    assert len(passed) == 1000
    assert np.min(np.diff(passed)) >= 20_000_000 - 2_500_000 - 2_000_000


def test_rate_limiter_after_a_stall_starts_a_new_grid():
    """A tick after a long stall passes at once, and the period counts from it."""
    limiter = RateLimiter(20_000_000)
    assert limiter.due(0)
    assert not limiter.due(19_999_999)
    assert limiter.due(500_000_000)
    assert not limiter.due(510_000_000)
    assert limiter.due(520_000_000)
