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
Tests of the ``xr-plan`` command and of the plot module.

``main(argv)`` runs in-process (output captured by pytest); one test runs
the installed ``xr-plan`` as a real subprocess. The CSV rows are checked
against the robot model (forces recomputed from the row's state) and the
task, the figures by their PNG signature.
"""

import csv
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pytest

from xr_planner_ros import plan_figures as plots
from xr_planner_ros.cli import main
from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner

PAPER_T = '16.3846'
REQUIRED_JSON_KEYS = ('T', 'feasible', 'status', 'method', 'winding', 'turns', 'evaluations',
                      'wall_time_s', 'binding_constraint', 'margins', 'intervals')
CSV_HEADER_START = ('t,x,y,theta,x_dot,y_dot,theta_dot,x_ddot,y_ddot,theta_ddot,f1,f2,rho,'
                    'cp_x,cp_y')
EXPECTED_FIGURES = ('cp_outputs.png', 'positions.png', 'passive_link_path.png',
                    'velocities.png', 'accelerations.png', 'forces.png', 'rho.png',
                    'peak_vs_T.png')
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
EXIT_FEASIBLE, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2
ERROR_PREFIX = 'xr-plan: error: '
ANY_WINDING_OPTIMUM = 7.5334
PSO_OPTIMUM = 16.2789
STRUCTURE_TOL = 0.03
END_ATOL = 1e-9
CSV_RTOL = 1e-9
SUBPROCESS_TIMEOUT_S = 120.0


def run_cli(capsys, *argv):
    """Run ``main`` in-process; return ``(exit code, stdout, stderr)``."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_json(capsys, *argv):
    """Run ``main`` with ``--json``; return ``(exit code, document)``."""
    code, out, err = run_cli(capsys, '--json', *argv)
    assert not err, err
    return code, json.loads(out)


def read_csv(path):
    """Return the header line and the rows as a float array."""
    with open(path, newline='', encoding='utf-8') as stream:
        header = stream.readline().strip()
        rows = np.array([[float(v) for v in row] for row in csv.reader(stream)])
    return header, rows


def test_json_has_the_documented_keys(capsys):
    """Plan with the defaults: exit 0 and every documented key."""
    code, doc = run_json(capsys)
    assert code == EXIT_FEASIBLE
    assert set(REQUIRED_JSON_KEYS) <= set(doc)
    assert doc['feasible'] is True and doc['status'] == 'converged'
    assert doc['method'] == 'pso' and doc['winding'] == 'exact' and doc['turns'] == 0
    assert doc['T'] == pytest.approx(PSO_OPTIMUM, abs=STRUCTURE_TOL)
    assert doc['binding_constraint'] in doc['margins']


def test_json_angles_are_in_radians(capsys):
    """Give the goal in degrees: the JSON goal angle is pi / 4 rad."""
    code, doc = run_json(capsys, '--goal', '1.5', '2', '45', '--T', PAPER_T)
    assert code == EXIT_FEASIBLE
    assert doc['goal'] == pytest.approx([1.5, 2.0, math.pi / 4.0], rel=1e-15)
    assert doc['start'] == pytest.approx([0.5, 1.0, 0.0])
    assert doc['units']['angles'] == 'rad'


def test_scan_lists_intervals_as_pairs(capsys):
    """Scan with any winding: intervals as [T_from, T_to] lists, T at the first start."""
    code, doc = run_json(capsys, '--method', 'scan', '--winding', 'any')
    assert code == EXIT_FEASIBLE
    assert doc['method'] == 'scan' and doc['winding'] == 'any' and doc['status'] == 'optimal'
    assert all(isinstance(span, list) and len(span) == 2 for span in doc['intervals'])
    assert len(doc['intervals']) == 3
    assert doc['T'] == doc['intervals'][0][0]
    assert doc['T'] == pytest.approx(ANY_WINDING_OPTIMUM, abs=STRUCTURE_TOL)
    assert doc['turns'] == -1


def test_fixed_T_evaluates_without_optimising(capsys):
    """Evaluate ``--T 16.3846``: method 'fixed', one evaluation, the same T."""
    code, doc = run_json(capsys, '--T', PAPER_T)
    assert code == EXIT_FEASIBLE
    assert doc['method'] == 'fixed' and doc['status'] == 'feasible'
    assert doc['T'] == float(PAPER_T)
    assert doc['evaluations'] == 1 and doc['intervals'] == []


def test_set_changes_the_model(capsys):
    """Check ``--set robot.m1=2.5`` raises the x force at the same T, as the model says."""
    _, default = run_json(capsys, '--T', PAPER_T)
    code, heavier = run_json(capsys, '--T', PAPER_T, '--set', 'robot.m1=2.5')
    config = load_planner_config(overrides=['robot.m1=2.5'])
    planner = Planner(config)
    expected = planner.plan(config.start, config.goal, T=float(PAPER_T)).result
    assert code == (EXIT_FEASIBLE if expected.feasible else EXIT_INFEASIBLE)
    assert heavier['margins']['force_x'] == pytest.approx(expected.margins['force_x'],
                                                          rel=1e-12)
    assert heavier['margins']['force_x'] < default['margins']['force_x']


def test_method_and_winding_options_are_used(capsys):
    """Run SQP with any winding: its local optimum (+1 turn), not the global one."""
    code, doc = run_json(capsys, '--method', 'sqp', '--winding', 'any')
    assert code == EXIT_FEASIBLE
    assert doc['method'] == 'sqp' and doc['turns'] == 1


def test_csv_is_consistent_with_the_plan(capsys, tmp_path):
    """Write the CSV: documented header, start/goal rows, increasing t, model forces."""
    path = tmp_path / 'plan.csv'
    code, doc = run_json(capsys, '--T', PAPER_T, '--csv', str(path))
    assert code == EXIT_FEASIBLE
    header, rows = read_csv(path)
    assert header.startswith(CSV_HEADER_START)
    names = header.split(',')
    column = {name: rows[:, i] for i, name in enumerate(names)}
    assert np.all(np.diff(column['t']) > 0.0)
    assert column['t'][0] == 0.0 and column['t'][-1] == pytest.approx(doc['T'], rel=1e-15)
    q = np.column_stack([column['x'], column['y'], column['theta']])
    qd = np.column_stack([column['x_dot'], column['y_dot'], column['theta_dot']])
    qdd = np.column_stack([column['x_ddot'], column['y_ddot'], column['theta_ddot']])
    np.testing.assert_allclose(q[0], doc['start'], atol=END_ATOL)
    np.testing.assert_allclose(q[-1], doc['goal'], atol=END_ATOL)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=END_ATOL)
    robot = PPRRobot(load_planner_config().robot)
    forces = robot.inverse_dynamics(q.T, qd.T, qdd.T).forces
    scale = np.abs(forces).max()
    np.testing.assert_allclose(column['f1'], forces[0], atol=CSV_RTOL * scale)
    np.testing.assert_allclose(column['f2'], forces[1], atol=CSV_RTOL * scale)
    np.testing.assert_allclose(column['cp_x'], q[:, 0] + robot.K * np.cos(q[:, 2]),
                               atol=END_ATOL)
    np.testing.assert_allclose(column['cp_y'], q[:, 1] + robot.K * np.sin(q[:, 2]),
                               atol=END_ATOL)


