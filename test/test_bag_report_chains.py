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
``report`` on synthetic bags of the URDF chains and with replanning events (no ROS needed).

Each chain bag is a plan of its preset (``config/<name>.yaml``) with a known
offset of the measured passive axis, written by :class:`PlannedRun`.
"""

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.bag import record, report
from xr_planner_ros.bag.report import compute_report
from xr_planner_ros.bag.run_data import (ReportError, RobotSource, robot_from_config,
                                         robot_from_urdf)
from xr_planner_ros.bag.synthetic import PlannedRun, SyntheticEvent, SyntheticRun, write_bag

ROOT = Path(__file__).resolve().parents[1]
CHAINS = ('rrr', 'prr', 'rpr')
CHAIN_JOINTS = ['q1', 'q2', 'theta']
EXACT = 1e-9
# The reference's quintic interpolation between the plan's samples, mapped to the axis.
INTERPOLATION_TOL = 1e-6
PLOT_FILES = {'tracking.png', 'tracking_error.png', 'forces.png', 'path.png'}
PNG_MAGIC = b'\x89PNG'
EVENTS = (SyntheticEvent(0.5, 'splice', 'new goal', (1.0, 1.5, 0.3)),
          SyntheticEvent(1.0, 'splice_refused', 'infeasible from the switch state'),
          SyntheticEvent(1.2, 'splice', 'new goal'),
          SyntheticEvent(1.6, 'recovery', 'tracking error 0.2 m > 0.05 m'),
          SyntheticEvent(2.2, 'recovery_failed', 'no feasible plan'))
EXPECTED_COUNTS = {'splice': 2, 'splice_refused': 1, 'recovery': 1, 'recovery_failed': 1}


def urdf_text(name):
    """Return the preset's URDF text."""
    return (ROOT / 'urdf' / f'{name}.urdf').read_text(encoding='utf-8')


@pytest.fixture(scope='module')
def runs():
    """One planned run per chain preset, carrying its URDF and the events."""
    return {name: PlannedRun.from_config(ROOT / 'config' / f'{name}.yaml',
                                         robot_description=urdf_text(name), events=EVENTS)
            for name in CHAINS}


@pytest.fixture(scope='module')
def bags(runs, tmp_path_factory):
    """Write the bag of each run, with /robot_description, and one without it."""
    folder = tmp_path_factory.mktemp('chains')
    paths = {}
    for name, run in runs.items():
        paths[name] = folder / name
        write_bag(paths[name], run)
    bare = PlannedRun(runs['rrr'].plan, table=runs['rrr'].table)
    paths['rrr_bare'] = folder / 'rrr_bare'
    write_bag(paths['rrr_bare'], bare)
    return paths


@pytest.mark.parametrize('name', CHAINS)
def test_chain_report_measures_at_the_passive_axis(runs, bags, name):
    """A chain bag: robot from the bag, its joints, known errors, one peak per active joint."""
    run = runs[name]
    result = compute_report(bags[name])
    offset = math.hypot(*run.position_offset)
    assert result['robot'] == name and result['robot_source'] == RobotSource.BAG.value
    assert result['joint_names'] == CHAIN_JOINTS
    assert result['effort_names'] == CHAIN_JOINTS[:2]
    assert result['final_position_error_m'] == pytest.approx(offset, abs=EXACT)
    assert result['final_angle_error_rad'] == pytest.approx(run.angle_offset, abs=EXACT)
    assert result['max_tracking_error_m'] == pytest.approx(offset, abs=INTERPOLATION_TOL)
    assert result['max_tracking_angle_error_rad'] == pytest.approx(run.angle_offset,
                                                                   abs=INTERPOLATION_TOL)
    goal = np.array(result['goal']) - run.goal
    assert np.remainder(goal + math.pi, 2 * math.pi) - math.pi == pytest.approx(0.0, abs=EXACT)
    assert result['controller_rate_hz'] == pytest.approx(run.command_rate_hz, rel=1e-6)
    peaks = np.abs(run.table.forces).max(axis=0)
    assert result['effort_peaks'] == pytest.approx(peaks, rel=1e-2)
    limits = [joint.effort for joint in run.robot.description.joints[:2]]
    assert result['effort_limits'] == pytest.approx(limits)
    assert result['replan_events'] == EXPECTED_COUNTS


