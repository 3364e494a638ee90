"""Selection by held-out groups (people): folds never split a group, and the choice is what works on new ones."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

from movement_common.baselines import DtwNearestNeighbour
from movement_common.datasets import load_labelled_dir, write_labelled_dir, write_sources
from movement_common.selection import group_folds, select_config
from movement_common.trajectory import Sample


def test_group_folds_keep_each_group_whole_and_balance_the_folds():
    labels = ['a', 'b'] * 12
    groups = [f'p{i % 6}' for i in range(24)]
    folds, k, why = group_folds(labels, groups, max_folds=3)
    assert (k, why) == (3, '')
    for g in set(groups):
        assert len({folds[i] for i, gi in enumerate(groups) if gi == g}) == 1
    assert sorted(np.bincount(folds).tolist()) == [8, 8, 8]
    folds, k, _ = group_folds(labels, groups, max_folds=10)
    assert k == 6   # leave one group out


def test_group_folds_refuse_a_class_only_one_group_performed():
    folds, k, why = group_folds(['a', 'a', 'b', 'b', 'c'], ['p1', 'p2', 'p1', 'p2', 'p1'])
    assert k == 0 and 'c' in why and not folds.any()
    assert group_folds(['a', 'b'], ['p1', 'p1'])[1] == 0


def _people(n_people: int, per_class: int, seed: int, noise: float = 0.8) -> list[Sample]:
    """Three shapes (one, two and three bumps along the first coordinate) performed by each person at a place of
    their own per shape (a large offset, the same every time: how a person stands for that action), the shapes
    themselves noisy. Within the taught people the place alone tells the class; for a new person only the
    shape does."""
    rng = np.random.default_rng(seed)
    out = []
    for p in range(n_people):
        places = rng.normal(0.0, 3.0, size=(3, 2))
        for c in range(3):
            for _ in range(per_class):
                t = np.linspace(0.0, 1.0, 40)
                bump = np.sin((c + 1) * np.pi * t) * (1 + 0.2 * rng.normal())
                x = np.column_stack([bump, 0.3 * t]) + rng.normal(0.0, noise, (40, 2)) + places[c]
                out.append(Sample(f'c{c}', t, x, meta={'group': f'p{p}'}))
    return out


@pytest.mark.slow  # two selections of DTW-1NN: seconds
def test_selection_by_people_chooses_what_works_on_new_people():
    """Folds that mix people keep the absolute place (it identifies a taught person's action); folds by person
    translate it away, and that is what recognizes new people."""
    taught, new = _people(5, 4, seed=1), _people(5, 4, seed=2)
    grouped, report = select_config(DtwNearestNeighbour, taught)
    assert report['scheme'] == 'leave-one-group-out' and report['groups'] == 5 and report['folds'] == 5
    mixed, mixed_report = select_config(DtwNearestNeighbour, [Sample(s.label, s.t, s.x) for s in taught])
    assert mixed_report['scheme'] != 'leave-one-group-out' and 'groups' not in mixed_report
    assert mixed.get('translate') == 'none' and grouped.get('translate', 'start') == 'start'

    def accuracy(overrides: dict) -> float:
        rec = DtwNearestNeighbour('default', **overrides).fit_samples(taught)
        return float(np.mean([rec.recognize(s.t, s.x).label == s.label for s in new]))

    assert accuracy(grouped) > accuracy(mixed) + 0.2


def test_without_groups_for_every_example_the_folds_are_stratified():
    taught = _people(3, 3, seed=3)
    taught[0].meta.pop('group')
    _, report = select_config(DtwNearestNeighbour, taught)
    assert report['scheme'] in ('stratified k-fold', 'leave-one-out') and 'without a group' in report['groups_unused']


def test_sources_file_gives_each_loaded_trajectory_its_group(tmp_path):
    samples = [Sample(label, np.linspace(0, 1, 5), np.zeros((5, 2)) + k, source=f'bag{k}:1.0',
                      meta={'group': f'p{k % 2}'}) for k, label in enumerate('aabb')]
    files = write_labelled_dir(samples, tmp_path)
    write_sources(tmp_path, files, samples)
    loaded = load_labelled_dir(tmp_path)
    assert [(s.label, s.meta['group'], s.meta['origin']) for s in loaded] == \
        [(s.label, s.meta['group'], s.source) for s in samples]
    (tmp_path / 'sources.csv').unlink()   # an older export without the file loads as before, without groups
    assert all('group' not in s.meta for s in load_labelled_dir(tmp_path))


def test_a_sources_file_with_a_wrong_header_is_an_error_naming_it(tmp_path):
    from movement_common.datasets import DataError

    write_labelled_dir([Sample('a', np.linspace(0, 1, 5), np.zeros((5, 2)))], tmp_path)
    (tmp_path / 'sources.csv').write_text('name,person\nx,y\n')
    with pytest.raises(DataError, match=r'sources\.csv:1'):
        load_labelled_dir(tmp_path)


class _PrefersNarrowWarping(DtwNearestNeighbour):
    """DTW-1NN whose ``auto`` tries a narrower warping band after its search, as the DMP and HMM try writer
    variations (``auto_prefer``)."""

    auto_prefer: ClassVar[dict] = {'window': 3}


@pytest.mark.slow  # two selections of DTW-1NN
def test_with_people_held_out_the_preferred_overrides_are_judged_on_them_not_on_probes():
    taught = _people(3, 2, seed=4)
    _, grouped = select_config(_PrefersNarrowWarping, taught)
    _, mixed = select_config(_PrefersNarrowWarping, [Sample(s.label, s.t, s.x) for s in taught])
    assert next(c for c in grouped['candidates'] if c['stage'] == 'writers').get('writer_probes') is None
    assert next(c for c in mixed['candidates'] if c['stage'] == 'writers')['writer_probes'] > 0
