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

"""Loop-timing statistics (rate and period jitter)."""

from collections import deque
from dataclasses import dataclass

import numpy as np

DEFAULT_WINDOW = 5000


@dataclass(frozen=True)
class LoopSummary:
    """
    Rate and period percentiles of a loop.

    Attributes
    ----------
    count : int
        Periods in the window.
    rate_hz : float
        Mean rate over the window.
    period_p50_ms, period_p99_ms, period_max_ms : float
        Period percentiles [ms].

    """

    count: int
    rate_hz: float
    period_p50_ms: float
    period_p99_ms: float
    period_max_ms: float

    def as_dict(self, prefix=''):
        """Return a flat dict with optional key prefix."""
        return {f'{prefix}{k}': v for k, v in self.__dict__.items()}


def summarise_periods(periods_s):
    """Summarise loop periods given in seconds."""
    periods = np.asarray(periods_s, dtype=float)
    if periods.size == 0:
        nan = float('nan')
        return LoopSummary(0, nan, nan, nan, nan)
    ms = 1e3 * periods
    return LoopSummary(count=int(periods.size), rate_hz=float(1.0 / periods.mean()),
                       period_p50_ms=float(np.percentile(ms, 50)),
                       period_p99_ms=float(np.percentile(ms, 99)),
                       period_max_ms=float(ms.max()))


class LoopTimer:
    """Collects the periods between successive ticks of a loop."""

    def __init__(self, window=DEFAULT_WINDOW):
        self.periods = deque(maxlen=window)
        self.last_ns = None

    def tick(self, now_ns):
        """Record one loop iteration at ``now_ns``."""
        if self.last_ns is not None and now_ns > self.last_ns:
            self.periods.append((now_ns - self.last_ns) * 1e-9)
        self.last_ns = now_ns

    def summary(self):
        """Summary of the current window."""
        return summarise_periods(self.periods)


class RateLimiter:
    """
    Lets at most one event through per period, on the grid of the first one.

    Parameters
    ----------
    period_ns : int
        Shortest time between two events let through [ns].
    slack_ns : int
        An event this much before its grid point is let through: a loop's
        ticks come a little early or late, and the limiter keeps its rate
        rather than slipping one tick each time.

    """

    def __init__(self, period_ns, slack_ns=0):
        self.period_ns = int(period_ns)
        self.slack_ns = int(slack_ns)
        self.next_ns = None

    def due(self, now_ns):
        """Whether an event at ``now_ns`` goes through (and counts, if it does)."""
        if self.next_ns is not None and now_ns < self.next_ns - self.slack_ns:
            return False
        behind = self.next_ns is None or now_ns >= self.next_ns + self.period_ns
        self.next_ns = (now_ns if behind else self.next_ns) + self.period_ns
        return True
