"""Offline: hand end (the tag's end) to the first LETTER a robot is told, and whether that first LETTER stood.

The graph's figures of ``movrec demo`` / ``scale-bench`` mix the detector's decision (sensor time) with the
recognizers' and DDS's wall time on a shared machine. This replays a bag exactly: the detector node's per-frame
loop (:class:`motion_detector.batch.NodeLoop`, with or without the completion judge of
:mod:`motion_detector.completion`) publishes every revision of every movement, both default recognizers answer
each revision ``answer_lag_s`` after the detector's decision (sensor time), and :class:`HouseFusion` (the
house_fusion node's logic, the letter gate) turns them into LETTER / CORRECTION / RETRACTION events. Per bag:
first-LETTER latency p5 / p50 / p99 from the tag's end, first and final LETTERs right, LETTERs later corrected or
retracted, false letters (a LETTER on no letter's tag, not retracted).

``python -m movrec.lab.first_letter BAG [BAG ...] [--no-judge] [--json OUT]``; ``--writers DIR`` first writes
:data:`WRITERS` there (writers who are not the bundled bags' one: they rest after a letter, lower the arm slowly or
fast, write far ahead, or are seen by a noisier tracker) and evaluates those bags too.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from movement_common.fusion import CORRECTION, LETTER, RETRACTION, Evidence, HouseFusion, SegmentInfo, shape_of
from movement_common.intervals import overlap
from movement_common.recognizer import (
    SEGMENT_MIN_DURATION_S,
    SEGMENT_MIN_EXTENT_M,
    SEGMENT_MIN_POINTS,
    Recognizer,
    check_segment,
)
from movement_common.stats import percentiles
from movement_common.tags import Tag, is_letter_label, read_tags
from movement_common.trajectory import TrajectoryError

from .house_analysis import body_of_tag, load_default_models

#: Other writers and trackers than the bundled bags' (``movement_synthesis.synth.SynthConfig`` fields), each
#: writing LASA test demonstrations 6 and 7 of all 30 shapes (60 letters), seed :data:`WRITERS_SEED`.
WRITERS: dict[str, dict] = {
    'rest': {'hold_s': (0.3, 0.9)},                               # the hand rests after the letter
    'slow_lowering': {'lower_s': (1.8, 2.6)},
    'fast_lowering': {'lower_s': (0.4, 0.6)},
    'noisy_tracker': {'hand_jitter_m': 0.018, 'inferred_start_p': 0.012},
    'far_ahead': {'plane_ahead_m': 0.55},
}
WRITERS_SEED = 101


def write_writer_bags(out: Path) -> list[Path]:
    """The :data:`WRITERS` bags (with tags.xml and tags.csv) under ``out``; existing ones are replaced."""
    from movement_common.bags import SkeletonBagWriter
    from movement_common.datasets import load_lasa
    from movement_common.tags import tags_to_csv, tags_to_xml
    from movement_synthesis.synth import SynthConfig, synthesize

    samples = load_lasa(demos=[6, 7])
    paths = []
    for name, fields in WRITERS.items():
        rec = synthesize(samples, seed=WRITERS_SEED, config=SynthConfig(**fields))
        writer = SkeletonBagWriter(out / name, overwrite=True)
        with writer:
            for frame in rec.frames:
                writer.write(frame)
            writer.add_file('tags.xml', tags_to_xml(rec.tags))
            writer.add_file('tags.csv', tags_to_csv(rec.tags))
        paths.append(out / name)
    return paths


#: A recognizer's final this long after the detector's decision (sensor time), the second one twice as long.
ANSWER_LAG_S = 0.005


def bag_events(bag: str | Path, models: dict[str, Recognizer], judge: Recognizer | None,
               detector: dict | None = None) -> list[tuple[float, object]]:
    """Every fusion event of a bag as (sensor time, Decision), each movement's revisions at their decision times."""
    from motion_detector.batch import NodeLoop
    from motion_detector.completion import LetterCompletion
    from motion_detector.detection import DetectorConfig
    from motion_detector.skeleton_input import detector_joints, hand_and_torso
    from movement_common.bags import read_body_streams

    class Publications(NodeLoop):
        def __init__(self, *args) -> None:
            super().__init__(*args)
            self.ends: list[tuple[int, object]] = []

        def _events(self, events) -> None:
            self.ends += [(ev.revision, ev.segment) for ev in events if ev.kind == 'end']
            super()._events(events)

    inputs: list[tuple[float, int, object]] = []
    movement = 0
    for stream in read_body_streams(bag, joints=detector_joints):
        hand, torso, ok = hand_and_torso(stream.layout, stream.common(), stream.confidence, stream.joints)
        loop = Publications(DetectorConfig(**(detector or {})), 1.0,
                            LetterCompletion(judge) if judge is not None else None)
        for k in np.argsort(stream.t_ns, kind='stable'):
            loop.step(float(stream.t_ns[k] * 1e-9), hand[k], torso[k], bool(ok[k]))
        loop.finish()
        body = str(int(stream.body_id))
        for revision, seg in loop.ends:
            movement += revision == 0
            decided = float(seg.decided) if np.isfinite(seg.decided) else seg.end
            inputs.append((decided, 1, SegmentInfo('', body, movement, seg.start, seg.end, revision,
                                                   shape_of(seg.t, seg.x))))
            for j, (name, model) in enumerate(models.items()):
                try:
                    tc, xc = check_segment(seg.t, seg.x[:, :int(model.n_dims or 2)], SEGMENT_MIN_POINTS,
                                           SEGMENT_MIN_DURATION_S, SEGMENT_MIN_EXTENT_M)
                except TrajectoryError:
                    continue
                r = model.recognize(tc, xc)
                inputs.append((decided + ANSWER_LAG_S * (j + 1), 2, Evidence(
                    name, '', body, movement, r.label, float(r.confidence),
                    dict(zip(r.class_names, map(float, r.scores), strict=True)), float(tc[0]), float(tc[-1]),
                    revision)))
    fusion = HouseFusion(tuple(models), None, None, id_prefix='offline', expect_segments=True)
    out: list[tuple[float, object]] = []
    for now, what, item in sorted(inputs, key=lambda x: (x[0], x[1])):
        out += [(now, d) for d in fusion.poll(now)]
        (fusion.add_segment if what == 1 else fusion.add)(item, now)
        out += [(now, d) for d in fusion.poll(now)]
    last = inputs[-1][0] if inputs else 0.0
    return out + [(last + 1e3, d) for d in fusion.poll(last + 1e3, flush=True)]


