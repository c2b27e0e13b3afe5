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
Copyright and license header of every Python file.

ament_copyright cannot be installed here, so the check is done directly:
each file must have, within its first lines, the copyright line followed
by the Apache-2.0 notice.
"""

from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
CHECKED_FOLDERS = ('xr_planner_ros', 'test', 'bench', 'launch', 'scripts')
CHECKED_FILES = ('setup.py',)
COPYRIGHT_LINE = '# Copyright 2026 xr_planner_ros contributors'
LICENSE_LINE = '# Licensed under the Apache License, Version 2.0'
COPYRIGHT_WITHIN_LINES = 5
# Comment lines allowed between the copyright line and the license line.
LICENSE_WITHIN_LINES = 3


def python_files():
    """Return every checked Python file, sorted."""
    files = [PACKAGE_ROOT / name for name in CHECKED_FILES]
    for folder in CHECKED_FOLDERS:
        files += (PACKAGE_ROOT / folder).rglob('*.py')
    return sorted(path for path in files if path.is_file())


def has_header(path):
    """Tell whether the copyright line and, after it, the license line are there."""
    with open(path, encoding='utf-8') as stream:
        head = [stream.readline().rstrip('\n') for _ in range(
            COPYRIGHT_WITHIN_LINES + LICENSE_WITHIN_LINES)]
    for i, line in enumerate(head[:COPYRIGHT_WITHIN_LINES]):
        if line.strip() == COPYRIGHT_LINE:
            following = head[i + 1:i + 1 + LICENSE_WITHIN_LINES]
            for notice in following:
                if notice.startswith(LICENSE_LINE):
                    return True
                if not notice.startswith('#'):
                    return False
    return False


def test_copyright():
    """Check every Python file starts with the copyright and Apache-2.0 header."""
    files = python_files()
    assert files, 'no Python files found'
    missing = [str(path.relative_to(PACKAGE_ROOT)) for path in files if not has_header(path)]
    assert not missing, f'{len(missing)} file(s) without the copyright header:\n' + '\n'.join(
        missing)
