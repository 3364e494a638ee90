"""``movrec train``: fit a recognizer on labelled trajectories and write a model file."""

from __future__ import annotations

import argparse

from movement_common.datasets import select_data
from movement_common.outputs import check_output
from movement_common.selection import check_training_set

from ..registry import RECOGNIZERS, recognizer_class


def register(sub) -> None:
    p = sub.add_parser('train', help='train a recognizer and save its model file',
                       description='Train a DMP, HMM or DTW recognizer on LASA or on a labelled CSV directory.')
    p.add_argument('--recognizer', required=True, choices=sorted(RECOGNIZERS))
    p.add_argument('--config', default=None,
                   help='named configuration: thesis, default or auto (hyperparameters chosen by cross-validation '
                        'on the training data); default: auto for a directory of your own, default for lasa')
    p.add_argument('--select', action='store_true', help='the same as --config auto')
    p.add_argument('--data', required=True, help='"lasa" or a directory of <label>/<name>.csv files')
    p.add_argument('--split', default=None, choices=('train', 'test', 'all'),
                   help='default: the train part of a split the data carry (LASA demos 1-3, a train/ folder '
                        'beside test/, split.json), else a directory whole; train/test on a plain directory: a '
                        'seeded per-class split')
    p.add_argument('--seed', type=int, default=0, help='seed of the split of a directory')
    p.add_argument('--reject-below', type=float, default=0.0, metavar='P',
                   help='answer "unknown" when the best score is below P (0 = never)')
    p.add_argument('--out', required=True, help='model file to write (.npz)')
    p.set_defaults(func=run)


def train(kind: str, config: str | None, data: str, split: str | None, out, seed: int = 0,
          reject_below: float = 0.0) -> None:
    """Fit ``kind``/``config`` on the data and write its model file (also ``movrec install-models``).

    ``config`` None: ``auto`` (selection on the training data) for a directory of one's own, when the
    recognizer offers it, else ``default``.
    """
    cls = recognizer_class(kind)
    if config is None:
        config = 'auto' if data != 'lasa' and 'auto' in cls.config_names else 'default'
    if config not in cls.config_names:
        raise ValueError(f'unknown {kind} configuration {config!r}; use {", ".join(cls.config_names)}')
    if not 0.0 <= reject_below <= 1.0:
        raise ValueError('--reject-below must be in [0, 1]')
    check_output(out, 'model file')  # before the training, not after it
    choice = select_data(data, split, role='train', seed=seed)
    print(choice.summary(data), flush=True)
    samples = choice.samples
    check_training_set(samples)
    rec = cls(config, reject_below=reject_below)
    if config == 'auto':
        print(f'{kind}: choosing the configuration by cross-validation on the {len(samples)} '
              'training trajectories (candidate, held-out accuracy):', flush=True)
    rec.fit_samples(samples, log=lambda line: print(line, flush=True))
    rec.save(out)
    s = rec.summary
    if 'selection' in s:
        sel = s['selection']
        print(f'selection took {sel["seconds"]:.1f} s (CPU {sel.get("cpu_seconds", 0.0):.1f} s); choice and '
              'candidates stored in the model file')
    print(f'trained {kind}/{config} on {s["n_train"]} trajectories of {s["n_classes"]} classes '
          f'in {s["train_time_s"]:.2f} s -> {out}', flush=True)


def run(args: argparse.Namespace) -> int:
    if args.select:
        if args.config not in (None, 'auto'):
            raise ValueError(f'--select chooses the configuration; it cannot be combined with --config {args.config}')
        args.config = 'auto'
    train(args.recognizer, args.config, args.data, args.split, args.out, args.seed, args.reject_below)
    return 0
