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
The one start-up and shutdown path of every entry point of the package.

The nodes (``planner``, ``controller``, ``plant``) and the bag tools
(``record``, ``replay``) run inside a :class:`RosSession`:

- From the moment the session starts, SIGINT and SIGTERM are noted, never
  raised: no ``KeyboardInterrupt`` can strike in the middle of start-up or
  clean-up (a second Ctrl-C during ``destroy_node`` once ended a node with
  exit code -2). rclpy's own handler, installed by ``rclpy.init`` on top of
  this one, shuts the context down and wakes the executors, then passes the
  signal on to the note.
- A signal that arrives before ``rclpy.init`` has installed rclpy's handler
  is seen at the next step: the session then shuts down at once.
- An error rclpy raises because the context went down under a running step
  (creating a subscription, initialising a wait set, publishing, taking a
  message) ends the session as a normal shutdown: exit code 0, no traceback.
  Any other error, or one while no shutdown was asked for, still propagates.
- Clean-up first asks each node to cancel its pending work (a node that
  has any defines ``cancel_pending()``: the planner releases the GetPlan
  calls that wait), lets the executors finish the callbacks in flight
  (bounded by :data:`EXECUTOR_SHUTDOWN_TIMEOUT_S`), then destroys the nodes
  (newest first) and shuts rclpy down.
  Then both signals are ignored for the rest of the process: when Python
  finalises it restores the default handlers, and a SIGINT there (a launch's
  second Ctrl-C) ended the process with -2 after a clean shutdown.
