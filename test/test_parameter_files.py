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
Bad parameter files at start-up: refused with one line and exit code 2.

A file that cannot be read (missing, a directory, a YAML syntax error), one
with nothing usable (empty, a scalar, no ``ros__parameters``) and one that
names a parameter the node does not declare (``robot.m9``) are refused, by
``xr-plan --config`` and by a node started as a process alike; the shipped
``config/ppr.yaml`` and the override files of the demo and the test harness
pass (the launch file's have the harness's layout).
"""

import os
import subprocess

import pytest
from test_nodes_harness import (assert_ros_isolated, CONFIG_FILE, console_script,
                                LOCKSTEP_PARAMETERS, make_node, PARAMS_FILE_ARGS,
                                unique_namespace, write_override_file)
import yaml

from xr_planner_ros.cli import main as xr_plan
from xr_planner_ros.core.parameter_files import (check_ros_arguments, load_planner_config,
                                                 read_parameter_file, ros_arguments)
from xr_planner_ros.core.parameter_table import is_ros_parameter, NODE_PARAMS, spec_table
from xr_planner_ros.demo import build_parser as build_demo_parser, options_from
from xr_planner_ros.demo_processes import write_override_file as demo_write_override_file
from xr_planner_ros.nodes.controller import ControllerNode
from xr_planner_ros.nodes.declared_parameters import start_arguments_valid
from xr_planner_ros.nodes.planner import PlannerNode
from xr_planner_ros.nodes.plant import PlantNode

EXIT_BAD_INPUT = 2
STARTUP_EXIT_TIMEOUT_S = 60.0
SECTION = {'/**': {'ros__parameters': {'robot': {'m1': 2.0}}}}

# name: (file text, or None for "no file at this path", or 'DIR'; reason in the message)
BAD_FILES = {
    'missing': (None, 'No such file or directory'),
    'directory': ('DIR', 'is a directory'),
    'yaml_syntax': ('/**:\n  ros__parameters:\n    robot: [1.0,\n', 'is not valid YAML'),
    'empty': ('', 'is empty'),
    'scalar': ('5\n', 'must hold a mapping of node sections'),
    'no_ros_parameters': ('/**:\n  robot:\n    m1: 2.0\n', 'not inside a node section'),
    'unknown_key': ('/**:\n  ros__parameters:\n    robot:\n      m9: 5.0\n',
                    "unknown parameter 'robot.m9' in section '/**'; did you mean 'robot.m"),
    'unknown_node_key': ('/**/planner:\n  ros__parameters:\n    optimizer:\n'
                         '      methd: scan\n',
                         "unknown parameter 'optimizer.methd' in section '/**/planner'; "
                         "did you mean 'optimizer.method'?"),
    'mixed_list': ('/**:\n  ros__parameters:\n    limits:\n      position_min: [-1, -1.0]\n',
                   'must all have one type'),
}


def bad_file(tmp_path, kind):
    """Write the bad file of ``kind``; return its path."""
    text, _ = BAD_FILES[kind]
    path = tmp_path / f'{kind}.yaml'
    if text == 'DIR':
        path.mkdir()
    elif text is not None:
        path.write_text(text, encoding='utf-8')
    return path


@pytest.mark.parametrize('kind', sorted(BAD_FILES))
def test_xr_plan_refuses_a_bad_config_with_one_line(capsys, tmp_path, kind):
    """``xr-plan --config BAD``: exit 2, one ``xr-plan: error:`` line naming the file."""
    path = bad_file(tmp_path, kind)
    code = xr_plan(['--config', str(path)])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == EXIT_BAD_INPUT and not captured.out
    assert len(lines) == 1 and lines[0].startswith('xr-plan: error:'), captured.err
    assert str(path) in lines[0] and BAD_FILES[kind][1] in lines[0]


@pytest.mark.parametrize('name, kind', [('planner', kind) for kind in sorted(BAD_FILES)]
                         + [('controller', 'unknown_key'), ('plant', 'yaml_syntax')])
def test_a_node_refuses_a_bad_parameter_file_with_one_line(ros_isolation, tmp_path, name,
                                                           kind):
    """A node process given a bad file exits 2 with one line, without a traceback."""
    assert_ros_isolated(ros_isolation)
    path = bad_file(tmp_path, kind)
    command = console_script(name) + ['--ros-args', '-r',
                                      f'__ns:={unique_namespace("bad_file")}',
                                      '--params-file', str(path)]
    done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ),
                          timeout=STARTUP_EXIT_TIMEOUT_S)
    output = (done.stdout + done.stderr).strip()
    print(output)
    assert done.returncode == EXIT_BAD_INPUT
    lines = output.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'{name}: invalid parameters:'), output
    assert str(path) in lines[0] and BAD_FILES[kind][1] in lines[0]


def test_a_node_refuses_an_unknown_p_name(ros_isolation):
    """``-p plant.rate:=3.0`` (a typo of plant.rate_hz): exit 2, with the name meant."""
    assert_ros_isolated(ros_isolation)
    command = console_script('plant') + PARAMS_FILE_ARGS + ['-p', 'plant.rate:=3.0']
    done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ),
                          timeout=STARTUP_EXIT_TIMEOUT_S)
    assert done.returncode == EXIT_BAD_INPUT
    assert "unknown parameter 'plant.rate'" in done.stderr
    assert "did you mean 'plant.rate_hz'?" in done.stderr


def test_what_rcl_cannot_parse_is_one_line_too(capsys):
    """A malformed remap rule is refused by rcl's own parser: one line, no traceback."""
    assert not start_arguments_valid('plant', ['plant', '--ros-args', '-r', 'foo'])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Couldn't parse remap rule" in err[0], err


