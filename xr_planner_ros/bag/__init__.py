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
Bag tools: ``record``, ``replay`` and ``report`` of runs, with rosbags.

``report`` and what it reads and writes bags with (:mod:`.report`,
:mod:`.run_data`, :mod:`.run_figures`, :mod:`.storage`, :mod:`.synthetic`,
:mod:`.background_writer`) need no rclpy, so a bag can be evaluated without
ROS. ``record`` and ``replay`` talk to the ROS graph and import rclpy
(:mod:`.record`, :mod:`.replay`, :mod:`.qos`, :mod:`.ros_support`).
"""
