"""The report of ``movrec replay-eval``: headline table, Markdown report and PNG plots (matplotlib, Agg)."""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np


def _pct(v: float | None) -> str:
    return '-' if v is None else f'{100 * v:.1f}'


def _ms(v: float | None) -> str:
    return '-' if v is None else f'{v:.0f}'


def headline_table(report: dict) -> str:
    """One row per condition and recognizer: accuracy [95 % CI], n, misses, insertions, latency, early @0.5."""
    head = ('| condition | recognizer | accuracy % [95 % CI] | offline % | n | misses | insertions | '
            'hand end to final p50/p95/p99 ms (decision + recognition p50) | early @0.5 % | dropped frames |')
    lines = [head, '|' + '---|' * 10]
    for c, res in report['results'].items():
        dropped = sum(r.get('dropped_frames') or 0 for r in report['runs'] if r['condition'] == c)
        for r, st in res['recognizers'].items():
            lo, hi = st['accuracy_ci95']
            lat = st['latency_ms']
            lines.append(f'| {c} | {r} | {_pct(st["accuracy"])} [{_pct(lo)}, {_pct(hi)}] | '
                         f'{_pct(st.get("offline_accuracy"))} | {st["n"]} | {st["misses"]} | {st["insertions"]} | '
                         f'{_ms(lat["p50"])}/{_ms(lat["p95"])}/{_ms(lat["p99"])} '
                         f'({_ms((st.get("decision_ms") or {}).get("p50"))} + {_ms(st["processing_ms"]["p50"])}) | '
                         f'{_pct(st["early_curve"].get("0.5"))} | {dropped} |')
    return '\n'.join(lines)


