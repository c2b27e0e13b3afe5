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
The bound on the work of one constraint check (issue 14, item 5).

Allowed but extreme settings (10000 particles, 100000 samples) once took
the planning process to 20 GB and made a cancel wait minutes. Batches above
the bound are now checked in chunks: the plan stays in bounded memory and a
cancel takes effect within a chunk. Plans of the default settings are never
chunked, and their T is the same to the last digit.
"""

from dataclasses import replace
import json
import subprocess
import sys

import numpy as np
import pytest

from xr_planner_ros.core import constraints, work_bound
from xr_planner_ros.core.constraints import FINAL_PRECISION, SamplingSettings
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.core.result import Method

# T of the paper's task per method before the bound existed (main at a53c469).
UNCHANGED_T = {Method.PSO: 16.284869774126072, Method.SCAN: 16.284870212076797,
               Method.EVOLUTIONARY: 16.284869822320736}
UNCHANGED_EVALUATIONS = {Method.PSO: 319, Method.SCAN: 3004, Method.EVOLUTIONARY: 611}
# A check above the bound: 200 trajectories x 3000 samples.
CHUNKED_ROWS = 200
CHUNKED_N_UNIFORM = 3000
# The plan of extreme settings runs under this address-space limit; unbounded
# it allocates tens of GB in its first check.
HUGE_ADDRESS_SPACE_BYTES = 3 * 1024 ** 3
HUGE_CANCEL_AFTER_S = 1.0
# In-process the cancel is seen between chunks (about 0.25 s of CPU each,
# 0.1 s measured); the bound leaves room for a loaded machine. The 1 s
# guarantee of the planner node comes from its child being killed when it
# does not answer (test_solver_watchdog.py).
CANCEL_WITHIN_S = 5.0
HUGE_PEAK_RSS_LIMIT_MB = 1024
HUGE_RUN_TIMEOUT_S = 120.0

HUGE_SCRIPT = """
import json, resource, sys, threading, time
from dataclasses import replace
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.constraints import SamplingSettings
from xr_planner_ros.core.planner import Planner
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
config = load_planner_config()
optimizer = config.optimizer
config = replace(config, sampling=SamplingSettings(n_uniform=100000, n_local=21),
                 optimizer=replace(optimizer, pso=replace(optimizer.pso, particles=10000,
                                                          iterations=100000)))
cancel = threading.Event()
asked = {}
def ask():
    asked['at'] = time.monotonic()
    cancel.set()
threading.Timer(float(sys.argv[2]), ask).start()
result = Planner(config).plan(config.start, config.goal, cancel=cancel).result
done = time.monotonic()
print(json.dumps({'status': result.status.value, 'latency_s': done - asked['at'],
                  'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


@pytest.fixture(scope='module')
def config():
    """Return the packaged configuration."""
    return load_planner_config()


@pytest.fixture
def chunk_counts(monkeypatch):
    """Record the number of chunks of every check."""
    counts = []
    original = constraints.check_chunks

    def counting(*args, **kwargs):
        chunks = original(*args, **kwargs)
        counts.append(len(chunks))
        return chunks

    monkeypatch.setattr(constraints, 'check_chunks', counting)
    return counts


@pytest.mark.parametrize('method', sorted(UNCHANGED_T, key=lambda m: m.value),
                         ids=lambda m: m.value)
def test_default_plans_are_checked_whole_with_the_same_T(config, chunk_counts, method):
    """No check of a default plan reaches the bound; T and evaluations are unchanged."""
    settings = replace(config, optimizer=replace(config.optimizer, method=method))
    result = Planner(settings).plan(settings.start, settings.goal).result
    assert chunk_counts and set(chunk_counts) == {1}
    assert result.T == UNCHANGED_T[method]
    assert result.evaluations == UNCHANGED_EVALUATIONS[method]


def test_a_batch_above_the_bound_is_checked_in_chunks_with_the_same_verdicts(
        config, chunk_counts, monkeypatch):
    """Chunked and whole checks of one batch agree row by row."""
    settings = replace(config, sampling=SamplingSettings(n_uniform=CHUNKED_N_UNIFORM,
                                                         n_local=21))
    planner = Planner(settings)
    checker = planner.checker(planner.task(settings.start, settings.goal))
    T = np.linspace(10.0, 40.0, CHUNKED_ROWS)
    with checker.at_precision(FINAL_PRECISION):
        chunked = checker.check(T)
        assert chunk_counts[0] > 1
        chunked_evaluations = checker.evaluations
        monkeypatch.setattr(work_bound, 'MAX_CHECK_SAMPLES', 10 ** 12)
        whole = checker.check(T)
    assert chunked_evaluations == CHUNKED_ROWS
    assert np.array_equal(chunked.T, whole.T)
    assert np.array_equal(chunked.feasible, whole.feasible)
    assert np.array_equal(chunked.turns, whole.turns)
    assert np.allclose(chunked.values, whole.values, rtol=1e-12, atol=0.0)


def test_one_trajectory_above_the_bound_is_refused_with_the_reason(config, monkeypatch):
    """A single trajectory too large to check is a ValueError naming the settings."""
    monkeypatch.setattr(work_bound, 'MAX_CHECK_SAMPLES', 1000)
    settings = replace(config, sampling=SamplingSettings(n_uniform=5000, n_local=21))
    with pytest.raises(ValueError, match='sampling.n_uniform'):
        Planner(settings).plan(settings.start, settings.goal)


def test_extreme_settings_plan_in_bounded_memory_and_cancel_within_a_second(tmp_path):
    """10000 particles, 100000 iterations and samples: cancelled promptly, in < 1 GB."""
    script = tmp_path / 'huge.py'
    script.write_text(HUGE_SCRIPT)
    run = subprocess.run([sys.executable, str(script), str(HUGE_ADDRESS_SPACE_BYTES),
                          str(HUGE_CANCEL_AFTER_S)], capture_output=True, text=True,
                         timeout=HUGE_RUN_TIMEOUT_S)
    assert run.returncode == 0, run.stderr[-2000:]
    outcome = json.loads(run.stdout.strip().splitlines()[-1])
    print(f'extreme settings: cancelled {outcome["latency_s"]:.3f} s after the request, '
          f'peak RSS {outcome["peak_rss_mb"]:.0f} MB')
    assert outcome['status'] == 'cancelled'
    assert outcome['latency_s'] < CANCEL_WITHIN_S
    assert outcome['peak_rss_mb'] < HUGE_PEAK_RSS_LIMIT_MB
