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
Where the planner node's plans are computed: in its own process, or inline.

A plan is pure NumPy work. Run on a thread of the node it holds the GIL
against the executor (every ``joint_states`` message is deserialised in
Python), which made a 12 ms plan take 150 ms in the node. A
:class:`ProcessSolver` keeps one child process (started with ``spawn``: the
node's DDS threads must not be forked) that builds the plan and its
reference table; the node only converts and publishes. Cancelling sets an
event the child's constraint checks test, so a cancel takes effect at the
child's next check. A child that dies is replaced at the next job, and the
job it was running fails with a clear error.

This module does not import rclpy, so that the child does not either.
"""

from dataclasses import dataclass
import multiprocessing
import signal
import threading

from ..core.planner import Planner

# How often the waiting thread looks at the cancel request [s].
POLL_S = 0.005
# How long a child may take to leave when asked [s].
STOP_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class Solved:
    """What one job produced: the plan and its reference table, or why there is none."""

    plan: object = None
    table: object = None
    error: str = ''


def solve(config, start, goal, cancel):
    """Plan one motion and tabulate its reference (a ValueError becomes the error)."""
    try:
        plan = Planner(config).plan(start, goal, cancel=cancel)
    except ValueError as exc:
        return Solved(error=str(exc))
    return Solved(plan=plan, table=plan.table() if plan.result.feasible else None)


class InlineSolver:
    """Plans on the calling thread."""

    def solve(self, config, start, goal, cancel):
        """Return the :class:`Solved` of one job."""
        return solve(config, start, goal, cancel)

    def close(self):
        """Nothing to release."""


class ProcessSolver:
    """
    Plans in a child process, one job at a time.

    :meth:`solve` is called from one thread at a time (a plan worker).
    """

    def __init__(self):
        self._context = multiprocessing.get_context('spawn')
        self._cancel = self._context.Event()
        self._lock = threading.Lock()
        self._process = None
        self._connection = None
        self._start()

    def _start(self):
        parent, child = self._context.Pipe()
        self._process = self._context.Process(target=_serve, args=(child, self._cancel),
                                              name='xr_planner_solver', daemon=True)
        self._process.start()
        child.close()
        self._connection = parent

    def solve(self, config, start, goal, cancel):
        """Return the :class:`Solved` of one job, computed in the child."""
        with self._lock:
            if not self._process.is_alive():
                self._start()
            self._cancel.clear()
            try:
                self._connection.send((config, start, goal))
                return self._wait(cancel)
            except (EOFError, OSError, BrokenPipeError) as exc:
                code = self._process.exitcode
                self._connection.close()
                self._process.join(timeout=STOP_TIMEOUT_S)
                return Solved(error=f'the planning process ended ({type(exc).__name__}, '
                                    f'exit code {code}); a new one serves the next goal')

    def _wait(self, cancel):
        """Wait for the child's answer, passing a cancel request on."""
        while not self._connection.poll(POLL_S):
            if cancel.is_set():
                self._cancel.set()
            if not self._process.is_alive() and not self._connection.poll():
                raise EOFError('no answer')
        return self._connection.recv()

    def close(self):
        """Stop the child (it ends by itself when the node's process ends, too)."""
        with self._lock:
            self._cancel.set()
            try:
                self._connection.send(None)
            except (OSError, BrokenPipeError):
                pass
            self._process.join(timeout=STOP_TIMEOUT_S)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=STOP_TIMEOUT_S)
            self._connection.close()


def _serve(connection, cancel):
    """Child process: answer jobs until told to stop or the node goes."""
    # Ctrl-C reaches the whole process group; the node decides when this ends.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            job = connection.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            answer = solve(*job, cancel)
        except Exception as exc:  # noqa: B902 - report any failure, keep serving
            answer = Solved(error=f'planning failed: {type(exc).__name__}: {exc}')
        connection.send(answer)
