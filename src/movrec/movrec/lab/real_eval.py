"""How well Autotag's tags match the annotated actions of real recordings (``python -m movrec.lab.real_eval``).

For every bag under the folders that holds annotations (``truth.xml``, as ``movrec import-utkinect`` /
``import-mocap-csv --annotations truth`` write them) and autotag's result (``autotag.json``), each annotated
action is

- **found** when a detected movement overlaps it;
- **its own** when one detected movement overlaps it and no other annotated action (two actions in one tag
  are not told apart: a person would have to split it); each body apart, so that in a recording of two
  people an interaction with a movement of each is its own (PKU-MMD: see :func:`match_actions`);
- **bounded** when, in addition, both boundaries are within ``--tolerance`` (0.5 s) of the annotation's (only
  for annotations that have boundaries: a whole-file annotation has none).

Detected movements overlapping no annotation are counted apart; over stretches where the annotation says
nobody acts (``idle`` labels, or whole recordings annotated ``idle``) they are the false tags per 10 minutes.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from movement_common.intervals import overlap
from movement_common.tags import Tag, read_tags
from movement_synthesis.house_synth import TRUTH_FILE

from ..cli import main as movrec
from ..launch.graph import default_params_file
from ..tagging.autotagger import find_bags, read_sidecar
from ..tagging.editor.session import EditorSession

IDLE_LABEL = 'idle'


def match_actions(truth: list[Tag], spans: list[tuple[float, float]], bounded: bool, tolerance: float = 0.5,
                  bodies: list | None = None) -> dict:
    """Per annotated action: found, own, bounded (see the module docstring); and the unmatched detections.

    ``bodies`` (one key per span, e.g. (topic, body id); default: all one body) judges each person apart: in a
    recording of two people an interaction has a movement of each, so an action is its own when, for some body,
    exactly one of its movements overlaps it and that movement overlaps no other annotated action (the annotation
    does not say who acts); bounded when such a movement has both ends within ``tolerance``."""
    keys = bodies if bodies is not None else [0] * len(spans)
    if len(keys) != len(spans):
        raise ValueError(f'{len(keys)} body keys for {len(spans)} spans')
    rows = []
    used: set[int] = set()
    acts = [t for t in truth if t.label != IDLE_LABEL]
    for tg in acts:
        over = [i for i, (s, e) in enumerate(spans) if overlap(s, e, tg.start_s, tg.end_s) > 0]
        used.update(over)
        own_spans = []
        for key in dict.fromkeys(keys[i] for i in over):
            mine = [i for i in over if keys[i] == key]
            if len(mine) == 1 and not any(o is not tg and overlap(*spans[mine[0]], o.start_s, o.end_s) > 0
                                          for o in acts):
                own_spans.append(spans[mine[0]])
        ok_b = any(abs(s - tg.start_s) <= tolerance and abs(e - tg.end_s) <= tolerance for s, e in own_spans)
        rows.append({'label': tg.label, 'start': tg.start_s, 'end': tg.end_s, 'found': bool(over),
                     'own': bool(own_spans), 'bounded': ok_b if bounded else None,
                     'detected': [list(spans[i]) for i in over]})
    idle = [t for t in truth if t.label == IDLE_LABEL]
    idle_s = sum(t.end_s - t.start_s for t in idle)
    in_idle = sum(1 for i, (s, e) in enumerate(spans) if i not in used and any(
        overlap(s, e, t.start_s, t.end_s) > 0 for t in idle))
    return {'actions': rows, 'unmatched': len(spans) - len(used), 'idle_s': idle_s, 'idle_tags': in_idle}


def evaluate(paths: list[str], tolerance: float = 0.5) -> dict:
    bags, _problems = find_bags(paths)
    per_set: dict[str, dict] = defaultdict(lambda: defaultdict(float))
    details = []
    for bag in bags:
        truth_path = bag / TRUTH_FILE
        side = read_sidecar(bag)
        if not truth_path.exists() or side is None:
            continue
        truth = read_tags(truth_path)
        spans = [(float(m['start']), float(m['end'])) for m in side['movements']]
        bodies = [(m.get('topic', ''), m.get('body', 0)) for m in side['movements']]
        bounded = not all(t.source.startswith('file ') for t in truth)
        res = match_actions(truth, spans, bounded, tolerance, bodies)
        name = bag.parent.name
        s = per_set[name]
        s['recordings'] += 1
        s['hours'] += float(side.get('hours', 0.0))
        s['actions'] += len(res['actions'])
        s['found'] += sum(r['found'] for r in res['actions'])
        s['own'] += sum(r['own'] for r in res['actions'])
        if bounded:
            s['with_bounds'] += len(res['actions'])
            s['bounded'] += sum(bool(r['bounded']) for r in res['actions'])
        s['unmatched'] += res['unmatched']
        s['idle_s'] += res['idle_s']
        s['idle_tags'] += res['idle_tags']
        details.append({'bag': str(bag), **res})
    out = {}
    for name, s in per_set.items():
        n = max(s['actions'], 1)
        out[name] = {**s, 'found_pct': 100 * s['found'] / n, 'own_pct': 100 * s['own'] / n,
                     'bounded_pct': 100 * s['bounded'] / s['with_bounds'] if s['with_bounds'] else None,
                     'idle_tags_per_10min': 600 * s['idle_tags'] / s['idle_s'] if s['idle_s'] else None}
    return {'sets': out, 'details': details}


def name_actions(bag: Path, labels: set[str] | None = None) -> int:
    """What a person does in the tag editor on an autotagged bag (through the editor's own API, in-process):
    where autotag found an annotated action, the tags over it are replaced by one tag with the action's name
    and the annotation's boundaries (delete, create, as on the page); then Save. Returns the tags named."""
    truth = [t for t in read_tags(bag / TRUTH_FILE) if labels is None or t.label in labels]
    session = EditorSession(bag)
    if session.error:
        raise ValueError(session.error)
    session.wait_detection(600)
    t0 = session.t0
    found = [(t['start'] + t0, t['end'] + t0) for t in session.state()['tags']]
    named = 0
    for tg in truth:
        if not any(overlap(s, e, tg.start_s, tg.end_s) > 0 for s, e in found):
            continue  # autotag did not find it: nothing to name
        tags = session.state()['tags']
        over = [i for i, t in enumerate(tags) if overlap(t['start'], t['end'], tg.start_s - t0, tg.end_s - t0) > 0]
        if any(tags[i]['label'] != 'movement' for i in over):
            continue  # overlaps an action named already (annotations that overlap)
        if over:  # one tag over several actions is split: the person draws each action's own boundaries
            session.op({'op': 'delete', 'indices': over})
        session.op({'op': 'create', 'start': tg.start_s - t0, 'end': tg.end_s - t0, 'label': tg.label})
        named += 1
    session.save()
    session.close()
    return named


def vocabulary(root: Path, work: Path, train_people: set[str], labels: set[str] | None = None) -> dict:
    """Teach the recognizers the annotated actions of a set through autotag, the tag editor, export and train;
    test every recognizer and DTW-1NN on the people held out. ``root`` holds one bag per recording, named
    ``sXX_...`` by person (``movrec import-utkinect --annotations truth``)."""
    bags = sorted(p.parent for p in root.rglob(TRUTH_FILE))
    out: dict = {'train_people': sorted(train_people), 'named': {}, 'accuracy': {}}
    split = {'train': work / 'train', 'test': work / 'test'}
    for part in split.values():
        part.mkdir(parents=True, exist_ok=True)
    for bag in bags:
        part = 'train' if bag.name.split('_')[0] in train_people else 'test'
        dest = split[part] / bag.name
        if not dest.exists():
            import shutil

            shutil.copytree(bag, dest)
    for part, folder in split.items():
        if movrec(['autotag', str(folder), '--jobs', '1', '--quiet']) not in (0,):
            raise RuntimeError(f'autotag failed on {folder}')
        out['named'][part] = sum(name_actions(b, labels) for b in sorted(folder.iterdir()) if b.is_dir())
        movrec(['autotag', str(folder), '--jobs', '1', '--quiet', '--export', str(work / f'{part}_trajectories')])
    for kind in ('dmp', 'hmm', 'dtw'):
        model = work / f'{kind}.npz'
        movrec(['train', '--recognizer', kind, '--data', str(work / 'train_trajectories'), '--split', 'all',
                '--out', str(model)] + (['--config', 'auto'] if kind != 'dtw' else []))
        res_path = work / f'{kind}_eval.json'
        movrec(['evaluate', '--model', str(model), '--data', str(work / 'test_trajectories'), '--split', 'all',
                '--json', str(res_path)])
        out['accuracy'][kind] = json.loads(res_path.read_text())['accuracy']
    return out


#: Between two clips of :func:`clips_bag`: no frame for this long (more than any gap limit), as a camera that
#: goes silent, or separate recordings.
CLIP_GAP_S = 3.0


def clips_bag(bags: list[Path], out: Path, labels: set[str] | None = None, gap_s: float = CLIP_GAP_S) -> int:
    """One bag of every annotated action of ``bags`` cut at its annotated boundaries, the clips one after the
    other with ``gap_s`` without frames between them (and ``truth.xml`` for the clips): recordings that hold one
    action each, as Florence 3D or MSR Action3D give them, made of continuous ones. Returns the clips written."""
    from movement_common.bags import SkeletonBagWriter, read_frames
    from movement_common.tags import tags_to_xml

    clips: list[Tag] = []
    t_next = int(10e9)  # a clock that starts at 0 reads as unset to ROS
    with SkeletonBagWriter(out, custom_data={'movrec.synthesised': 'false',
                                             'movrec.source': 'annotated actions cut out (movrec.lab.real_eval)'},
                           overwrite=True) as writer:
        for bag in bags:
            frames = read_frames(bag)
            for tg in read_tags(bag / TRUTH_FILE):
                if tg.label == IDLE_LABEL or (labels is not None and tg.label not in labels):
                    continue
                part = [f for f in frames if tg.start_s - 1e-6 <= f.stamp_s <= tg.end_s + 1e-6]
                if len(part) < 2:
                    continue
                shift = t_next - part[0].stamp_ns
                for f in part:
                    writer.write(replace(f, stamp_ns=f.stamp_ns + shift, log_time_ns=f.stamp_ns + shift, raw=None))
                clips.append(Tag(tg.label, (part[0].stamp_ns + shift) * 1e-9, (part[-1].stamp_ns + shift) * 1e-9,
                                 source=f'{bag.name} {tg.start_s:.2f}-{tg.end_s:.2f} s'))
                t_next = part[-1].stamp_ns + shift + int(gap_s * 1e9)
        writer.add_file(TRUTH_FILE, tags_to_xml(clips))
    return len(clips)


def graph_params(dest: Path, models: dict[str, Path]) -> Path:
    """The recognition graph's parameter file (the packaged ``recognition.yaml``) with the detector in the
    ``actions`` profile (its detector parameters left to the profile, which they would override) and each
    recognizer on its taught model."""
    import yaml

    from motion_detector.detection import DetectorConfig

    doc = yaml.safe_load(default_params_file().read_text(encoding='utf-8'))
    det = doc['/**/motion_detector']['ros__parameters']
    for name in DetectorConfig.names():
        det.pop(name, None)
    det['profile'] = 'actions'
    for kind, path in models.items():
        doc[f'/**/{kind}_recognizer']['ros__parameters']['model_path'] = str(path)
    dest.write_text(yaml.safe_dump(doc, sort_keys=False), encoding='utf-8')
    return dest


def live_labels(truth: list[Tag], movements: list[dict], recognizers: list[str]) -> list[dict]:
    """Per annotated action, what the graph said: the label of the movement that overlaps it most (its last
    revision), per recognizer; None when no movement overlaps it. A movement over several actions counts for each
    (it can be right for one of them at most)."""
    rows = []
    for tg in truth:
        if tg.label == IDLE_LABEL:
            continue
        best, most = None, 0.0
        for m in movements:
            over = min(m['end'], tg.end_s) - max(m['start'], tg.start_s)
            if over > most:
                best, most = m, over
        rows.append({'label': tg.label, 'start': tg.start_s, 'end': tg.end_s,
                     **{r: (best[r]['label'] if best is not None and r in best else None) for r in recognizers}})
    return rows


def live(bags: list[Path], models: dict[str, Path], work: Path, rate: float = 1.0) -> dict:
    """The taught actions recognized live: each bag replayed through the graph (``movrec demo``, the detector in
    the actions profile, the recognizers on ``models``) at ``rate``; per annotated action (``truth.xml``) the label
    of the movement that overlaps it most (:func:`live_labels`)."""
    work.mkdir(parents=True, exist_ok=True)
    params = graph_params(work / 'graph.yaml', models)
    rows: list[dict] = []
    recognizers = sorted(models)
    for bag in bags:
        out = work / f'{bag.name}.json'
        code = movrec(['demo', '--bag', str(bag), '--tags', str(bag / TRUTH_FILE), '--params', str(params),
                       '--rate', str(rate), '--no-offline', '--json', str(out), '--no-respawn'])
        if code != 0:
            raise RuntimeError(f'movrec demo failed on {bag} (exit status {code})')
        summary = json.loads(out.read_text(encoding='utf-8'))
        rows += [{'bag': bag.name, **r}
                 for r in live_labels(read_tags(bag / TRUTH_FILE), summary['letters'], recognizers)]
    n = max(len(rows), 1)
    res = {'rate': rate, 'actions': len(rows),
           'found': sum(any(r[k] is not None for k in recognizers) for r in rows) / n,
           'accuracy': {k: sum(r[k] == r['label'] for r in rows) / n for k in recognizers}, 'rows': rows}
    (work / 'live.json').write_text(json.dumps(res, indent=1) + '\n', encoding='utf-8')
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('paths', nargs='+', help='folders of autotagged bags with truth.xml (one folder per set)')
    ap.add_argument('--tolerance', type=float, default=0.5)
    ap.add_argument('--json', help='write the figures (and per action) here')
    ap.add_argument('--vocabulary', metavar='WORK', help='instead: teach the actions of the first folder (train: the '
                                                          'people of --train-people) and test on the others')
    ap.add_argument('--train-people', default='s01,s02,s03,s04,s05')
    ap.add_argument('--labels', default='', help='only these actions (comma-separated; default all)')
    ap.add_argument('--live-rate', type=float, default=0.0, metavar='R',
                    help='with --vocabulary: then replay the held-out recordings through the graph at this rate '
                         '(1 = real time), whole and as one clip per annotated action (default 0: not)')
    args = ap.parse_args(argv)
    if args.vocabulary:
        labels = set(args.labels.split(',')) if args.labels else None
        work = Path(args.vocabulary)
        res = vocabulary(Path(args.paths[0]), work, set(args.train_people.split(',')), labels)
        if args.live_rate > 0:
            models = {k: work / f'{k}.npz' for k in ('dmp', 'hmm')}
            held_out = sorted(b for b in (work / 'test').iterdir() if (b / TRUTH_FILE).exists())
            clips = work / 'live' / 'held_out_clips'
            clips_bag(held_out, clips, labels)
            for name, bags in (('live_recordings', held_out), ('live_clips', [clips])):
                res[name] = live(bags, models, work / 'live' / name, args.live_rate)
                res[name].pop('rows')  # per action: WORK/live/<name>/live.json
        print(json.dumps(res, indent=1))
        return 0
    res = evaluate(args.paths, args.tolerance)
    for name, s in sorted(res['sets'].items()):
        b = '-' if s['bounded_pct'] is None else f'{s["bounded_pct"]:.1f} %'
        i = '-' if s['idle_tags_per_10min'] is None else f'{s["idle_tags_per_10min"]:.2f}'
        print(f'{name}: {int(s["recordings"])} recordings, {s["hours"] * 60:.1f} min, {int(s["actions"])} actions: '
              f'found {s["found_pct"]:.1f} %, own tag {s["own_pct"]:.1f} %, boundaries within {args.tolerance} s '
              f'{b}; {int(s["unmatched"])} tags on no action; idle tags per 10 min {i}')
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
