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

"""The Jazzy ``main`` pattern, shared by every node of the package."""

import sys
import traceback

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.executors import SingleThreadedExecutor

from .parameters import start_arguments_valid

EXIT_BAD_CONFIGURATION = 2
# The executor function in whose frames a failed take of a message shows.
TAKE_FRAME = '_take_subscription'
# Dropped messages are logged at most this often [s].
DROPPED_LOG_PERIOD_S = 5.0


def spin_node(label, factory, args=None, threads=1):
    """
    Create a node, spin it until Ctrl-C or shutdown, and clean up.

    Parameters
    ----------
    label : str
        Name used in the error message of an invalid configuration.
    factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    threads : int
        Executor threads (1: single-threaded executor).

    Returns
    -------
    int
        Exit code: 0, or 2 when the node rejected its parameters.

    """
    if not start_arguments_valid(label, args):
        return EXIT_BAD_CONFIGURATION
    rclpy.init(args=args)
    node = None
    try:
        node = _create(label, factory)
        if node is None:
            return EXIT_BAD_CONFIGURATION
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 \
            else SingleThreadedExecutor()
        executor.add_node(node)
        spin_dropping_bad_takes(executor, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # Ctrl-C shuts the context down while the executor may be taking a
        # message; rclpy then raises RuntimeError from take_message. That is
        # a normal shutdown; any RuntimeError while the context is up is not.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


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
    return any(frame.name == TAKE_FRAME for frame in traceback.extract_tb(exc.__traceback__))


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
