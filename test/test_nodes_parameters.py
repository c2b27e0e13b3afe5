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
Parameter validation of the nodes: at run time and at startup.

At run time ``set_parameters`` (in-process, and through the node's
``set_parameters`` service, as ``ros2 param set`` does) must refuse an
out-of-range value or combination with a reason and leave the node's
configuration untouched. At startup a node given an invalid value must exit
with code 2 and say why on stderr, without a traceback.
"""

import os
import subprocess

import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from test_nodes_harness import (assert_ros_isolated, make_node, make_probe,
                                node_process_command, unique_namespace, wait_until,
                                write_override_file)

from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.planner import PlannerNode

EXIT_BAD_CONFIGURATION = 2
STARTUP_EXIT_TIMEOUT_S = 60.0
SERVICE_TIMEOUT_S = 20.0
# (s + 2)^4 = s^4 + 8 s^3 + 24 s^2 + 32 s + 16, as (k0, k1, k2, k3).
POLES_MINUS_TWO = [-2.0, -2.0, -2.0, -2.0]
GAINS_MINUS_TWO = [16.0, 32.0, 24.0, 8.0]


@pytest.fixture
def start_node(ros_isolation, ros_context, spinning):
    """Return a function ``(factory, label)`` that starts one spinning node."""
    def start(factory, label):
        assert_ros_isolated(ros_isolation)
        return spinning(make_node(ros_context, factory, unique_namespace(label)))
    return start


def set_one(node, name, value):
    """Set one parameter in-process; return the ``SetParametersResult``."""
    return node.set_parameters([Parameter(name, value=value)])[0]


@pytest.mark.parametrize('name, value, reason', [
    ('limits.force', -5.0, 'limits.force'),
    ('optimizer.T_min', 70.0, 'T_min'),
    ('optimizer.method', 'magic', 'must be one of'),
    ('sampling.n_uniform', 2, 'sampling.n_uniform'),
], ids=['force_negative', 'T_min_above_T_max', 'unknown_method', 'too_few_samples'])
def test_planner_rejects_an_invalid_parameter_at_run_time(start_node, name, value, reason):
    """Planner: unsuccessful result with a reason; value and planner config unchanged."""
    node = start_node(PlannerNode, 'planner_parameters')
    before, config_before = node.get_parameter(name).value, node.planner.config
    result = set_one(node, name, value)
    assert not result.successful
    assert reason in result.reason
    assert node.get_parameter(name).value == before
    assert node.params[name] == before
    assert node.planner.config == config_before


def test_planner_applies_a_valid_change_to_its_snapshot(start_node):
    """Planner: an accepted change is in the node's settings, its policy's and its planner's."""
    node = start_node(PlannerNode, 'planner_new_settings')
    changes = [Parameter('planner.rest_velocity_tol', value=0.01),
               Parameter('replan.settle_s', value=2.5),
               Parameter('boundary.xi_g', value=-0.2)]
    assert all(result.successful for result in node.set_parameters(changes))
    assert node.settings.rest_velocity_tol == 0.01
    assert node.settings.replan.settle_s == 2.5
    assert node.policy.settings is node.settings.replan
    assert node.planner.config is node.settings.config
    assert node.planner.config.boundary.xi_g == -0.2


@pytest.mark.parametrize('name, value, reason', [
    ('controller.poles', [1.0, -1.0, -1.0, -1.0], 'above the maximum'),
    ('controller.poles', [-1.0, -1.0, -1.0], 'expected 4 values'),
    ('controller.disturbance_gain', 1.5, 'controller.disturbance_gain'),
    ('controller.rate_hz', 100.0, 'read-only'),
], ids=['unstable_pole', 'three_poles', 'observer_gain_above_1', 'read_only_rate'])
def test_controller_rejects_an_invalid_parameter_at_run_time(start_node, name, value, reason):
    """Controller: unsuccessful result with a reason; value and gains unchanged."""
    node = start_node(ControllerNode, 'controller_parameters')
    before, gains_before = node.get_parameter(name).value, list(node.controller.gains)
    result = set_one(node, name, value)
    assert not result.successful
    assert reason in result.reason
    assert node.get_parameter(name).value == before
    assert list(node.controller.gains) == gains_before


def test_controller_applies_a_valid_change_at_run_time(start_node):
    """Controller: poles at -2 are accepted and give the gains of (s + 2)^4."""
    node = start_node(ControllerNode, 'controller_new_poles')
    assert set_one(node, 'controller.poles', POLES_MINUS_TWO).successful
    assert list(node.controller.gains) == pytest.approx(GAINS_MINUS_TWO)


def test_parameter_service_rejects_an_invalid_value(start_node, ros_context, spinning):
    """Through the planner's set_parameters service, limits.force = -5 N is refused."""
    node = start_node(PlannerNode, 'parameter_service')
    probe = spinning(make_probe(ros_context, node.get_namespace()))
    client = probe.create_client(SetParameters, f'{node.get_fully_qualified_name()}'
                                 '/set_parameters')
    assert client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S)
    request = SetParameters.Request(
        parameters=[Parameter('limits.force', value=-5.0).to_parameter_msg()])
    future = client.call_async(request)
    wait_until(future.done, SERVICE_TIMEOUT_S, 'the set_parameters reply')
    result = future.result().results[0]
    assert not result.successful
    assert 'limits.force' in result.reason
    assert node.get_parameter('limits.force').value == pytest.approx(60.0)


@pytest.mark.parametrize('name, overrides, extra_args, parameter', [
    ('planner', None, ['-p', 'limits.force:=-5.0'], 'limits.force'),
    ('planner', {'planner': {'optimizer.T_min': 70.0}}, [], 'T_min'),
    ('controller', {'controller': {'controller.poles': [1.0, -1.0, -1.0, -1.0]}}, [],
     'controller.poles'),
    ('plant', {'plant': {'plant.mass_scale': 0.0}}, [], 'plant.mass_scale'),
], ids=['planner_force_negative', 'planner_T_min_above_T_max', 'controller_unstable_pole',
        'plant_zero_mass_scale'])
def test_invalid_parameter_at_startup_exits_with_code_2(ros_isolation, tmp_path, name,
                                                        overrides, extra_args, parameter):
    """A node started with an invalid value exits with 2 and one clear line on stderr."""
    assert_ros_isolated(ros_isolation)
    override_file = write_override_file(tmp_path / 'invalid.yaml', overrides) \
        if overrides else None
    command = node_process_command(name, unique_namespace('startup'), override_file,
                                   extra_args)
    done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ),
                          timeout=STARTUP_EXIT_TIMEOUT_S)
    print(done.stderr.strip())
    assert done.returncode == EXIT_BAD_CONFIGURATION
    assert f'{name}: invalid parameters' in done.stderr
    assert parameter in done.stderr
    assert 'Traceback' not in done.stderr
