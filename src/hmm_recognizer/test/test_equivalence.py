"""The typed configuration and named state changed no result: scores, predictions and learned parameters of
small fits equal those the dict-and-tuple code gave (``data/equivalence_reference.json``).

The reference was written by this module's :func:`compute` run on the code before ``hmm_recognizer.config``
existed (``python test_equivalence.py OUT.json`` with that code first on the path), so :func:`compute` uses
only what both have: the recognizer's keywords, ``fit_samples``, ``recognize``, ``online_stream``,
``get_arrays`` and :func:`movement_common.selection.select_config`. The comparison allows a relative 1e-7
for another machine's floating point; on the machine that wrote the reference they were bit-identical.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from hmm_recognizer.recognizer import HmmRecognizer
from movement_common.datasets import load_lasa
from movement_common.selection import select_config

REFERENCE = Path(__file__).with_name('data') / 'equivalence_reference.json'
SHAPES = ['Angle', 'GShape', 'WShape']
#: (name, configuration, overrides): the thesis model, the default one (beginning models, online models,
#: calibration, open set) and writer variations with noisy training copies (the augmentation paths).
CASES = [('thesis', 'thesis', {}), ('default', 'default', {}),
         ('augmented', 'default', {'augment_writers': 1, 'augment_copies': 2, 'prefix_fractions': [0.5],
                                   'online': None})]


def _plain(a) -> list | float:
    return np.asarray(a, dtype=float).tolist()


def compute() -> dict:
    """Every case's learned-array sums, and per test letter its label, scores, novelty, partial scores and online
    read-outs; then a selection on the training letters (its choice and every candidate's held-out result)."""
    train, test = load_lasa((1, 2, 3), SHAPES), load_lasa((4, 5), SHAPES)
    out: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        for name, config, overrides in CASES:
            rec = HmmRecognizer(config, **overrides).fit_samples(train)
            case: dict = {'arrays': {k: [float(np.sum(v)), float(np.sum(np.abs(v)))]
                                     for k, v in sorted(rec.get_arrays().items())}, 'letters': []}
            for s in test:
                r = rec.recognize(s.t, s.x)
                n = len(s.t) // 2
                stream = rec.online_stream()
                for t, p in zip(s.t[:n], s.x[:n], strict=True):
                    stream.add(float(t), p)
                online = stream.scores()
                case['letters'].append({
                    'label': r.label, 'scores': _plain(r.scores), 'novelty': float(r.novelty),
                    'partial': _plain(rec.recognize(s.t[:n], s.x[:n], partial=True).scores),
                    'online': None if online is None else _plain(online)})
            out[name] = case
        choice, report = select_config(HmmRecognizer, train)
    out['selection'] = {'choice': choice, 'candidates': [
        {k: c[k] for k in ('stage', 'overrides', 'cv_correct', 'cv_nll')} for c in report['candidates']]}
    return out


def _close(got, want, where: str) -> None:
    if isinstance(want, dict):
        assert set(got) == set(want), where
        for k in want:
            _close(got[k], want[k], f'{where}.{k}')
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _close(g, w, f'{where}[{i}]')
    elif isinstance(want, float) and not isinstance(got, str):
        if np.isnan(want):
            assert np.isnan(got), where
        else:
            assert got == pytest.approx(want, rel=1e-7, abs=1e-300), where
    else:
        assert got == want, where


#: Selection stages (and the preprocessing choice without scaling) added after the reference was written: their
#: candidates are left out of the comparison (the
#: choice, and every other candidate, must still be the reference's, so none of them may have been chosen).
NEWER_STAGES = ('resampling', 'covariance prior')


@pytest.mark.slow
def test_results_equal_those_of_the_untyped_code():
    want = json.loads(REFERENCE.read_text())
    got = json.loads(json.dumps(compute()))  # the same JSON form (NaN as NaN, tuples as lists)
    got['selection']['candidates'] = [c for c in got['selection']['candidates'] if c['stage'] not in NEWER_STAGES
                                      and c['overrides'].get('scale') != 'none']   # a newer preprocessing choice
    _close(got, want, 'reference')


if __name__ == '__main__':
    Path(sys.argv[1]).write_text(json.dumps(compute(), indent=1, sort_keys=True) + '\n')