@pytest.mark.parametrize('name', CHAINS)
def test_chain_report_draws_its_figures(bags, name, tmp_path, capsys):
    """``report --json --plot`` on a chain bag: JSON and the four PNG figures."""
    plots = tmp_path / 'plots'
    assert report.main([str(bags[name]), '--json', '--plot', str(plots)]) == 0
    assert json.loads(capsys.readouterr().out)['robot'] == name
    assert {path.name for path in plots.iterdir()} == PLOT_FILES
    for path in plots.iterdir():
        assert path.read_bytes().startswith(PNG_MAGIC)


def test_chain_bag_without_a_robot_is_refused_with_the_reason(bags, capsys):
    """No /robot_description and joints other than x, y, theta: exit 1 naming --urdf."""
    assert report.main([str(bags['rrr_bare'])]) == 1
    error = capsys.readouterr().err.strip()
    assert error.startswith('report: error:') and '--urdf' in error and 'q1' in error
    assert len(error.splitlines()) == 1


def test_robot_from_urdf_or_config_options(runs, bags, capsys):
    """The bare rrr bag with --urdf and with --config: the same errors, the robot's source."""
    offset = math.hypot(*runs['rrr'].position_offset)
    by_urdf = compute_report(bags['rrr_bare'], robot=robot_from_urdf(ROOT / 'urdf' / 'rrr.urdf'))
    assert by_urdf['robot_source'] == RobotSource.URDF.value
    assert by_urdf['final_position_error_m'] == pytest.approx(offset, abs=EXACT)
    assert report.main([str(bags['rrr_bare']), '--config', str(ROOT / 'config' / 'rrr.yaml'),
                        '--json']) == 0
    by_config = json.loads(capsys.readouterr().out)
    assert by_config['robot_source'] == RobotSource.CONFIG.value
    assert by_config['final_position_error_m'] == pytest.approx(offset, abs=EXACT)
    assert by_config['replan_topic_recorded'] is False


def test_wrong_robot_is_refused_with_the_reason(bags):
    """An rrr bag read with the PPR's URDF: its joints are not there."""
    with pytest.raises(ReportError, match="no joint 'x'"):
        compute_report(bags['rrr'], robot=robot_from_urdf(ROOT / 'urdf' / 'ppr.urdf'))


class ThreeEffortRun(PlannedRun):
    """A run whose commands carry one effort too many."""

    def command_message(self, types, start_ns, offset_s):
        """Append a third effort."""
        message = super().command_message(types, start_ns, offset_s)
        message.data = np.append(message.data, 0.0)
        return message


def test_wrong_effort_count_is_refused_with_the_reason(runs, tmp_path):
    """Commands of three efforts for a two-actuator chain: the counts in the error."""
    path = tmp_path / 'three'
    write_bag(path, ThreeEffortRun(runs['rpr'].plan, table=runs['rpr'].table,
                                   robot_description=urdf_text('rpr')))
    with pytest.raises(ReportError, match='carries 3 efforts.*2 active joints'):
        compute_report(path)


def test_a_ppr_config_gives_its_force_limit(tmp_path):
    """A PPR bag with --config config/ppr.yaml: the PPR of the file, limits.force."""
    path = tmp_path / 'ppr'
    write_bag(path, SyntheticRun())
    result = compute_report(path, robot=robot_from_config(ROOT / 'config' / 'ppr.yaml'))
    assert result['robot'] == 'ppr' and result['force_limit_n'] == 60.0
    assert result['robot_source'] == RobotSource.CONFIG.value


