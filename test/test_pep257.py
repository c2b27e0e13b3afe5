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

"""Docstring style: ament_pep257, as in the ``ros2 pkg create`` template."""

from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
EXCLUDED = ('.venv', 'build', 'install', 'log')


@pytest.mark.pep257
def test_pep257(monkeypatch):
    """Check every docstring with the ament convention (summary on the second line)."""
    monkeypatch.chdir(PACKAGE_ROOT)
    rc = main(argv=['.', 'test', '--exclude', *EXCLUDED])
    assert rc == 0, 'Found code style errors / warnings'