@pytest.mark.parametrize('name', sorted(NODE_PARAMS))
def test_the_shipped_config_and_overrides_pass(tmp_path, name):
    """config/ppr.yaml with the demo's and the test harness's override files."""
    demo_options = options_from(build_demo_parser().parse_args(
        ['--set', 'optimizer.method=scan', '--set', 'robot.m1=2.0', '--rate', '100']))
    override_files = [demo_write_override_file(demo_options, tmp_path),
                      write_override_file(tmp_path / 'lockstep.yaml', LOCKSTEP_PARAMETERS)]
    argv = [name, '--ros-args', '-r', '__ns:=/arm1', '--params-file', str(CONFIG_FILE)]
    for path in override_files:
        argv += ['--params-file', str(path)]
    assert start_arguments_valid(name, argv)


def test_sections_apply_by_node_name_and_namespace(tmp_path):
    """A section for another node or namespace is not this node's business."""
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'controller': {'rate_hz': 100.0}}},
        '/**/controller': {'ros__parameters': {'controller': {'rate_hz': 100.0}}},
        '/arm2/planner': {'ros__parameters': {'robot': {'m9': 1.0}}},
        'arm1': {'planner': {'ros__parameters': {'limits': {'force': 50.0}}}}}))
    argv = ['--ros-args', '-r', '__ns:=/arm1', '--params-file', str(path)]
    check_ros_arguments(argv, 'planner', NODE_PARAMS['planner'])
    merged = read_parameter_file(path, 'planner', '/arm1')
    assert merged == {'controller.rate_hz': 100.0, 'limits.force': 50.0}
    with pytest.raises(ValueError, match="'robot.m9' in section '/arm2/planner'"):
        check_ros_arguments(['--ros-args', '-r', '__ns:=/arm2', '--params-file', str(path)],
                            'planner', NODE_PARAMS['planner'])
    with pytest.raises(ValueError, match="'controller.rate_hz' in section '/arm1/planner'"):
        path.write_text(yaml.safe_dump(
            {'/arm1/planner': {'ros__parameters': {'controller': {'rate_hz': 1.0}}}}))
        check_ros_arguments(argv, 'planner', NODE_PARAMS['planner'])


