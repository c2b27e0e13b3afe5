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
Declare the core's parameter table on a node, with descriptors and ranges.

Validation happens in ``add_on_set_parameters_callback`` (no side effects)
using the same :class:`~xr_planner_ros.core.parameter_table.ParamSpec` checks as the
offline command; nodes apply accepted changes in a post-set callback.
"""

import contextlib
import os
import re
import sys

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from ..core.parameter_files import check_ros_arguments
from ..core.parameter_table import NODE_PARAMS, spec_table

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
          list: ParameterType.PARAMETER_DOUBLE_ARRAY}


def descriptor(spec):
    """Build the ``ParameterDescriptor`` of a spec."""
    text = spec.description
    if spec.choices:
        text += ' (one of: ' + ', '.join(spec.choices) + ')'
    desc = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind], description=text,
                               read_only=spec.read_only)
    if spec.kind is float and spec.low is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                        to_value=float(spec.high), step=0.0)]
    elif spec.kind is int and spec.low is not None:
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    elif spec.kind is list and spec.low is not None:
        desc.additional_constraints = f'every element in [{spec.low:g}, {spec.high:g}]'
    return desc


class DeclaredParameters:
    """
    The parameters of one node, declared from specs and validated.

    Parameters
    ----------
    node : rclpy.node.Node
        The node to declare on.
    specs : tuple of ParamSpec
        What to declare.
    check : callable, optional
        ``check(values)`` raises ValueError for a combination the node
        cannot use (e.g. T_min >= T_max); run on proposed changes too.

    Raises
    ------
    ValueError
        If a value from the parameter file or command line is invalid.

    """

    def __init__(self, node, specs, check=None):
        self.node = node
        self.table = spec_table(specs)
        self.check = check
        self.values = {}
        for name, spec in self.table.items():
            value = node.declare_parameter(name, spec.default, descriptor(spec)).value
            self.values[name] = spec.validate(value)
        if check is not None:
            check(self.values)
        node.add_on_set_parameters_callback(self._validate)

    def _validate(self, parameters):
        """Reject invalid values with a clear reason; never change state."""
        proposed = dict(self.values)
        try:
            for parameter in parameters:
                spec = self.table.get(parameter.name)
                if spec is not None:
                    proposed[parameter.name] = spec.validate(parameter.value)
            if self.check is not None:
                self.check(proposed)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def refresh(self, parameters):
        """Store accepted values (post-set callback); returns the changed names."""
        changed = []
        for parameter in parameters:
            if parameter.name in self.table:
                self.values[parameter.name] = self.table[parameter.name].validate(
                    parameter.value)
                changed.append(parameter.name)
        return changed

    def __getitem__(self, name):
        """Return the current value of a parameter."""
        return self.values[name]


def start_arguments_valid(label, args=None):
    """
    Check a node's ROS arguments before ``rclpy.init``; print why on stderr if not.

    The parameter files (``--params-file``) must be readable ROS parameter
    files whose sections for this node (``/**``, ``planner``,
    ``/**/planner``...) name only parameters of the node's table in
    :data:`~xr_planner_ros.core.parameter_table.NODE_PARAMS` (a ``/**`` section: of
    any node of the package); ``-p`` names likewise. What rcl itself
    cannot parse is found by parsing the arguments once in a context of
    their own, so that a missing or broken file is one line, not rcl's
    traceback, and a misspelt name is refused instead of ignored.

    Parameters
    ----------
    label : str
        The node's name (its table in ``NODE_PARAMS``; a node without one
        has its files checked for their form only), first word of the message.
    args : list of str, optional
        The arguments ``rclpy.init`` gets (None: ``sys.argv``).

    Returns
    -------
    bool
        True when the node may start; False after one ``label: invalid
        parameters: ...`` line on stderr.

    """
    argv = list(sys.argv if args is None else args)
    try:
        check_ros_arguments(argv, label, NODE_PARAMS.get(label))
        _parse_as_rcl(argv)
    except ValueError as exc:
        print(f'{label}: invalid parameters: {exc}', file=sys.stderr, flush=True)
        return False
    return True


def _parse_as_rcl(argv):
    """Let rcl parse ``argv`` in a throwaway context; ValueError with its reason if it fails."""
    context = Context()
    try:
        with _quiet_stderr():
            context.init(argv, initialize_logging=False)
    except _rclpy.RCLError as exc:
        raise ValueError(rcl_reason(exc)) from None
    finally:
        context.try_shutdown()


def rcl_reason(exc):
    """One line of an ``RCLError``: its first line without rcl's source locations."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return re.sub(r', at /\S+:\d+', '', text)


@contextlib.contextmanager
def _quiet_stderr():
    """Send file descriptor 2 to /dev/null (rcl logs its parse errors there itself)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, 'w', encoding='utf-8') as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