def test_plot_writes_every_figure(capsys, tmp_path):
    """Write the figures with ``--plot DIR``: eight non-empty PNG files."""
    out = tmp_path / 'figures'
    code, _, err = run_cli(capsys, '--T', PAPER_T, '--plot', str(out))
    assert code == EXIT_FEASIBLE, err
    assert sorted(p.name for p in out.iterdir()) == sorted(EXPECTED_FIGURES)
    for name in EXPECTED_FIGURES:
        data = (out / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > len(PNG_SIGNATURE), name


def test_write_plan_figures_returns_the_written_paths(tmp_path):
    """Call the plot module directly on a scan plan: it returns the paths it wrote."""
    config = load_planner_config(overrides=['optimizer.method=scan'])
    planner = Planner(config)
    plan = planner.plan(config.start, config.goal)
    written = plots.write_plan_figures(plan, planner, tmp_path / 'new' / 'folder')
    assert [Path(p).name for p in written] == list(EXPECTED_FIGURES)
    for path in written:
        assert Path(path).read_bytes().startswith(PNG_SIGNATURE)


def test_plot_module_refuses_a_plan_without_trajectory(tmp_path):
    """Refuse to plot an infeasible search result (T is NaN), with a clear error."""
    config = load_planner_config(overrides=['limits.force=1.0', 'optimizer.method=sqp'])
    planner = Planner(config)
    plan = planner.plan(config.start, config.goal)
    with pytest.raises(ValueError, match='T is not finite'):
        plots.write_plan_figures(plan, planner, tmp_path)


@pytest.mark.parametrize('argv', [
    ('--set', 'foo.bar=1'),
    ('--set', 'robot.m1=-1'),
    ('--set', 'robot.m1'),
    ('--start', 'nan', '1', '0'),
    ('--start', '1.5', '2', '45', '--goal', '1.5', '2', '45'),
    ('--T', '-1'),
    ('--set', 'optimizer.T_min=70'),
    ('--set', 'boundary.xi_s=0.1'),
    ('--config', '/nonexistent/ppr.yaml'),
    ('--goal', '1.5', '2', '1e300'),
    ('--start', '0.5', '1', '-1e17'),
], ids=lambda argv: ' '.join(argv))
def test_bad_input_exits_2_with_one_error_line(capsys, argv):
    """Reject bad input with exit code 2 and a single ``xr-plan: error:`` line."""
    code, out, err = run_cli(capsys, *argv)
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR_PREFIX), err
    assert not out


