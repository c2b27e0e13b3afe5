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
The robot a configuration names: a URDF chain, or the PPR of ``robot.*``.

``robot_description`` (the URDF text, the ROS convention) wins over
``robot.urdf_file``; with neither the PPR robot of ``robot.m1..I3`` is
used, as before URDF support. A chain's limits come from its URDF
(``<limit>``: position, velocity, effort) and from the parameters
``limits.joint_acceleration`` (one per active joint), ``limits.rho_min``
and ``limits.singularity_min``.
"""

from pathlib import Path

from ..constraints import Limits
from .chain import ChainRobot
from .urdf import load_chain_description, UrdfError


def urdf_source(values, search_dirs=()):
    """
    Return the URDF a configuration names, or None for the PPR robot.

    Parameters
    ----------
    values : dict
        Validated flat parameter values.
    search_dirs : iterable of path
        Where a relative ``robot.urdf_file`` is looked up after the
        working directory (e.g. the package share).

    Returns
    -------
    str or pathlib.Path or None
        The URDF text, a file path, or None.

    """
    text = values.get('robot_description', '')
    if text.strip():
        return text
    name = values.get('robot.urdf_file', '')
    if not name.strip():
        return None
    path = Path(name).expanduser()
    if path.is_absolute():
        return path
    candidates = [Path.cwd() / path] + [Path(d) / path for d in search_dirs]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    tried = ', '.join(str(c) for c in candidates)
    raise UrdfError(f'robot.urdf_file {name!r} not found (looked in {tried})')


def configured_chain(values, search_dirs=()):
    """Return the :class:`ChainRobot` of a configuration, or None for the PPR robot."""
    source = urdf_source(values, search_dirs)
    if source is None:
        return None
    return ChainRobot(load_chain_description(source), g0=values['robot.g0'],
                      branch=values['robot.branch'])


def chain_limits(robot, values):
    """:class:`Limits` of a chain: its URDF limits and the acceleration parameters."""
    joints = robot.description.joints[:2]
    return Limits(position_min=tuple(j.lower for j in joints),
                  position_max=tuple(j.upper for j in joints),
                  velocity=tuple(j.velocity for j in joints),
                  acceleration=tuple(values['limits.joint_acceleration']),
                  force=tuple(j.effort for j in joints), rho_min=values['limits.rho_min'],
                  singularity_min=values['limits.singularity_min'])
