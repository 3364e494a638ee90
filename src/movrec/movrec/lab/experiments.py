"""The thesis's chapter IV on LASA: thesis and default recognizers side by side, with a DTW reference.

Reproduces tables 1-4 and figures 60, 64, 66 and 71 over the canonical split (demos 1-3
train, 4-7 test) and seeded random 3/4 splits, and writes a markdown report, a JSON file
and PNG plots. All recognizers of one split see the same corrupted test letters (the
corruption is seeded per split and condition), so their figures are paired comparisons.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from movement_common.corruption import parse_condition
from movement_common.datasets import load_lasa, random_split
from movement_common.metrics import evaluate, prepare
from movement_common.outputs import write_json, write_text, write_with
from movement_common.trajectory import Sample, preprocess_sample

from ..registry import recognizer_class

#: (display name, kind, configuration)
RECOGNIZERS = (
    ('DMP thesis', 'dmp', 'thesis'),
    ('DMP default', 'dmp', 'default'),
    ('HMM thesis', 'hmm', 'thesis'),
    ('HMM default', 'hmm', 'default'),
    ('DTW-1NN', 'dtw', 'default'),
)
TABLE_CONDITIONS = ('original', 'broken-pen', 'snr:35', 'snr:30', 'snr:25', 'snr:20')


@dataclass
class Plan:
    """What to run; :meth:`quick` is a small version for tests and smoke runs."""

    random_splits: int = 10
    seed: int = 0
    shapes: Sequence[str] | None = None
    snr_sweep: Sequence[float] = tuple(range(19, 0, -1))
    hmm_states: Sequence[int] = tuple(range(3, 16))
    dmp_gaussians: Sequence[int] = tuple(range(3, 40, 3))
    reproduction_gaussians: Sequence[int] = tuple(range(10, 51, 4))
    sweep_splits: int = 3
    """Random splits used (besides the canonical one) for the parameter sweeps of figures 60 and 66."""

    @classmethod
    def quick(cls) -> Plan:
        return cls(random_splits=1, shapes=('GShape', 'Sine', 'Zshape', 'WShape', 'Angle', 'Leaf_1'),
                   snr_sweep=(15, 5, 1), hmm_states=(3, 5), dmp_gaussians=(6, 27),
                   reproduction_gaussians=(10, 30), sweep_splits=0)

    @property
    def conditions(self) -> list[str]:
        sweep = [f'snr:{s:g}' for s in self.snr_sweep]
        return list(TABLE_CONDITIONS) + [c for c in sweep if c not in TABLE_CONDITIONS]


class Progress:
    """One status line per step (rewritten in place on a terminal), with elapsed time."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.started = time.perf_counter()
        self.tty = hasattr(stream, 'isatty') and stream.isatty()

    def step(self, text: str) -> None:
        self.done += 1
        line = f'[{self.done:>4}/{self.total}] {time.perf_counter() - self.started:6.1f} s  {text}'
        if self.tty:
            self.stream.write('\r\033[K' + line)
            if self.done == self.total:
                self.stream.write('\n')
        else:
            self.stream.write(line + '\n')
        self.stream.flush()


@dataclass
class Results:
    plan: Plan
    splits: list[str] = field(default_factory=list)
    accuracy: dict = field(default_factory=dict)       # [recognizer][condition][split] -> fraction
    ms_per_letter: dict = field(default_factory=dict)  # [recognizer][split]
    train_s: dict = field(default_factory=dict)        # [recognizer][split]
    n_params: dict = field(default_factory=dict)       # [recognizer] -> thesis eq. 18/19
    n_test: dict = field(default_factory=dict)         # [split]
    n_classes: int = 0
    hmm_states: dict = field(default_factory=dict)     # [config][n][split]
    dmp_gaussians: dict = field(default_factory=dict)  # [config][n][split]
    reproduction: dict = field(default_factory=dict)   # [config][n] -> mean error
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != 'plan'} | {
            'plan': {k: list(v) if isinstance(v, tuple) else v for k, v in self.plan.__dict__.items()}}


def make_splits(plan: Plan) -> list[tuple[str, list[Sample], list[Sample]]]:
    samples = load_lasa(shapes=plan.shapes)
    splits = [('canonical', [s for s in samples if s.meta['demo'] <= 3], [s for s in samples if s.meta['demo'] > 3])]
    for k in range(plan.random_splits):
        train, test = random_split(samples, 3, seed=plan.seed + k)
        splits.append((f'random{plan.seed + k}', train, test))
    return splits


