"""The open-set development shapes: every family written, seeded, labelled as no letter."""

from __future__ import annotations

import numpy as np

from movement_common.datasets import load_lasa
from movement_common.tags import is_letter_label
from movement_synthesis.novel_shapes import FAMILIES, NEAR_VOCABULARY, novel_movements, novel_shapes, rewrite


def test_every_family_gives_a_plausible_seeded_movement():
    shapes = novel_shapes(2, seed=4)
    assert len(shapes) == 2 * len(FAMILIES) and set(NEAR_VOCABULARY) <= set(FAMILIES)
    for s in shapes:
        assert s.x.shape == (len(s.t), 2) and np.all(np.isfinite(s.x)) and np.all(np.diff(s.t) > 0)
        assert 1.0 <= s.t[-1] - s.t[0] <= 4.0 and 0.1 <= np.ptp(s.x, axis=0).max() <= 0.6
    again = novel_shapes(2, seed=4)
    assert all(np.array_equal(a.x, b.x) for a, b in zip(shapes, again, strict=True))


def test_scene_movements_are_no_letters_and_rewritten_letters_keep_their_label():
    moves = novel_movements(40, seed=1)
    assert len(moves) == 40 and not any(is_letter_label(m.label) for m in moves)
    assert len({m.label for m in moves}) == len(FAMILIES)
    letter = load_lasa(demos=[1], shapes=['GShape'])[0]
    r = rewrite(letter, np.random.default_rng(0))
    assert r.label == 'GShape' and r.source == letter.source and np.all(np.isfinite(r.x))
