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

"""Tests of the nodes' spin loop, without ROS: a failed take is dropped, not fatal."""

from rclpy.executors import ExternalShutdownException
import pytest

from xr_planner_ros.nodes import lean_executor
from xr_planner_ros.nodes.runner import failed_take, RCLPY_TAKE_FRAME, spin_dropping_bad_takes

TAKE_ERROR = "Unable to convert call argument '0' to Python object"


def _take_subscription():
    """Raise what rclpy's take raises for a message it cannot convert (named as rclpy's)."""
    raise RuntimeError(TAKE_ERROR)


def raised(function):
    """Return the exception ``function`` raises."""
    try:
        function()
    except RuntimeError as exc:
        return exc
    raise AssertionError('nothing raised')


class Logger:
    """Collects warnings."""

    def __init__(self):
        self.warnings = []

    def warn(self, message, **kwargs):
        """Keep one warning."""
        self.warnings.append(message)


class Node:
    """Just a logger."""

    def __init__(self):
        self.logger = Logger()

    def get_logger(self):
        """Return the logger."""
        return self.logger


class Executor:
    """Raises the given exceptions from ``spin`` in turn, then returns."""

    def __init__(self, *errors):
        self.errors = list(errors)
        self.spins = 0

    def spin(self):
        """Raise the next error, or return when there is none."""
        self.spins += 1
        if self.errors:
            raise self.errors.pop(0)


def test_the_frame_names_are_the_executors():
    """Both executors, rclpy's and the package's, take messages in functions of those names."""
    import inspect
    import rclpy.executors
    assert RCLPY_TAKE_FRAME in inspect.getsource(rclpy.executors)
    assert callable(getattr(lean_executor.LeanExecutor, lean_executor.TAKE_FRAME))


def _take_message():
    """Raise what rclpy's take raises, in the frame name of the package's executor."""
    raise RuntimeError(TAKE_ERROR)


def test_a_failed_take_is_recognised_by_its_frame():
    """A RuntimeError from the take is a failed take; one from elsewhere is not."""
    assert failed_take(raised(_take_subscription))
    assert failed_take(raised(_take_message))
    assert not failed_take(raised(lambda: (_ for _ in ()).throw(RuntimeError(TAKE_ERROR))))


def test_spinning_goes_on_after_failed_takes():
    """Two failed takes are logged and dropped; the executor is spun again each time."""
    node, executor = Node(), Executor(raised(_take_subscription), raised(_take_subscription))
    spin_dropping_bad_takes(executor, node, context_ok=lambda: True)
    assert executor.spins == 3
    assert len(node.logger.warnings) == 2 and TAKE_ERROR in node.logger.warnings[0]


def test_other_errors_and_shutdown_still_end_the_spin():
    """A RuntimeError elsewhere, or any take error once the context is down, is raised."""
    with pytest.raises(RuntimeError, match='something else'):
        spin_dropping_bad_takes(Executor(RuntimeError('something else')), Node(),
                                context_ok=lambda: True)
    states = iter([True, False])
    with pytest.raises(RuntimeError, match='Unable to convert'):
        spin_dropping_bad_takes(Executor(raised(_take_subscription)), Node(),
                                context_ok=lambda: next(states))
    with pytest.raises(ExternalShutdownException):
        spin_dropping_bad_takes(Executor(ExternalShutdownException()), Node(),
                                context_ok=lambda: True)
