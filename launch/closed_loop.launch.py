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
[lockstep:=true] [params_file:=...]``; then publish a goal, e.g.
``ros2 topic pub --once /arm1/goal geometry_msgs/msg/Pose2D
"{x: 1.5, y: 2.0, theta: 0.7854}"``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Describe the three nodes sharing one parameter file and namespace."""
    default_params = os.path.join(get_package_share_directory('xr_planner_ros'), 'config',
                                  'ppr.yaml')
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    lockstep = LaunchConfiguration('lockstep')
    common = {'use_sim_time': lockstep}
    nodes = [
        Node(package='xr_planner_ros', executable='plant', name='plant', namespace=namespace,
             parameters=[params_file, common, {'plant.lockstep': lockstep}], output='screen'),
        Node(package='xr_planner_ros', executable='controller', name='controller',
             namespace=namespace, output='screen',
             parameters=[params_file, common, {'controller.lockstep': lockstep}]),
        Node(package='xr_planner_ros', executable='planner', name='planner',
             namespace=namespace, parameters=[params_file, common], output='screen'),
    ]
    return LaunchDescription([
        SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameter file'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the three nodes'),
        DeclareLaunchArgument('lockstep', default_value='true',
                              description='deterministic lockstep on simulated time'),
        *nodes,
    ])