def write_report(report: dict, plots: Sequence[str], path: Path) -> None:
    res = report['results']
    recs = report['recognizers']
    L = ['# Replay evaluation through the graph', '',
         f'Bags: {", ".join(report["bags"])}; rate {report["rate"]}; seed {report["seed"]}; conditions: '
         f'{", ".join(report["conditions"])}.', '', '## Headline', '', headline_table(report), '',
         'Accuracy counts a missed letter as wrong; CI is the Wilson 95 % interval. *offline* = `movrec evaluate`\'s '
         'path (the same model files on the same LASA demonstrations, the condition applied to the preprocessed '
         'letter). Latency: tag end to final Recognition (detector decision delay in sensor time + recognizer wall '
         'time). *early @0.5*: the newest partial Recognition with at most half of the movement seen is right.', '']
    L += ['## Letters and movements that are not letters', '',
          'Per bag tags labelled `_other:<kind>` are movements that are not letters. A *false letter* is a final '
          'answer other than `unknown` on one of them (a robot would act on it); an *insertion* is an answer where '
          'no movement was tagged at all. *house*: the house_fusion node\'s `letters`, when it ran.', '',
          '| condition | output | letters recognized | non-letters rejected | false letters | per non-letter | '
          'per hour | insertions |', '|---|---|---|---|---|---|---|---|']
    for c, rc in res.items():
        for name, o in rc.get('letters_and_non_letters', {}).items():
            per_n = o['false_letters_per_non_letter']
            per_h = o['false_letters_per_hour']
            L.append(f'| {c} | {name} | {o["letters_recognized"]}/{o["letters"]} | '
                     f'{o["non_letters_rejected"]}/{o["non_letters"]} | {o["false_letters"]} | '
                     f'{"-" if per_n is None else f"{per_n:.3f}"} | {"-" if per_h is None else f"{per_h:.1f}"} | '
                     f'{o["insertions"]} |')
    L += ['']
    L += ['## Tables 2-4 of the thesis, through the graph (accuracy %)', '',
          '| recognizer | ' + ' | '.join(res) + ' |', '|---|' + '---|' * len(res)]
    for r in recs:
        L.append(f'| {r} (graph) | ' + ' | '.join(_pct(res[c]['recognizers'][r]['accuracy']) for c in res) + ' |')
        L.append(f'| {r} (offline) | ' + ' | '.join(_pct(res[c]['recognizers'][r].get('offline_accuracy'))
                                                  for c in res) + ' |')
    L += ['', '## Runs', '', '| bag | condition | exit | wall s | published | received | dropped | withheld by '
          'condition | source held s |', '|---|---|---|---|---|---|---|---|---|']
    for run in report['runs']:
        L.append(f'| {run["bag"]} | {run["condition"]} | {run["exit_code"]} | {run["wall_time_s"]} | '
                 f'{run.get("published_frames")} | {run.get("received_frames")} | {run.get("dropped_frames")} | '
                 f'{run.get("withheld_by_condition")} | {run.get("source_held_s")} |')
    L += ['', '## Segmentation (motion detector)', '',
          '| condition | precision | recall | F1 | onset error ms (mean abs / median / p95 abs) | offset error ms |',
          '|---|---|---|---|---|---|']
    for c, rc in res.items():
        d = rc['detector']
        on, off = d['onset_error_ms'], d['offset_error_ms']
        L.append(f'| {c} | {d["segmentation_precision"]:.3f} | {d["segmentation_recall"]:.3f} | '
                 f'{d["segmentation_f1"]:.3f} | {on["mean_abs"]} / {on["median"]} / {on["p95_abs"]} | '
                 f'{off["mean_abs"]} / {off["median"]} / {off["p95_abs"]} |')
    L += ['', f'Boundaries within {next(iter(res.values()))["detector"]["tolerance_s"]} s count as a match.'
          if res else '', '', '## Early recognition (accuracy % against the fraction of the movement seen)', '',
          '| condition | recognizer | ' + ' | '.join(f'{0.1 * k:.1f}' for k in range(1, 11)) + ' | first correct '
          'partial p50/p95 ms after start |', '|---|---|' + '---|' * 11]
    for c, rc in res.items():
        for r, st in rc['recognizers'].items():
            fc = st['first_correct_partial_ms']
            L.append(f'| {c} | {r} | ' + ' | '.join(_pct(v) for v in st['early_curve'].values())
                     + f' | {_ms(fc["p50"])}/{_ms(fc["p95"])} (n {st["first_correct_partial_n"]}) |')
    L += ['', '## Latency from the end of the hand\'s movement (ms)', '',
          'Hand end (the tag\'s end) to the final Recognition = decision (tag end to the detector\'s decision, sensor '
          'time) + recognition (segment to final Recognition, wall time). Each movement as its newest revision.', '',
          '| condition | recognizer | hand end to final p50/p95/p99 | decision p50/p95/p99 | '
          'recognition (wall) p50/p95/p99 | letters revised |', '|---|---|---|---|---|---|']
    for c, rc in res.items():
        for r, st in rc['recognizers'].items():
            a, b = st['latency_ms'], st['processing_ms']
            d = st.get('decision_ms') or {'p50': None, 'p95': None, 'p99': None}
            L.append(f'| {c} | {r} | {_ms(a["p50"])}/{_ms(a["p95"])}/{_ms(a["p99"])} | '
                     f'{_ms(d["p50"])}/{_ms(d["p95"])}/{_ms(d["p99"])} | '
                     f'{_ms(b["p50"])}/{_ms(b["p95"])}/{_ms(b["p99"])} | {st.get("revised", 0)} |')
    L += ['', '## Agreement between recognizers', '']
    for c, rc in res.items():
        ag = rc.get('agreement')
        if ag:
            g = ag['right_wrong']
            L.append(f'- {c}: same label on {_pct(ag["agreement"])} % of {ag["n"]} letters; '
                     + ', '.join(f'{k} {v}' for k, v in g.items()))
    L += ['', '## Per-class precision and recall (original condition or the first one)', '']
    first = res.get('original') or (next(iter(res.values())) if res else None)
    if first:
        L += ['| class | ' + ' | '.join(f'{r} P | {r} R' for r in recs) + ' |', '|---|' + '---|---|' * len(recs)]
        labels = first['recognizers'][recs[0]]['labels']
        for lab in labels:
            cells = []
            for r in recs:
                pc = first['recognizers'][r]['per_class'][lab]
                cells += [f'{pc["precision"]:.2f}', f'{pc["recall"]:.2f}']
            L.append(f'| {lab} | ' + ' | '.join(cells) + ' |')
    if plots:
        L += ['', '## Figures', ''] + [f'![{Path(p).stem}]({Path(p).name})' for p in plots]
    from movement_common.outputs import write_text

    write_text(path, '\n'.join(L) + '\n', what='report')


def write_all(report: dict, records: dict, out_dir: Path, plots: bool = True) -> list[str]:
    """``report.json``, then ``report.md``, then the plots (and ``report.md`` again with them): a report
    step never loses what the run measured, and a plot that fails is a warning, not the end."""
    from movement_common.outputs import write_json

    write_json(out_dir / 'report.json', report, 'report')
    write_report(report, [], out_dir / 'report.md')
    files = write_plots(report, records, out_dir) if plots else []
    if files:
        write_report(report, files, out_dir / 'report.md')
    return files


