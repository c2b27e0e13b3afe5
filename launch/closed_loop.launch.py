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

``ros2 launch xr_planner_ros closed_loop.launch.py [namespace:=/arm1]
[lockstep:=true|false] [params_file:=FILE] [robot_description:=true]``; then
publish a goal, e.g. ``ros2 topic pub --once /arm1/goal
geometry_msgs/msg/Pose2D "{x: 1.5, y: 2.0, theta: 0.7854}"``.

``robot_description:=true`` also starts ``robot_state_publisher`` with
``urdf/ppr.urdf`` when that package is installed; without it the launch logs
why and runs the three nodes alone.
"""

import os
import tempfile

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from ament_index_python.packages import PackageNotFoundError
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.actions import SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
import yaml

PACKAGE = 'xr_planner_ros'
NODES = ('plant', 'controller', 'planner')
# Simulated time runs faster than real time in lockstep: give the reference
# time to reach the controller before it starts.
LOCKSTEP_START_DELAY_S = 3.0
ROBOT_STATE_PUBLISHER = 'robot_state_publisher'
URDF_FILE = ('urdf', 'ppr.urdf')
TRUE_WORDS = ('true', '1', 'yes', 'on')


def is_true(context, name):
    """Whether the launch argument ``name`` is a true word (``true``, ``1``, ...)."""
    return LaunchConfiguration(name).perform(context).strip().lower() in TRUE_WORDS


def lockstep_overrides(lockstep):
    """
    Write the per-node lockstep overrides as a parameter file and return its path.

    The ``/**/<node>`` sections of ``ppr.yaml`` take precedence over plain
    parameters, so the overrides use the same section names in a later file.
    """
    document = {}
    for name in NODES:
        values = {'use_sim_time': lockstep}
        if name != 'planner':
            values[f'{name}.lockstep'] = lockstep
        elif lockstep:
            values['planner.start_delay_s'] = LOCKSTEP_START_DELAY_S
        document[f'/**/{name}'] = {'ros__parameters': values}
    handle, path = tempfile.mkstemp(prefix='xr_planner_overrides_', suffix='.yaml')
    with os.fdopen(handle, 'w') as stream:
        yaml.safe_dump(document, stream)
    return path


def package_installed(name):
    """Whether the ament index knows package ``name``."""
    try:
        get_package_prefix(name)
    except PackageNotFoundError:
        return False
    return True


def robot_state_publisher(namespace, use_sim_time):
    """
    Actions for ``robot_description:=true``: the publisher, or why it is not started.

    It gets ``urdf/ppr.urdf`` as ``robot_description`` and reads the
    namespace's ``joint_states``.
    """
    if not package_installed(ROBOT_STATE_PUBLISHER):
        return [LogInfo(msg=f'robot_description:=true but {ROBOT_STATE_PUBLISHER} is not '
                        'installed: starting without it (install '
                        f'ros-jazzy-robot-state-publisher for TF of the robot)')]
    urdf_path = os.path.join(get_package_share_directory(PACKAGE), *URDF_FILE)
    with open(urdf_path, encoding='utf-8') as stream:
        description = stream.read()
    return [Node(package=ROBOT_STATE_PUBLISHER, executable=ROBOT_STATE_PUBLISHER,
                 namespace=namespace, output='screen',
                 parameters=[{'robot_description': description,
                              'use_sim_time': use_sim_time}])]


def launch_nodes(context):
    """Create the nodes once the launch arguments are known."""
    params_file = LaunchConfiguration('params_file').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    lockstep = is_true(context, 'lockstep')
    overrides = lockstep_overrides(lockstep)
    actions = [Node(package=PACKAGE, executable=name, name=name, namespace=namespace,
                    parameters=[params_file, overrides], output='screen') for name in NODES]
    if is_true(context, 'robot_description'):
        actions += robot_state_publisher(namespace, lockstep)
    return actions


def generate_launch_description():
    """Describe the nodes sharing one parameter file and namespace."""
    default_params = os.path.join(get_package_share_directory(PACKAGE), 'config', 'ppr.yaml')
    return LaunchDescription([
        SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameter file'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the nodes'),
        DeclareLaunchArgument('lockstep', default_value='true',
                              description='deterministic lockstep on simulated time'),
        DeclareLaunchArgument('robot_description', default_value='false',
                              description='also start robot_state_publisher with '
                                          'urdf/ppr.urdf (if installed)'),
        OpaqueFunction(function=launch_nodes),
    ])
