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

"""scripts/render_markers.py on a synthetic bag: the visualizer's messages, and a PNG."""

import importlib.util
from pathlib import Path

import pytest

from xr_planner_ros.bag.synthetic import SyntheticRun, write_bag
from xr_planner_ros.nodes.conversions import to_ns

pytest.importorskip('matplotlib', reason='matplotlib is in the plot and test extras')

SCRIPT = Path(__file__).resolve().parents[1] / 'scripts' / 'render_markers.py'
CONFIG_FILE = Path(__file__).resolve().parents[1] / 'config' / 'ppr.yaml'
NAMESPACE = '/xr_demo'
PNG_MAGIC = b'\x89PNG'


@pytest.fixture(scope='module')
def script():
    """Return the script loaded as a module."""
    spec = importlib.util.spec_from_file_location('render_markers', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_messages_and_picture_of_a_recorded_run(script, tmp_path):
    """Planned paths over the reference, markers at state stamps, a PNG on disk."""
    run = SyntheticRun()
    bag = tmp_path / 'bag'
    write_bag(bag, run, namespace=NAMESPACE)
    out = script.messages_of(bag, NAMESPACE, CONFIG_FILE)
    received = out['reference']
    assert len(out['planned_path'].poses) == len(received.reference.t) == run.reference_points
    assert out['planned_path'].header.frame_id == 'base_link'
    assert to_ns(out['planned_cp_path'].header.stamp) == received.start_ns
    stamps = [stamp for stamp, _ in out['robot_markers']]
    assert stamps and all(b - a >= 50_000_000 for a, b in zip(stamps, stamps[1:])), \
        'markers at most 20 Hz of joint_states time'
    assert len(out['executed_path'].poses) == len(stamps)
    png = script.render(out, tmp_path / 'markers.png')
    assert png.read_bytes()[:4] == PNG_MAGIC
