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
from dataclasses import replace
from pathlib import Path

import numpy as np

from movement_common.datasets import load_lasa
from movement_common.fusion import LetterGate
from movement_common.outputs import check_output, write_json, write_text
from movement_common.recognizer import UNKNOWN
from movement_synthesis.novel_shapes import NEAR_VOCABULARY, novel_shapes, rewrite

from ..gesture_logs import is_near_vocabulary, load_gesture_logs
from ..registry import recognizer_class
from .house_analysis import load_default_models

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


# --- judged on other people's shapes ----------------------------------------------------------------------

def _share(flags) -> float | None:
    flags = np.asarray(flags, dtype=bool)
    return float(flags.mean()) if flags.size else None


def gate_passes(recognitions: dict[str, object], gate) -> bool:
    """Whether the house gate (:class:`movement_common.fusion.LetterGate`) would send a letter for one movement
    seen by one camera, from each recognizer's final Recognition. No shape: pen logs have no depth or body,
    so only the recognizers' part of the gate (confidence, agreement, each score, open set) is judged."""
    from movement_common.fusion import Evidence, View

    view = View('', '1', 0)
    for kind, r in recognitions.items():
        view.evidence[kind] = Evidence(kind, '', '1', 0, r.label, float(r.confidence),
                                       dict(zip(r.class_names, (float(v) for v in r.scores), strict=True)), 0.0, 1.0)
    return gate.judge([view]).accepted


def judge(shapes, letters, models: dict, near) -> dict:
    """Per recognizer how many ``shapes`` (movements outside the vocabulary) are ``unknown``, how many pass the
    house gate (``open_set`` any, all, off), and each recognizer's accuracy on the known ``letters`` with and
    without the open set: the issue's three figures. ``near(sample)``: nearly a vocabulary shape (counted
    apart: it may fairly pass)."""
    from movement_common.fusion import GateConfig

    is_near = np.array([bool(near(s)) for s in shapes])
    families = np.array([s.label.split(':', 1)[-1] for s in shapes])
    res: dict = {'n_shapes': len(shapes), 'n_near': int(is_near.sum()), 'n_letters': len(letters),
                 'recognizers': {}, 'gate': {}, 'families': sorted(set(families))}
    recs: dict[str, list] = {}
    for kind, model in models.items():
        model.use_open_set = True
        recs[kind] = [model.recognize(s.t, s.x) for s in shapes]
        unknown = np.array([r.label == UNKNOWN for r in recs[kind]])
        truth = [s.label for s in letters]
        with_os = [model.recognize(s.t, s.x) for s in letters]
        model.use_open_set = False
        without = [model.recognize(s.t, s.x) for s in letters]
        model.use_open_set = True
        res['recognizers'][kind] = {
            'unknown_far': _share(unknown[~is_near]), 'unknown_near': _share(unknown[is_near]),
            'unknown_all': _share(unknown),
            'unknown_by_family': {f: _share(unknown[families == f]) for f in res['families']},
            'best_by_family': {f: _most_common([r.best_label for r, g in zip(recs[kind], families) if g == f])
                               for f in res['families']},
            'letters_right': float(np.mean([r.label == y for r, y in zip(with_os, truth)])) if letters else None,
            'letters_right_without_open_set': (float(np.mean([r.label == y for r, y in zip(without, truth)]))
                                               if letters else None),
            'letters_unknown': int(sum(r.label == UNKNOWN for r in with_os)),
            'threshold': model.open_set.threshold if model.open_set is not None else None}
    for mode in ('any', 'all', 'off'):
        gate = LetterGate(replace(GateConfig(), open_set=mode))
        passed = np.array([gate_passes({k: recs[k][i] for k in recs}, gate) for i in range(len(shapes))])
        res['gate'][mode] = {'letter_far': _share(passed[~is_near]), 'letter_near': _share(passed[is_near]),
                             'letter_all': _share(passed),
                             'letter_by_family': {f: _share(passed[families == f]) for f in res['families']}}
    return res


def _most_common(labels: list[str]) -> str:
    if not labels:
        return ''
    values, counts = np.unique(labels, return_counts=True)
    return str(values[int(np.argmax(counts))])


def judge_report(res: dict, source: str) -> str:
    def pct(v):
        return '-' if v is None else f'{100 * v:.1f} %'

    lines = ['# Open set judged on other people\'s shapes', '',
             f'Shapes: {res["n_shapes"]} from `{source}` ({res["n_near"]} nearly a vocabulary shape, counted apart); '
             f'letters: {res["n_letters"]} canonical LASA test letters (demos 4-7). The default models (trained on '
             'LASA demos 1-3, kappa as chosen on the development sets) - nothing here was tuned on these shapes. '
             'Gate: the house gate\'s recognizer tests (confidence, agreement, each score, open set) on one view; '
             'no shape test (pen logs have no body).', '',
             '| recognizer | unknown: shapes | nearly-vocabulary shapes | all | letters right (open set) | '
             'letters right (no open set) | letters unknown |', '|---|---|---|---|---|---|---|']
    for kind, r in res['recognizers'].items():
        lines.append(f'| {kind} | {pct(r["unknown_far"])} | {pct(r["unknown_near"])} | {pct(r["unknown_all"])} | '
                     f'{pct(r["letters_right"])} | {pct(r["letters_right_without_open_set"])} | '
                     f'{r["letters_unknown"]} |')
    lines += ['', '| gate open_set | no letter: shapes | nearly-vocabulary shapes | all |', '|---|---|---|---|']
    for mode, g in res['gate'].items():
        lines.append(f'| {mode} | {pct(None if g["letter_far"] is None else 1 - g["letter_far"])} | '
                     f'{pct(None if g["letter_near"] is None else 1 - g["letter_near"])} | '
                     f'{pct(None if g["letter_all"] is None else 1 - g["letter_all"])} |')
    kinds = list(res['recognizers'])
    lines += ['', '| shape | ' + ' | '.join(f'{k} unknown (best class)' for k in kinds) + ' | gate (any): no letter |',
              '|---|' + '---|' * (len(kinds) + 1)]
    for f in res['families']:
        cells = [f'{pct(res["recognizers"][k]["unknown_by_family"][f])} ({res["recognizers"][k]["best_by_family"][f]})'
                 for k in kinds]
        passed = res['gate']['any']['letter_by_family'][f]
        lines.append(f'| {f} | ' + ' | '.join(cells) + f' | {pct(None if passed is None else 1 - passed)} |')
    return '\n'.join(lines) + '\n'


def main_judge(out: Path, source: Path) -> Path:
    """``movrec experiment open-set --judge LOGS``: the default models on other people's gesture logs."""
    out = Path(out)
    check_output(out / 'judged.md')
    shapes = load_gesture_logs(source)
    letters = load_lasa(demos=[4, 5, 6, 7])
    res = judge(shapes, letters, load_default_models(), is_near_vocabulary)
    res['source'] = Path(source).name   # where the user keeps the logs is theirs
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / 'judged.json', res)
    path = out / 'judged.md'
    write_text(path, judge_report(res, Path(source).name))
    return path
