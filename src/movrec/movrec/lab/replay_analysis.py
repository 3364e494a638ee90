"""ROS-free analysis of ``movrec replay-eval``: what the graph published (a record bag) against the tags.

The record bag (written by ``movement_ros.recorder`` with ``bag:=...``) holds the
segments (``motion/segments``), the final and partial Recognitions of each recognizer,
the source's replay record (``skeleton_source/stats``: frames published, pacing origin) and
the motion detector's ``frames_received``. :func:`read_record_bag` turns it into plain data; :func:`analyse_run`
matches it to the ground-truth tags; :func:`pooled_metrics` computes the figures of
the report from the records of one or more runs of a condition.

Matching: a final Recognition and a tag are paired one to one by time overlap of
the Recognition's ``[movement_start, movement_end]`` with the tag (largest overlap
first, overlap > 0). A tag left without a Recognition is a *miss*, a Recognition
left without a tag an *insertion*. Accuracy = correct / tags (a miss counts as wrong).

Times: tags and Recognitions carry sensor time; receipts carry wall time. The
source publishes its pacing origin (wall time of the first frame, its bag time,
rate), so ``sensor_at(wall) = bag0 + (wall - wall0) * rate``. The end-to-final
latency (from the end of the hand's movement: the tag's end) is the *decision*, the sensor time from the tag's
end until the detector decided the movement had ended (the segment's header stamp; the detector's decision delay, which
does not depend on the replay rate; ``sensor_at`` of its receipt when the stamp is
missing), plus the *recognition*, the wall time from the segment's receipt to the final Recognition's
(the recognizer's work and DDS): what a live run would see. A movement that went on after its end was published
is re-published (``revision`` + 1): each movement counts once, as its newest revision. A detector lagging
behind a fast replay is not counted (it would be multiplied by the rate).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from movement_common import stats
from movement_common.intervals import overlap
from movement_common.metrics import confusion_matrix, per_class_metrics, wilson_interval
from movement_common.recognizer import UNKNOWN
from movement_common.tags import Tag, is_letter_label

from ..matching import match_tags, overlap_tag

#: Boundary tolerance when segments are compared with tags (as ``movrec demo``).
SEGMENT_TOLERANCE_S = 0.3
#: Fractions of the movement seen at which the early-recognition curve is given.
EARLY_FRACTIONS = tuple(round(0.1 * k, 1) for k in range(1, 11))


@dataclass
class Rec:
    """One Recognition as received: sensor-time interval, label, and receive wall time (s)."""

    recognizer: str
    label: str
    confidence: float
    start: float
    end: float
    recv: float
    partial: bool = False
    key: tuple = ()
    """(camera, body id, movement number) of the movement; () when unknown."""
    revision: int = 0


@dataclass
class Segment:
    start: float
    end: float
    recv: float
    decided: float | None = None
    """Sensor time at which the detector decided the end (the MovementSegment's header stamp)."""
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    key: tuple = ()
    revision: int = 0


def last_revisions(items: Sequence, kind=lambda x: ()) -> list:
    """Each movement once, as its newest revision (a movement that went on is re-published extended; the newer
    one replaces the older). Items without a key are all kept."""
    newest: dict = {}
    keep = []
    for x in items:
        if not x.key:
            keep.append(x)
            continue
        k = (kind(x), x.key)
        if k not in newest or x.revision >= newest[k].revision:
            newest[k] = x
    return keep + list(newest.values())


@dataclass
class RunData:
    """Everything one run of the graph published that the report uses."""

    segments: list[Segment] = field(default_factory=list)
    recognitions: list[Rec] = field(default_factory=list)
    source_stats: dict = field(default_factory=dict)
    detector_stats: dict = field(default_factory=dict)
    letters: list[str] = field(default_factory=list)
    #: The house_fusion node's LetterEvents (``letters``), as final answers of recognizer ``house``.
    house: list[Rec] = field(default_factory=list)

    def sensor_at(self, wall: float) -> float | None:
        s = self.source_stats
        if s.get('wall0') is None or s.get('bag0') is None:
            return None
        return s['bag0'] + (wall - s['wall0']) * s.get('rate', 1.0)

    @property
    def dropped_frames(self) -> int | None:
        if 'published' not in self.source_stats or 'received' not in self.detector_stats:
            return None
        return int(self.source_stats['published']) - int(self.detector_stats['received'])


def read_record_bag(path: str | Path) -> RunData:
    """The record bag of one run, decoded with the project's typestore."""
    from rosbags.rosbag2 import Reader

    from movement_common.bags import read_metadata, typestore

    store = typestore()
    data = RunData()
    house_events: dict[str, Rec] = {}
    read_metadata(path)  # bounded and alias-free before rosbags parses it
    with Reader(Path(path)) as reader:
        wanted = [c for c in reader.connections if c.topic in ('/motion/segments', '/skeleton_source/stats',
                                                               '/motion_detector/frames_received',
                                                               '/recognized_letter', '/letters')
                  or c.topic.endswith('/recognition')]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            recv = t_ns * 1e-9
            if conn.topic == '/motion/segments':
                if not len(msg.positions) or len(msg.times) != len(msg.positions):
                    continue
                t0 = msg.start.sec + 1e-9 * msg.start.nanosec
                st = [t0 + float(dt) for dt in msg.times]
                xy = np.array([(p.x, p.y) for p in msg.positions])
                decided = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                data.segments.append(Segment(st[0], st[-1], recv, decided if decided >= st[-1] else None, xy,
                                             (msg.camera, msg.body_id, int(msg.movement_id)),
                                             int(getattr(msg, 'revision', 0))))
            elif conn.topic.endswith('/recognition'):
                name = conn.topic.strip('/').split('/')[0].removesuffix('_recognizer')
                data.recognitions.append(Rec(
                    msg.recognizer or name, msg.label, float(msg.confidence),
                    msg.movement_start.sec + 1e-9 * msg.movement_start.nanosec,
                    msg.movement_end.sec + 1e-9 * msg.movement_end.nanosec, recv, bool(msg.partial),
                    (msg.camera, msg.body_id, int(msg.movement_id)), int(getattr(msg, 'revision', 0))))
            elif conn.topic == '/letters':
                # What a robot is left with: per event the last LETTER (0) or CORRECTION (1), unless a RETRACTION
                # (2) came after it; MOVEMENT_ENDED (3) carries no label.
                kind = int(getattr(msg, 'kind', 0))
                if kind in (0, 1):
                    event = getattr(msg, 'event_id', '') or str(len(house_events))
                    first = house_events.get(event)   # a correction keeps the time the letter first went out
                    house_events[event] = Rec('house', msg.label, float(msg.confidence),
                                              msg.movement_start.sec + 1e-9 * msg.movement_start.nanosec,
                                              msg.movement_end.sec + 1e-9 * msg.movement_end.nanosec,
                                              first.recv if first is not None else recv)
                elif kind == 2:
                    house_events.pop(getattr(msg, 'event_id', ''), None)
            elif conn.topic == '/skeleton_source/stats':
                data.source_stats = json.loads(msg.data)
            elif conn.topic == '/motion_detector/frames_received':
                data.detector_stats = {'received': int(msg.data)}
            else:
                data.letters.append(msg.data)
    data.house = sorted(house_events.values(), key=lambda r: r.recv)
    return data


# --- matching ----------------------------------------------------------------------------------------

def match_by_overlap(intervals: Sequence[tuple[float, float]], tags: Sequence[Tag]) -> dict[int, int]:
    """Interval index -> tag index, one to one, largest overlap first; pairs need a positive overlap."""
    pairs = sorted(((overlap(a, b, t.start_s, t.end_s), i, j) for i, (a, b) in enumerate(intervals)
                    for j, t in enumerate(tags) if overlap(a, b, t.start_s, t.end_s) > 0), reverse=True)
    out: dict[int, int] = {}
    used: set[int] = set()
    for _, i, j in pairs:
        if i not in out and j not in used:
            out[i] = j
            used.add(j)
    return out


def match_boundaries(segments: Sequence[tuple[float, float]], tags: Sequence[Tag],
                     tolerance: float = SEGMENT_TOLERANCE_S) -> dict[int, int]:
    """Segment index -> tag index for segmentation P/R/F1: both boundaries within ``tolerance``."""

    return match_tags(list(segments), list(tags), tolerance)


# --- letters and movements that are not letters ----------------------------------------------------------

def letter_outcomes(outputs: Sequence[tuple[float, float, str]], tags: Sequence[Tag], duration_s: float) -> dict:
    """What a letter consumer saw, against tags of letters and of non-letters (label ``_other:<kind>``).

    ``outputs`` are (start, end, label) of every final answer (``unknown`` = rejected). Accepted answers are
    paired one to one with letter tags by overlap; an accepted answer left over that overlaps a non-letter
    movement is a **false letter** (the robot would act on a wave); one that overlaps no tag at all is a
    detector **insertion**. A non-letter movement is **rejected** when no accepted answer overlaps it.
    """
    letters = [t for t in tags if is_letter_label(t.label)]
    others = [t for t in tags if not is_letter_label(t.label)]
    accepted = [o for o in outputs if o[2] != UNKNOWN]
    m = match_by_overlap([(a, b) for a, b, _ in accepted], letters)
    correct = sum(accepted[i][2] == letters[j].label for i, j in m.items())
    false_letters, insertions, hit = 0, 0, set()
    for i, (a, b, _) in enumerate(accepted):
        if i in m:
            continue
        j = overlap_tag(a, b, others)
        if j is None:
            insertions += 1
        else:
            false_letters += 1
            hit.add(j)
    hours = duration_s / 3600.0
    return {
        'letters': len(letters), 'letters_recognized': int(correct),
        'letter_accuracy': correct / len(letters) if letters else None,
        'letters_rejected': sum(1 for t in letters if not any(
            overlap(a, b, t.start_s, t.end_s) > 0 for a, b, lab in outputs if lab != UNKNOWN)),
        'non_letters': len(others), 'non_letters_rejected': len(others) - len(hit),
        'non_letter_rejection': (len(others) - len(hit)) / len(others) if others else None,
        'false_letters': false_letters,
        'false_letters_per_non_letter': false_letters / len(others) if others else None,
        'false_letters_per_hour': false_letters / hours if hours > 0 else None,
        'insertions': insertions, 'duration_s': duration_s,
    }


# --- per-run records -----------------------------------------------------------------------------------

@dataclass
class Letter:
    """One tag and what each recognizer made of it."""

    tag: Tag
    pred: dict[str, str | None] = field(default_factory=dict)
    latency_ms: dict[str, float] = field(default_factory=dict)
    """End of the hand's movement (the tag's end) to the final Recognition: ``decision_ms`` + ``processing_ms``."""
    decision_ms: dict[str, float] = field(default_factory=dict)
    """The tag's end to the detector's decision (sensor time)."""
    processing_ms: dict[str, float] = field(default_factory=dict)
    """The segment's receipt to the final Recognition's (wall time: recognition and DDS)."""
    revisions: dict[str, int] = field(default_factory=dict)
    first_correct_ms: dict[str, float] = field(default_factory=dict)
    early: dict[str, list[tuple[float, bool]]] = field(default_factory=dict)
    """Per recognizer: (fraction of the tag seen, correct?) of each partial, in order."""
    xy: np.ndarray | None = field(default=None, repr=False)


@dataclass
class RunRecords:
    letters: list[Letter]
    insertions: dict[str, int]
    segments: list[tuple[float, float]]
    segment_matches: dict[int, int]
    tags: list[Tag]
    #: Per recognizer (and ``house`` when the house_fusion node's letters were recorded): :func:`letter_outcomes`.
    outcomes: dict[str, dict] = field(default_factory=dict)


def analyse_run(data: RunData, tags: Sequence[Tag], recognizers: Sequence[str],
                duration_s: float | None = None) -> RunRecords:
    """Pair what one run published with its tags: per letter predictions, latencies and early results.

    Tags of movements that are not letters (label ``_other:<kind>``) are no letters: a final answer on one
    is a false letter (:func:`letter_outcomes`), neither a letter nor a detector insertion.
    """
    every = sorted(tags, key=lambda t: t.start_s)
    tags = [t for t in every if is_letter_label(t.label)]
    others = [t for t in every if not is_letter_label(t.label)]
    if duration_s is None:
        stamps = [x.end for x in data.recognitions] + [t.end_s for t in every]
        first = [x.start for x in data.recognitions] + [t.start_s for t in every]
        duration_s = max(stamps) - min(first) if stamps else 0.0
    # A movement that went on after its end was published comes again (revision + 1): its newest revision is
    # the answer, the older ones are no extra movements.
    all_finals = last_revisions([x for x in data.recognitions if not x.partial], kind=lambda x: x.recognizer)
    segments_now = last_revisions(data.segments)
    outcomes = {r: letter_outcomes([(f.start, f.end, f.label) for f in all_finals if f.recognizer == r],
                                   every, duration_s)
                for r in recognizers}
    if data.house:
        outcomes['house'] = letter_outcomes([(f.start, f.end, f.label) for f in data.house], every, duration_s)
    letters = [Letter(t) for t in tags]
    insertions: dict[str, int] = {}
    seg_by_end = sorted(segments_now, key=lambda s: s.end)
    seg_match = match_by_overlap([(s.start, s.end) for s in seg_by_end], tags)
    for i, j in seg_match.items():
        letters[j].xy = seg_by_end[i].xy
    for r in recognizers:
        finals = sorted((x for x in all_finals if x.recognizer == r), key=lambda x: x.end)
        partials = sorted((x for x in data.recognitions if x.recognizer == r and x.partial), key=lambda x: x.end)
        m = match_by_overlap([(f.start, f.end) for f in finals], tags)
        insertions[r] = sum(1 for i, f in enumerate(finals)
                            if i not in m and overlap_tag(f.start, f.end, others) is None)
        for i, j in m.items():
            f, letter = finals[i], letters[j]
            letter.pred[r] = f.label
            letter.revisions[r] = f.revision
            same = [s for s in seg_by_end if f.key and s.key == f.key]
            seg = same[0] if same else min(seg_by_end, key=lambda s: abs(s.end - f.end), default=None)
            if seg is not None and abs(seg.end - f.end) < 0.05:
                decided = seg.decided if seg.decided is not None else data.sensor_at(seg.recv)
                processing = 1000.0 * (f.recv - seg.recv)
                letter.processing_ms[r] = processing
                if decided is not None:
                    letter.decision_ms[r] = 1000.0 * (decided - letter.tag.end_s)
                    letter.latency_ms[r] = letter.decision_ms[r] + processing
        for letter in letters:
            if letter.pred.get(r) is None:
                continue
            t = letter.tag
            mine = [p for p in partials if overlap(p.start, p.end, t.start_s, t.end_s) > 0
                    and t.start_s - 1.0 <= p.start <= t.end_s]
            # Fraction of the letter seen: from the tag's start, not the partial's (whose trajectory starts when
            # the detector's state went active, typically 0.2 s before the letter, during the approach).
            # Partials after the letter's end (the hand lowering before the detector ends the movement) are
            # not early recognitions of the letter and are left out of the curve.
            letter.early[r] = [(float(np.clip((p.end - t.start_s) / t.duration_s, 0.0, 1.0)), p.label == t.label)
                               for p in mine if p.end <= t.end_s + 0.05]
            first = next((p for p in mine if p.label == t.label), None)
            if first is not None:
                letter.first_correct_ms[r] = 1000.0 * (first.end - t.start_s)
    segments = [(s.start, s.end) for s in seg_by_end]
    return RunRecords(letters, insertions, segments, match_boundaries(segments, tags), list(tags), outcomes)


# --- pooled metrics ------------------------------------------------------------------------------------

def percentiles(values: Sequence[float], qs: Sequence[int] = (50, 95, 99)) -> dict[str, float | None]:
    return stats.percentiles(values, qs, digits=1)


def early_curve(letters: Sequence[Letter], recognizer: str,
                fractions: Sequence[float] = EARLY_FRACTIONS) -> dict[str, float | None]:
    """Accuracy when a fraction f of the movement has been seen: the newest partial Recognition with at most f
    seen must be right; a letter with no partial yet counts as wrong. Over letters with a final Recognition."""
    pool = [lt for lt in letters if lt.pred.get(recognizer) is not None]
    out: dict[str, float | None] = {}
    for f in fractions:
        if not pool:
            out[f'{f:.1f}'] = None
            continue
        ok = 0
        for lt in pool:
            seen = [c for frac, c in lt.early.get(recognizer, []) if frac <= f + 1e-9]
            ok += bool(seen and seen[-1])
        out[f'{f:.1f}'] = round(ok / len(pool), 4)
    return out


def recognizer_metrics(runs: Sequence[RunRecords], recognizer: str) -> dict:
    letters = [lt for run in runs for lt in run.letters]
    true = [lt.tag.label for lt in letters]
    pred = [lt.pred.get(recognizer) or '(missed)' for lt in letters]
    n = len(letters)
    correct = sum(t == p for t, p in zip(true, pred))
    misses = sum(lt.pred.get(recognizer) is None for lt in letters)
    lo, hi = wilson_interval(correct, n)
    labels = sorted(set(true))
    conf = confusion_matrix(true, pred, labels)
    return {
        'accuracy': correct / n if n else 0.0, 'accuracy_ci95': [lo, hi], 'n': n, 'correct': correct,
        'misses': misses, 'insertions': sum(run.insertions.get(recognizer, 0) for run in runs),
        'latency_ms': percentiles([lt.latency_ms[recognizer] for lt in letters if recognizer in lt.latency_ms]),
        'decision_ms': percentiles([lt.decision_ms[recognizer] for lt in letters if recognizer in lt.decision_ms]),
        'processing_ms': percentiles([lt.processing_ms[recognizer] for lt in letters
                                      if recognizer in lt.processing_ms]),
        'revised': sum(lt.revisions.get(recognizer, 0) > 0 for lt in letters),
        'first_correct_partial_ms': percentiles([lt.first_correct_ms[recognizer] for lt in letters
                                                 if recognizer in lt.first_correct_ms]),
        'first_correct_partial_n': sum(recognizer in lt.first_correct_ms for lt in letters),
        'early_curve': early_curve(letters, recognizer),
        'labels': labels, 'confusion': conf.tolist(), 'confusion_columns': [*labels, '(other)'],
        'per_class': per_class_metrics(conf, labels),
    }


def detector_metrics(runs: Sequence[RunRecords]) -> dict:
    """Segmentation P/R/F1 (boundaries within the tolerance) and onset/offset errors of the matched segments."""
    n_seg = sum(len(r.segments) for r in runs)
    n_tags = sum(len(r.tags) for r in runs)
    tp = sum(len(r.segment_matches) for r in runs)
    onset = [1000.0 * (r.segments[i][0] - r.tags[j].start_s) for r in runs for i, j in r.segment_matches.items()]
    offset = [1000.0 * (r.segments[i][1] - r.tags[j].end_s) for r in runs for i, j in r.segment_matches.items()]
    precision = tp / n_seg if n_seg else 0.0
    recall = tp / n_tags if n_tags else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0

    def err(v: list[float]) -> dict:
        a = np.asarray(v)
        return {'mean_abs': round(float(np.mean(np.abs(a))), 1) if a.size else None,
                'median': round(float(np.median(a)), 1) if a.size else None,
                'p95_abs': stats.percentile(np.abs(a), 95, 1)}

    return {'segmentation_precision': precision, 'segmentation_recall': recall, 'segmentation_f1': f1,
            'n_segments': n_seg, 'n_tags': n_tags, 'tolerance_s': SEGMENT_TOLERANCE_S,
            'onset_error_ms': err(onset), 'offset_error_ms': err(offset)}


def agreement(runs: Sequence[RunRecords], a: str, b: str) -> dict:
    """How often two recognizers give the same label, and the 2 x 2 of right/wrong, over letters both labelled."""
    both = [lt for r in runs for lt in r.letters if lt.pred.get(a) and lt.pred.get(b)]
    grid = {'both_right': 0, f'{a}_only': 0, f'{b}_only': 0, 'both_wrong': 0}
    same = 0
    labels = sorted({lt.tag.label for r in runs for lt in r.letters})
    pa, pb = [lt.pred[a] for lt in both], [lt.pred[b] for lt in both]
    for lt in both:
        ra, rb = lt.pred[a] == lt.tag.label, lt.pred[b] == lt.tag.label
        same += lt.pred[a] == lt.pred[b]
        key = 'both_right' if ra and rb else f'{a}_only' if ra else f'{b}_only' if rb else 'both_wrong'
        grid[key] += 1
    return {'n': len(both), 'agreement': same / len(both) if both else None, 'right_wrong': grid,
            'labels': labels, 'matrix': confusion_matrix(pa, pb, labels).tolist(),
            'matrix_rows': a, 'matrix_columns': b}


def pooled_outcomes(runs: Sequence[RunRecords]) -> dict[str, dict]:
    """:func:`letter_outcomes` summed over runs, per recognizer (and ``house``)."""
    out: dict[str, dict] = {}
    for run in runs:
        for name, o in run.outcomes.items():
            acc = out.setdefault(name, {k: 0 for k in ('letters', 'letters_recognized', 'letters_rejected',
                                                       'non_letters', 'non_letters_rejected', 'false_letters',
                                                       'insertions', 'duration_s')})
            for k in acc:
                acc[k] += o[k]
    for acc in out.values():
        n, hours = acc['non_letters'], acc['duration_s'] / 3600.0
        acc['letter_accuracy'] = acc['letters_recognized'] / acc['letters'] if acc['letters'] else None
        acc['non_letter_rejection'] = acc['non_letters_rejected'] / n if n else None
        acc['false_letters_per_non_letter'] = acc['false_letters'] / n if n else None
        acc['false_letters_per_hour'] = acc['false_letters'] / hours if hours > 0 else None
    return out


def pooled_metrics(runs: Sequence[RunRecords], recognizers: Sequence[str]) -> dict:
    out = {'recognizers': {r: recognizer_metrics(runs, r) for r in recognizers}, 'detector': detector_metrics(runs)}
    out['letters_and_non_letters'] = pooled_outcomes(runs)
    if len(recognizers) >= 2:
        out['agreement'] = agreement(runs, recognizers[0], recognizers[1])
    return out
