"""``movrec demo``: the main job. Run the whole graph on a tagged bag and report every movement.

Starts the graph of ``movrec launch`` (each node its own process) plus a
``recognition_recorder``; prints one line per movement (and per revision of a
movement that went on) as its final recognitions arrive (time, true label from
the bag's tag file, DMP label and score, HMM label and score, latency from the
end of the hand's movement, the tag's end, to the last final Recognition) and a
summary: accuracy of each recognizer, their agreement, letters missed or extra,
segment F1 against the tags, latency percentiles from the end of the hand's
movement split into the detector's decision (tag end to the segment's decision
stamp, sensor time) and the recognition (segment to final Recognition, wall
time), and the offline accuracy of the same models on the same letters (the LASA
demonstrations named in the tags' ``source``) for comparison.
``--json OUT`` writes the same summary as JSON.
"""

from __future__ import annotations

import argparse
import importlib
import json
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from movement_common.outputs import check_output, write_json
from movement_common.stats import percentile

from ..cli import CommandError
from ..launch.graph import (
    DEFAULT_MAX_LAG_FRAMES,
    NodeLog,
    add_respawn_arguments,
    build_graph,
    keep_recognizers,
    recorder_spec,
    repo_root,
    respawn_policy,
)
from ..matching import TOLERANCE_S, match_tags, overlap_tag

RECOGNIZERS = ('dmp', 'hmm')
@dataclass
class Movement:
    start: float
    end: float
    recv: float
    n: int
    true: str | None = None
    results: dict[str, dict] = field(default_factory=dict)
    partials: dict[str, int] = field(default_factory=dict)
    printed: bool = False
    key: tuple | None = None
    """(camera, body id, movement number) as the detector named it."""
    decided: float | None = None
    """Sensor time at which the detector decided the end (the segment's header stamp)."""
    revision: int = 0
    tag_end: float | None = None
    earlier: dict[int, Movement] = field(default_factory=dict)
    """The movement as it was at each earlier revision (its finals included): a LETTER decided on one of them can
    reach the recorder after the next revision's segment (at rate 10 a revision follows 10 ms later)."""

    def at_revision(self, revision: int) -> Movement | None:
        return self if revision == self.revision else self.earlier.get(revision)


