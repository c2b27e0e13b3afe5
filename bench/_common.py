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
Helpers shared by ``bench_peers.py``, ``bench_batch.py`` and ``bench_scaling.py``.

Not a benchmark itself: the planner built from the packaged configuration,
a timer that wraps a callable, percentiles and log-log slopes, and the
``--json``/table output switch.
"""

import json
import time

import numpy as np

from xr_planner_ros.core import constraints
from xr_planner_ros.core.parameter_files import load_planner_config
from xr_planner_ros.core.planner import Planner
from xr_planner_ros.resources import default_config_path

PERCENTILES = (50, 90)


def default_config():
    """Return the packaged configuration (``config/ppr.yaml``), typed."""
    return load_planner_config(str(default_config_path()))


def default_planner(config=None):
    """Return a planner of ``config`` (the packaged configuration by default)."""
    return Planner(default_config() if config is None else config)


class TimedCall:
    """
    A callable that forwards to ``func`` and accumulates its calls and seconds.

    Attributes
    ----------
    calls : int
        Number of calls so far.
    seconds : float
        Wall time spent inside ``func`` so far [s].

    """

    def __init__(self, func):
        self.func = func
        self.calls = 0
        self.seconds = 0.0

    def __call__(self, *args, **kwargs):
        """Call ``func`` and add its wall time."""
        started = time.perf_counter()
        try:
            return self.func(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - started
            self.calls += 1


def time_checks(checker):
    """Route every ``checker.check`` call through a :class:`TimedCall`; return it."""
    timer = TimedCall(checker.check)
    checker.check = timer
    return timer


# Check precisions a benchmark can give an objective: "search" is what our
# swarm ranks with (a third of the even samples), "boundary" the verdict of
# the final check (what every returned T is confirmed with).
PRECISIONS = {'search': constraints.GLOBAL_SEARCH_PRECISION,
              'boundary': constraints.BOUNDARY_PRECISION}


def task_checker(planner, winding, precision='search'):
    """Checker of the configured task at the named precision (see ``PRECISIONS``)."""
    config = planner.config
    return planner.checker(planner.task(config.start, config.goal), winding,
                           precision=PRECISIONS[precision])


def median_p90_ms(seconds):
    """Median and p90 of wall times in seconds, in milliseconds."""
    median, p90 = np.percentile(1e3 * np.asarray(seconds, dtype=float), PERCENTILES)
    return float(median), float(p90)


def loglog_slope(x, y):
    """Exponent p of the least-squares fit ``y ~ c x^p``."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def output(args, payload, print_table):
    """Print ``payload`` as one JSON object with ``--json``, else as a table."""
    if args.json:
        print(json.dumps(payload, indent=2))
    else:
        print_table(payload)
