"""What a bag directory is: one rule for Autotag's search and for what the bag writer may replace."""

from __future__ import annotations

import pytest

from movement_common.bags import BagError, SkeletonBagWriter, is_bag_dir


def test_a_bag_is_its_metadata_or_its_storage_files(tmp_path):
    (tmp_path / 'meta').mkdir()
    (tmp_path / 'meta' / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    (tmp_path / 'lost_metadata').mkdir()
    (tmp_path / 'lost_metadata' / 'lost_metadata_0.mcap').write_bytes(b'')
    (tmp_path / 'plain').mkdir()
    (tmp_path / 'plain' / 'notes.txt').write_text('not a bag')
    (tmp_path / 'file.mcap').write_bytes(b'')
    assert is_bag_dir(tmp_path / 'meta') and is_bag_dir(tmp_path / 'lost_metadata')
    assert not is_bag_dir(tmp_path / 'plain') and not is_bag_dir(tmp_path / 'file.mcap')
    assert not is_bag_dir(tmp_path / 'missing')


def test_the_writer_replaces_only_a_bag(tmp_path):
    (tmp_path / 'plain').mkdir()
    with pytest.raises(BagError, match='not a bag'):
        SkeletonBagWriter(tmp_path / 'plain', overwrite=True)
    (tmp_path / 'half').mkdir()
    (tmp_path / 'half' / 'half_0.db3').write_bytes(b'')
    SkeletonBagWriter(tmp_path / 'half', overwrite=True)  # a bag that lost its metadata may be replaced
