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

"""The lockstep handshake without rclpy: answer each state once, resend a lost answer."""

import yaml

from xr_planner_ros.core.lockstep import (Answer, ANSWER_LOST_S, ControllerLockstep,
                                          LOCKSTEP_NODES, LOCKSTEP_START_DELAY_S,
                                          lockstep_parameters, PlantLockstep,
                                          shared_node_overrides, SIM_START_NS,
                                          write_node_overrides)
from xr_planner_ros.core.units import NS_PER_S

PERIOD_S = 0.005
STEP_NS = int(PERIOD_S * NS_PER_S)
LOST_NS = int(ANSWER_LOST_S * NS_PER_S)


def test_each_new_state_is_answered_once():
    """A new stamp is a step; the same stamp again soon after is ignored."""
    handshake = ControllerLockstep(PERIOD_S)
    assert handshake.receive(SIM_START_NS, 0, can_resend=False) is Answer.STEP
    assert handshake.receive(SIM_START_NS, 1, can_resend=True) is Answer.IGNORE
    assert handshake.receive(SIM_START_NS + STEP_NS, 2, can_resend=True) is Answer.STEP
    assert handshake.last_stamp_ns == SIM_START_NS + STEP_NS


def test_a_repeat_long_after_the_answer_is_resent_once():
    """The answer was lost: send it again, then wait as long again before the next resend."""
    handshake = ControllerLockstep(PERIOD_S)
    handshake.receive(SIM_START_NS, 0, can_resend=False)
    assert handshake.receive(SIM_START_NS, LOST_NS + 1, can_resend=True) is Answer.RESEND
    assert handshake.receive(SIM_START_NS, LOST_NS + 2, can_resend=True) is Answer.IGNORE
    assert handshake.receive(SIM_START_NS, 2 * LOST_NS + 2, can_resend=True) is Answer.RESEND


def test_nothing_to_resend_means_no_resend():
    """Without a command sent yet, a late repeat is ignored and the clock is not reset."""
    handshake = ControllerLockstep(PERIOD_S)
    handshake.receive(SIM_START_NS, 0, can_resend=False)
    assert handshake.receive(SIM_START_NS, LOST_NS + 1, can_resend=False) is Answer.IGNORE
    assert handshake.last_answer_ns == 0


def test_a_stamp_that_goes_back_is_a_restarted_plant():
    """Counting starts again: the earlier stamp is a new state."""
    handshake = ControllerLockstep(PERIOD_S)
    handshake.receive(SIM_START_NS + 10 * STEP_NS, 0, can_resend=False)
    assert handshake.receive(SIM_START_NS, 1, can_resend=True) is Answer.STEP
    assert handshake.last_stamp_ns == SIM_START_NS


def test_the_next_step_continues_the_simulation():
    """Up to 1.5 periods after the last answered state: no time lost; not before one."""
    handshake = ControllerLockstep(PERIOD_S)
    assert not handshake.continues(SIM_START_NS)
    handshake.receive(SIM_START_NS, 0, can_resend=False)
    assert handshake.continues(SIM_START_NS + STEP_NS)
    assert not handshake.continues(SIM_START_NS)
    assert not handshake.continues(SIM_START_NS + 2 * STEP_NS)


def test_the_plant_repeats_its_first_state_until_commanded():
    """The plant handshakes until the first command, then steps once per command."""
    plant = PlantLockstep()
    assert plant.handshaking
    plant.commanded()
    assert not plant.handshaking
    assert plant.commands == 1


def test_lockstep_parameters_and_their_file(tmp_path):
    """One home for the overrides: sim time, lockstep modes and the planner's start delay."""
    on = {name: lockstep_parameters(name, True) for name in LOCKSTEP_NODES}
    assert on == {
        'plant': {'use_sim_time': True, 'plant.lockstep': True},
        'controller': {'use_sim_time': True, 'controller.lockstep': True},
        'planner': {'use_sim_time': True, 'planner.start_delay_s': LOCKSTEP_START_DELAY_S}}
    assert lockstep_parameters('planner', False) == {'use_sim_time': False}
    assert lockstep_parameters('plant', False) == {'use_sim_time': False,
                                                   'plant.lockstep': False}
    path = write_node_overrides(tmp_path / 'overrides.yaml', on)
    document = yaml.safe_load(path.read_text(encoding='utf-8'))
    assert document['/**/planner']['ros__parameters'] == on['planner']
    assert set(document) == {f'/**/{name}' for name in LOCKSTEP_NODES}


def test_shared_overrides_are_one_file_per_label_and_leave_nothing_behind(tmp_path):
    """Launches reuse one override file per timing mode: no temporary files pile up."""
    values = {name: lockstep_parameters(name, True) for name in LOCKSTEP_NODES}
    first = shared_node_overrides(values, 'lockstep', tmp_path)
    second = shared_node_overrides(values, 'lockstep', tmp_path)
    other = shared_node_overrides({name: lockstep_parameters(name, False)
                                   for name in LOCKSTEP_NODES}, 'wall_time', tmp_path)
    assert first == second != other
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first.name, other.name])
    document = yaml.safe_load(first.read_text(encoding='utf-8'))
    assert document['/**/plant']['ros__parameters']['plant.lockstep'] is True
