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

"""Waiting for a condition in tests: never a fixed sleep, always a bound."""

import time

# How often a condition is polled [s].
POLL_PERIOD_S = 0.01


def wait_until(condition, timeout_s, what, poll_s=POLL_PERIOD_S):
    """
    Poll ``condition`` until it returns something true; return that value.

    Raises
    ------
    AssertionError
        If ``timeout_s`` passes first (the message says what was awaited).

    """
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s:g} s waiting for {what}')
        time.sleep(poll_s)
