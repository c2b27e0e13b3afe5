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
using the same :class:`~xr_planner_ros.core.params.ParamSpec` checks as the
offline command; nodes apply accepted changes in a post-set callback.
"""

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from ..core.params import spec_table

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
