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
Packaging tests: package.xml, setup.py, setup.cfg, and a real ``colcon build``.

The colcon test copies the package (git-tracked and untracked files, not
build products) into a temporary workspace and builds it there, so the
source tree is never touched.
"""

import configparser
import os
from pathlib import Path
import runpy
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import pytest
import setuptools

PACKAGE = 'xr_planner_ros'
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = ('planner', 'controller', 'plant', 'visualizer', 'xr-plan', 'demo', 'record',
               'replay', 'report')
REQUIRED_DEPENDENCIES = ('rclpy', 'std_msgs', 'geometry_msgs', 'sensor_msgs',
                         'trajectory_msgs', 'diagnostic_msgs', 'visualization_msgs')
DEPENDENCY_TAGS = ('depend', 'exec_depend', 'build_depend')
SCRIPT_DIR = f'$base/lib/{PACKAGE}'
EXCLUDED_TOP_LEVEL = ('.venv', 'build', 'install', 'log', '.git')
COLCON_TIMEOUT_S = 300.0
GIT_TIMEOUT_S = 60.0


def package_xml():
    """Return the root element of package.xml."""
    return ElementTree.parse(PACKAGE_ROOT / 'package.xml').getroot()


def setup_keywords(monkeypatch):
    """Run setup.py with ``setuptools.setup`` replaced; return its keyword arguments."""
    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kwargs: captured.update(kwargs))
    monkeypatch.chdir(PACKAGE_ROOT)
    runpy.run_path(str(PACKAGE_ROOT / 'setup.py'), run_name='__main__')
    return captured


def test_package_xml_is_format_3_ament_python():
    """Check format 3, the package name and the ament_python build type."""
    root = package_xml()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == PACKAGE
    assert root.findtext('export/build_type') == 'ament_python'
    assert root.findtext('license')


def test_package_xml_depends_on_rclpy_and_the_messages():
    """Declare rclpy and every message package the nodes use."""
    root = package_xml()
    declared = {element.text for tag in DEPENDENCY_TAGS for element in root.iter(tag)}
    missing = set(REQUIRED_DEPENDENCIES) - declared
    assert not missing, f'package.xml misses {sorted(missing)}'


def test_setup_py_matches_package_xml_and_installs_the_data(monkeypatch):
    """Check name, version, console scripts and data files of setup.py."""
    keywords = setup_keywords(monkeypatch)
    root = package_xml()
    assert keywords['name'] == PACKAGE
    assert keywords['version'] == root.findtext('version')
    scripts = {entry.split('=')[0].strip()
               for entry in keywords['entry_points']['console_scripts']}
    assert set(EXECUTABLES) <= scripts
    data = {folder: set(files) for folder, files in keywords['data_files']}
    assert f'resource/{PACKAGE}' in data['share/ament_index/resource_index/packages']
    assert 'package.xml' in data[f'share/{PACKAGE}']
    assert 'config/ppr.yaml' in data[f'share/{PACKAGE}/config']
    assert (PACKAGE_ROOT / 'resource' / PACKAGE).is_file()


def test_setup_cfg_installs_scripts_where_ros2_run_looks():
    """Check script_dir and install_scripts are ``$base/lib/xr_planner_ros``."""
    config = configparser.ConfigParser(interpolation=None)
    config.read(PACKAGE_ROOT / 'setup.cfg')
    assert config['develop']['script_dir'] == SCRIPT_DIR
    assert config['install']['install_scripts'] == SCRIPT_DIR


def colcon_command():
    """Return the colcon next to this interpreter, or on PATH, or skip."""
    beside = Path(sys.executable).with_name('colcon')
    found = str(beside) if beside.exists() else shutil.which('colcon')
    if found is None:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    return found


def package_files():
    """List the package's files: git-tracked and untracked, not build products."""
    try:
        listed = subprocess.run(
            ['git', 'ls-files', '--cached', '--others', '--exclude-standard'],
            cwd=PACKAGE_ROOT, capture_output=True, text=True, timeout=GIT_TIMEOUT_S,
            check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        listed = [str(p.relative_to(PACKAGE_ROOT)) for p in PACKAGE_ROOT.rglob('*')
                  if p.is_file()]
    return sorted({name for name in listed
                   if Path(name).parts[0] not in EXCLUDED_TOP_LEVEL})


def copy_package(destination):
    """Copy the package's files to ``destination``, skipping files removed meanwhile."""
    for name in package_files():
        source = PACKAGE_ROOT / name
        if not source.is_file():
            continue
        target = destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, target)


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    """Build a copy of the package with colcon; return the install prefix."""
    colcon = colcon_command()
    workspace = tmp_path_factory.mktemp('ws')
    copy_package(workspace / 'src' / PACKAGE)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    done = subprocess.run([colcon, 'build', '--base-paths', 'src'], cwd=workspace,
                          capture_output=True, text=True, timeout=COLCON_TIMEOUT_S, env=env,
                          check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    return workspace / 'install' / PACKAGE


def test_colcon_build_installs_every_executable(colcon_install):
    """Find every executable where ``ros2 run xr_planner_ros NAME`` looks."""
    lib = colcon_install / 'lib' / PACKAGE
    missing = [name for name in EXECUTABLES
               if not (lib / name).is_file() or not os.access(lib / name, os.X_OK)]
    assert not missing, f'not installed in {lib}: {missing}'


def test_colcon_build_installs_the_share_files(colcon_install):
    """Find package.xml, the parameter file and the ament index marker."""
    share = colcon_install / 'share'
    assert (share / PACKAGE / 'package.xml').is_file()
    assert (share / PACKAGE / 'config' / 'ppr.yaml').is_file()
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