def test_a_ppr_bag_with_its_urdf_reports_as_without(tmp_path):
    """The PPR's URDF on /robot_description: the same errors and peaks as the default PPR."""
    plain, described = tmp_path / 'plain', tmp_path / 'described'
    write_bag(plain, SyntheticRun())
    write_bag(described, SyntheticRun(robot_description=urdf_text('ppr')))
    without, with_urdf = compute_report(plain), compute_report(described)
    assert with_urdf['robot_source'] == RobotSource.BAG.value
    assert without['robot_source'] == RobotSource.PPR_DEFAULT.value
    for key in ('final_position_error_m', 'final_angle_error_rad', 'max_tracking_error_m',
                'max_tracking_angle_error_rad', 'force_peak_n', 'force_limit_n'):
        assert with_urdf[key] == pytest.approx(without[key], abs=EXACT), key


def test_replan_events_are_counted_timed_and_printed(tmp_path, capsys):
    """Events on planner/replan_events: counts per kind, their times, the summary line."""
    path = tmp_path / 'events'
    write_bag(path, SyntheticRun(events=EVENTS), namespace='arm')
    result = compute_report(path)
    assert result['replan_events'] == EXPECTED_COUNTS
    assert result['replan_topic_recorded'] is True
    assert [item['time_s'] for item in result['replan_event_log']] == pytest.approx(
        [event.offset_s for event in EVENTS], abs=EXACT)
    assert [item['message'] for item in result['replan_event_log']] == [
        event.message for event in EVENTS]
    assert report.main([str(path), '--plot', str(tmp_path / 'plots')]) == 0
    text = capsys.readouterr().out
    assert 'replanning: splice 2, splice refused 1, recovery 1, recovery failed 1' in text
    assert {item.name for item in (tmp_path / 'plots').iterdir()} == PLOT_FILES


def test_a_bag_without_events_says_so(tmp_path):
    """No planner/replan_events topic: zero counts and the note in the summary."""
    path = tmp_path / 'quiet'
    write_bag(path, SyntheticRun())
    result = compute_report(path)
    assert set(result['replan_events'].values()) == {0}
    assert 'no planner/replan_events in the bag' in report.format_report(result)


def test_recorder_records_the_events_and_the_robot_by_default():
    """The recorder's default topics include the replanning events and robot_description."""
    assert 'planner/replan_events' in record.DEFAULT_TOPICS
    assert 'robot_description' in record.DEFAULT_TOPICS


def _bag_imports(path):
    """Modules of ``xr_planner_ros.bag`` that a module there imports (relative imports)."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                found.add(node.module.split('.')[0])
            else:
                found.update(alias.name for alias in node.names)
    return found


def test_bag_package_has_no_import_circle():
    """The imports inside xr_planner_ros/bag form no cycle (report -> figures -> run data)."""
    folder = ROOT / 'xr_planner_ros' / 'bag'
    graph = {path.stem: _bag_imports(path) for path in folder.glob('*.py')}

    def reaches(start, target, seen=()):
        return any(item == target or (item not in seen and reaches(item, target,
                                                                   seen + (item,)))
                   for item in graph.get(start, ()))

    assert [name for name in graph if reaches(name, name)] == []
    assert 'report' not in graph['run_figures'] and 'report' not in graph['run_data']


def test_a_bad_robot_description_is_refused_with_the_reason(tmp_path, capsys):
    """A /robot_description that is no URDF chain: exit 1 saying where the robot came from."""
    path = tmp_path / 'bad_urdf'
    write_bag(path, SyntheticRun(robot_description='<robot name="broken"/>'))
    assert report.main([str(path)]) == 1
    error = capsys.readouterr().err.strip()
    assert error.startswith("report: error: robot from the bag's /robot_description")
    assert len(error.splitlines()) == 1
