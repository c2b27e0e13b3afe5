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

"""Small rclpy helpers shared by ``record`` and ``replay``."""

import argparse
import importlib
import sys
import textwrap
from typing import List, Optional, Sequence

from rclpy.utilities import remove_ros_args

EXIT_OK = 0
EXIT_ERROR = 1
"""A bag could not be read or written (a one-line message went to stderr)."""


def import_message_type(msgtype: str) -> Optional[type]:
    """Return the rclpy message class for ``'pkg/msg/Name'``, or None if it is not installed."""
    parts = msgtype.split('/')
    if len(parts) != 3 or not all(parts):
        return None
    package, interface, name = parts
    try:
        module = importlib.import_module(f'{package}.{interface}')
    except ImportError:
        return None
    return getattr(module, name, None)


def command_line(args: Optional[Sequence[str]]) -> List[str]:
    """
    Return the command-line arguments (without the program name) of a ``main``.

    ``args`` of None means ``sys.argv[1:]``.
    """
    return list(sys.argv[1:] if args is None else args)


def parse_without_ros_args(parser: argparse.ArgumentParser, argv: Sequence[str]):
    """Parse ``argv`` with ``parser`` after removing the ``--ros-args ...`` part."""
    return parser.parse_args(remove_ros_args(['program', *argv])[1:])


def print_error(program: str, message: str) -> None:
    """Print the one-line error of a command to stderr."""
    print(f'{program}: error: {message}', file=sys.stderr)


class _Formatter(argparse.HelpFormatter):
    """Help formatter that never breaks an option such as ``--ros-args`` at its hyphen."""

    def _fill_text(self, text, width, indent):
        return textwrap.fill(' '.join(text.split()), width, initial_indent=indent,
                             subsequent_indent=indent, break_on_hyphens=False)


def document_ros_args(parser: argparse.ArgumentParser, example: str) -> argparse.ArgumentParser:
    """
    Show ``[--ros-args ...]`` in the usage and say what it takes in the epilog.

    The ROS arguments are removed before ``parser`` sees the command line
    (:func:`parse_without_ros_args`), so argparse alone would not list them.
    """
    parser.formatter_class = _Formatter
    usage = parser.format_usage().strip()
    parser.usage = usage[len('usage: '):] + ' [--ros-args ...]'
    parser.epilog = ('ROS arguments follow --ros-args at the end of the command line, e.g. '
                     f'{example}.')
    return parser
