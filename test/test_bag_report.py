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

"""``report`` on synthetic bags with known errors, rates and force peaks (no ROS needed)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from rosbags.rosbag2 import Writer

from xr_planner_ros.bag import report
from xr_planner_ros.bag.report import compute_report
from xr_planner_ros.bag.run_data import hermite, ReferenceTrajectory, StateSeries, track
from xr_planner_ros.bag.storage import BagError, jazzy_typestore, StorageFormat
from xr_planner_ros.bag.synthetic import SyntheticRun, write_bag

RUN = SyntheticRun()
EXPECTED_POSITION_ERROR_M = math.hypot(*RUN.position_offset)
EXACT = 1e-9
PLOT_FILES = {'tracking.png', 'tracking_error.png', 'forces.png', 'path.png'}
PNG_MAGIC = b'\x89PNG'


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    """Write the default synthetic run once for the module; return its path and counts."""
    path = tmp_path_factory.mktemp('report') / 'run'
    counts = write_bag(path, RUN, StorageFormat.MCAP)
    return path, counts


@pytest.mark.parametrize('storage', list(StorageFormat), ids=lambda item: item.value)
def test_known_errors_rate_and_forces(tmp_path, storage):
    """Report a synthetic run: the known errors, rate, force peaks and counts."""
    path = tmp_path / 'run'
    counts = write_bag(path, RUN, storage)
    result = compute_report(path)
    assert result['final_position_error_m'] == pytest.approx(EXPECTED_POSITION_ERROR_M, abs=EXACT)
    assert result['final_angle_error_rad'] == pytest.approx(RUN.angle_offset, abs=EXACT)
    assert result['max_tracking_error_m'] == pytest.approx(EXPECTED_POSITION_ERROR_M, abs=EXACT)
    assert result['rms_tracking_error_m'] == pytest.approx(EXPECTED_POSITION_ERROR_M, abs=EXACT)
    assert result['max_tracking_angle_error_rad'] == pytest.approx(RUN.angle_offset, abs=EXACT)
    assert result['controller_rate_hz'] == pytest.approx(RUN.command_rate_hz, rel=1e-6)
    period_ms = 1000.0 / RUN.command_rate_hz
    for key in ('controller_period_p50_ms', 'controller_period_p99_ms',
                'controller_period_max_ms'):
        assert result[key] == pytest.approx(period_ms, rel=1e-6)
    assert result['force_peak_f1_n'] == pytest.approx(RUN.force_amplitude_n)
    assert result['force_peak_f2_n'] == pytest.approx(RUN.force_amplitude_n / 2)
    assert result['force_limit_exceeded'] is True
    assert result['message_counts'] == counts
    assert result['goal'] == pytest.approx(list(RUN.goal))


def test_force_limit_option(run_bag):
    """Raise the force limit above the peak: not exceeded."""
    result = compute_report(run_bag[0], force_limit_n=RUN.force_amplitude_n + 1)
    assert result['force_limit_exceeded'] is False
    assert result['force_samples_over_limit'] == 0


def test_cli_json_and_plots(run_bag, tmp_path, capsys):
    """Run ``report --json --plot``: valid JSON and the four PNG figures."""
    plots = tmp_path / 'plots'
    assert report.main([str(run_bag[0]), '--json', '--plot', str(plots)]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document['final_position_error_m'] == pytest.approx(EXPECTED_POSITION_ERROR_M)
    assert {path.name for path in plots.iterdir()} == PLOT_FILES
    for path in plots.iterdir():
        assert path.read_bytes().startswith(PNG_MAGIC)


def test_cli_text_output(run_bag, capsys):
    """Run ``report``: the text summary shows the final error and the rate."""
    assert report.main([str(run_bag[0])]) == 0
    text = capsys.readouterr().out
    assert 'final error: position 0.0500 m, angle 0.0100 rad' in text
    assert 'controller: 200.0 Hz' in text


def test_text_output_shows_a_small_final_error_and_by_how_much_a_limit_is_exceeded(run_bag):
    """6.4e-08 m is not printed as 0.0000 m; a 60.0035 N peak says 0.0035 N (0.0058 %)."""
    result = dict(compute_report(run_bag[0]), final_position_error_m=6.4e-08,
                  force_peak_n=60.0035, force_limit_n=60.0, force_limit_exceeded=True,
                  force_samples_over_limit=2)
    text = report.format_report(result)
    assert 'final error: position 6.4e-08 m' in text
    assert 'EXCEEDED by 0.0035 N (0.0058 %) in 2 samples' in text
    assert 'within limit' in report.format_report(dict(result, force_limit_exceeded=False))


def test_bag_without_joint_states_is_an_error(rosbag2_fixtures, capsys):
    """Report a bag without joint_states: exit 1 and a one-line error."""
    assert report.main([str(rosbag2_fixtures / 'mcap' / 'talker')]) == 1
    error = capsys.readouterr().err.strip()
    assert error.startswith('report: error:') and 'joint_states' in error
    assert len(error.splitlines()) == 1


def test_bag_without_reference_is_an_error(tmp_path):
    """Report a bag without reference: ReportError."""
    path = tmp_path / 'states_only'
    typestore = jazzy_typestore()
    with Writer(path, version=9) as writer:
        connection = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                           typestore=typestore)
        message = RUN.joint_state_message(typestore.types.__getitem__, 0, 0.0)
        writer.write(connection, 1, typestore.serialize_cdr(message, connection.msgtype))
    with pytest.raises(BagError, match='no reference'):
        compute_report(path)


def test_unreadable_bag_is_an_error(rosbag2_fixtures, capsys):
    """Report the wrong-format bag: exit 1 naming the format."""
    assert report.main([str(rosbag2_fixtures / 'sqlite3' / 'wrong_rmw_test')]) == 1
    assert 'wrong_format' in capsys.readouterr().err


def test_namespaced_topics_are_found_and_ambiguity_reported(tmp_path):
    """Report a namespaced run: found alone or by --namespace."""
    path = tmp_path / 'ns'
    write_bag(path, RUN, namespace='robot')
    assert compute_report(path)['final_angle_error_rad'] == pytest.approx(RUN.angle_offset)
    assert compute_report(path, namespace='/robot')['tracking_samples'] > 0
    with pytest.raises(BagError, match='no joint_states'):
        compute_report(path, namespace='other')


def test_reference_is_exact_on_a_quintic_with_accelerations():
    """Interpolate a quintic with rates and accelerations (core's SampledReference): exact."""
    times = np.array([0.0, 0.3, 1.0])
    quintic = np.array([[t**5 - 2 * t**3 + t] * 3 for t in times])
    rate = np.array([[5 * t**4 - 6 * t**2 + 1] * 3 for t in times])
    accel = np.array([[20 * t**3 - 12 * t] * 3 for t in times])
    query = np.linspace(0.0, 1.0, 41)
    expected = query**5 - 2 * query**3 + query
    reference = ReferenceTrajectory(0, times, quintic, rate, accel)
    sampled = reference.sample(np.rint(query * 1e9).astype(np.int64))
    assert sampled[:, 0] == pytest.approx(expected)


def test_a_reference_with_a_non_finite_value_is_an_error():
    """A NaN in a reference point: ReportError naming the cause, not a traceback."""
    times = np.array([0.0, 1.0])
    positions = np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 0.0]])
    reference = ReferenceTrajectory(0, times, positions, np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(BagError, match='cannot be interpolated.*non-finite'):
        reference.sample(np.array([500_000_000]))


def test_hermite_is_exact_on_a_cubic_and_linear_without_velocities():
    """Interpolate a cubic with rates: exact; without rates: linear."""
    times = np.array([0.0, 0.4, 1.0])
    cubic = np.array([[t**3 - t] for t in times])
    slope = np.array([[3 * t**2 - 1] for t in times])
    query = np.linspace(-0.5, 1.5, 41)
    clamped = np.clip(query, 0.0, 1.0)
    assert hermite(times, cubic, slope, query)[:, 0] == pytest.approx(clamped**3 - clamped)
    linear = hermite(times, cubic, None, np.array([0.2]))
    assert linear[0, 0] == pytest.approx(cubic[1, 0] / 2)


def test_tracking_uses_the_reference_active_at_each_stamp():
    """Pair states with references: the active one, none before the first."""
    first = ReferenceTrajectory(0, np.array([0.0, 1.0]), np.zeros((2, 3)), None)
    second = ReferenceTrajectory(2_000_000_000, np.array([0.0, 1.0]), np.ones((2, 3)), None)
    stamps = np.array([-1, 500_000_000, 2_500_000_000], dtype=np.int64)
    series = track([first, second], StateSeries(stamps, np.full((3, 3), 0.5), stamps))
    assert list(series.stamps_ns) == [500_000_000, 2_500_000_000]  # before any plan: ignored
    assert series.reference[:, 0] == pytest.approx([0.0, 1.0])


def test_report_module_does_not_import_rclpy():
    """Import the report, its reading, figure and synthetic modules: rclpy is not loaded."""
    code = ('import sys, xr_planner_ros.bag.report, xr_planner_ros.bag.synthetic, '
            'xr_planner_ros.bag.run_data, xr_planner_ros.bag.run_figures; '
            'sys.exit("rclpy" in sys.modules)')
    assert subprocess.run([sys.executable, '-c', code], check=False).returncode == 0
