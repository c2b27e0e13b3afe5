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

"""Print the Markdown table of every declared parameter (for the README)."""

from xr_planner_ros.core.parameter_table import (CONTROLLER_PARAMS, PLANNER_NODE_PARAMS,
                                                 PLANNER_PARAMS, PLANT_PARAMS, SHARED_PARAMS,
                                                 VISUALIZER_PARAMS)

SECTIONS = (('/** (all nodes)', SHARED_PARAMS), ('planner', PLANNER_PARAMS + PLANNER_NODE_PARAMS),
            ('controller', CONTROLLER_PARAMS), ('plant', PLANT_PARAMS),
            ('visualizer', VISUALIZER_PARAMS))


def value_range(spec):
    """Describe the allowed values of a spec."""
    if spec.choices:
        return ', '.join(spec.choices)
    if spec.low is None:
        return '-'
    return f'[{spec.low:g}, {spec.high:g}]'


def main():
    """Print the table."""
    print('| section | name | default | allowed | description |')
    print('|---|---|---|---|---|')
    for section, specs in SECTIONS:
        for spec in specs:
            default = spec.default
            if isinstance(default, float):
                default = f'{default:g}'
            description = spec.description.replace('|', '\\|')
            print(f'| {section} | `{spec.name}` | {default} | {value_range(spec)} | '
                  f'{description}{" (read-only)" if spec.read_only else ""} |')


if __name__ == '__main__':
    main()
