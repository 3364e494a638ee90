"""Open-set rejection in the DMP recognizer: a shape none of its classes explains is unknown, scores kept."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_recognizer.recognizer import DmpRecognizer
from movement_common.datasets import load_lasa
from movement_common.model_io import load_model, save_model
from movement_common.recognizer import UNKNOWN

SHAPES = ['Angle', 'GShape', 'Sshape', 'WShape', 'Zshape', 'Line']


def circle(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A circle written in about 2 s with a little jitter: in no LASA vocabulary."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, 60)
    a = np.pi / 2 + 2 * np.pi * t / 2.0
    x = 0.2 * np.column_stack([np.cos(a), np.sin(a)]) + rng.normal(0.0, 0.002, (60, 2))
    return t, x


@pytest.fixture(scope='module')
def fitted():
    return DmpRecognizer('default').fit_samples(load_lasa((1, 2, 3), SHAPES))


def test_a_circle_is_unknown_with_its_scores_kept(fitted):
    r = fitted.recognize(*circle())
    assert r.label == UNKNOWN and r.rejected
    assert r.best_label in SHAPES
    assert r.scores.shape == (len(SHAPES),) and r.scores.sum() == pytest.approx(1.0)
    assert r.novelty > fitted.open_set.threshold
    fitted.use_open_set = False
    try:
        assert fitted.recognize(*circle()).label == r.best_label
    finally:
        fitted.use_open_set = True


def test_known_letters_of_unseen_demonstrations_are_not_unknown(fitted):
    for s in load_lasa((4, 5, 6, 7), SHAPES):
        r = fitted.recognize(s.t, s.x)
        assert r.label == s.label, (s.label, r.best_label, r.novelty, fitted.open_set.threshold)


def test_partials_are_never_unknown_for_novelty(fitted):
    t, x = circle()
    r = fitted.recognize(t, x, partial=True)
    assert r.label != UNKNOWN and np.isnan(r.novelty)


def test_the_threshold_round_trips_and_old_model_files_still_load(fitted, tmp_path):
    path = tmp_path / 'dmp.npz'
    fitted.save(path)
    loaded = DmpRecognizer.load(path)
    assert loaded.open_set == fitted.open_set
    assert loaded.summary['open_set']['threshold'] == pytest.approx(fitted.open_set.threshold, abs=1e-4)
    assert loaded.recognize(*circle()).novelty == pytest.approx(fitted.recognize(*circle()).novelty)
    # A model file written before open-set rejection (no open_set array) loads and never says unknown for novelty.
    model = load_model(path)
    del model.arrays['open_set']
    old = tmp_path / 'old.npz'
    save_model(old, model)
    legacy = DmpRecognizer.load(old)
    assert legacy.open_set is None
    r = legacy.recognize(*circle())
    assert r.label == r.best_label and np.isnan(r.novelty)


def test_white_noise_on_a_known_letter_is_not_taken_for_novelty(fitted):
    from movement_common.corruption import parse_condition
    from movement_common.metrics import evaluate

    test = load_lasa((4, 5, 6, 7), SHAPES)
    with_open_set = evaluate(fitted, test, parse_condition('snr:10'), seed=1).accuracy
    fitted.use_open_set = False
    try:
        without = evaluate(fitted, test, parse_condition('snr:10'), seed=1).accuracy
    finally:
        fitted.use_open_set = True
    assert with_open_set >= without - 1 / len(test)


def test_the_thesis_configuration_rejects_nothing_for_novelty():
    rec = DmpRecognizer('thesis').fit_samples(load_lasa((1, 2, 3), SHAPES))
    assert rec.open_set is None
    r = rec.recognize(*circle())
    assert r.label == r.best_label and np.isnan(r.novelty)


def test_a_closed_stroke_is_unknown_even_where_a_class_fits_it(fitted):
    from dataclasses import replace

    from movement_common.open_set import closure
    from movement_common.trajectory import preprocess

    # No training letter of this vocabulary ends where it started, so the bound is a share of theirs.
    trained = [preprocess(s.t, s.x, **fitted.preprocessing)[1] for s in load_lasa((1, 2, 3), SHAPES)]
    assert 0 < fitted.open_set.min_closure < min(closure(x) for x in trained)
    loose = replace(fitted.open_set, threshold=1e9)   # the fit measure alone would accept anything
    kept = fitted.open_set
    fitted.open_set = loose
    try:
        r = fitted.recognize(*circle())
        assert r.label == UNKNOWN and r.novelty == np.inf and r.best_label in SHAPES
        letter = load_lasa((4,), ['Sshape'])[0]
        assert fitted.recognize(letter.t, letter.x).label == 'Sshape'
        assert fitted.recognize(*circle(), partial=True).label != UNKNOWN   # partials are not tested
    finally:
        fitted.open_set = kept