class Collector:
    """Follows the recorder's JSON lines and turns them into movements."""

    def __init__(self, path: Path, tags, recognizers: list[str], t0: float, printer):
        self.path, self.tags, self.recognizers, self.t0 = path, tags, recognizers, t0
        self.movements: list[Movement] = []
        self.letters: list[str] = []
        self.partials: list[dict] = []
        #: Finals whose segment (or revision) the recorder has not written yet.
        self.early: list[dict] = []
        self.n_early = 0
        #: LETTERs whose revision's segment the recorder has not written yet (no order between the publishers).
        self.early_letters: list[dict] = []
        #: house_fusion's first LETTER of each movement, with the latency a robot sees (:meth:`on_letter_event`).
        self.letter_events: list[dict] = []
        self.changed: set[str] = set()
        """event_ids whose first LETTER was later corrected or retracted."""
        self._pos = 0
        self._buf = ''
        self.print = printer

    def poll(self) -> None:
        if not self.path.exists():
            return
        with open(self.path, encoding='utf-8') as fh:
            fh.seek(self._pos)
            data = fh.read()
            self._pos = fh.tell()
        self._buf += data
        *lines, self._buf = self._buf.split('\n')
        for line in lines:
            if line.strip():
                self.handle(json.loads(line))

    def _movement_for(self, rec: dict) -> Movement | None:
        """The movement a final Recognition is about: the same camera, body and movement number, and its span
        inside the segment's (without a key: the same end). None when its segment has not come (yet)."""
        key = _key(rec)
        if key is not None:
            same = [m for m in self.movements if m.key == key and _within(rec, m)]
            return same[-1] if same else None
        near = [m for m in self.movements if abs(m.end - rec['end']) < 0.05]
        return near[-1] if near else None

    def handle(self, rec: dict) -> None:
        kind = rec['kind']
        if kind == 'segment' and rec.get('n'):
            j = overlap_tag(rec['start'], rec['end'], self.tags)
            true = self.tags[j].label if j is not None else None
            tag_end = self.tags[j].end_s if j is not None else None
            same = [m for m in self.movements if m.key is not None and m.key == _key(rec)]
            if same and rec.get('revision', 0) > same[-1].revision:
                # The movement went on: the same movement, extended; its new finals replace the old ones.
                m = same[-1]
                m.earlier[m.revision] = replace(m, earlier={})
                m.start, m.end, m.recv, m.n, m.true, m.tag_end = rec['start'], rec['end'], rec['recv'], rec['n'], \
                    true, tag_end
                m.decided, m.revision, m.printed = rec.get('decided'), rec['revision'], False
                m.results = {}
            else:
                # (A restarted detector numbers its movements from 1 again: the same key is a new movement.)
                m = Movement(rec['start'], rec['end'], rec['recv'], rec['n'], true, key=_key(rec),
                             decided=rec.get('decided'), revision=rec.get('revision', 0), tag_end=tag_end)
                self.movements.append(m)
            # Finals that came before this segment (a recognizer can answer before the recorder takes the segment
            # from the detector: two publishers, no order between them) are this movement's if they fit it.
            for early in [e for e in self.early if e['revision'] == m.revision and self._movement_for(e) is m]:
                self.early.remove(early)
                self._take(m, early)
            for early in [e for e in self.early_letters if e['revision'] == m.revision
                          and m.key in {(v[0], v[1], v[2]) for v in e['evidence']}]:
                self.early_letters.remove(early)
                self.on_letter_event(early)
        elif kind == 'recognition':
            if rec['partial']:
                self.partials.append(rec)
                return
            rec.setdefault('revision', 0)
            m = self._movement_for(rec)
            if m is None or rec['revision'] > m.revision:
                self.early.append(rec)  # its segment (or that revision of it) has not come yet
                self.n_early += 1
                return
            if rec['revision'] < m.revision:
                # An older revision's final arriving late: the newer one is the answer; kept with that revision for
                # a LETTER fusion may have decided on it.
                old = m.earlier.get(rec['revision'])
                if old is not None:
                    old.results.setdefault(rec['recognizer'], rec)
                return
            self._take(m, rec)
        elif kind == 'letter':
            self.letters.append(rec['label'])
        elif kind == 'letter_event':
            self.on_letter_event(rec)

    def on_letter_event(self, rec: dict) -> None:
        """A LETTER: from the end of the hand's movement (its tag's end) to it, = the detector's decision (sensor
        time) + recognition (segment -> the last final of the movement's revision, receipt times) + fusion (that
        final -> the LETTER). A CORRECTION or RETRACTION of it: the first LETTER was not the answer."""
        if rec['event_kind'] in (1, 2):
            if any(e['event_id'] == rec['event_id'] for e in self.letter_events):
                self.changed.add(rec['event_id'])
            return
        if rec['event_kind'] != 0:
            return
        views = {(v[0], v[1], v[2]) for v in rec['evidence']}
        latest = next((m for m in reversed(self.movements) if m.key in views), None)
        # The figures of the revision the LETTER was decided on (its `revision`), not the movement's newest one.
        m = latest.at_revision(rec.get('revision', latest.revision)) if latest is not None else None
        if m is None and latest is not None and rec['revision'] > latest.revision:
            self.early_letters.append(rec)
            return
        if m is None or m.decided is None or m.tag_end is None:
            return
        finals = [r['recv'] for r in m.results.values() if r['recv'] <= rec['recv']]
        last_final = max(finals) if finals else None   # (its finals not recorded yet: no split)
        self.letter_events.append({
            'event_id': rec['event_id'], 'label': rec['label'], 'true': m.true,
            'hand_end_ms': 1000.0 * (m.decided - m.tag_end) + 1000.0 * (rec['recv'] - m.recv),
            'decision_ms': 1000.0 * (m.decided - m.tag_end),
            'recognition_ms': None if last_final is None else 1000.0 * (last_final - m.recv),
            'fusion_ms': None if last_final is None else 1000.0 * (rec['recv'] - last_final)})

    def _take(self, m: Movement, rec: dict) -> None:
        """``rec`` is the final of ``m`` (its current revision) by its recognizer."""
        name = rec['recognizer']
        rec['latency_ms'] = 1000.0 * (rec['recv'] - m.recv)
        if m.decided is not None and m.tag_end is not None:
            rec['decision_ms'] = 1000.0 * (m.decided - m.tag_end)
            rec['hand_end_ms'] = rec['decision_ms'] + rec['latency_ms']
        # Early recognitions of this movement that arrived before its final one.
        m.partials[name] = sum(1 for p in self.partials if p['recognizer'] == name and p['recv'] < rec['recv']
                               and m.start <= p['end'] <= m.end + 0.5)  # its newest point is in the movement
        m.results[name] = rec
        if not m.printed and all(r in m.results for r in self.recognizers):
            m.printed = True
            self.print(self.line(m))

    def answered(self) -> bool:
        """Every recognizer has answered the newest movement (its current revision): a recognizer takes segments in
        order, so nothing more is owed for the ones before (a movement it missed is lost, and listed so)."""
        return not self.movements or all(r in self.movements[-1].results for r in self.recognizers)

    def line(self, m: Movement) -> str:
        cells = [f'{m.start - self.t0:8.2f}s', f'{(m.true or "(none)"):16s}']
        for r in self.recognizers:
            res = m.results.get(r)
            if res is None:
                cells.append(f'{"-":16s} {"":5s}')
                continue
            ok = '+' if res['label'] == m.true else ' '
            cells.append(f'{ok}{res["label"][:15]:15s} {res["confidence"]:5.2f}')
        lat = max((m.results[r].get('hand_end_ms', float('nan')) for r in self.recognizers if r in m.results),
                  default=float('nan'))
        cells.append(f'{lat:7.1f} ms' + (f'  (revision {m.revision})' if m.revision else ''))
        return '  '.join(cells)


