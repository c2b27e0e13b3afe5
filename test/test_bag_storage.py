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

"""The bag reading layer on real rosbag2 bags and on damaged ones (no ROS needed)."""

import random
import shutil
import struct

import pytest
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader

from xr_planner_ros.bag.storage import BagError, BagSource, open_writer, StorageFormat
from xr_planner_ros.bag.synthetic import SyntheticRun, write_bag

WBAG_MESSAGES = 6074
TALKER_STRINGS = 10
SHORT_RUN = SyntheticRun(duration_s=0.5, hold_s=0.1)
MCAP_FOOTER_SIZE = 37
MCAP_SUMMARY_OFFSET_FIELD = 9
MCAP_RECORD_HEADER_SIZE = 16


@pytest.fixture(params=[StorageFormat.SQLITE3, StorageFormat.MCAP], ids=lambda item: item.value)
def storage(request):
    """Run the test for each storage plugin."""
    return request.param


def test_split_bag_yields_every_message(rosbag2_fixtures):
    """Read the split wbag: 6074 messages, as announced per topic."""
    with BagSource(rosbag2_fixtures / 'mcap' / 'wbag') as bag:
        counts = bag.count_messages()
        announced = {name: topic.message_count for name, topic in bag.topics.items()}
    assert sum(counts.values()) == WBAG_MESSAGES
    assert counts == announced


def test_split_bag_messages_are_in_time_order(rosbag2_fixtures):
    """Read the split wbag: timestamps never decrease."""
    with BagSource(rosbag2_fixtures / 'mcap' / 'wbag') as bag:
        stamps = [message.timestamp_ns for message in bag.messages()]
    assert stamps == sorted(stamps)


@pytest.mark.parametrize('storage_dir', ['sqlite3', 'mcap'])
def test_talker_metadata_qos_mismatch_is_detected_and_not_empty(rosbag2_fixtures, storage_dir):
    """Read talker, whose metadata QoS is stale: flagged, 10 strings."""
    path = rosbag2_fixtures / storage_dir / 'talker'
    with Reader(path) as plain:  # what rosbags alone gives on this folder
        plain_count = sum(1 for _ in plain.messages())
    with BagSource(path) as bag:
        assert '/topic' in bag.qos_mismatches
        texts = [message.data for message in bag.messages(['/topic'])]
    assert plain_count == 0
    assert len(texts) == TALKER_STRINGS
    assert all(message.startswith(b'\x00\x01') for message in texts)  # CDR little endian


def test_bag_with_unknown_types_is_readable(rosbag2_fixtures):
    """Read a bag of uninstalled types: its raw messages are there."""
    with BagSource(rosbag2_fixtures / 'mcap' / 'bag_with_topics_and_service_events') as bag:
        counts = bag.count_messages()
        assert bag.topics['/test_topic1'].msgtype == 'test_msgs/msg/Strings'
    assert counts['/test_service1/_service_event'] == 4
    assert sum(counts.values()) == 10


def test_wrong_serialization_format_is_refused(rosbag2_fixtures):
    """Open wrong_rmw_test: BagError naming the format."""
    with pytest.raises(BagError, match='wrong_format'):
        BagSource(rosbag2_fixtures / 'sqlite3' / 'wrong_rmw_test').open()


def test_missing_path_is_refused(tmp_path):
    """Open a path that does not exist: BagError."""
    with pytest.raises(BagError, match='does not exist'):
        BagSource(tmp_path / 'nothing').open()


def test_folder_without_metadata_is_refused(tmp_path):
    """Open a folder without metadata.yaml: BagError."""
    with pytest.raises(BagError, match='not a rosbag2 bag'):
        BagSource(tmp_path).open()


def test_missing_data_file_is_refused(tmp_path, rosbag2_fixtures):
    """Open a bag whose data file is gone: BagError."""
    bag = shutil.copytree(rosbag2_fixtures / 'sqlite3' / 'talker', tmp_path / 'talker')
    (bag / 'talker.db3').unlink()
    with pytest.raises(BagError, match='missing'):
        BagSource(bag).open()


def test_garbage_data_file_is_refused(tmp_path, rosbag2_fixtures):
    """Open a bag whose data file is garbage: BagError."""
    bag = shutil.copytree(rosbag2_fixtures / 'mcap' / 'talker', tmp_path / 'talker')
    (bag / 'talker.mcap').write_bytes(b'not an mcap file' * 64)
    with pytest.raises(BagError, match='cannot read bag'):
        BagSource(bag).open()


def test_corrupt_chunk_is_a_bag_error(tmp_path):
    """Read a bag with a damaged chunk: BagError instead of silently fewer messages."""
    path = tmp_path / 'run'
    write_bag(path, SHORT_RUN, StorageFormat.MCAP)
    data_file = path / 'run.mcap'
    content = bytearray(data_file.read_bytes())
    (summary_start,) = struct.unpack_from('<Q', content, len(content) - MCAP_FOOTER_SIZE
                                          + MCAP_SUMMARY_OFFSET_FIELD)
    damaged = slice(len(content) // 8, summary_start - MCAP_RECORD_HEADER_SIZE)
    content[damaged] = random.Random(0).randbytes(damaged.stop - damaged.start)
    data_file.write_bytes(bytes(content))
    with BagSource(path) as bag:
        with pytest.raises(BagError, match='corrupt data'):
            bag.count_messages()


def test_written_bag_has_version_9_and_recorded_qos(tmp_path, storage):
    """Write a run: version 9, storage id and latched QoS in the metadata."""
    path = tmp_path / 'run'
    counts = write_bag(path, SHORT_RUN, storage)
    with BagSource(path) as bag:
        assert bag.count_messages() == counts
        reference = bag.topics['/reference']
    assert reference.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL
    metadata = (path / 'metadata.yaml').read_text()
    assert 'version: 9' in metadata
    assert f'storage_identifier: {storage.value}' in metadata


def test_writer_refuses_existing_path(tmp_path):
    """Create a writer on an existing path: BagError."""
    with pytest.raises(BagError, match='exists already'):
        open_writer(tmp_path, StorageFormat.MCAP)


def test_unknown_storage_name_is_refused():
    """Parse an unknown storage name: BagError."""
    with pytest.raises(BagError, match='unknown storage'):
        StorageFormat.parse('rosbag1')