"""

import signal
import sys
import traceback

import rclpy
from rclpy.exceptions import NotInitializedException, ParameterException
from rclpy.executors import ExternalShutdownException

from .declared_parameters import start_arguments_valid
from .lean_executor import LeanExecutor, TAKE_FRAME as LEAN_TAKE_FRAME
from .scheduling import apply_thread_priority

EXIT_OK = 0
EXIT_BAD_CONFIGURATION = 2
# What rclpy raises from a step whose context was shut down under it
# (RCLError and InvalidHandle are RuntimeErrors).
SHUTDOWN_ERRORS = (RuntimeError, NotInitializedException)
# The signals that end an entry point cleanly.
SHUTDOWN_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# The executor functions in whose frames a failed take of a message shows
# (rclpy's executor, and the package's own).
RCLPY_TAKE_FRAME = '_take_subscription'
TAKE_FRAMES = (RCLPY_TAKE_FRAME, LEAN_TAKE_FRAME)
# Dropped messages are logged at most this often [s].
DROPPED_LOG_PERIOD_S = 5.0
# Longest wait at shutdown for the callbacks in flight to return [s].
EXECUTOR_SHUTDOWN_TIMEOUT_S = 1.0


class ShutdownSignals:
    """
    SIGINT and SIGTERM handlers that note the signal and raise nothing.

    Python handlers run on the main thread between two bytecodes, wherever
    it is; this one only appends to a list, so it is safe at any point.
    """

    def __init__(self):
        self.received = []

    def install(self):
        """Replace the handlers of :data:`SHUTDOWN_SIGNALS`; return self."""
        for signum in SHUTDOWN_SIGNALS:
            signal.signal(signum, self._note)
        return self

    @property
    def requested(self):
        """Whether a shutdown signal has arrived."""
        return bool(self.received)

    def ignore(self):
        """Ignore :data:`SHUTDOWN_SIGNALS` from now on (the process is ending)."""
        for signum in SHUTDOWN_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)

    def _note(self, signum, frame):
        self.received.append(signum)


class RosSession:
    """
    ``rclpy.init`` on entry, clean shutdown on exit, whatever signal comes when.

    Use as ``with RosSession(args) as session:``; create nodes with
    :meth:`create_node` (or register them with :meth:`add`), spin with
    :meth:`spin`. Leaving the block destroys the nodes and shuts rclpy down;
    an exception caused by a shutdown (see :meth:`ended_by_shutdown`) is
    swallowed, so the code after the block runs and returns the exit code.

    Parameters
    ----------
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.

    """

    def __init__(self, args=None):
        self._args = args
        self.signals = ShutdownSignals()
        self._nodes = []
        self._executors = []
        self.interrupted = False

    def __enter__(self):
        self.signals.install()
        rclpy.init(args=self._args)
        if self.signals.requested:
            # The signal came before rclpy's handler was there to act on it.
            rclpy.try_shutdown()
        return self

    def __exit__(self, exc_type, exc, tb):
        swallowed = exc is not None and self.ended_by_shutdown(exc)
        self.interrupted = self.interrupted or swallowed or self.stopping
        try:
            self._stop_work()
            for node in reversed(self._nodes):
                node.destroy_node()
        finally:
            self._nodes.clear()
            rclpy.try_shutdown()
            self.signals.ignore()
        return swallowed

    def _stop_work(self):
        """Cancel the nodes' pending work, then let the executors' callbacks return."""
        for node in reversed(self._nodes):
            cancel_pending = getattr(node, 'cancel_pending', None)
            if cancel_pending is not None:
                cancel_pending()
        for executor in self._executors:
            executor.shutdown(timeout_sec=EXECUTOR_SHUTDOWN_TIMEOUT_S)
        self._executors.clear()

    @property
    def stopping(self):
        """Whether a shutdown was asked for (a signal, or the context went down)."""
        return self.signals.requested or not rclpy.ok()

    def ended_by_shutdown(self, exc):
        """Whether ``exc`` is how a step ends when the session is shut down under it."""
        if isinstance(exc, (KeyboardInterrupt, ExternalShutdownException)):
            return True
        return isinstance(exc, SHUTDOWN_ERRORS) and self.stopping

    def add(self, node):
        """Register ``node`` for destruction at the end of the session; return it."""
        if node is not None:
            self._nodes.append(node)
        return node

    def create_node(self, name, **kwargs):
        """Create a plain node that the session destroys at its end."""
        return self.add(rclpy.create_node(name, **kwargs))

    def spin(self, executor, node):
        """Spin ``executor`` (holding ``node``) until shutdown; the session shuts it down."""
        self._executors.append(executor)
        if not self.stopping:
            spin_dropping_bad_takes(executor, node)

    def spin_until(self, node, future):
        """Spin ``node`` until ``future`` completes or shutdown."""
        if not self.stopping:
            rclpy.spin_until_future_complete(node, future)


def spin_node(label, factory, args=None, threads=1):
    """
    Create a node, spin it until Ctrl-C, SIGTERM or shutdown, and clean up.

    A node with a ``thread_priority`` (the controller and the plant in wall
    time) puts the process's threads under ``SCHED_FIFO`` at that priority
    first (:func:`~xr_planner_ros.nodes.scheduling.apply_thread_priority`).

    Parameters
    ----------
    label : str
        Name used in the error message of an invalid configuration.
    factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    threads : int
        Executor threads (1: every callback in the spinning thread; more: a
        pool for the callbacks of a
        :class:`~xr_planner_ros.nodes.lean_executor.BlockingCallbackGroup`,
        see :class:`~xr_planner_ros.nodes.lean_executor.LeanExecutor`).

    Returns
    -------
    int
        Exit code: 0, or 2 when the node rejected its parameters.

    """
    if not start_arguments_valid(label, args):
        return EXIT_BAD_CONFIGURATION
    with RosSession(args) as session:
        if session.stopping:
            return EXIT_OK
        node = session.add(_create(label, factory))
        if node is None:
            return EXIT_BAD_CONFIGURATION
        # The process's scheduling is the entry point's: a node built in
        # another process (a test, a composition) leaves that one alone.
        apply_thread_priority(node, getattr(node, 'thread_priority', 0))
        if session.stopping:
            return EXIT_OK
        executor = LeanExecutor(pool_threads=threads if threads > 1 else 0)
        executor.add_node(node)
        session.spin(executor, node)
    return EXIT_OK


def spin_dropping_bad_takes(executor, node, context_ok=rclpy.ok):
    """
    Spin ``executor`` until shutdown, dropping messages rclpy fails to take.

    Under load rclpy's ``take_message`` now and then raises ``RuntimeError``
    ("Unable to convert call argument '0' to Python object", ros2/rclpy#848,
    ros/joint_state_publisher#117) for a message it could not convert; the
    executor re-raises it from ``spin``, which ended the node with exit code
    1. Such a message is dropped with a warning and spinning goes on; any
    other error still ends the node.
    """
    while context_ok():
        try:
            executor.spin()
            return
        except RuntimeError as exc:
            if not context_ok() or not failed_take(exc):
                raise
            node.get_logger().warn(f'dropped a message rclpy could not take: {exc}',
                                   throttle_duration_sec=DROPPED_LOG_PERIOD_S)


def failed_take(exc):
    """Whether an exception was raised while the executor took a subscription's message."""
    return any(frame.name in TAKE_FRAMES for frame in traceback.extract_tb(exc.__traceback__))


def _create(label, factory):
    """Build the node; print why and return None if its parameters are invalid."""
    try:
        return factory()
    except (ValueError, ParameterException) as exc:
        print(f'{label}: invalid parameters: {exc}', file=sys.stderr, flush=True)
        return None


def exit_with(code):
    """Exit with ``code`` unless it is 0 (keeps ``main()`` returning normally)."""
    if code:
        sys.exit(code)