def _key(rec: dict) -> tuple | None:
    return (rec['camera'], rec['body_id'], rec['movement_id']) if 'body_id' in rec else None


#: Slack of the span test (stamps carry nanoseconds; the JSON lines floats).
SPAN_SLACK_S = 1e-3


def _within(rec: dict, m: Movement) -> bool:
    """A final's span (the trajectory it recognized: the segment's, maybe trimmed) lies inside the movement's."""
    return m.start - SPAN_SLACK_S <= rec['start'] and rec['end'] <= m.end + SPAN_SLACK_S


def offline_accuracy(model_path: Path, tags, condition=None, seed: int = 0) -> tuple[float, int] | None:
    """Accuracy of the model on the LASA demonstrations the tags name (``lasa:<shape>:<demo>``), under a test
    condition of :mod:`movement_common.corruption` if given (``movrec evaluate``'s path)."""
    from movement_common.datasets import load_lasa
    from movement_common.metrics import evaluate
    from movement_synthesis.scene import tag_source_fields

    from ..registry import load_recognizer

    # A scene's tags carry ';action=...;body=...' after the origin.
    wanted = [tag_source_fields(t.source)['origin'] for t in tags if t.source.startswith('lasa:')]
    if not wanted:
        return None
    shapes = sorted({s.split(':')[1] for s in wanted})
    demos = sorted({int(s.split(':')[2]) for s in wanted})
    by_source = {s.source: s for s in load_lasa(demos, shapes)}
    samples = [by_source[s] for s in wanted if s in by_source]
    result = evaluate(load_recognizer(model_path), samples, condition, seed)
    return result.accuracy, result.n


