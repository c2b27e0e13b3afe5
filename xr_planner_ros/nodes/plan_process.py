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
child's next check (the work of one check is bounded, see
``core/work_bound.py``); the child also stops a job when its parent has
gone. A child that does not answer within :data:`CANCEL_TIMEOUT_S` of a
cancel is killed and replaced, so a cancel always takes effect.

A watchdog guards the child: it beats a heartbeat every
:data:`HEARTBEAT_PERIOD_S` from a thread of its own; a child whose heartbeat
is older than the watchdog timeout (stopped, e.g. by SIGSTOP, or hung) is
killed and replaced, and the job it had fails with the reason. A child that
dies is replaced, and the job it was running fails with a clear error.

This module does not import rclpy. Under ``spawn`` the child imports the
node's main module again (rclpy with it, when that is the node's script),
but never initialises ROS.
"""

from dataclasses import dataclass
import multiprocessing
import signal
import threading
import time

from ..core.planner import Planner

# How often the waiting thread looks at the cancel request [s].
POLL_S = 0.005
# How long a child may take to leave when asked [s].
STOP_TIMEOUT_S = 5.0
# How long an idle child may take to leave at close before it is killed [s]
# (it holds nothing to flush; its interpreter teardown alone takes longer).
CLOSE_TIMEOUT_S = 0.1
# How long a child may take to answer a cancelled job before it is killed [s].
CANCEL_TIMEOUT_S = 0.5
# Period of the child's heartbeat [s].
HEARTBEAT_PERIOD_S = 0.1
# A child whose heartbeat is older than this is stalled [s].
WATCHDOG_TIMEOUT_S = 5.0
# Longest wait for a new child's first heartbeat (its imports) [s].
START_TIMEOUT_S = 60.0


@dataclass(frozen=True)
class Solved:
    """What one job produced: the plan and its reference table, or why there is none."""

    plan: object = None
    table: object = None
    error: str = ''


def solve(config, start, goal, cancel, moving=None):
    """Plan one motion (from a moving start if given) and tabulate it; a ValueError: the error."""
    try:
        plan = Planner(config).plan(start, goal, cancel=cancel, moving=moving)
    except ValueError as exc:
        return Solved(error=str(exc))
    return Solved(plan=plan, table=plan.table() if plan.result.feasible else None)


class InlineSolver:
    """Plans on the calling thread."""

    def solve(self, config, start, goal, cancel, moving=None):
        """Return the :class:`Solved` of one job."""
        return solve(config, start, goal, cancel, moving)

    def begin_close(self):
        """Nothing to release."""

    def close(self):
        """Nothing to release."""


class _Stalled(Exception):
    """The child does not answer: it is killed and replaced."""


class ProcessSolver:
    """
    Plans in a child process, one job at a time.

    :meth:`solve` is called from one thread at a time (a plan worker).

    Parameters
    ----------
    start_now : bool
        Start the child at once (its imports take about a second), or at
        the first job.
    watchdog_timeout_s : float
        Age of the child's heartbeat past which it is stalled.

    """

    def __init__(self, start_now=True, watchdog_timeout_s=WATCHDOG_TIMEOUT_S):
        self._context = multiprocessing.get_context('spawn')
        self._cancel = self._context.Event()
        self._lock = threading.Lock()
        self._watchdog_timeout_s = watchdog_timeout_s
        self._closing = False
        self._process = None
        self._connection = None
        self._heartbeat = None
        self._started_at = 0.0
        if start_now:
            self._start()

    @property
    def pid(self):
        """Process id of the current child (None before the first)."""
        return None if self._process is None else self._process.pid

    def _start(self):
        """Start a child; Ctrl-C stays blocked until it ignores it (no import tracebacks)."""
        parent, child = self._context.Pipe()
        self._heartbeat = self._context.RawValue('d', 0.0)
        self._started_at = time.monotonic()
        process = self._context.Process(target=_serve,
                                        args=(child, self._cancel, self._heartbeat),
                                        name='xr_planner_solver', daemon=True)
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        child.close()
        self._connection = parent
        # Set once started: a shutdown on another thread may kill it from now on.
        self._process = process

    def solve(self, config, start, goal, cancel, moving=None):
        """Return the :class:`Solved` of one job, computed in the child."""
        with self._lock:
            if self._process is None or not self._process.is_alive():
                self._start()
            self._cancel.clear()
            try:
                self._send((config, start, goal, moving))
                return self._wait(cancel)
            except _Stalled as exc:
                self._replace()
                return Solved(error=f'the planning process {exc}; it was killed and a new '
                                    'one serves the next goal')
            except (EOFError, OSError) as exc:
                self._connection.close()
                self._process.join(timeout=STOP_TIMEOUT_S)
                return Solved(error=f'the planning process ended ({type(exc).__name__}, '
                                    f'exit code {self._process.exitcode}); a new one serves '
                                    'the next goal')

    def _send(self, job):
        """Send a job; a child found dead (it died while idle) is replaced once."""
        try:
            self._connection.send(job)
        except OSError:
            self._connection.close()
            self._process.join(timeout=STOP_TIMEOUT_S)
            self._start()
            self._connection.send(job)

    def _wait(self, cancel):
        """Wait for the child's answer, passing a cancel request on, watching the child."""
        asked_at = None
        while not self._connection.poll(POLL_S):
            now = time.monotonic()
            if asked_at is None and (cancel.is_set() or self._closing):
                self._cancel.set()
                asked_at = now
            if asked_at is not None and now - asked_at > CANCEL_TIMEOUT_S:
                raise _Stalled(f'did not stop within {CANCEL_TIMEOUT_S} s of the cancel')
            if not self._process.is_alive() and not self._connection.poll():
                raise EOFError('no answer')
            self._watch(now)
        return self._connection.recv()

    def _watch(self, now):
        """Raise :class:`_Stalled` if the child's heartbeat is too old."""
        beat = self._heartbeat.value
        if beat == 0.0:
            if now - self._started_at > START_TIMEOUT_S:
                raise _Stalled(f'did not start within {START_TIMEOUT_S} s')
            return
        if now - beat > self._watchdog_timeout_s:
            raise _Stalled(f'stopped answering (no heartbeat for {now - beat:.1f} s, '
                           f'watchdog {self._watchdog_timeout_s} s)')

    def _replace(self):
        """Kill the current child and, unless closing, start a new one."""
        self._process.kill()
        self._process.join(timeout=STOP_TIMEOUT_S)
        self._connection.close()
        if not self._closing:
            self._start()

    def begin_close(self):
        """Start closing (returns at once): a job still running is ended by killing the child."""
        self._closing = True
        self._cancel.set()
        if self._lock.locked() and self._process is not None:
            # Shutdown: the job's answer is not wanted; its wait then fails at once.
            self._process.kill()

    def close(self):
        """Stop the child, killing it if it does not leave in time."""
        self.begin_close()
        if not self._lock.acquire(timeout=STOP_TIMEOUT_S):
            # A job is running and its child does not answer: end it; the
            # waiting job then fails and lets the lock go.
            if self._process is not None:
                self._process.kill()
            self._lock.acquire()
        try:
            if self._process is None:
                return
            try:
                self._connection.send(None)
            except OSError:
                pass
            self._process.join(timeout=CLOSE_TIMEOUT_S)
            if self._process.is_alive():
                self._process.kill()
                self._process.join(timeout=STOP_TIMEOUT_S)
            self._connection.close()
        finally:
            self._lock.release()


class _CancelOrOrphaned:
    """A cancel request that is also set once the parent process has gone."""

    def __init__(self, cancel):
        self._cancel = cancel
        self._parent = multiprocessing.parent_process()

    def is_set(self):
        """Whether the job should stop."""
        return self._cancel.is_set() or (self._parent is not None
                                         and not self._parent.is_alive())


def _beat(heartbeat):
    """Child's heartbeat thread: the time of its latest beat, for the parent's watchdog."""
    while True:
        heartbeat.value = time.monotonic()
        time.sleep(HEARTBEAT_PERIOD_S)


def _serve(connection, cancel, heartbeat):
    """Child process: answer jobs until told to stop or the node goes."""
    # Ctrl-C reaches the whole process group; the node decides when this ends.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    threading.Thread(target=_beat, args=(heartbeat,), name='heartbeat', daemon=True).start()
    stop = _CancelOrOrphaned(cancel)
    while True:
        try:
            job = connection.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        try:
            config, start, goal, moving = job
            answer = solve(config, start, goal, stop, moving)
        except Exception as exc:  # noqa: B902 - report any failure, keep serving
            answer = Solved(error=f'planning failed: {type(exc).__name__}: {exc}')
        try:
            connection.send(answer)
        except OSError:
            return
