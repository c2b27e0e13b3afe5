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
Smoke test of ``bench/bench_wall_time.py``: one short run prints the table.

The figures are the benchmark's business (a busy machine decides them); this
only checks that ``--quick`` runs one wall-time demo and prints the table,
in the session's ROS domain on loopback.
"""

import os
from pathlib import Path
import subprocess
import sys

from test_nodes_harness import assert_ros_isolated

BENCH = Path(__file__).resolve().parents[1] / 'bench' / 'bench_wall_time.py'
BENCH_TIMEOUT_S = 600.0
TABLE_HEADER = '| case | runs | pass |'


def test_quick_bench_prints_the_table(ros_isolation, tmp_path):
    """``--quick --cases fast``: exit 0, a per-run line and the table's fast row."""
    assert_ros_isolated(ros_isolation)
    run = subprocess.run([sys.executable, str(BENCH), '--quick', '--cases', 'fast',
                          '--domain-id', os.environ['ROS_DOMAIN_ID'], '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=BENCH_TIMEOUT_S,
                         env=dict(os.environ))
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert any(line.startswith('fast     #00 ') for line in lines), run.stdout
    assert TABLE_HEADER in run.stdout, run.stdout
    assert any(line.startswith('| fast | 1 | ') for line in lines), run.stdout
    assert (tmp_path / 'fast_00' / 'planner.log').exists()