def summarize(col: Collector, tags, recognizers: list[str], models: dict[str, Path], offline: bool) -> dict:
    segs = [(m.start, m.end) for m in col.movements]
    matched = match_tags(segs, tags)
    tp = len(matched)
    precision = tp / len(segs) if segs else 0.0
    recall = tp / len(tags) if tags else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    for i, j in matched.items():  # the tag the boundaries match, for the decision delay
        m = col.movements[i]
        for res in m.results.values():
            if m.decided is not None:
                res['decision_ms'] = 1000.0 * (m.decided - tags[j].end_s)
                res['hand_end_ms'] = res['decision_ms'] + res['latency_ms']
    found = {j for j in matched.values()}
    missed = [tags[j].label for j in range(len(tags)) if j not in found]
    extra = [f'{m.start - col.t0:.2f}s' for i, m in enumerate(col.movements) if i not in matched]
    out: dict = {'n_tags': len(tags), 'n_segments': len(segs), 'segment_f1': f1,
                 'segment_precision': precision, 'segment_recall': recall, 'missed': missed, 'extra': extra,
                 'letters': [], 'recognizers': {}}
    for i, m in enumerate(col.movements):
        true = tags[matched[i]].label if i in matched else m.true
        out['letters'].append({
            'time_s': round(m.start - col.t0, 3), 'start': m.start, 'end': m.end, 'true': true,
            'revision': m.revision,
            **{r: {'label': m.results[r]['label'], 'score': m.results[r]['confidence'],
                   'latency_ms': m.results[r]['latency_ms'], 'decision_ms': m.results[r].get('decision_ms'),
                   'hand_end_ms': m.results[r].get('hand_end_ms'), 'processing_ms': m.results[r].get('processing_ms'),
                   'partials_before': m.partials.get(r, 0)}
               for r in recognizers if r in m.results}})
    for r in recognizers:
        lat = [m.results[r]['latency_ms'] for m in col.movements if r in m.results]
        correct = sum(1 for i, m in enumerate(col.movements)
                      if i in matched and r in m.results and m.results[r]['label'] == tags[matched[i]].label)
        # Movements the detector closed that got no final Recognition from this recognizer (for example while
        # its node was down and being respawned): reported by time, never silently dropped.
        lost = [round(m.start - col.t0, 3) for m in col.movements if r not in m.results]
        # The recognizer's own time from the segment's callback to the publish: the rest of the latency is
        # waiting (for a core, behind earlier messages in the node's queue) and DDS.
        inside = [m.results[r]['processing_ms'] for m in col.movements
                  if r in m.results and m.results[r].get('processing_ms') is not None]
        hand = [m.results[r]['hand_end_ms'] for m in col.movements
                if r in m.results and m.results[r].get('hand_end_ms') is not None]
        decision = [m.results[r]['decision_ms'] for m in col.movements
                    if r in m.results and m.results[r].get('decision_ms') is not None]
        # latency_ms: segment to final Recognition (the recognition part); hand_end_ms: from the end of the
        # hand's movement (the tag's end), = decision_ms + latency_ms.
        stats = {'accuracy': correct / len(tags) if tags else 0.0, 'correct': correct, 'n': len(tags),
                 'n_recognitions': len(lat), 'latency_ms_p50': percentile(lat, 50),
                 'latency_ms_p99': percentile(lat, 99),
                 'hand_end_ms_p50': percentile(hand, 50), 'hand_end_ms_p99': percentile(hand, 99),
                 'decision_ms_p50': percentile(decision, 50), 'decision_ms_p99': percentile(decision, 99),
                 'revised': sum(1 for m in col.movements if m.revision > 0),
                 'processing_ms_p50': percentile(inside, 50),
                 'processing_ms_p99': percentile(inside, 99), 'lost': lost}
        if offline:
            off = offline_accuracy(models[r], tags)
            if off is not None:
                stats['offline_accuracy'], stats['offline_n'] = off
        out['recognizers'][r] = stats
    both = [m for m in col.movements if all(r in m.results for r in recognizers)]
    if len(recognizers) > 1 and both:
        out['agreement'] = sum(len({m.results[r]['label'] for r in recognizers}) == 1 for m in both) / len(both)
    out['recognized_letters'] = col.letters
    ev = col.letter_events
    out['house'] = {'letters': len(ev), 'first_letters_changed': len(col.changed),
                    'correct': sum(1 for e in ev if e['label'] == e['true'])}
    for name in ('hand_end', 'decision', 'recognition', 'fusion'):
        values = [e[f'{name}_ms'] for e in ev if e[f'{name}_ms'] is not None]
        out['house'][f'{name}_ms_p50'], out['house'][f'{name}_ms_p99'] = percentile(values, 50), percentile(values, 99)
    return out