def test_ros_arguments_reads_only_the_ros_args_parts():
    """Options outside ``--ros-args ... --`` and remaps of another node do not count."""
    ros = ros_arguments(['prog', '--params-file', 'a.yaml', '--ros-args', '--log-level',
                         'info', '--params-file', 'b.yaml', '-p', 'planner:robot.m1:=2.0',
                         '-r', 'plant:__ns:=/x', '-r', '__node:=arm', '--', '--params-file',
                         'c.yaml'], 'planner')
    assert ros.params_files == ('b.yaml',)
    assert ros.parameters == (('planner', 'robot.m1'),)
    assert ros.remaps == {'__node': 'arm'}


def test_ros_node_parameters_are_known():
    """``use_sim_time`` and QoS overrides are rclpy's own: allowed in every section."""
    assert is_ros_parameter('use_sim_time')
    assert is_ros_parameter('qos_overrides./diagnostics.publisher.depth')
    assert not is_ros_parameter('use_sim_tme')


def test_load_planner_config_refuses_an_unknown_key(tmp_path):
    """The core loader (xr-plan, xr-demo) refuses what the nodes refuse."""
    path = bad_file(tmp_path, 'unknown_key')
    with pytest.raises(ValueError, match="unknown parameter 'robot.m9'"):
        load_planner_config(path)


@pytest.mark.parametrize('name, factory', [('planner', PlannerNode),
                                           ('controller', ControllerNode),
                                           ('plant', PlantNode)])
def test_node_params_is_what_each_node_declares(ros_isolation, ros_context, name, factory):
    """The table the file check uses is each node's declared parameters, no more, no less."""
    node = make_node(ros_context, factory, unique_namespace('declared'),
                     {'planner.separate_process': False} if name == 'planner' else None)
    try:
        declared = {n for n in node._parameters if not is_ros_parameter(n)}
    finally:
        node.destroy_node()
    assert declared == set(spec_table(NODE_PARAMS[name]))


def test_xr_plan_checks_the_sections_of_every_node(capsys, tmp_path):
    """A typo in the controller's section fails xr-plan too; a foreign section is a warning."""
    path = tmp_path / 'params.yaml'
    path.write_text('/**/controller:\n  ros__parameters:\n    controller:\n      rate: 3.0\n')
    assert xr_plan(['--config', str(path)]) == EXIT_BAD_INPUT
    assert "did you mean 'controller.rate_hz'?" in capsys.readouterr().err
    path.write_text('/**/planer:\n  ros__parameters:\n    optimizer:\n      method: scan\n')
    assert xr_plan(['--config', str(path), '--T', '16.3']) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"xr-plan: warning: section '/**/planer' of {path} applies to none of the "
                   'nodes planner, controller, plant, visualizer']


@pytest.mark.parametrize('argv, reason', [
    (['--config', 'BAD'], "unknown parameter 'robot.m9'"),
    (['--set', 'plant.mass_scal=2.0'], "did you mean 'plant.mass_scale'?"),
    (['--set', 'robot.m1=-1'], 'robot.m1: -1.0 is below the minimum'),
], ids=['unknown_key_in_file', 'unknown_set_name', 'bad_set_value'])
def test_xr_demo_refuses_bad_input_before_starting_nodes(capsys, tmp_path, argv, reason):
    """``xr-demo``: exit 2 and one line (a bad file was a traceback), no node started."""
    from xr_planner_ros.demo import main as xr_demo
    argv = [str(bad_file(tmp_path, 'unknown_key')) if arg == 'BAD' else arg for arg in argv]
    assert xr_demo(argv) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('xr-demo: error:') and reason in lines[0]


def test_a_node_without_a_table_has_its_files_checked_for_form_only(tmp_path, capsys):
    """A node not in NODE_PARAMS (a new one): a broken file is refused, names are not checked."""
    assert start_arguments_valid('newcomer', ['newcomer', '--ros-args', '--params-file',
                                              str(bad_file(tmp_path, 'unknown_key'))])
    assert not start_arguments_valid('newcomer', ['newcomer', '--ros-args', '--params-file',
                                                  str(bad_file(tmp_path, 'empty'))])
    assert 'newcomer: invalid parameters: parameter file' in capsys.readouterr().err