def write_plots(report: dict, records: dict, out_dir: Path) -> list[str]:
    """Accuracy per condition, early curve, confusion matrices, agreement, latency, gallery; returns the files.

    Each plot is made on its own: one that fails (odd data, a full disk) is a warning naming it, and the
    others are still made. The report's numbers are written before this is called.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from movement_common.outputs import write_with

    res, recs = report['results'], report['recognizers']
    if not res:
        return []
    files = []
    conds = list(res)
    base = 'original' if 'original' in res else conds[0]

    def save(fig, name: str) -> None:
        p = out_dir / name
        try:
            fig.tight_layout()
            write_with(p, lambda fh: fig.savefig(fh, dpi=90, format='png'), what='plot')
        finally:
            plt.close(fig)
        files.append(str(p))

    def accuracy() -> None:
        fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(conds), 3.6))
        w = 0.8 / len(recs)
        for k, r in enumerate(recs):
            acc = np.array([res[c]['recognizers'][r]['accuracy'] for c in conds], dtype=float)
            ci = np.array([res[c]['recognizers'][r]['accuracy_ci95'] for c in conds], dtype=float)
            x = np.arange(len(conds)) + (k - (len(recs) - 1) / 2) * w
            # Error bars never below 0: rounding puts the Wilson bound of 6/6 a hair under the estimate.
            yerr = np.clip([100 * (acc - ci[:, 0]), 100 * (ci[:, 1] - acc)], 0.0, None)
            ax.bar(x, 100 * acc, w, label=r, yerr=yerr, capsize=3)
        ax.set_xticks(np.arange(len(conds)), conds)
        ax.set_ylabel('accuracy % (95 % CI)')
        ax.set_ylim(0, 105)
        ax.legend()
        save(fig, 'accuracy_by_condition.png')

    def early() -> None:
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        for c in conds:
            for r in recs:
                curve = res[c]['recognizers'][r]['early_curve']
                if c == 'original' or len(conds) == 1:
                    ax.plot([float(f) for f in curve], [100 * (v or 0) for v in curve.values()], marker='o',
                            label=f'{r} ({c})')
        ax.axhline(90, color='grey', lw=0.8, ls='--')
        ax.axvline(0.5, color='grey', lw=0.8, ls=':')
        ax.set_xlabel('fraction of the movement seen')
        ax.set_ylabel('accuracy of the newest partial %')
        ax.set_ylim(0, 105)
        ax.legend()
        save(fig, 'early_curve.png')

    def confusion(r: str) -> None:
        st = res[base]['recognizers'][r]
        m = np.asarray(st['confusion'])
        fig, ax = plt.subplots(figsize=(7, 6))
        ax.imshow(m, cmap='Blues')
        ax.set_xticks(range(m.shape[1]), st['confusion_columns'], rotation=90, fontsize=6)
        ax.set_yticks(range(m.shape[0]), st['labels'], fontsize=6)
        ax.set_xlabel('predicted')
        ax.set_ylabel('true')
        ax.set_title(f'{r}, {base}: confusion')
        save(fig, f'confusion_{r}.png')

    def agreement() -> None:
        ag = res[base].get('agreement')
        if not ag:
            return
        m = np.asarray(ag['matrix'])
        fig, ax = plt.subplots(figsize=(7, 6))
        ax.imshow(m, cmap='Greens')
        ax.set_xticks(range(m.shape[1]), [*ag['labels'], '(other)'], rotation=90, fontsize=6)
        ax.set_yticks(range(m.shape[0]), ag['labels'], fontsize=6)
        ax.set_xlabel(ag['matrix_columns'])
        ax.set_ylabel(ag['matrix_rows'])
        ax.set_title(f'agreement {ag["matrix_rows"]} vs {ag["matrix_columns"]}, {base}')
        save(fig, 'agreement.png')

    def latency() -> None:
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        for r in recs:
            lat = [lt.latency_ms[r] for run in records.get(base, []) for lt in run.letters if r in lt.latency_ms]
            if lat:
                ax.hist(lat, bins=20, alpha=0.6, label=r)
        ax.set_xlabel('end of the hand\'s movement (tag end) to final Recognition, ms')
        ax.set_ylabel('letters')
        ax.legend()
        save(fig, 'latency.png')

    def gallery() -> None:
        letters = [lt for run in records.get(base, []) for lt in run.letters if lt.xy is not None and len(lt.xy)][:36]
        if not letters:
            return
        cols = 6
        rows = int(np.ceil(len(letters) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(2.0 * cols, 2.1 * rows), squeeze=False)
        for ax in axes.flat:
            ax.axis('off')
        for ax, lt in zip(axes.flat, letters):
            ax.plot(lt.xy[:, 0], lt.xy[:, 1], lw=1)
            ax.plot(lt.xy[0, 0], lt.xy[0, 1], 'go', ms=3)
            ax.set_aspect('equal')
            preds = ' '.join(f'{r}:{(lt.pred.get(r) or "-")[:10]}' for r in recs)
            ok = all(lt.pred.get(r) == lt.tag.label for r in recs)
            ax.set_title(f'{lt.tag.label[:14]}\n{preds}', fontsize=6, color='black' if ok else 'red')
        save(fig, 'gallery.png')

    plots = [('accuracy_by_condition', accuracy), ('early_curve', early),
             *((f'confusion_{r}', functools.partial(confusion, r)) for r in recs),
             ('agreement', agreement), ('latency', latency), ('gallery', gallery)]
    for name, make in plots:
        try:
            make()
        except Exception as exc:  # a plot is a view of numbers already written: never lose the run over it
            plt.close('all')
            warnings.warn(f'plot {name} not written: {type(exc).__name__}: {exc}', stacklevel=2)
    return files
