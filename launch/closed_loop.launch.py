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
Planner, controller and simulated plant in one namespace.

``ros2 launch xr_planner_ros closed_loop.launch.py [robot:=ppr|rrr|prr|rpr]
[namespace:=/arm1] [lockstep:=true] [params_file:=...] [visualizer:=false]
[loopback_only:=true]``; then publish a goal, e.g.
``ros2 topic pub --once /arm1/goal geometry_msgs/msg/Pose2D
"{x: 1.5, y: 2.0, theta: 0.7854}"``.

``robot:=<name>`` runs the preset ``config/<name>.yaml`` (its robot is
``urdf/<name>.urdf``; ``ppr``, the default, is the PPR robot of ``robot.*``);
``params_file:=`` replaces the preset's file.

``robot_description:=true`` also starts ``robot_state_publisher`` with
``urdf/<robot>.urdf`` when that package is installed; without it the launch logs
that it is not installed and runs without it.
"""

import os

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from ament_index_python.packages import PackageNotFoundError
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, LogInfo, OpaqueFunction,
                            SetEnvironmentVariable, UnsetEnvironmentVariable)
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from xr_planner_ros.core.lockstep import LOCKSTEP_NODES, lockstep_parameters
from xr_planner_ros.core.lockstep import shared_node_overrides
from xr_planner_ros.network import network_settings

NODES = LOCKSTEP_NODES
# Markers and paths for RViz; needs no clock or lockstep override (it uses message stamps).
VISUALIZER = 'visualizer'
# robot_description:=true: this package, if installed, publishes TF from joint_states.
ROBOT_STATE_PUBLISHER = 'robot_state_publisher'
# robot:= presets: config/<robot>.yaml, whose robot is urdf/<robot>.urdf.
ROBOTS = ('ppr', 'rrr', 'prr', 'rpr')
DEFAULT_ROBOT = 'ppr'


def share_file(*parts):
    """Path of a file in the package's share directory."""
    return os.path.join(get_package_share_directory('xr_planner_ros'), *parts)


def robot_name(context):
    """Return the ``robot:=`` preset; ValueError naming the choices for another one."""
    robot = LaunchConfiguration('robot').perform(context).strip().lower()
    if robot not in ROBOTS:
        raise ValueError(f"robot:={robot!r} is not a preset; choose one of {', '.join(ROBOTS)}")
    return robot


def params_file(context):
    """``params_file:=`` if given, else the preset ``config/<robot>.yaml``."""
    given = LaunchConfiguration('params_file').perform(context).strip()
    return given or share_file('config', f'{robot_name(context)}.yaml')


def lockstep_overrides(lockstep):
    """
    Return the parameter file of the per-node lockstep overrides.

    The ``/**/<node>`` sections of the parameter file take precedence over plain
    parameters, so the overrides use the same section names in a later file.
    One file per timing mode and user serves every launch (none is left behind).
    """
    values = {name: lockstep_parameters(name, lockstep) for name in NODES}
    return str(shared_node_overrides(values, 'lockstep' if lockstep else 'wall_time'))


def package_installed(name):
    """Whether the ament index knows package ``name``."""
    try:
        get_package_prefix(name)
    except PackageNotFoundError:
        return False
    return True


def robot_state_publisher(context):
    """
    With ``robot_description:=true``: robot_state_publisher, or a message why not.

    It publishes ``urdf/<robot>.urdf`` as ``robot_description`` and the TF of
    the namespace's ``joint_states``, on the same clock as the other nodes.
    """
    if LaunchConfiguration('robot_description').perform(context).lower() not in ('true', '1'):
        return []
    if not package_installed(ROBOT_STATE_PUBLISHER):
        return [LogInfo(msg=f'robot_description:=true but {ROBOT_STATE_PUBLISHER} is not '
                        'installed: starting without it (sudo apt install '
                        'ros-jazzy-robot-state-publisher)')]
    urdf_path = share_file('urdf', f'{robot_name(context)}.urdf')
    with open(urdf_path, encoding='utf-8') as stream:
        description = stream.read()
    lockstep = LaunchConfiguration('lockstep').perform(context).lower() in ('true', '1')
    return [Node(package=ROBOT_STATE_PUBLISHER, executable=ROBOT_STATE_PUBLISHER,
                 namespace=LaunchConfiguration('namespace').perform(context), output='screen',
                 parameters=[{'robot_description': description, 'use_sim_time': lockstep}])]


def launch_nodes(context):
    """Create the three nodes once the launch arguments are known."""
    parameters_file = params_file(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    lockstep = LaunchConfiguration('lockstep').perform(context).lower() in ('true', '1')
    overrides = lockstep_overrides(lockstep)
    names = NODES
    if LaunchConfiguration('visualizer').perform(context).lower() in ('true', '1'):
        names += (VISUALIZER,)
    return [Node(package='xr_planner_ros', executable=name, name=name, namespace=namespace,
                 parameters=[parameters_file, overrides], output='screen') for name in names]


def network_environment(context):
    """
    Environment of the nodes: every DDS socket on 127.0.0.1 unless ``loopback_only:=false``.

    With ``false``, ``ROS_AUTOMATIC_DISCOVERY_RANGE`` of the environment
    (LOCALHOST when unset); see docs/network.md.
    """
    enabled = LaunchConfiguration('loopback_only').perform(context).lower() in ('true', '1')
    settings = network_settings(dict(context.environment), enabled)
    return ([UnsetEnvironmentVariable(name) for name in settings.remove]
            + [SetEnvironmentVariable(name, value) for name, value in settings.assign.items()])


def generate_launch_description():
    """Describe the three nodes sharing one parameter file and namespace."""
    return LaunchDescription([
        DeclareLaunchArgument('robot', default_value=DEFAULT_ROBOT, choices=list(ROBOTS),
                              description='preset: config/<robot>.yaml and urdf/<robot>.urdf'),
        DeclareLaunchArgument('params_file', default_value='',
                              description='ROS parameter file (default: the preset '
                              'config/<robot>.yaml)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the three nodes'),
        DeclareLaunchArgument('lockstep', default_value='true',
                              description='deterministic lockstep on simulated time'),
        DeclareLaunchArgument('visualizer', default_value='true',
                              description='also start the visualizer (robot_markers, paths)'),
        DeclareLaunchArgument('loopback_only', default_value='true',
                              description='bind every DDS socket to 127.0.0.1 (Fast DDS '
                              'profile); false: discovery range of the environment'),
        OpaqueFunction(function=network_environment),
        OpaqueFunction(function=launch_nodes),
        DeclareLaunchArgument('robot_description', default_value='false',
                              description='also robot_state_publisher with '
                              'urdf/<robot>.urdf'),
        OpaqueFunction(function=robot_state_publisher),
    ])
