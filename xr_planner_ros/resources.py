"""Locate the package's installed data files (config, launch)."""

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
