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
``urdf/ppr.urdf`` read with a URDF parser: valid, and the robot of ``config/ppr.yaml``.

``check_urdf``-style checks (one tree rooted at ``base_link``, every joint
between known links) with yourdfpy, the joint names of ``joint_states``,
masses, lengths and limits of the parameter file, and the markers drawn
where the URDF's visuals are.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from xr_planner_ros.core.model import PPRRobot
from xr_planner_ros.core.parameter_files import load_values, robot_parameters
from xr_planner_ros.core.parameter_table import ALL_PLANNER_PARAMS
from xr_planner_ros.core.visual import RobotGeometry
from xr_planner_ros.nodes.conversions import joint_state_message

yourdfpy = pytest.importorskip('yourdfpy', reason='yourdfpy is in the test extra: '
                               "pip install -e '.[test]'")

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
# The joints the plant's joint_states name for the PPR robot.
STATE_JOINTS = tuple(joint_state_message((0.0,) * 3, (0.0,) * 3, (0.0,) * 2, 0,
                                         PPRRobot.joint_names).name)
URDF_FILE = PACKAGE_ROOT / 'urdf' / 'ppr.urdf'
CONFIG_FILE = PACKAGE_ROOT / 'config' / 'ppr.yaml'
ROOT_LINK = 'base_link'
LINK_OF_MASS = {'x_carriage': 'robot.m1', 'y_carriage': 'robot.m2', 'passive_link': 'robot.m3'}
ACTIVE_JOINTS = ('x', 'y')
PASSIVE_JOINT = 'theta'
TOL = 1e-12
# Poses to compare markers and URDF visuals at.
POSES = ((0.5, 1.0, 0.0), (1.5, 2.0, math.pi / 4.0), (-0.3, 2.7, -2.5))


@pytest.fixture(scope='module')
def urdf():
    """Return the parsed URDF (no meshes: the file has none)."""
    return yourdfpy.URDF.load(str(URDF_FILE), load_meshes=False, build_scene_graph=True)


@pytest.fixture(scope='module')
def values():
    """Return the planner's validated values of the parameter file."""
    return load_values(CONFIG_FILE, ALL_PLANNER_PARAMS, 'planner')


def joint(urdf, name):
    """Return the joint called ``name``."""
    return urdf.robot.joints[[j.name for j in urdf.robot.joints].index(name)]


def link(urdf, name):
    """Return the link called ``name``."""
    return urdf.robot.links[[item.name for item in urdf.robot.links].index(name)]


def test_urdf_is_one_tree_rooted_at_base_link(urdf):
    """The parser validates it; each link but the root is the child of exactly one joint."""
    assert urdf.validate()
    links = [item.name for item in urdf.robot.links]
    assert len(set(links)) == len(links)
    children = [j.child for j in urdf.robot.joints]
    assert len(set(children)) == len(children), 'a link with two parent joints'
    assert all(j.parent in links and j.child in links for j in urdf.robot.joints)
    roots = set(links) - set(children)
    assert roots == {ROOT_LINK}
    assert urdf.base_link == ROOT_LINK


def test_joint_names_are_those_of_joint_states_and_the_robot(urdf):
    """Joints x, y, theta in chain order, as the plant publishes and PPRRobot names them."""
    names = tuple(j.name for j in urdf.robot.joints)
    assert names == STATE_JOINTS == PPRRobot.joint_names
    assert tuple(urdf.actuated_joint_names) == PPRRobot.joint_names


def test_joint_types_axes_and_the_passive_joint(urdf):
    """Two prismatic joints along x and y, then a passive revolute joint about z."""
    assert [joint(urdf, name).type for name in STATE_JOINTS] == \
        ['prismatic', 'prismatic', 'continuous']
    for name, axis in zip(STATE_JOINTS, np.eye(3)):
        assert joint(urdf, name).axis == pytest.approx(axis)
    assert joint(urdf, PASSIVE_JOINT).limit.effort == 0.0


def test_masses_lengths_and_inertia_match_the_parameter_file(urdf, values):
    """m1, m2, m3, l3, d and I3 of config/ppr.yaml."""
    params = robot_parameters(values)
    for name, parameter in LINK_OF_MASS.items():
        assert link(urdf, name).inertial.mass == pytest.approx(values[parameter], abs=TOL)
    bar = link(urdf, 'passive_link')
    assert bar.visuals[0].geometry.box.size[0] == pytest.approx(params.l3, abs=TOL)
    assert bar.inertial.origin[:3, 3] == pytest.approx([params.d, 0.0, 0.0], abs=TOL)
    assert bar.inertial.inertia[2, 2] == pytest.approx(params.I3, abs=TOL)


def test_active_joint_limits_match_the_parameter_file(urdf, values):
    """Position range, velocity and force bounds of x and y."""
    for index, name in enumerate(ACTIVE_JOINTS):
        limit = joint(urdf, name).limit
        assert limit.lower == values['limits.position_min'][index]
        assert limit.upper == values['limits.position_max'][index]
        assert limit.velocity == values['limits.velocity']
        assert limit.effort == values['limits.force']


@pytest.mark.parametrize('q', POSES)
def test_markers_sit_on_the_urdf_visuals(urdf, values, q):
    """Carriage and link markers are centred and turned like the URDF's visuals."""
    geometry = RobotGeometry.of(PPRRobot(robot_parameters(values)))
    urdf.update_cfg(dict(zip(STATE_JOINTS, q)))
    parts = {part.name: part for part in geometry.parts(q)}
    for name in ('x_carriage', 'y_carriage', 'passive_link'):
        visual = link(urdf, name).visuals[0]
        origin = np.eye(4) if visual.origin is None else visual.origin
        pose = urdf.get_transform(name, ROOT_LINK) @ origin
        assert parts[name].position == pytest.approx(pose[:3, 3], abs=1e-9), name
        yaw = math.atan2(pose[1, 0], pose[0, 0])
        assert math.remainder(parts[name].yaw - yaw, 2.0 * math.pi) == \
            pytest.approx(0.0, abs=1e-9), name
        assert parts[name].size == pytest.approx(visual.geometry.box.size), name
