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

"""Locate the package's installed data files (config, launch, Fast DDS profile)."""

from pathlib import Path
import sys

PACKAGE = 'xr_planner_ros'


def share_directory():
    """
    Return the package's share directory.

    Tries the ament index (colcon install), then ``<prefix>/share`` (pip
    install), then the source tree (editable install).
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE))
    except (ImportError, LookupError, ValueError, OSError):
        pass
    installed = Path(sys.prefix) / 'share' / PACKAGE
    if (installed / 'config').is_dir():
        return installed
    return Path(__file__).resolve().parents[1]


def default_config_path():
    """Path of ``config/ppr.yaml``."""
    return share_directory() / 'config' / 'ppr.yaml'


def loopback_profile_path():
    """
    Path of ``config/fastdds/loopback.xml``, the loopback-only Fast DDS profile.

    The installed copy when there is one, else the source tree's.
    """
    relative = Path('config') / 'fastdds' / 'loopback.xml'
    installed = share_directory() / relative
    if installed.is_file():
        return installed
    return Path(__file__).resolve().parents[1] / relative
