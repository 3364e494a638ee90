"""The export refuses a directory that is not an export with a type of its own (the editor answers 409)."""

from __future__ import annotations

import numpy as np
import pytest

from movement_common.bags import SkeletonBagWriter, SkeletonFrame
from movement_common.trajectory import Sample
from movrec.tagging.export import ExportError, ExportRefused, write_export


def test_an_existing_directory_that_is_no_export_is_refused_not_failed(tmp_path):
    (tmp_path / 'mine').mkdir()
    sample = Sample('a', np.linspace(0.0, 1.0, 5), np.zeros((5, 2)))
    with pytest.raises(ExportRefused, match='not replacing'):
        write_export([sample], tmp_path / 'mine', 'test')
    with pytest.raises(ExportError) as nothing:
        write_export([], tmp_path / 'new', 'test')
    assert not isinstance(nothing.value, ExportRefused)


def test_the_export_says_who_each_trajectory_came_from_and_train_reads_it_back(tmp_path):
    """``sources.csv`` beside the trajectories: the recording's person (``movrec.person`` of its bag) or, when
    the bag does not say, the recording; the labelled-directory loader puts it into each sample's group."""
    from movement_common.datasets import load_labelled_dir
    from movement_common.layouts import KINECT_V1
    from movement_common.tags import Tag
    from movrec.tagging.export import recording_group, tag_samples

    bags = {}
    for name, custom in (('clip_07', {'movrec.person': 's03'}), ('kitchen_1', {})):
        bags[name] = tmp_path / name
        with SkeletonBagWriter(bags[name], custom_data=custom) as w:
            w.write(SkeletonFrame(stamp_ns=10**9, body_id=1, layout=KINECT_V1,
                                  positions=np.ones((KINECT_V1.n_joints, 3)),
                                  confidence=np.full(KINECT_V1.n_joints, 2, dtype=np.uint8)))
    assert recording_group(bags['clip_07']) == 's03' and recording_group(bags['kitchen_1']) == 'kitchen_1'
    assert recording_group(tmp_path / 'not_a_bag') == 'not_a_bag'
    t = np.linspace(0.0, 2.0, 21)
    hand = np.column_stack([t, t ** 2, np.zeros_like(t)])
    samples = []
    for name, bag in bags.items():
        got, _ = tag_samples([Tag('wave', 0.2, 1.0), Tag('drink', 1.1, 1.9)], t, hand, name,
                             group=recording_group(bag))
        samples += got
    write_export(samples, tmp_path / 'export', 'test')
    loaded = load_labelled_dir(tmp_path / 'export')
    assert sorted((s.label, s.meta['group'], s.meta['origin']) for s in loaded) == [
        ('drink', 'kitchen_1', 'kitchen_1:1.100000'), ('drink', 's03', 'clip_07:1.100000'),
        ('wave', 'kitchen_1', 'kitchen_1:0.200000'), ('wave', 's03', 'clip_07:0.200000')]


def test_an_export_to_a_relative_directory_names_its_files_relative_to_it(tmp_path, monkeypatch):
    from movement_common.datasets import load_labelled_dir

    monkeypatch.chdir(tmp_path)
    samples = [Sample('a', np.linspace(0.0, 1.0, 5), np.zeros((5, 3)) + k, source=f'bag{k}', meta={'group': f'p{k}'})
               for k in range(2)]
    write_export(samples, 'export', 'test')
    assert (tmp_path / 'export' / 'sources.csv').read_text().splitlines()[1] == 'a/a_0001.csv,p0,bag0'
    assert [s.meta['group'] for s in load_labelled_dir('export')] == ['p0', 'p1']
