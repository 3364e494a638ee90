"""``movrec replay-eval``: evaluate the running graph on tagged bags under the thesis's test conditions.

For every bag and condition it starts the graph of ``movrec launch`` (each node
its own process, DDS on loopback) with the condition applied by the skeleton
source to the joint stream of each tagged movement (``condition``/``seed``
parameters, :mod:`skeleton_source.condition`), and a ``recognition_recorder``
that records everything the graph publishes into ``DIR/runs/<bag>__<condition>/record``
(a rosbag2 mcap bag written with rosbags). Then it reads those bags, matches the
final Recognitions to the tags (:mod:`movrec.lab.replay_analysis`), and writes
``DIR/report.md``, ``DIR/report.json`` and PNG plots; the headline table goes to
the screen. See ``docs/replay_eval.md``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from movement_common.outputs import check_output, check_output_dir, write_json

from ..cli import CommandError
from ..launch.graph import DEFAULT_MAX_LAG_FRAMES

DEFAULT_CONDITIONS = 'original,broken-pen,snr:35,snr:30,snr:25,snr:20'


def register(sub) -> None:
    p = sub.add_parser('replay-eval', help='evaluate the running graph on tagged bags under test conditions',
                       description='Replay each bag through the real graph once per condition (broken pen, white '
                                   'noise at an SNR, applied to the joint stream), record what the graph publishes, '
                                   'match it to the tags and write report.md, report.json and plots.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='tagged bag directories (tags.xml/tags.csv inside)')
    p.add_argument('--rate', type=float, default=10.0, help='replay rate (default 10)')
    p.add_argument('--conditions', default=DEFAULT_CONDITIONS,
                   help=f'comma-separated conditions (default {DEFAULT_CONDITIONS})')
    p.add_argument('--seed', type=int, default=0, help='seed of the conditions (default 0)')
    p.add_argument('--out', required=True, metavar='DIR', help='output directory (record bags, report, plots)')
    p.add_argument('--params', metavar='FILE', help='YAML parameter file (default: movrec_bringup config)')
    p.add_argument('--start-offset', type=float, default=0.0, metavar='S', help='skip S seconds of each bag')
    p.add_argument('--duration', type=float, default=0.0, metavar='S',
                   help='replay only S seconds of each bag (after --start-offset); tags outside are left out')
    p.add_argument('--max-lag-frames', type=int, default=DEFAULT_MAX_LAG_FRAMES, metavar='N',
                   help=f'the source holds back while N frames ahead of the detector (default '
                        f'{DEFAULT_MAX_LAG_FRAMES}; 0 = never)')
    p.add_argument('--no-offline', action='store_true', help='skip the offline evaluation of the same letters')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG plots')
    p.add_argument('--record-skeleton', action='store_true', help='also record the (conditioned) skeleton stream')
    p.add_argument('--node-timeout', type=float, metavar='S', help='kill a node still running S s after it started')
    p.add_argument('--reuse', action='store_true',
                   help='analyse the record bags of an earlier run in DIR again instead of replaying')
    p.add_argument('--verbose', action='store_true', help='print the nodes\' logs (default: to a file per run)')
    p.set_defaults(func=run)


def _slug(text: str) -> str:
    return ''.join(c if c.isalnum() or c in '-_.' else '_' for c in text)


def bag_tags(bag: Path, start_offset: float, duration: float) -> list:
    """The bag's tags, only those wholly inside the replayed slice."""
    from movement_common.bags import bag_info, find_tag_file
    from movement_common.tags import read_tags

    tag_file = find_tag_file(bag)
    if tag_file is None:
        raise CommandError(f'{bag}: no tag file (tags.xml or tags.csv) inside')
    tags = sorted(read_tags(tag_file), key=lambda t: t.start_s)
    first = bag_info(bag, scan=False).start_ns * 1e-9
    lo = first + start_offset
    hi = lo + duration if duration > 0 else float('inf')
    return [t for t in tags if t.start_s >= lo - 1e-6 and t.end_s <= hi + 1e-6]