def format_summary(s: dict, recognizers: list[str]) -> str:
    def ms(v: float | None) -> str:
        return f'{v:7.1f}' if v is not None else f'{"-":>7s}'

    lines = ['', 'latency from the end of the hand\'s movement (the tag\'s end) to the final Recognition = decision '
             '(tag end to the detector\'s decision, sensor time) + recognition (segment to final Recognition)',
             f'{"recognizer":12s} {"accuracy":>9s} {"correct":>8s} {"offline":>8s}   {"hand end p50/p99 ms":>19s}  '
             f'{"decision p50/p99":>17s}  {"recognition p50/p99":>19s}']
    for r in recognizers:
        st = s['recognizers'][r]
        off = f'{100 * st["offline_accuracy"]:7.1f}%' if 'offline_accuracy' in st else f'{"-":>8s}'
        lines.append(f'{r:12s} {100 * st["accuracy"]:8.1f}% {st["correct"]:>3d}/{st["n"]:<4d} {off}   '
                     f'{ms(st.get("hand_end_ms_p50"))} / {ms(st.get("hand_end_ms_p99"))}  '
                     f'{ms(st.get("decision_ms_p50"))} / {ms(st.get("decision_ms_p99"))}  '
                     f'{ms(st["latency_ms_p50"])} / {ms(st["latency_ms_p99"])}')
    h = s.get('house') or {}
    if h.get('letters'):
        lines.append(f'{"house":12s} {h["letters"]} LETTERs ({h["correct"]} right), {h["first_letters_changed"]} '
                     f'later corrected or retracted; hand end to the first LETTER p50/p99 {ms(h["hand_end_ms_p50"])} / '
                     f'{ms(h["hand_end_ms_p99"])} ms = decision {ms(h["decision_ms_p50"])} / {ms(h["decision_ms_p99"])}'
                     f' + recognition {ms(h["recognition_ms_p50"])} / {ms(h["recognition_ms_p99"])} + fusion '
                     f'{ms(h["fusion_ms_p50"])} / {ms(h["fusion_ms_p99"])}')
    revised = max((s['recognizers'][r].get('revised', 0) for r in recognizers), default=0)
    if revised:
        lines.append(f'{revised} movement(s) went on after their end was published and were revised (the newest '
                     'revision counts)')
    inside = [f'{r} {st["processing_ms_p50"]:.1f} / {st["processing_ms_p99"]:.1f}' for r in recognizers
              if (st := s['recognizers'][r]).get('processing_ms_p50') is not None]
    if inside:
        lines.append('of which inside the recognizer (p50 / p99 ms): ' + ', '.join(inside))
    for r in recognizers:
        lost = s['recognizers'][r].get('lost') or []
        if lost:
            lines.append(f'{r}: {len(lost)} movement(s) lost (no final Recognition), at '
                         + ', '.join(f'{t:.2f}s' for t in lost))
    if s.get('restarts'):
        lines.append('respawned nodes: ' + ', '.join(f'{n} x{k}' for n, k in sorted(s['restarts'].items())))
    if 'agreement' in s:
        lines.append(f'agreement between {" and ".join(recognizers)}: {100 * s["agreement"]:.1f} %')
    lines.append(f'segments: {s["n_segments"]} for {s["n_tags"]} tagged letters, F1 {s["segment_f1"]:.3f} '
                 f'(boundaries within {TOLERANCE_S} s)')
    lines.append(f'missed letters: {", ".join(s["missed"]) or "none"}')
    lines.append(f'extra movements: {", ".join(s["extra"]) or "none"}')
    return '\n'.join(lines)


def register(sub) -> None:
    p = sub.add_parser('demo', help='run the graph on the demo bag and report every movement',
                       description='Run the whole graph (separate processes) on a tagged bag; print one line per '
                                   'movement and a summary table.')
    p.add_argument('--bag', help='tagged bag to replay (default bags/lasa_demo)')
    p.add_argument('--tags', help='tag file (default: tags.xml inside the bag)')
    p.add_argument('--rate', type=float, default=10.0, help='replay rate (default 10)')
    p.add_argument('--params', metavar='FILE', help='YAML parameter file (default: movrec_bringup config)')
    p.add_argument('--json', metavar='OUT', help='write the summary as JSON')
    p.add_argument('--no-offline', action='store_true', help='skip the offline accuracy on the same letters')
    p.add_argument('--node-timeout', type=float, metavar='S', help='kill a node still running S s after it started')
    p.add_argument('--max-lag-frames', type=int, default=DEFAULT_MAX_LAG_FRAMES, metavar='N',
                   help=f'the source holds back while N frames ahead of the detector (default '
                        f'{DEFAULT_MAX_LAG_FRAMES}; 0 = never, as ros2 bag play)')
    p.add_argument('--verbose', action='store_true', help='print the nodes\' logs (default: to a file)')
    add_respawn_arguments(p)
    p.set_defaults(func=run)


