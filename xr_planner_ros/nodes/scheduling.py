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
Real-time scheduling of a loop node's threads (``<node>.thread_priority``).

As ros2_control's ``controller_manager`` does with its ``thread_priority``,
a node of the loop may run under Linux's ``SCHED_FIFO`` policy, so that a
busy machine's other processes (at normal priority) cannot delay its steps.
Every thread of the process gets the policy: the spinning thread, the DDS
threads that receive the messages and those started later (they inherit
it); a child process does not (``SCHED_RESET_ON_FORK``). The node's entry
point applies it (:func:`~xr_planner_ros.nodes.runner.spin_node`), in wall
time only: a lockstep run is on simulated time, and a node built inside
another process (a test, a composition) leaves that process alone.
Without the privilege (root, ``CAP_SYS_NICE`` or an ``rtprio`` limit in
``/etc/security/limits.conf``) the request is refused, and the node goes
on at normal priority with a warning that says why. Linux keeps 5 %
of each second for normal processes (``sched_rt_runtime_us``), so a
real-time thread that never blocks cannot lock the machine up.
"""

import argparse
from dataclasses import dataclass
import os

from ..core.parameter_table import MAX_THREAD_PRIORITY

# /proc folder of the threads of this process.
TASKS_DIR = '/proc/self/task'


@dataclass(frozen=True)
class SchedulingResult:
    """
    What became of a thread-priority request.

    Attributes
    ----------
    priority : int
        The ``SCHED_FIFO`` priority asked for (0: normal scheduling).
    threads : int
        Threads that got it.
    refusal : str or None
        Why it was refused (None: granted, or not asked for).

    """

    priority: int
    threads: int = 0
    refusal: str = None

    @property
    def message(self):
        """Return the log line of this result (None when nothing was asked for)."""
        if self.priority == 0:
            return None
        if self.refusal is not None:
            return (f'thread_priority {self.priority} refused ({self.refusal}): running at '
                    'normal priority; see docs/wall_time.md for the privilege it needs')
        return f'running {self.threads} threads under SCHED_FIFO at priority {self.priority}'


def loop_thread_priority(settings):
    """Return the priority a loop node's settings ask for: 0 in lockstep (simulated time)."""
    return 0 if settings.lockstep else settings.thread_priority


def set_thread_priority(priority, scheduler=os.sched_setscheduler, tasks_dir=TASKS_DIR):
    """
    Put every thread of this process under ``SCHED_FIFO`` at ``priority``.

    Parameters
    ----------
    priority : int
        1-99; 0 leaves the scheduling as it is.
    scheduler : callable, optional
        ``(tid, policy, param)``, :func:`os.sched_setscheduler` (a test's stand-in).
    tasks_dir : str, optional
        Folder listing the thread ids of the process.

    Returns
    -------
    SchedulingResult
        The threads that got the policy, or the reason of a refusal.

    """
    if priority == 0:
        return SchedulingResult(priority)
    param = os.sched_param(priority)
    granted = 0
    for tid in sorted(int(name) for name in os.listdir(tasks_dir)):
        try:
            scheduler(tid, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, param)
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except OSError as exc:
            return SchedulingResult(priority, granted, exc.strerror or str(exc))
        granted += 1
    return SchedulingResult(priority, granted)


def apply_thread_priority(node, priority):
    """Set ``priority`` for the threads of ``node``'s process and log the outcome; return it."""
    result = set_thread_priority(priority)
    if result.refusal is not None:
        node.get_logger().warn(result.message)
    elif result.message is not None:
        node.get_logger().info(result.message)
    return result


def priority_argument(text):
    """Parse a command-line thread priority: an integer from 0 to :data:`MAX_THREAD_PRIORITY`."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_THREAD_PRIORITY:
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a thread priority: an integer from 0 (normal scheduling) to '
            f'{MAX_THREAD_PRIORITY}')
    return value
