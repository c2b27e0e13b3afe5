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

"""The planner node's typed snapshot of its settings, built from the parameter table."""

import dataclasses

import pytest

from xr_planner_ros.core.controller import ControllerSettings
from xr_planner_ros.core.loop_settings import (ControllerNodeSettings, PlannerNodeSettings,
                                               PlantNodeSettings, VisualizerNodeSettings)
from xr_planner_ros.core.parameter_files import planner_config, TaskBoundary
from xr_planner_ros.core.parameter_table import default_values, NODE_PARAMS, spec_table
from xr_planner_ros.core.replanning import ReplanSettings

PLANNER_SPECS = NODE_PARAMS['planner']


@pytest.fixture
def table_values():
    """Return the planner node's parameter values: the table's defaults."""
    return default_values(PLANNER_SPECS)


def test_the_snapshot_of_the_defaults_is_the_table(table_values):
    """Every field of the snapshot is the table's default of its parameter."""
    settings = PlannerNodeSettings.from_values(table_values)
    table = spec_table(PLANNER_SPECS)
    assert settings.config == planner_config(table_values)
    assert settings.replan == ReplanSettings.from_values(table_values)
    assert settings.frame_id == table['frame_id'].default
    for name in ('start_delay_s', 'state_timeout_s', 'rest_velocity_tol',
                 'diagnostics_period_s', 'separate_process'):
        assert getattr(settings, name) == table[f'planner.{name}'].default, name
    ends = ('xi_s', 'xi_g', 'eta_s', 'eta_g')
    assert settings.config.boundary == TaskBoundary(
        **{name: table[f'boundary.{name}'].default for name in ends})


@pytest.mark.parametrize('cls', (PlannerNodeSettings, TaskBoundary, ControllerNodeSettings,
                                 ControllerSettings, PlantNodeSettings, VisualizerNodeSettings,
                                 ReplanSettings),
                         ids=lambda cls: cls.__name__)
def test_the_snapshot_carries_no_defaults_of_its_own(cls):
    """The parameter table is the one home of every node's defaults."""
    assert all(field.default is dataclasses.MISSING
               and field.default_factory is dataclasses.MISSING
               for field in dataclasses.fields(cls))


@pytest.mark.parametrize('name, value, reason', [
    ('optimizer.T_min', 70.0, 'T_min'),
    ('replan.settle_s', -1.0, 'replan.settle_s'),
], ids=['T_min_above_T_max', 'negative_settle_time'])
def test_an_invalid_value_is_refused_with_the_reason(table_values, name, value, reason):
    """A combination the core refuses raises ValueError naming it (the node's check)."""
    with pytest.raises(ValueError, match=reason):
        PlannerNodeSettings.from_values({**table_values, name: value})


def test_a_missing_value_is_a_key_error_naming_it(table_values):
    """The snapshot and the table cannot drift apart: a missing parameter is named."""
    del table_values['planner.start_delay_s']
    with pytest.raises(KeyError, match='planner.start_delay_s'):
        PlannerNodeSettings.from_values(table_values)


def test_the_visualizer_snapshot_of_the_defaults_is_the_table():
    """rate_hz, executed_path_length and frame_id come from the table."""
    table = spec_table(NODE_PARAMS['visualizer'])
    settings = VisualizerNodeSettings.from_values(default_values(NODE_PARAMS['visualizer']))
    assert (settings.rate_hz, settings.executed_path_length, settings.frame_id) == (
        table['visualizer.rate_hz'].default, table['visualizer.executed_path_length'].default,
        table['frame_id'].default)
