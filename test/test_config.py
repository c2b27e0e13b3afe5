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
Tests of ``config/ppr.yaml`` and of the parameter loader.

The parameter file is read with plain PyYAML and flattened here (not with
the package's reader), checked for the ROS 2 parameter-file layout, and
compared value by value and type by type with the declared specs, so the
file and ``core/parameter_table.py`` cannot drift apart.
"""

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from xr_planner_ros.core.constraints import SamplingSettings, Winding
from xr_planner_ros.core.free_mode import FastSettings
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import (degrees_pose, load_planner_config, parse_override,
                                                 read_parameter_file, TaskBoundary)
from xr_planner_ros.core.parameter_table import (ALL_PLANNER_PARAMS, CONTROLLER_PARAMS,
                                                 default_values, PLANNER_NODE_PARAMS,
                                                 PLANNER_PARAMS, PLANT_PARAMS, SHARED_PARAMS,
                                                 spec_table, VISUALIZER_PARAMS)
from xr_planner_ros.core.result import Method
from xr_planner_ros.core.search_settings import (EvolutionarySettings, OptimizerSettings,
                                                 PSOSettings, ScanSettings, SQPSettings)

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
PARAMETER_FILE = PACKAGE_ROOT / 'config' / 'ppr.yaml'
WILDCARD = '/**'
PLANNER_NODE = '/**/planner'
NODE_SECTIONS = {
    WILDCARD: SHARED_PARAMS,
    PLANNER_NODE: PLANNER_PARAMS + PLANNER_NODE_PARAMS,
    '/**/controller': CONTROLLER_PARAMS,
    '/**/plant': PLANT_PARAMS,
    '/**/visualizer': VISUALIZER_PARAMS,
}
EVERY_SPEC = SHARED_PARAMS + PLANNER_PARAMS + PLANNER_NODE_PARAMS + CONTROLLER_PARAMS \
    + PLANT_PARAMS + VISUALIZER_PARAMS
ROS_PARAMETERS = 'ros__parameters'
PAPER_START = (0.5, 1.0, 0.0)
PAPER_GOAL = (1.5, 2.0, math.pi / 4.0)
UNIFORM_BAR_K = 2.0 / 3.0


def flat_names(tree, prefix=''):
    """Flatten nested mappings to dotted names, as ROS does."""
    flat = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(flat_names(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


@pytest.fixture(scope='module')
def document():
    """Return the parameter file as PyYAML reads it."""
    with open(PARAMETER_FILE, encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def section(document, node):
    """Return the flat parameters of one node section."""
    return flat_names(document[node][ROS_PARAMETERS])


def test_parameter_file_has_the_ros2_layout(document):
    """Check node sections holding only a ``ros__parameters`` mapping."""
    assert set(document) == set(NODE_SECTIONS)
    for node, body in document.items():
        assert isinstance(body, dict) and list(body) == [ROS_PARAMETERS], node
        assert isinstance(body[ROS_PARAMETERS], dict), node


def test_shared_and_planner_parameters_are_in_their_sections(document):
    """Put robot, boundary and limits under ``/**``, each node's own under its name."""
    for node, specs in NODE_SECTIONS.items():
        assert set(section(document, node)) == {spec.name for spec in specs}, node


def test_every_file_value_equals_its_spec_default(document):
    """Compare every value of the file with the default in core/parameter_table.py."""
    values = {name: value for node in NODE_SECTIONS
              for name, value in section(document, node).items()}
    specs = spec_table(EVERY_SPEC)
    assert set(values) == set(specs)
    for name, value in values.items():
        assert value == specs[name].default, name


def test_every_file_value_has_the_ros_type_of_its_spec(document):
    """Write doubles as floats, integers as integers, lists of doubles as float lists."""
    values = {name: value for node in NODE_SECTIONS
              for name, value in section(document, node).items()}
    specs = spec_table(EVERY_SPEC)
    for name, value in values.items():
        kind = specs[name].kind
        assert type(value) is kind, \
            f'{name}: {type(value).__name__} in the file, {kind.__name__} declared'
        if kind is list:
            assert all(type(item) is float for item in value), name


def test_every_default_passes_its_own_validation():
    """Validate each spec's default with its own range, choices and length."""
    for spec in ALL_PLANNER_PARAMS:
        assert spec.validate(spec.default) == spec.default, spec.name


def test_package_reader_agrees_with_plain_yaml(document):
    """Read the file with the package's reader: the same flat values."""
    merged = {**section(document, WILDCARD), **section(document, PLANNER_NODE)}
    assert read_parameter_file(PARAMETER_FILE, PLANNER_NODE) == merged


def test_file_and_built_in_defaults_give_the_same_config():
    """Load with and without the file: identical typed configuration."""
    assert load_planner_config(PARAMETER_FILE) == load_planner_config()


def test_defaults_are_the_papers_task():
    """Check the default task is Eq. 29 (angles in radians) and K = 2/3 m."""
    config = load_planner_config(PARAMETER_FILE)
    assert (config.start.x, config.start.y, config.start.theta) == PAPER_START
    assert (config.goal.x, config.goal.y) == PAPER_GOAL[:2]
    assert config.goal.theta == pytest.approx(PAPER_GOAL[2], rel=1e-15)
    assert config.boundary == TaskBoundary(xi_s=-0.1, xi_g=-0.1, eta_s=0.0, eta_g=0.0)
    assert PPRRobot(config.robot).K == pytest.approx(UNIFORM_BAR_K, rel=1e-12)


@pytest.mark.parametrize('override, attribute, expected', [
    ('robot.m1=2.5', lambda c: c.robot.m1, 2.5),
    ('limits.force=45', lambda c: c.limits.force, 45.0),
    ('limits.position_min=[-2.0, -0.5]', lambda c: c.limits.position_min, (-2.0, -0.5)),
    ('optimizer.method=scan', lambda c: c.optimizer.method, Method.SCAN),
    ('optimizer.passive_winding=any', lambda c: c.winding, Winding.ANY),
    ('optimizer.pso.particles=10', lambda c: c.optimizer.pso.particles, 10),
    ('optimizer.scan.step=0.05', lambda c: c.optimizer.scan.step, 0.05),
    ('sampling.n_local=5', lambda c: c.sampling.n_local, 5),
    ('boundary.xi_g=-0.2', lambda c: c.boundary.xi_g, -0.2),
    ('optimizer.seed=42', lambda c: c.seed, 42),
])
def test_overrides_by_dotted_name(override, attribute, expected):
    """Override one parameter by its dotted name, over the file's value."""
    config = load_planner_config(PARAMETER_FILE, overrides=[override])
    assert attribute(config) == expected


def test_node_section_overrides_the_shared_section(tmp_path):
    """Let the ``planner`` section win over ``/**`` for the same name."""
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump({
        WILDCARD: {ROS_PARAMETERS: {'limits': {'force': 50.0}}},
        PLANNER_NODE: {ROS_PARAMETERS: {'limits': {'force': 70.0}}}}))
    assert load_planner_config(path).limits.force == 70.0


@pytest.mark.parametrize('override, message', [
    ('robot.m1=-1', 'robot.m1'),
    ('robot.l3=nan', 'robot.l3'),
    ('robot.d=2.0', 'robot.d'),
    ('limits.force=abc', 'limits.force'),
    ('limits.position_min=[1.0, 2.0, 3.0]', 'limits.position_min'),
    ('limits.position_min=[3.0, -1.0]', 'joint range'),
    ('optimizer.method=newton', 'optimizer.method'),
    ('optimizer.passive_winding=sometimes', 'optimizer.passive_winding'),
    ('optimizer.T_min=70', 'optimizer.T_min'),
    ('sampling.n_uniform=2.5', 'sampling.n_uniform'),
    ('optimizer.pso.inertia=3', 'optimizer.pso.inertia'),
    ('task.goal=[1.0, 2.0]', 'task.goal'),
])
def test_invalid_values_are_rejected_with_the_name(override, message):
    """Reject a bad value with a message that names the parameter."""
    with pytest.raises(ValueError, match=message.replace('.', r'\.')):
        load_planner_config(PARAMETER_FILE, overrides=[override])


def test_unknown_parameter_name_is_rejected():
    """Reject an unknown dotted name, quoting it."""
    with pytest.raises(ValueError, match="unknown parameter 'robot.mass'"):
        load_planner_config(overrides=['robot.mass=3'])


def test_override_without_equals_sign_is_rejected():
    """Reject ``--set NAME`` without a value."""
    with pytest.raises(ValueError, match='NAME=VALUE'):
        parse_override('robot.m1')
    assert parse_override(' robot.m1 = 2.5 ') == ('robot.m1', '2.5')


@pytest.mark.parametrize('content, message', [
    ('planner: [1, 2', 'not valid YAML'),
    ('- just\n- a list\n', 'must hold a mapping'),
])
def test_malformed_parameter_files_are_rejected(tmp_path, content, message):
    """Reject a file that is not YAML, or not a mapping of node sections."""
    path = tmp_path / 'bad.yaml'
    path.write_text(content)
    with pytest.raises(ValueError, match=message):
        load_planner_config(path)


def test_missing_parameter_file_is_rejected(tmp_path):
    """Reject a path that does not exist, naming it."""
    missing = tmp_path / 'missing.yaml'
    with pytest.raises(ValueError, match='cannot read parameter file'):
        load_planner_config(missing)


def test_degrees_pose_converts_to_radians():
    """Convert ``[x, y, theta_deg]`` to a pose in radians."""
    pose = degrees_pose(['1.5', '2', '45'])
    assert (pose.x, pose.y) == (1.5, 2.0)
    assert pose.theta == pytest.approx(math.pi / 4.0, rel=1e-15)


SETTINGS_CLASSES = (PSOSettings, ScanSettings, SQPSettings, EvolutionarySettings,
                    OptimizerSettings, FastSettings, SamplingSettings, TaskBoundary)


@pytest.mark.parametrize('cls', SETTINGS_CLASSES, ids=lambda cls: cls.__name__)
def test_settings_dataclasses_carry_no_defaults_of_their_own(cls):
    """The parameter table is the one home of every default: no field has one."""
    assert all(field.default is dataclasses.MISSING
               and field.default_factory is dataclasses.MISSING
               for field in dataclasses.fields(cls))


def test_the_default_configuration_is_the_table_snapshot():
    """Without a file the planner's settings are exactly the table's defaults, typed."""
    config = load_planner_config()
    values = default_values()
    assert config.optimizer == OptimizerSettings.from_values(values)
    assert config.fast == FastSettings.from_values(values)
    assert config.sampling == SamplingSettings.from_values(values)
    table = spec_table(ALL_PLANNER_PARAMS)
    assert config.optimizer.pso.particles == table['optimizer.pso.particles'].default
    assert config.fast.swarm.particles == table['optimizer.fast.particles'].default
    assert config.fast.swarm.inertia == table['optimizer.pso.inertia'].default
