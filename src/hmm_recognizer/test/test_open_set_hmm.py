"""Open-set rejection in the HMM recognizer: a shape none of its class models explains is unknown, scores kept."""

from __future__ import annotations

import numpy as np
import pytest

from hmm_recognizer.recognizer import HmmRecognizer
from movement_common.datasets import load_lasa
from movement_common.recognizer import UNKNOWN

SHAPES = ['Angle', 'GShape', 'Sshape', 'WShape', 'Zshape', 'Line']


def star() -> tuple[np.ndarray, np.ndarray]:
    """A five-pointed star written in one stroke in about 3 s: in no LASA vocabulary."""
    a = np.pi / 2 + np.arange(6) * 4 * np.pi / 5
    corners = 0.2 * np.column_stack([np.cos(a), np.sin(a)])
    t = np.linspace(0.0, 3.0, 90)
    u = np.linspace(0.0, 5.0, 90)
    x = np.column_stack([np.interp(u, np.arange(6), corners[:, k]) for k in range(2)])
    return t, x + np.random.default_rng(0).normal(0.0, 0.002, x.shape)


@pytest.fixture(scope='module')
def fitted():
    return HmmRecognizer('default', online=None).fit_samples(load_lasa((1, 2, 3), SHAPES))


def test_a_star_is_unknown_with_its_scores_kept_and_known_letters_are_not(fitted, tmp_path):
    r = fitted.recognize(*star())
    assert r.label == UNKNOWN and r.best_label in SHAPES
    assert r.scores.sum() == pytest.approx(1.0) and r.novelty > fitted.open_set.threshold
    for s in load_lasa((4, 5, 6, 7), SHAPES):
        assert fitted.recognize(s.t, s.x).label == s.label
    path = tmp_path / 'hmm.npz'
    fitted.save(path)
    loaded = HmmRecognizer.load(path)
    assert loaded.open_set == fitted.open_set
    assert loaded.recognize(*star()).label == UNKNOWN
