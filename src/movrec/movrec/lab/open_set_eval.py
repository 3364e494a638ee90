"""``movrec experiment open-set``: how often each recognizer says ``unknown`` for shapes it never learned,
and what that costs on letters it knows, on development sets made from LASA's *training* demonstrations only.

Why this design: the open-set threshold (:mod:`movement_common.open_set`, ``kappa``) must be chosen on
shapes outside the vocabulary, never on the shapes it is judged on, and without touching the canonical
test letters whose accuracy it must keep. Each fold here:

- holds ``1/folds`` of the LASA classes out of training (leave-classes-out) and one of the three training
  demonstrations of the others (leave-demo-out);
- trains each recognizer (its ``default`` configuration, open-set calibration included) on the remaining
  two demonstrations of the kept classes;
- scores **known** letters (the held-out demonstration of each kept class), the same **rewritten** with the
  variability of the generated shapes (:func:`movement_synthesis.novel_shapes.rewrite`: another writer, as far as this
  can say), **held-out classes** (every
  training demonstration of the classes left out) and **generated shapes** (:mod:`movement_synthesis.novel_shapes`,
  a seed per fold; the families nearly a LASA shape are reported apart).

Every figure is given for a sweep of ``kappa`` (a shape is novel when its novelty exceeds ``kappa`` times the
model's own held-out q90), so the choice can be read off: the table marks each recognizer's ``open_set_kappa``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from movement_common.datasets import load_lasa
from movement_common.outputs import check_output, write_json, write_text
from movement_synthesis.novel_shapes import NEAR_VOCABULARY, novel_shapes, rewrite

from ..registry import recognizer_class

KAPPAS = (2.0, 2.5, 3.0, 4.0, 5.0, 6.0)


def _ratios(rec, samples) -> tuple[np.ndarray, np.ndarray]:
    """Novelty over the model's held-out q90 (the kappa at which each would just pass) and the best labels."""
    out, labels = [], []
    for s in samples:
        r = rec.recognize(s.t, s.x)
        out.append(r.novelty / rec.open_set.q90)
        labels.append(r.best_label)
    return np.asarray(out), np.asarray(labels)