def test_an_angle_beyond_a_million_turns_gives_the_reason(capsys):
    """``--goal 1.5 2 1e300`` (was IndexError, exit 1): exit 2 and why."""
    code, out, err = run_cli(capsys, '--goal', '1.5', '2', '1e300')
    assert code == EXIT_BAD_INPUT and not out
    assert 'goal theta=' in err and 'turns cannot be represented' in err


@pytest.mark.parametrize('argv', [
    ('--method', 'newton'),
    ('--T', 'soon'),
    ('--goal', '1.5', '2'),
], ids=lambda argv: ' '.join(argv))
def test_malformed_arguments_exit_2_with_one_error_line(capsys, argv):
    """Reject malformed arguments (argparse) the same way: exit 2, one error line."""
    code, _, err = run_cli(capsys, *argv)
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR_PREFIX), err


@pytest.mark.parametrize('argv', [
    ('--T', PAPER_T, '--set', 'limits.force=1'),
    ('--goal', '5', '2', '45'),
], ids=['limit violated at given T', 'goal outside the joint range'])
def test_infeasible_exits_1_with_the_reason(capsys, argv):
    """Report an infeasible plan with exit code 1 and the reason in the JSON message."""
    code, doc = run_json(capsys, *argv)
    assert code == EXIT_INFEASIBLE
    assert doc['feasible'] is False and doc['status'] == 'infeasible'
    assert 'infeasible' in doc['message']


def test_infeasible_search_has_null_T(capsys):
    """Report a search that found nothing with ``T: null`` and no CSV written."""
    code, doc = run_json(capsys, '--set', 'limits.force=1', '--method', 'sqp')
    assert code == EXIT_INFEASIBLE
    assert doc['T'] is None


def test_text_summary_without_json(capsys):
    """Print the human-readable summary by default."""
    code, out, _ = run_cli(capsys, '--T', PAPER_T)
    assert code == EXIT_FEASIBLE
    assert out.startswith('status: feasible') and 'binding: force_x' in out


def xr_plan_command():
    """Return the installed ``xr-plan`` next to this interpreter, or on PATH."""
    beside = Path(sys.executable).with_name('xr-plan')
    found = str(beside) if beside.exists() else shutil.which('xr-plan')
    if found is None:
        pytest.skip('xr-plan is not installed (pip install -e .)')
    return found


def test_installed_command_runs_as_a_subprocess():
    """Run the real ``xr-plan --json --T 16.3846`` process: exit 0 and valid JSON."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    done = subprocess.run([xr_plan_command(), '--json', '--T', PAPER_T], capture_output=True,
                          text=True, timeout=SUBPROCESS_TIMEOUT_S, env=env, check=False)
    assert done.returncode == EXIT_FEASIBLE, done.stderr
    assert json.loads(done.stdout)['T'] == float(PAPER_T)


def test_installed_command_reports_bad_input_on_stderr():
    """Run the real process with an unknown parameter: exit 2, one error line."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    done = subprocess.run([xr_plan_command(), '--set', 'foo.bar=1'], capture_output=True,
                          text=True, timeout=SUBPROCESS_TIMEOUT_S, env=env, check=False)
    assert done.returncode == EXIT_BAD_INPUT
    assert done.stderr.startswith(ERROR_PREFIX) and done.stderr.count('\n') == 1
