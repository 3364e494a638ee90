"""``movrec experiment thesis``: the thesis's chapter IV on LASA, thesis and default configurations side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import experiments


def register(sub) -> None:
    p = sub.add_parser('experiment', help='run the thesis experiments on LASA and write a report',
                       description='Tables 1-4 and figures 60, 64, 66, 71 of the thesis for the thesis and default '
                                   'DMP and HMM recognizers and a DTW-1NN reference: markdown, JSON and PNG plots.')
    p.add_argument('name', choices=('thesis',), help='the experiment to run')
    p.add_argument('--splits', type=int, default=10, help='seeded random 3/4 splits besides the canonical one')
    p.add_argument('--seed', type=int, default=0, help='seed of the first random split')
    p.add_argument('--quick', action='store_true', help='a small version (6 shapes, 1 split, short sweeps)')
    p.add_argument('--out', required=True, type=Path, help='directory for report.md, report.json and plots')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.splits < 0:
        raise ValueError('--splits must be 0 or more')
    plan = experiments.Plan.quick() if args.quick else experiments.Plan()
    if not args.quick:
        plan.random_splits = args.splits
    plan.seed = args.seed
    results = experiments.run(plan)
    report = experiments.write_report(results, args.out)
    print(experiments.summary_table(results))
    print(f'report: {report}')
    return 0