class Progress:
    """Follows the recorder's JSON lines: final Recognitions so far, shown as one updating line."""

    def __init__(self, path: Path, label: str, n_tags: int, recognizers: list[str]):
        self.path, self.label, self.n_tags, self.recognizers = path, label, n_tags, recognizers
        self.pos = 0
        self.finals = {r: 0 for r in recognizers}
        self.segments = 0
        self.next_print = 0.0
        self.started = time.monotonic()
        self.tty = sys.stdout.isatty()

    def poll(self) -> None:
        if self.path.exists():
            with open(self.path, encoding='utf-8') as fh:
                fh.seek(self.pos)
                chunk = fh.read()
            cut = chunk.rfind('\n') + 1
            self.pos += len(chunk[:cut].encode('utf-8'))
            for line in chunk[:cut].splitlines():
                rec = json.loads(line) if line.strip() else {}
                if rec.get('kind') == 'segment' and rec.get('n'):
                    self.segments += 1
                elif rec.get('kind') == 'recognition' and not rec.get('partial') and rec['recognizer'] in self.finals:
                    self.finals[rec['recognizer']] += 1
        now = time.monotonic()
        if now >= self.next_print:
            self.next_print = now + (1.0 if self.tty else 10.0)
            self.show()

    def show(self, end: bool = False) -> None:
        done = ' '.join(f'{r} {n}' for r, n in self.finals.items())
        line = (f'[replay-eval] {self.label}: {self.segments} movements of {self.n_tags} tagged; final {done}; '
                f'{time.monotonic() - self.started:.0f} s')
        if self.tty:
            print('\r' + line.ljust(100), end='\n' if end else '', flush=True)
        else:
            print(line, flush=True)


def run_one(bag: Path, condition: str, args: argparse.Namespace, recognizers: list[str], run_dir: Path,
            n_tags: int) -> dict:
    """One replay of one bag under one condition; returns the run's facts (paths, exit code, wall time)."""
    from ..launch.graph import NodeLog, build_graph, keep_recognizers, recorder_spec

    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    jsonl, record, log_path = run_dir / 'recognitions.jsonl', run_dir / 'record', run_dir / 'nodes.log'
    recorder_args = ['-p', f'out:={jsonl}', '-p', f'recognizers:={json.dumps(recognizers)}', '-p', f'bag:={record}']
    if args.record_skeleton:
        recorder_args += ['-p', 'record_skeleton:=true']
    recorder = recorder_spec(recorder_args)
    log = NodeLog(log_path, args.verbose)

    source = {'condition': condition, 'seed': int(args.seed), 'start_offset': float(args.start_offset),
              'duration': float(args.duration), 'max_lag_frames': int(args.max_lag_frames)}
    graph = build_graph([str(bag)], args.params, args.rate, run_dir, extra=[recorder], out=log,
                        node_timeout=args.node_timeout, source_params=source)
    keep_recognizers(graph, recognizers, run_dir)
    progress = Progress(jsonl, f'{bag.name} [{condition}]', n_tags, recognizers)
    started = time.monotonic()
    try:
        code = graph.run(poll=progress.poll)
    finally:
        log.close()
    progress.poll()
    progress.show(end=True)
    facts = {'bag': str(bag), 'condition': condition, 'record_bag': str(record), 'log': str(log_path),
             'exit_code': code, 'wall_time_s': round(time.monotonic() - started, 2),
             'shutdown_s': graph.stop_duration_s}
    if code != 0:
        lines = log_path.read_text(encoding='utf-8').splitlines()
        why = [ln for ln in lines if '[FATAL]' in ln or '[launch]' in ln or '[ERROR]' in ln]
        print('[replay-eval] the graph failed:\n' + '\n'.join(why or lines[-30:]), flush=True)
    return facts