def available_recognizers() -> tuple[list[str], dict[str, Path], list[str]]:
    """The recognizers whose package imports and whose default model exists (the demo runs with what exists)."""
    from movement_ros.model_paths import default_model_path

    names, models, notes = [], {}, []
    for r in RECOGNIZERS:
        try:
            importlib.import_module(f'{r}_recognizer.recognizer')
        except ImportError as exc:
            notes.append(f'{r}: recognizer package not importable ({exc}); skipped')
            continue
        path = default_model_path(r)
        if not path.is_file():
            notes.append(f'{r}: no default model at {path} (run bash ros2_ws/setup.sh, or movrec install-models '
                         'in an install tree); skipped')
            continue
        names.append(r)
        models[r] = path
    return names, models, notes


def run(args: argparse.Namespace) -> int:
    from movement_common.bags import find_tag_file
    from movement_common.tags import read_tags

    root = repo_root()
    bag = Path(args.bag) if args.bag else (root / 'bags' / 'lasa_demo' if root else Path('bags/lasa_demo'))
    if not bag.is_dir():
        raise CommandError(f'{bag}: no such bag directory')
    tag_file = Path(args.tags) if args.tags else find_tag_file(bag)
    if tag_file is None:
        raise CommandError(f'{bag}: no tag file (tags.xml or tags.csv) inside; give --tags')
    tags = sorted(read_tags(tag_file), key=lambda t: t.start_s)
    if args.json:
        check_output(args.json, 'summary')  # before the replay, not after it
    recognizers, models, notes = available_recognizers()
    for n in notes:
        print(f'[demo] {n}', flush=True)
    if not recognizers:
        raise CommandError('no recognizer is available (see above)')
    with tempfile.TemporaryDirectory(prefix='movrec-demo.') as tmp:
        work = Path(tmp)
        rec_file = work / 'recognitions.jsonl'
        log_path = work / 'nodes.log'
        log = NodeLog(log_path, args.verbose)
        recorder = recorder_spec(['-p', f'out:={rec_file}', '-p', f'recognizers:={json.dumps(recognizers)}',
                                  '-p', 'letter_events_topic:=letters'])
        graph = build_graph([str(bag)], args.params, args.rate, work, extra=[recorder], out=log,
                            node_timeout=args.node_timeout,
                            source_params={'max_lag_frames': int(args.max_lag_frames)},
                            respawn=respawn_policy(args))
        keep_recognizers(graph, recognizers, work)
        t0 = tags[0].start_s - (tags[0].start_s % 60) if tags else 0.0
        print(f'[demo] {bag} ({len(tags)} tagged letters) at rate {args.rate}; recognizers: {", ".join(recognizers)}',
              flush=True)
        header = f'{"time":>9s}  {"true":16s}  ' + '  '.join(f'{r + " (score)":22s}' for r in recognizers) \
            + '  hand end to final'
        print(header, flush=True)
        col = Collector(rec_file, tags, recognizers, t0, lambda s: print(s, flush=True))
        started = time.monotonic()
        try:
            # After the replay, until every recognizer has answered the newest movement (at most drain_max_s more):
            # on a loaded machine the last finals can come seconds after the source's end, and the detector
            # publishes the movement still in progress at the end of the bag once its frames stopped.
            code = graph.run(poll=col.poll, drained=col.answered)
        except KeyboardInterrupt:
            log.close()
            return 130
        col.poll()
        log.close()
        if code != 0:
            lines = log_path.read_text(encoding='utf-8').splitlines()
            why = [ln for ln in lines if '[FATAL]' in ln or '[launch]' in ln or '[ERROR]' in ln]
            print('[demo] the graph failed:')
            print('\n'.join(why or lines[-30:]))
            return 1
        for m in col.movements:
            if not m.printed:
                print(col.line(m))
        summary = summarize(col, tags, recognizers, models, not args.no_offline)
        summary.update({'bag': str(bag), 'rate': args.rate, 'wall_time_s': round(time.monotonic() - started, 2),
                        'finals_before_segment': col.n_early,
                        'shutdown_s': graph.stop_duration_s, 'n_partials': len(col.partials),
                        'restarts': dict(graph.restarts)})
        print(format_summary(summary, recognizers))
        if args.json:
            write_json(args.json, summary, 'summary')
            print(f'[demo] summary written to {args.json}')
    return 0