def summarize(events: list[tuple[float, object]], tags: list[Tag]) -> dict:
    """First-LETTER latency from the tag's end and how the first LETTERs fared, per real movement (event id)."""
    by_id: dict[str, list] = {}
    for now, d in events:
        if d.kind in (LETTER, CORRECTION, RETRACTION):
            by_id.setdefault(d.event_id, []).append((now, d))
    latency, first_right, final_right, corrected, retracted, false = [], 0, 0, 0, 0, 0
    for evs in by_id.values():
        first, final = evs[0][1], evs[-1][1]
        if first.kind != LETTER:
            continue
        corrected += any(d.kind == CORRECTION for _, d in evs)
        retracted += final.kind == RETRACTION
        mine = [t for t in tags if body_of_tag(t) in (None, int(first.body_id))]
        best = max(mine, key=lambda t: overlap(final.start_s, final.end_s, t.start_s, t.end_s), default=None)
        if best is None or overlap(final.start_s, final.end_s, best.start_s, best.end_s) <= 0 \
                or not is_letter_label(best.label):
            false += final.kind != RETRACTION
            continue
        latency.append(1000.0 * (evs[0][0] - best.end_s))
        first_right += first.label == best.label
        final_right += final.kind != RETRACTION and final.label == best.label

    pct = percentiles(latency, (5, 50, 99), digits=1)
    return {'letters': sum(is_letter_label(t.label) for t in tags), 'first_letters': len(latency),
            'first_right': first_right, 'final_right': final_right, 'corrected': corrected,
            'retracted': retracted, 'false_letters': false,
            'first_letter_ms_p5': pct['p5'], 'first_letter_ms_p50': pct['p50'], 'first_letter_ms_p99': pct['p99']}


def tag_file(bag: Path) -> Path | None:
    return next((bag / name for name in ('tags.xml', 'tags.csv') if (bag / name).is_file()), None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m movrec.lab.first_letter', description=__doc__.split('\n\n')[0])
    ap.add_argument('bags', nargs='*', type=Path)
    ap.add_argument('--writers', type=Path, metavar='DIR', help='write the other writers\' bags (WRITERS) here '
                    'and evaluate them too')
    ap.add_argument('--no-judge', action='store_true', help='the detector without its completion judge')
    ap.add_argument('--json', type=Path, help='write the summaries here')
    args = ap.parse_args(argv)
    bags = list(args.bags) + (write_writer_bags(args.writers) if args.writers else [])
    if not bags:
        ap.error('no bag (name some, or --writers DIR)')
    models = load_default_models()
    judge = None if args.no_judge else models['hmm']
    results = {}
    for bag in bags:
        tags_path = tag_file(bag)
        tags = read_tags(tags_path) if tags_path is not None else []
        results[str(bag)] = summarize(bag_events(bag, models, judge), tags)
        print(json.dumps({'bag': str(bag), 'judge': judge is not None, **results[str(bag)]}), flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