def run(args: argparse.Namespace) -> int:
    from movement_common.corruption import parse_condition

    from ..lab import replay_analysis as rv
    from .demo import available_recognizers, offline_accuracy

    if not 0.01 <= args.rate <= 100:
        raise CommandError('--rate must be in [0.01, 100]')
    conditions = [c.strip() for c in args.conditions.split(',') if c.strip()]
    if not conditions:
        raise CommandError('--conditions: no condition given')
    for c in conditions:
        parse_condition(c)  # ValueError -> one error line
    bags = [Path(b) for b in args.bags]
    for b in bags:
        if not b.is_dir():
            raise CommandError(f'{b}: no such bag directory')
    tags = {b: bag_tags(b, args.start_offset, args.duration) for b in bags}
    recognizers, models, notes = available_recognizers()
    for n in notes:
        print(f'[replay-eval] {n}', flush=True)
    if not recognizers:
        raise CommandError('no recognizer is available (see above)')
    out_dir = check_output_dir(args.out, 'output directory')
    for name in ('report.json', 'report.md'):
        check_output(out_dir / name, 'report')
    out_dir.mkdir(parents=True, exist_ok=True)
    print(f'[replay-eval] {len(bags)} bag(s) x {len(conditions)} condition(s) at rate {args.rate}, seed {args.seed}; '
          f'recognizers: {", ".join(recognizers)}; output in {out_dir}', flush=True)
    runs: list[dict] = []
    records: dict[str, list] = {c: [] for c in conditions}
    run_records: dict[tuple[str, str], object] = {}
    for c in conditions:
        for b in bags:
            run_dir = out_dir / 'runs' / f'{_slug(b.name)}__{_slug(c)}'
            facts_file = run_dir / 'run.json'
            if args.reuse and facts_file.is_file() and (run_dir / 'record' / 'metadata.yaml').is_file():
                facts = json.loads(facts_file.read_text(encoding='utf-8'))
            else:
                try:
                    facts = run_one(b, c, args, recognizers, run_dir, len(tags[b]))
                except KeyboardInterrupt:
                    return 130
                write_json(facts_file, facts, 'run facts')
            if facts['exit_code'] != 0 or not (run_dir / 'record' / 'metadata.yaml').is_file():
                facts['error'] = 'the graph failed (see log)'
                runs.append(facts)
                continue
            try:
                data = rv.read_record_bag(run_dir / 'record')
            except Exception as exc:  # a recorder killed mid-write leaves an unreadable bag: report, go on
                facts['error'] = f'record bag unreadable: {exc}'
                runs.append(facts)
                continue
            rec = rv.analyse_run(data, tags[b], recognizers)
            records[c].append(rec)
            run_records[(str(b), c)] = rec
            facts.update({'published_frames': data.source_stats.get('published'),
                          'received_frames': data.detector_stats.get('received'),
                          'withheld_by_condition': data.source_stats.get('withheld_by_condition'),
                          'source_held_s': data.source_stats.get('held_s'),
                          'dropped_frames': data.dropped_frames, 'n_tags': len(tags[b]),
                          'final_labels': {r: [lt.pred.get(r) for lt in rec.letters] for r in recognizers}})
            runs.append(facts)
    results = {c: rv.pooled_metrics(records[c], recognizers) for c in conditions if records[c]}
    all_tags = [t for b in bags for t in tags[b]]
    if not args.no_offline:
        for c, res in results.items():
            for r in recognizers:
                off = offline_accuracy(models[r], all_tags, parse_condition(c), args.seed)
                if off is not None:
                    res['recognizers'][r]['offline_accuracy'], res['recognizers'][r]['offline_n'] = off
    report = {'bags': [str(b) for b in bags], 'rate': args.rate, 'seed': args.seed, 'conditions': conditions,
              'recognizers': recognizers, 'start_offset_s': args.start_offset, 'duration_s': args.duration,
              'runs': runs, 'results': results}
    from ..lab.replay_report import headline_table, write_all

    write_all(report, records, out_dir, plots=not args.no_plots)
    print(headline_table(report), flush=True)
    print(f'[replay-eval] report: {out_dir / "report.md"}, {out_dir / "report.json"}', flush=True)
    return 0 if all(r['exit_code'] == 0 and 'error' not in r for r in runs) else 1
