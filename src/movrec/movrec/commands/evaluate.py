"""``movrec evaluate``: accuracy, confusion matrix and per-sample scores of a model on labelled data."""

from __future__ import annotations

import argparse
import warnings

from movement_common.corruption import parse_condition
from movement_common.datasets import DataWarning, select_data
from movement_common.metrics import early_curve, evaluate, format_confusion
from movement_common.outputs import check_output, write_json

from ..errors import CommandError
from ..registry import load_recognizer


def register(sub) -> None:
    p = sub.add_parser('evaluate', help='evaluate a model file on labelled data',
                       description='Classify every trajectory (thesis preprocessing, then the condition) '
                                   'and print accuracy and the confusion matrix.')
    p.add_argument('--model', required=True)
    p.add_argument('--data', required=True, help='"lasa" or a directory of <label>/<name>.csv files')
    p.add_argument('--split', default=None, choices=('train', 'test', 'all'),
                   help='default: the test part of a split the data carry (LASA demos 4-7, a test/ folder '
                        'beside train/, split.json), else every trajectory of a directory; train/test on a '
                        'plain directory: the seeded per-class split of movrec train --split')
    p.add_argument('--condition', default='original',
                   help='original, broken-pen, snr:DB or broken-pen+snr:DB (applied after preprocessing)')
    p.add_argument('--seed', type=int, default=0, help='seed of the corruption (and of a directory split)')
    p.add_argument('--early', action='store_true',
                   help='also the early-recognition curve: accuracy on the first 20 %%, 30 %%, ... of each letter '
                        '(classified as a movement in progress)')
    p.add_argument('--early-bag', metavar='BAG',
                   help='also the early-recognition curves on a tagged bag\'s own hand trajectories, as the graph '
                        'sees them (the detector\'s movements, the nodes\' partial rate and start; no ROS): '
                        '"tag span" and "graph" (movrec/lab/early_bag.py)')
    p.add_argument('--json', metavar='OUT', help='write the full result (records included) as JSON')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    condition = parse_condition(args.condition)
    if args.json:
        check_output(args.json, 'JSON result')  # before the evaluation, not after it
    rec = load_recognizer(args.model)
    choice = select_data(args.data, args.split, role='test', seed=args.seed)
    print(choice.summary(args.data), flush=True)
    samples, split = choice.samples, choice.split
    if not samples:
        raise CommandError(f'{args.data}: no {split} trajectories to evaluate (a seeded test split '
                           'takes files only from classes with at least 2; use --split all)')
    unseen = sorted({s.label for s in samples} - set(rec.class_names))
    if unseen:
        n = sum(s.label in unseen for s in samples)
        warnings.warn(f'{n} trajectories have labels the model never saw, they count as wrong: '
                      f'{", ".join(map(repr, unseen[:10]))}{", ..." if len(unseen) > 10 else ""}', DataWarning,
                      stacklevel=1)
    result = evaluate(rec, samples, condition, seed=args.seed)
    print(f'{rec.kind}/{rec.config_name} on {args.data}:{split} [{condition.name}]: '
          f'accuracy {100 * result.accuracy:.1f} % ({result.correct}/{result.n}), '
          f'{1000 * result.seconds_per_letter:.3f} ms per letter')
    print(format_confusion(result))
    curve = early_curve(rec, samples, condition, seed=args.seed) if args.early else None
    if curve is not None:
        print('early recognition (fraction of the letter seen: accuracy): '
              + ', '.join(f'{float(f):.0%}: {100 * a:.1f} %' for f, a in curve.items()))
    bag_curves = None
    if args.early_bag:
        from ..lab.early_bag import bag_early_curves

        bag_curves = bag_early_curves(rec, args.early_bag)
        for name in ('tag span', 'graph'):
            print(f'early recognition on {args.early_bag} ({name}): '
                  + ', '.join(f'{float(f):.0%}: {100 * a:.1f} %' for f, a in bag_curves[name].items()))
    if args.json:
        out = {'model': str(args.model), 'recognizer': rec.kind, 'config': rec.config_name,
               'data': args.data, 'split': split, 'seed': args.seed, 'n_data': choice.total,
               'data_note': choice.note, **result.to_dict()}
        if curve is not None:
            out['early_curve'] = curve
        if bag_curves is not None:
            out['early_bag'] = {'bag': str(args.early_bag), **bag_curves}
        write_json(args.json, out, 'JSON result')
    return 0
