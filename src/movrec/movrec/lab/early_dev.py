"""``movrec experiment early``: early-recognition curves on development splits, never the canonical test letters.

Where the defaults of the partials are chosen (issue 24: the DMP's ``prefix_length_prior`` and its beginnings
from 20 %): seeded random 3/4 LASA splits (3 demonstrations per shape train, the other 4 test; seeds 100-104,
apart from the thesis experiment's 0-9) and the canonical training demonstrations 1-3, each left out in turn
(2 train, 1 test per shape). Each curve is :func:`movement_common.metrics.early_curve` (point by point at the
letters' own timing, as a node's partials); the choice is made on their mean, each split weighing alike (the
three small leave-out splits as much as a random one: they are the only ones without any test demo). The
canonical test letters are measured once afterwards with ``movrec evaluate --early``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from movement_common.datasets import LASA_TRAIN_DEMOS, load_lasa, random_split
from movement_common.metrics import early_curve
from movement_common.outputs import check_output_dir, write_json, write_text
from movement_common.trajectory import Sample

from ..registry import recognizer_class

#: Seeds of the random splits (the thesis experiment uses 0-9).
SEEDS = (100, 101, 102, 103, 104)


def development_splits(seeds: Sequence[int] = SEEDS, shapes: Sequence[str] | None = None
                       ) -> list[tuple[str, list[Sample], list[Sample]]]:
    """(name, train, test): the random 3/4 splits, then each training demonstration left out of the others."""
    samples = load_lasa(shapes=shapes)
    splits = [(f'random{seed}', *random_split(samples, 3, seed)) for seed in seeds]
    training = [s for s in samples if s.meta['demo'] in LASA_TRAIN_DEMOS]
    for demo in sorted(LASA_TRAIN_DEMOS):
        splits.append((f'leave-out-demo{demo}', [s for s in training if s.meta['demo'] != demo],
                       [s for s in training if s.meta['demo'] == demo]))
    return splits


def development_curves(kind: str = 'dmp', config: str = 'default', overrides: dict | None = None,
                       seeds: Sequence[int] = SEEDS, shapes: Sequence[str] | None = None, log=print) -> dict:
    """Each split's early curve and their mean, each split alike (fractions as text keys, in %)."""
    splits: dict[str, dict] = {}
    totals: dict[str, float] = {}
    n = 0
    runs = development_splits(seeds, shapes)
    for name, train, test in runs:
        rec = recognizer_class(kind)(config, **(overrides or {})).fit_samples(train)
        curve = early_curve(rec, test)
        splits[name] = {'letters': len(test), 'curve': {k: round(100 * v, 2) for k, v in curve.items()}}
        for k, v in curve.items():
            totals[k] = totals.get(k, 0.0) + v / len(runs)
        n += len(test)
        log(f'  {name}: ' + ' '.join(f'{k}:{100 * v:.1f}' for k, v in curve.items()))
    mean = {k: round(100 * v, 2) for k, v in totals.items()}
    return {'kind': kind, 'config': config, 'overrides': overrides or {}, 'letters': n, 'mean': mean,
            'splits': splits}


def parse_overrides(items: Sequence[str]) -> dict:
    """``KEY=JSON`` pairs (``prefix_length_prior=0.5``, ``prefix_fractions=[0.2,0.5]``) as recognizer options."""
    out = {}
    for item in items:
        key, sep, value = item.partition('=')
        if not sep or not key:
            raise ValueError(f'{item!r}: an option is KEY=VALUE (VALUE in JSON)')
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            raise ValueError(f'{item!r}: the value is not JSON (a number, true/false, a list, a "string")') from None
    return out


def main(out: Path, kind: str, config: str, overrides: dict, seeds: Sequence[int]) -> Path:
    """Run the curves, write ``early.json`` and ``early.md`` to ``out``; the markdown file's path."""
    check_output_dir(out, 'report directory')  # before the minutes of training, not after
    result = development_curves(kind, config, overrides, seeds)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / 'early.json', result, 'early-recognition report')
    keys = list(result['mean'])
    rows = [f'| {name} ({s["letters"]}) | ' + ' | '.join(f'{s["curve"][k]:.1f}' for k in keys) + ' |'
            for name, s in result['splits'].items()]
    text = '\n'.join([
        f'# Early recognition on development splits: {kind} {config} {json.dumps(overrides) if overrides else ""}',
        '', 'Made by `movrec experiment early` (movrec/lab/early_dev.py); accuracy % of the partial read-out after '
        'each fraction of the letter, point by point. Never the canonical test letters.', '',
        '| split (letters) | ' + ' | '.join(f'{float(k):.0%}' for k in keys) + ' |',
        '|---|' + '---|' * len(keys), *rows,
        f'| **mean of the splits** ({result["letters"]} letters) | '
        + ' | '.join(f'**{result["mean"][k]:.1f}**' for k in keys) + ' |', ''])
    return write_text(out / 'early.md', text, 'early-recognition report')
