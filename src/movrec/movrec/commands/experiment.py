"""``movrec experiment thesis``: the thesis's chapter IV on LASA, thesis and default configurations side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..lab import experiments


def register(sub) -> None:
    p = sub.add_parser('experiment', help='run the thesis experiments on LASA and write a report',
                       description='Tables 1-4 and figures 60, 64, 66, 71 of the thesis for the thesis and default '
                                   'DMP and HMM recognizers and a DTW-1NN reference: markdown, JSON and PNG plots.')
    p.add_argument('name', choices=('thesis', 'beyond-lasa', 'open-set', 'early'),
                   help='thesis: chapter IV on LASA; beyond-lasa: development sets of other movement data, each '
                        'recognizer trained and evaluated with movrec train/evaluate against DTW-1NN; open-set: '
                        'unknown for LASA classes held out of training and for generated shapes outside the '
                        'vocabulary, against known letters kept, over a sweep of the open-set threshold; early: '
                        'early-recognition curves on random 3/4 LASA splits (seeds 100 + SEED ...) and the training '
                        'demonstrations left out in turn, never the canonical test letters (movrec/lab/early_dev.py)')
    p.add_argument('--splits', type=int, default=None,
                   help='seeded random 3/4 LASA splits besides the canonical one (thesis: 10, beyond-lasa: 3; '
                        'early: 5, instead of it)')
    p.add_argument('--recognizer', default='dmp', help='early: the recognizer (dmp, hmm, dtw)')
    p.add_argument('--config', default='default', help='early: its configuration')
    p.add_argument('--set', action='append', default=[], metavar='KEY=JSON',
                   help='early: a recognizer option, e.g. --set prefix_length_prior=0.5 (repeatable)')
    p.add_argument('--sets', help='beyond-lasa: comma-separated development sets (default: all of '
                                  'movrec/lab/devsets.py, and lasa: its canonical and random splits)')
    p.add_argument('--data-dir', type=Path, help='beyond-lasa: where the sets are written (default: OUT/sets)')
    p.add_argument('--seed', type=int, default=0, help='seed of the first random split')
    p.add_argument('--quick', action='store_true', help='a small version (6 shapes, 1 split, short sweeps)')
    p.add_argument('--folds', type=int, default=3, help='open-set: folds of held-out LASA classes')
    p.add_argument('--per-family', type=int, default=6,
                   help='open-set: generated examples of each shape family per fold (movement_synthesis.novel_shapes)')
    p.add_argument('--judge', type=Path, metavar='LOGS',
                   help='open-set: instead of the development sets, judge the default models on other people\'s '
                        'shapes: a directory or .zip of $1-style gesture logs (XML, movrec/gesture_logs.py; not '
                        'bundled). Writes judged.md and judged.json: unknown per recognizer, letters through the '
                        'gate, letter accuracy with and without the open set')
    p.add_argument('--out', required=True, type=Path, help='directory for report.md, report.json and plots')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.splits is None:
        args.splits = {'thesis': 10, 'early': 5}.get(args.name, 3)
    if args.splits < 0:
        raise ValueError('--splits must be 0 or more')
    if args.name == 'early':
        from ..lab import early_dev

        seeds = [100 + args.seed + k for k in range(args.splits)]
        report = early_dev.main(args.out, args.recognizer, args.config, early_dev.parse_overrides(args.set), seeds)
        print(report.read_text())
        print(f'report: {report}')
        return 0
    if args.name == 'open-set':
        from ..lab import open_set_eval

        if args.judge is not None:
            report = open_set_eval.main_judge(args.out, args.judge)
            print(report.read_text())
            print(f'report: {report}')
            return 0
        if args.folds < 2 or args.per_family < 1:
            raise ValueError('--folds must be 2 or more and --per-family 1 or more')
        report = open_set_eval.main(args.out, args.folds, args.per_family, args.seed)
        print(report.read_text())
        print(f'report: {report}')
        return 0
    if args.name == 'beyond-lasa':
        from ..lab import beyond_lasa, devsets

        sets = args.sets.split(',') if args.sets else None
        unknown = sorted(set(sets or []) - {*devsets.SETS, 'lasa'})
        if unknown:
            raise ValueError(f'unknown development set(s) {unknown}; use {", ".join(devsets.SETS)}')
        report = beyond_lasa.main(args.out, sets, args.seed, args.data_dir, args.splits)
        print(report.read_text())
        print(f'report: {report}')
        return 0
    plan = experiments.Plan.quick() if args.quick else experiments.Plan()
    if not args.quick:
        plan.random_splits = args.splits
    plan.seed = args.seed
    results = experiments.run(plan)
    report = experiments.write_report(results, args.out)
    print(experiments.summary_table(results))
    print(f'report: {report}')
    return 0