def run(plan: Plan, progress_stream=sys.stderr) -> Results:
    splits = make_splits(plan)
    conditions = plan.conditions
    sweep_splits = splits[: 1 + plan.sweep_splits]
    total = (len(splits) * len(RECOGNIZERS) + len(sweep_splits) * 2 * (len(plan.hmm_states) + len(plan.dmp_gaussians))
             + 2)
    progress = Progress(total, progress_stream)
    res = Results(plan, splits=[name for name, _, _ in splits], n_classes=len({s.label for s in splits[0][1]}))
    for name, train, test in splits:
        res.n_test[name] = len(test)
        prepared = {c: prepare(test, parse_condition(c), seed=_condition_seed(name, c)) for c in conditions}
        for display, kind, config in RECOGNIZERS:
            rec, train_s = _fit(kind, config, train)
            res.train_s.setdefault(display, {})[name] = train_s
            res.n_params[display] = rec.n_learned_parameters()
            for c in conditions:
                ev = evaluate(rec, test, parse_condition(c), prepared=prepared[c])
                res.accuracy.setdefault(display, {}).setdefault(c, {})[name] = ev.accuracy
                if c == 'original':
                    res.ms_per_letter.setdefault(display, {})[name] = 1000 * ev.seconds_per_letter
            progress.step(f'{name}: {display} ({100 * res.accuracy[display]["original"][name]:.1f} % original)')
    for name, train, test in sweep_splits:
        original = prepare(test, parse_condition('original'), seed=0)
        for config in ('thesis', 'default'):
            for n in plan.hmm_states:
                rec, _ = _fit('hmm', config, train, n_states=n)
                acc = evaluate(rec, test, prepared=original).accuracy
                res.hmm_states.setdefault(config, {}).setdefault(str(n), {})[name] = acc
                progress.step(f'{name}: HMM {config} with {n} states ({100 * acc:.1f} %)')
            for n in plan.dmp_gaussians:
                rec, _ = _fit('dmp', config, train, n_basis=n)
                acc = evaluate(rec, test, prepared=original).accuracy
                res.dmp_gaussians.setdefault(config, {}).setdefault(str(n), {})[name] = acc
                progress.step(f'{name}: DMP {config} with {n} Gaussians ({100 * acc:.1f} %)')
    for config in ('thesis', 'default'):
        res.reproduction[config] = reproduction_errors(splits[0][1], config, plan.reproduction_gaussians)
        progress.step(f'reproduction error of the {config} DMP vs Gaussians')
    return res


def _condition_seed(split: str, condition: str) -> int:
    """A fixed seed per (split, condition): the same corrupted letters for every recognizer."""
    return int.from_bytes(f'{split}/{condition}'.encode(), 'little') % (2 ** 31)


def _fit(kind: str, config: str, train: Sequence[Sample], **overrides):
    started = time.perf_counter()
    rec = recognizer_class(kind)(config, **overrides).fit_samples(train)
    return rec, time.perf_counter() - started


def reproduction_errors(train: Sequence[Sample], config: str, gaussians: Sequence[int]) -> dict[str, float]:
    """Figure 64: mean reproduction error of the class-mean training trajectories against N Gaussians."""
    from dmp_recognizer.dmp import reproduction_error
    from dmp_recognizer.recognizer import DmpRecognizer

    by_class: dict[str, list[np.ndarray]] = {}
    for s in train:
        by_class.setdefault(s.label, []).append(preprocess_sample(s))
    means = [np.mean(v, axis=0) for v in by_class.values()]
    out = {}
    for n in gaussians:
        rec = DmpRecognizer(config, n_basis=n)
        errs = [reproduction_error(x, rec.fit_dmp(x).reproduce(rec.times)[1]).mean() for x in means]
        out[str(n)] = float(np.mean(errs))
    return out


# -- report -------------------------------------------------------------------------------------------

def _stats(per_split: dict[str, float], random_names: list[str]) -> tuple[float, float, float]:
    """(canonical, mean over random splits, std over random splits), as percentages."""
    canon = 100 * per_split.get('canonical', float('nan'))
    vals = [100 * per_split[s] for s in random_names if s in per_split]
    mean = float(np.mean(vals)) if vals else float('nan')
    std = float(np.std(vals)) if len(vals) > 1 else 0.0
    return canon, mean, std