def run(folds: int = 3, per_family: int = 6, seed: int = 0, recognizers=('dmp', 'hmm'), log=None) -> dict:
    log = log or (lambda text: print(text, file=sys.stderr))
    demos = load_lasa(demos=[1, 2, 3])
    classes = sorted({s.label for s in demos})
    rng = np.random.default_rng(seed)
    held = np.array_split(rng.permutation(classes), folds)
    result: dict = {'folds': folds, 'kappas': list(KAPPAS), 'recognizers': {}}
    for kind in recognizers:
        parts: dict[str, list] = {'known': [], 'known_right': [], 'rewritten': [], 'rewritten_right': [],
                                  'held_out_classes': [], 'shapes': [], 'shapes_near': []}
        for f, out_classes in enumerate(held):
            out_set = set(out_classes)
            left_demo = f % 3  # which of each kept class's three demonstrations is left out
            kept = [s for s in demos if s.label not in out_set]
            by_class: dict[str, list] = {}
            for s in kept:
                by_class.setdefault(s.label, []).append(s)
            train = [s for c in sorted(by_class) for i, s in enumerate(by_class[c]) if i != left_demo]
            known = [by_class[c][left_demo] for c in sorted(by_class) if len(by_class[c]) > left_demo]
            started = time.process_time()
            rec = recognizer_class(kind)('default').fit_samples(train)
            log(f'open-set {kind} fold {f + 1}/{folds}: held out {", ".join(out_classes)}; trained in '
                f'{time.process_time() - started:.1f} s CPU; calibration {rec.summary.get("open_set")}')
            k_ratio, k_label = _ratios(rec, known)
            parts['known'] += list(k_ratio)
            parts['known_right'] += list(k_label == np.array([s.label for s in known]))
            rewritten = [rewrite(s, np.random.default_rng([seed, f, i])) for i, s in enumerate(known)]
            r_ratio, r_label = _ratios(rec, rewritten)
            parts['rewritten'] += list(r_ratio)
            parts['rewritten_right'] += list(r_label == np.array([s.label for s in known]))
            parts['held_out_classes'] += list(_ratios(rec, [s for s in demos if s.label in out_set])[0])
            shapes = novel_shapes(per_family, seed=seed * 100 + f)
            ratios = _ratios(rec, shapes)[0]
            near = np.array([s.label.split(':', 1)[1] in NEAR_VOCABULARY for s in shapes])
            parts['shapes'] += list(ratios[~near])
            parts['shapes_near'] += list(ratios[near])
        right = np.array(parts['known_right'], dtype=bool)
        known = np.array(parts['known'])
        r_right = np.array(parts['rewritten_right'], dtype=bool)
        rewritten = np.array(parts['rewritten'])
        rows = {}
        for kappa in KAPPAS:
            rows[str(kappa)] = {
                'known_right_kept': float(np.mean(known[right] <= kappa)) if right.any() else None,
                'known_rejected': int(np.sum(known > kappa)),
                'rewritten_right_kept': float(np.mean(rewritten[r_right] <= kappa)) if r_right.any() else None,
                'held_out_classes_rejected': float(np.mean(np.array(parts['held_out_classes']) > kappa)),
                'shapes_rejected': float(np.mean(np.array(parts['shapes']) > kappa)),
                'shapes_near_rejected': float(np.mean(np.array(parts['shapes_near']) > kappa)),
            }
        result['recognizers'][kind] = {
            'n_known': len(known), 'n_known_right': int(right.sum()), 'n_rewritten_right': int(r_right.sum()),
            'n_held_out_classes': len(parts['held_out_classes']), 'n_shapes': len(parts['shapes']),
            'n_shapes_near': len(parts['shapes_near']), 'by_kappa': rows,
            'kappa': recognizer_class(kind).open_set_kappa,
            'known_ratio_max_right': float(known[right].max()) if right.any() else None}
    return result


def report(res: dict) -> str:
    lines = ['# Open-set rejection on the development sets', '',
             f'{res["folds"]} folds; each holds a share of the LASA classes and one training demonstration of the '
             'others out of training; models trained on the other two demonstrations (LASA demos 1-3 only: the '
             'canonical test letters are never used). A shape is `unknown` when its novelty exceeds kappa times '
             'the model\'s held-out q90; each recognizer\'s own kappa is marked *.', '',
             '| recognizer | kappa | known letters: right ones kept | known rejected | known letters rewritten: right '
             'ones kept | held-out LASA classes rejected | generated shapes rejected | nearly-vocabulary shapes '
             'rejected |',
             '|---|---|---|---|---|---|---|---|']
    for kind, r in res['recognizers'].items():
        for kappa, row in r['by_kappa'].items():
            mark = '*' if float(kappa) == r['kappa'] else ''
            kept = f'{100 * row["known_right_kept"]:.1f} %' if row['known_right_kept'] is not None else '-'
            rkept = f'{100 * row["rewritten_right_kept"]:.1f} %' if row['rewritten_right_kept'] is not None else '-'
            lines.append(f'| {kind} | {kappa}{mark} | {kept} of {r["n_known_right"]} | {row["known_rejected"]} of '
                         f'{r["n_known"]} | {rkept} of {r["n_rewritten_right"]} | '
                         f'{100 * row["held_out_classes_rejected"]:.1f} % of '
                         f'{r["n_held_out_classes"]} | {100 * row["shapes_rejected"]:.1f} % of {r["n_shapes"]} | '
                         f'{100 * row["shapes_near_rejected"]:.1f} % of {r["n_shapes_near"]} |')
    return '\n'.join(lines) + '\n'


def main(out: Path, folds: int = 3, per_family: int = 6, seed: int = 0) -> Path:
    out = Path(out)
    check_output(out / 'report.md')
    res = run(folds, per_family, seed)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / 'report.json', res)
    path = out / 'report.md'
    write_text(path, report(res))
    return path
