"""``movrec bench``: recognition and training time, and accuracy, against a DTW-1NN reference run alongside.

Everything is measured in one process on the same letters (the canonical LASA split,
raw demonstrations, preprocessing included in the recognition time), so every figure
is printed next to the DTW-1NN figure and as a ratio: absolute times on a shared
machine say little, ratios from one run say more.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from movement_common.corruption import parse_condition
from movement_common.datasets import load_lasa_split
from movement_common.metrics import evaluate, prepare
from movement_common.outputs import check_output, write_json

from ..registry import recognizer_class

CONDITIONS = ('original', 'broken-pen', 'snr:35', 'snr:30', 'snr:25', 'snr:20', 'snr:15', 'snr:10', 'snr:5',
              'snr:1')
SUBJECTS = (('dmp', 'default'), ('hmm', 'default'), ('dmp', 'thesis'), ('hmm', 'thesis'))
REFERENCE = ('dtw', 'default')


def register(sub) -> None:
    p = sub.add_parser('bench', help='time and accuracy of the recognizers against DTW-1NN',
                       description='Per-letter recognition time (preprocessing included), training time and '
                                   'accuracy under each condition, for each recognizer and a DTW-1NN reference '
                                   '(dtaidistance, band 15) on the same letters in the same run.')
    p.add_argument('--repeats', type=int, default=3,
                   help='passes over the test letters for the timing (with --online: of the final CPU time)')
    p.add_argument('--seed', type=int, default=0, help='seed of the corruptions')
    p.add_argument('--json', metavar='OUT', help='write all figures as JSON')
    p.add_argument('--online', nargs='+', metavar='MODEL',
                   help='instead: what one update of a movement in progress costs with these model files '
                        '(movrec/lab/online_bench.py)')
    p.set_defaults(func=run)


def _time_recognition(rec, samples, repeats: int) -> float:
    """Median seconds per letter of ``recognize(t, x)`` on raw letters, over ``repeats`` passes."""
    per_pass = []
    for _ in range(repeats):
        started = time.perf_counter()
        for s in samples:
            rec.recognize(s.t, s.x)
        per_pass.append((time.perf_counter() - started) / len(samples))
    return float(np.median(per_pass))


def run(args: argparse.Namespace) -> int:
    if args.repeats < 1:
        raise ValueError('--repeats must be at least 1')
    if args.online:
        return _run_online(args)
    if args.json:
        check_output(args.json, 'JSON result')
    train, test = load_lasa_split('train'), load_lasa_split('test')
    prepared = {c: prepare(test, parse_condition(c), seed=args.seed) for c in CONDITIONS}
    rows = {}
    for kind, config in (REFERENCE, *SUBJECTS):
        name = f'{kind}/{config}'
        started = time.perf_counter()
        rec = recognizer_class(kind)(config).fit_samples(train)
        train_s = time.perf_counter() - started
        per_letter = _time_recognition(rec, test, args.repeats)
        acc = {c: evaluate(rec, test, parse_condition(c), prepared=prepared[c]).accuracy for c in CONDITIONS}
        rows[name] = {'train_s': train_s, 'ms_per_letter': 1000 * per_letter, 'accuracy': acc}
        print(f'  measured {name}: {1000 * per_letter:.3f} ms per letter, trained in {train_s:.2f} s', flush=True)
    ref = rows['/'.join(REFERENCE)]
    print()
    print(f'Canonical LASA split: {len(train)} training, {len(test)} test letters; '
          f'reference {"/".join(REFERENCE)} (dtaidistance DTW, Sakoe-Chiba band 15).')
    print(f'{"recognizer":<14}{"ms/letter":>10}{"x faster":>10}{"train s":>9}{"vs ref":>8}')
    for name, r in rows.items():
        print(f'{name:<14}{r["ms_per_letter"]:>10.3f}{ref["ms_per_letter"] / r["ms_per_letter"]:>10.1f}'
              f'{r["train_s"]:>9.2f}{r["train_s"] / max(ref["train_s"], 1e-9):>8.1f}')
    print()
    print('accuracy % (and ratio to the reference)')
    print(f'{"condition":<12}' + ''.join(f'{n:>20}' for n in rows))
    for c in CONDITIONS:
        cells = []
        for r in rows.values():
            a, b = r['accuracy'][c], ref['accuracy'][c]
            cells.append(f'{100 * a:6.1f} ({a / b if b else float("nan"):4.2f})')
        print(f'{c:<12}' + ''.join(f'{cell:>20}' for cell in cells))
    if args.json:
        write_json(args.json, {'reference': '/'.join(REFERENCE), 'rows': rows}, 'JSON result')
    return 0


def _run_online(args: argparse.Namespace) -> int:
    from ..lab.online_bench import bench_model, format_row

    rows = []
    for path in args.online:
        rows.append(bench_model(path, repeats=args.repeats))
        print(format_row(rows[-1]), flush=True)
    if args.json:
        write_json(args.json, {'online': rows}, 'JSON result')
    return 0