def _cell(per_split, random_names) -> str:
    canon, mean, std = _stats(per_split, random_names)
    if not random_names:
        return f'{canon:.1f}'
    return f'{canon:.1f} | {mean:.1f} ± {std:.1f}'


def write_report(res: Results, out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    random_names = [s for s in res.splits if s != 'canonical']
    plots = write_plots(res, out, random_names)
    names = [r[0] for r in RECOGNIZERS]
    head = '| | ' + ' | '.join(f'{n} canon. | {n} random' if random_names else n for n in names) + ' |'
    cols = len(names) * (2 if random_names else 1)
    sep = '|---' * (cols + 1) + '|'
    lines = [
        '# The thesis\'s chapter IV on the LASA Handwriting dataset',
        '',
        f'{res.n_classes} shapes x 7 human demonstrations; thesis preprocessing (150 points, '
        'duration 10, start at 0, range 1). **canon.**: the canonical split (demos 1-3 train, 4-7 test); '
        f'**random**: mean ± std over {len(random_names)} seeded random 3/4 splits. Accuracy in %. '
        'Every recognizer of a split classifies the same corrupted letters.',
        '',
    ]
    if res.n_classes == 30:
        lines += ['Note on the canonical split: demos 4-7 of the four `Multi_Models_*` shapes are other shapes '
        '(W, line, L, bended line, S, snake, trapezoid) than their demos 1-3, so 13 of the 120 canonical test '
        'letters (10.8 %) cannot be recognized from their training demos by any shape-based method: '
        '89.2 % is the practical ceiling there.', '']
    lines += [
        '## Table 1: learned-parameter complexity (thesis eq. 18 and 19, d = 2)',
        '',
        '| N Gaussians | DMP (N x d) | N states | HMM (N² + d²N + dN) |',
        '|---|---|---|---|',
    ]
    for g, st in zip(range(3, 40, 3), range(3, 16)):
        lines.append(f'| {g} | {g * 2} | {st} | {st * st + 4 * st + 2 * st} |')
    lines += ['', '## Table 2: original data', '',
              '| recognizer | accuracy canon. | accuracy random | learned parameters per class | '
              'ms per letter | training s |', '|---|---|---|---|---|---|']
    for n in names:
        canon, mean, std = _stats(res.accuracy[n]['original'], random_names)
        ms = np.median(list(res.ms_per_letter[n].values()))
        tr = np.median(list(res.train_s[n].values()))
        rand = f'{mean:.1f} ± {std:.1f}' if random_names else '-'
        lines.append(f'| {n} | {canon:.1f} | {rand} | {res.n_params[n]} | {ms:.3f} | {tr:.2f} |')
    lines += ['', '## Tables 3 and 4: broken pen and noise', '', head, sep]
    for c in TABLE_CONDITIONS:
        lines.append(f'| {c} | ' + ' | '.join(_cell(res.accuracy[n][c], random_names) for n in names) + ' |')
    lines += ['', '## Figure 71, extended: accuracy against SNR', '', head, sep]
    for s in res.plan.snr_sweep:
        c = f'snr:{s:g}'
        lines.append(f'| {c} | ' + ' | '.join(_cell(res.accuracy[n][c], random_names) for n in names) + ' |')
    lines += ['', '## Parameter sweeps (canonical split and the first random splits)', '']
    for title, table in (('HMM accuracy against number of states (figure 60)', res.hmm_states),
                         ('DMP accuracy against number of Gaussians (figure 66)', res.dmp_gaussians)):
        lines += [f'### {title}', '', '| N | thesis | default |', '|---|---|---|']
        keys = sorted({int(k) for cfg in table.values() for k in cfg})
        for k in keys:
            row = [f'{100 * np.mean(list(table[cfg][str(k)].values())):.1f}' if str(k) in table.get(cfg, {}) else '-'
                   for cfg in ('thesis', 'default')]
            lines.append(f'| {k} | ' + ' | '.join(row) + ' |')
        lines.append('')
    lines += ['### Reproduction error of the class-mean training trajectories (figure 64)', '',
              '| N Gaussians | thesis DMP | default DMP |', '|---|---|---|']
    for k in res.reproduction.get('thesis', {}):
        default = res.reproduction['default'].get(k, float('nan'))
        lines.append(f'| {k} | {res.reproduction["thesis"][k]:.4f} | {default:.4f} |')
    lines += ['', 'Error: mean absolute position error divided by the range of each dimension (section 3.2.2).', '',
              '## Plots', '', *[f'![{p.stem}]({p.name})' for p in plots]]
    if res.notes:
        lines += ['', '## Notes', ''] + [f'- {n}' for n in res.notes]
    report = out / 'report.md'
    write_json(out / 'report.json', res.to_json(), 'report')
    write_text(report, '\n'.join(lines) + '\n', 'report')
    return report


def write_plots(res: Results, out: Path, random_names: list[str]) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = []

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        try:
            write_with(path, lambda fh: fig.savefig(fh, dpi=110, format=path.suffix.lstrip('.') or 'png'), 'plot')
        finally:
            plt.close(fig)
        paths.append(path)

    names = [r[0] for r in RECOGNIZERS]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    width = 0.8 / len(names)
    x = np.arange(len(TABLE_CONDITIONS))
    for i, n in enumerate(names):
        vals = [_stats(res.accuracy[n][c], random_names) for c in TABLE_CONDITIONS]
        mean = [v[1] if random_names else v[0] for v in vals]
        err = [v[2] for v in vals] if random_names else None
        ax.bar(x + i * width, mean, width, yerr=err, label=n, capsize=2)
    ax.set_xticks(x + width * (len(names) - 1) / 2, TABLE_CONDITIONS)
    ax.set_ylabel('accuracy (%)')
    ax.set_ylim(0, 100)
    ax.set_title('Tables 2-4: ' + ('mean over random splits' if random_names else 'canonical split'))
    ax.legend(fontsize=8, ncol=3, loc='lower left')
    save(fig, 'tables_2_4.png')

    fig, ax = plt.subplots(figsize=(7, 4.5))
    snrs = list(res.plan.snr_sweep)
    for n in names:
        vals = [_stats(res.accuracy[n][f'snr:{s:g}'], random_names) for s in snrs]
        ax.plot(snrs, [v[1] if random_names else v[0] for v in vals], marker='o', label=n)
    ax.invert_xaxis()
    ax.set_xlabel('SNR (dB)')
    ax.set_ylabel('accuracy (%)')
    ax.set_ylim(0, 100)
    ax.set_title('Figure 71, extended: accuracy against white-noise SNR')
    ax.legend(fontsize=8)
    save(fig, 'fig71_snr.png')

    for fname, title, table, xlabel in (
            ('fig60_hmm_states.png', 'Figure 60: HMM accuracy against states', res.hmm_states, 'hidden states'),
            ('fig66_dmp_gaussians.png', 'Figure 66: DMP accuracy against Gaussians', res.dmp_gaussians, 'Gaussians')):
        fig, ax = plt.subplots(figsize=(6, 4))
        for cfg, per_n in table.items():
            ks = sorted(per_n, key=int)
            ax.plot([int(k) for k in ks], [100 * np.mean(list(per_n[k].values())) for k in ks], marker='o', label=cfg)
        ax.set_xlabel(xlabel)
        ax.set_ylabel('accuracy (%)')
        ax.set_ylim(0, 100)
        ax.set_title(title)
        ax.legend()
        save(fig, fname)

    fig, ax = plt.subplots(figsize=(6, 4))
    for cfg, per_n in res.reproduction.items():
        ks = sorted(per_n, key=int)
        ax.plot([int(k) for k in ks], [per_n[k] for k in ks], marker='o', label=f'{cfg} DMP')
    ax.set_xlabel('Gaussians')
    ax.set_ylabel('mean relative reproduction error')
    ax.set_yscale('log')
    ax.set_title('Figure 64: reproduction error of training means')
    ax.legend()
    save(fig, 'fig64_reproduction_error.png')
    return paths


def summary_table(res: Results, conditions: Sequence[str] = TABLE_CONDITIONS,
                  fmt: Callable[[float], str] = lambda v: f'{v:5.1f}') -> str:
    """The headline table for the terminal: canonical (and random mean) accuracy per condition."""
    random_names = [s for s in res.splits if s != 'canonical']
    names = [r[0] for r in RECOGNIZERS]
    width = max(len(c) for c in conditions) + 2
    lines = [' ' * width + ''.join(f'{n:>15}' for n in names)]
    for c in conditions:
        cells = []
        for n in names:
            canon, mean, _ = _stats(res.accuracy[n][c], random_names)
            cells.append(f'{fmt(canon)}/{fmt(mean)}' if random_names else fmt(canon))
        lines.append(f'{c:<{width}}' + ''.join(f'{cell:>15}' for cell in cells))
    lines.append('(accuracy %: canonical split' + ('/mean of random splits)' if random_names else ')'))
    return '\n'.join(lines)
