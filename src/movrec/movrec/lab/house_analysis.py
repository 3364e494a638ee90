"""Offline evaluation of the house: per camera and body the detector, both recognizers and the letter gate,
through the same functions the nodes call, on synthesised scenes or bags with tags.

Why offline: it is exact and fast (no DDS, no replay clock), so thresholds can be chosen on a tuning
recording and checked on others, and tests can assert figures. Per body: the tag editor's
:func:`~movrec.tagging.editor.recording.run_detection` (the detector node's per-frame path: person frame,
:class:`MotionSegmenter`), then for each segment the recognizer node's ``check_segment`` and
``Recognizer.recognize`` on its x, y, and the body's torso over the movement (the detector node's
``body_position``); then :func:`movement_common.fusion.fuse_offline` over every camera, with the house model
(rooms, poses, shared views) when there is one: without it every camera is its own room.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from movement_common import stats
from movement_common.bags import SkeletonFrame
from movement_common.fusion import (
    CORRECTION,
    LETTER,
    MOVEMENT_ENDED,
    RETRACTION,
    Decision,
    Evidence,
    GateConfig,
    SegmentInfo,
    Shape,
    final_letters,
    fuse_offline,
    shape_of,
)
from movement_common.house import HouseModel
from movement_common.intervals import overlap
from movement_common.recognizer import (
    SEGMENT_MIN_DURATION_S,
    SEGMENT_MIN_EXTENT_M,
    SEGMENT_MIN_POINTS,
    Recognizer,
    check_segment,
    load_model_for,
)
from movement_common.tags import Tag, is_letter_label
from movement_common.trajectory import TrajectoryError
from movement_synthesis.scene import tag_source_fields

from .replay_analysis import letter_outcomes, match_by_overlap

RECOGNIZERS = ('dmp', 'hmm')


def load_default_models() -> dict[str, Recognizer]:
    """The graph's default DMP and HMM models (ros2_ws/models, as the nodes find them)."""
    from dmp_recognizer.recognizer import DmpRecognizer
    from hmm_recognizer.recognizer import HmmRecognizer
    from movement_ros.model_paths import default_model_path

    return {'dmp': load_model_for('dmp', DmpRecognizer, default_model_path('dmp')),
            'hmm': load_model_for('hmm', HmmRecognizer, default_model_path('hmm'))}


@dataclass
class BodyResult:
    """One body on one camera: its segments, and per segment the evidence of each recognizer and its shape."""

    camera: str
    body_id: int
    segments: list[tuple[float, float]]
    evidence: list[list[Evidence]]
    shapes: list[Shape | None]
    #: Per segment the torso's mean in the camera's skeleton frame (None: never tracked).
    positions: list[tuple[float, float, float] | None] = field(default_factory=list)
    decided: list[float] = field(default_factory=list)
    """Per segment: sensor time at which the detector published it."""
    recognition_ms: list[float] = field(default_factory=list)
    """Per segment: wall time of the slower recognizer's final recognition here (the nodes run in parallel)."""


def body_position(frames: Sequence[SkeletonFrame], start_s: float, end_s: float) -> tuple[float, float, float] | None:
    """The torso (spine base and top mid, as the detector node's ``body_position``) averaged over the frames of
    ``start_s``-``end_s``, in the frames' own camera frame; None when no frame there has it tracked."""
    from motion_detector.person_frame import torso_point

    pts = []
    for f in frames:
        if not start_s <= f.stamp_ns * 1e-9 <= end_s:
            continue
        a, b = f.layout.index(f.layout.spine_base), f.layout.index(f.layout.spine_top)
        if f.confidence[a] and f.confidence[b] and np.all(np.isfinite(f.positions[[a, b]])):
            pts.append(torso_point(f.positions[a], f.positions[b]))
    return tuple(float(v) for v in np.mean(pts, axis=0)) if pts else None


def recognize_body(frames: Sequence[SkeletonFrame], camera: str, models: Mapping[str, Recognizer],
                   detector: dict | None = None) -> BodyResult:
    """Detector and recognizers over one body's frames, as the nodes run them."""
    from ..tagging.editor.recording import recording_of_frames, run_detection

    rec = recording_of_frames(frames)
    det = run_detection(rec, detector or {})
    body = int(frames[0].body_id)
    evidence, shapes, segments, positions, decided, recognition_ms = [], [], [], [], [], []
    for k, (t, x) in enumerate(det.trajectories):
        views, spent = [], 0.0
        for name, model in models.items():
            began = time.perf_counter()
            dims = int(model.n_dims or 2)
            try:
                # the recognizer node's default bounds
                tc, xc = check_segment(t, x[:, :dims], SEGMENT_MIN_POINTS, SEGMENT_MIN_DURATION_S,
                                       SEGMENT_MIN_EXTENT_M)
            except TrajectoryError:
                continue
            r = model.recognize(tc, xc)
            spent = max(spent, time.perf_counter() - began)
            views.append(Evidence(name, camera, str(body), k + 1, r.label, float(r.confidence),
                                  dict(zip(r.class_names, map(float, r.scores), strict=True)),
                                  float(tc[0]), float(tc[-1])))
        if views:
            evidence.append(views)
            shapes.append(shape_of(t, x))
            segments.append((float(t[0]), float(t[-1])))
            positions.append(body_position(frames, float(t[0]), float(t[-1])))
            decided.append(det.decided[k] if k < len(det.decided) else float('nan'))
            recognition_ms.append(1000.0 * spent)
    return BodyResult(camera, body, segments, evidence, shapes, positions, decided, recognition_ms)


def latency_from_hand_end(results: Sequence[BodyResult], tags: Sequence[Tag]) -> dict:
    """From the end of the hand's movement (the tag's end) to the final Recognition, offline: the detector's
    decision (its publication time in sensor time, as the node's) plus the recognition (this process's wall
    time of the slower recognizer), p50 / p99 ms over the segments that overlap a tag of their body."""
    decision, recognition = [], []
    for b in results:
        mine = [t for t in tags if body_of_tag(t) in (None, b.body_id)]
        for (a, e), d, ms in zip(b.segments, b.decided, b.recognition_ms, strict=True):
            best = max(mine, key=lambda t: overlap(a, e, t.start_s, t.end_s), default=None)
            if best is None or overlap(a, e, best.start_s, best.end_s) <= 0 or d != d:
                continue
            decision.append(1000.0 * (d - best.end_s))
            recognition.append(ms)

    def pct(values: list[float], q: float) -> float | None:
        return stats.percentile(values, q, 1)

    hand = [a + b for a, b in zip(decision, recognition, strict=True)]
    return {'n': len(hand), 'hand_end_ms_p50': pct(hand, 50), 'hand_end_ms_p99': pct(hand, 99),
            'decision_ms_p50': pct(decision, 50), 'decision_ms_p99': pct(decision, 99),
            'recognition_ms_p50': pct(recognition, 50), 'recognition_ms_p99': pct(recognition, 99)}


def latency_line(name: str, d: dict) -> str:
    def ms(v):
        return '-' if v is None else f'{v:.0f}'
    return (f'{name}: hand end to final Recognition p50/p99 {ms(d["hand_end_ms_p50"])}/{ms(d["hand_end_ms_p99"])} '
            f'ms = decision {ms(d["decision_ms_p50"])}/{ms(d["decision_ms_p99"])} + recognition '
            f'{ms(d["recognition_ms_p50"])}/{ms(d["recognition_ms_p99"])} (offline, {d["n"]} movements)')


def recognize_camera(frames: Sequence[SkeletonFrame], camera: str, models: Mapping[str, Recognizer],
                     detector: dict | None = None) -> list[BodyResult]:
    """:func:`recognize_body` for every body of a camera's frames."""
    by_body: dict[int, list[SkeletonFrame]] = {}
    for f in frames:
        by_body.setdefault(int(f.body_id), []).append(f)
    return [recognize_body(fs, camera, models, detector) for _, fs in sorted(by_body.items()) if len(fs) > 30]


def body_of_tag(tag: Tag) -> int | None:
    value = tag_source_fields(tag.source).get('body')
    return int(value) if value not in (None, '') else None


@dataclass
class SceneResult:
    per_camera: dict[str, dict] = field(default_factory=dict)
    house: dict = field(default_factory=dict)
    #: The letters the house is left with (per event, the last LETTER or CORRECTION not retracted).
    decisions: list[Decision] = field(default_factory=list)
    #: Every event fusion made, in order (MOVEMENT_ENDED, LETTER, CORRECTION, RETRACTION, -1 for judgements).
    events: list[Decision] = field(default_factory=list)


def _body_outputs(res: BodyResult, recognizer: str) -> list[tuple[float, float, str]]:
    return [(e.start_s, e.end_s, e.label) for views in res.evidence for e in views if e.recognizer == recognizer]


def evaluate_scene(cameras: Mapping[str, tuple[Sequence[SkeletonFrame], Sequence[Tag]]],
                   models: Mapping[str, Recognizer], gate: GateConfig | None = None,
                   detector: dict | None = None, results: Mapping[str, list[BodyResult]] | None = None,
                   house: HouseModel | None = None) -> SceneResult:
    """Per camera: each recognizer's letter outcomes, every body on its own tags (attribution: the tag's body);
    house level: the gate's decisions over all cameras, each real movement (actor + origin) counted once."""
    out = SceneResult()
    results = dict(results) if results is not None else {
        cam: recognize_camera(frames, cam, models, detector) for cam, (frames, _) in cameras.items()}
    all_ev: list[Evidence] = []
    segments: list[SegmentInfo] = []
    for cam, (frames, tags) in cameras.items():
        duration = (frames[-1].stamp_ns - frames[0].stamp_ns) * 1e-9
        cam_out: dict = {}
        for r in models:
            per = [letter_outcomes(_body_outputs(b, r), [t for t in tags if body_of_tag(t) in (None, b.body_id)],
                                   duration) for b in results[cam]]
            cam_out[r] = _sum_outcomes(per, duration)
        # Attribution: letters whose tag is a body's, recognized correctly by that body's stream.
        cam_out['bodies'] = sorted(b.body_id for b in results[cam])
        cam_out['latency'] = latency_from_hand_end(results[cam], tags)
        out.per_camera[cam] = cam_out
        for b in results[cam]:
            for k, (views, shape) in enumerate(zip(b.evidence, b.shapes, strict=True)):
                all_ev += views
                (t0, t1), where = b.segments[k], (b.positions[k] if b.positions else None)
                segments.append(SegmentInfo(cam, str(b.body_id), views[0].movement_id, t0, t1, 0, shape, where))
    out.events = fuse_offline(all_ev, None, tuple(models), gate, house=house, segments=segments)
    out.decisions = final_letters(out.events)
    out.house = house_outcomes(out.decisions, cameras)
    out.house['corrections'] = sum(e.kind == CORRECTION for e in out.events)
    out.house['retractions'] = sum(e.kind == RETRACTION for e in out.events)
    out.house.update(robot_events(out.events, cameras))
    rooms = [d.room for d in out.decisions]
    out.house['letters_with_room'] = sum(bool(r) for r in rooms)
    return out


def robot_events(events: Sequence[Decision],
                 cameras: Mapping[str, tuple[Sequence[SkeletonFrame], Sequence[Tag]]]) -> dict:
    """What a robot acting on every event sees, beyond the letters it is left with: LETTER events (a retracted one
    too: the robot may have acted on it) and MOVEMENT_ENDED events, and how many of each went out more than once
    for one real movement (``extra_*``: should be 0; a CORRECTION of a LETTER is not a second LETTER)."""
    out = {}
    for name, kind in (('letter_events', LETTER), ('movement_ended', MOVEMENT_ENDED)):
        mine = [replace(e, accepted=True) for e in events if e.kind == kind]
        out[name] = len(mine)
        out[f'extra_{name}'] = house_outcomes(mine, cameras, 0.0)['duplicates'] if mine else 0
    return out


def _sum_outcomes(per: list[dict], duration_s: float) -> dict:
    keys = ('letters', 'letters_recognized', 'non_letters', 'non_letters_rejected', 'false_letters', 'insertions')
    tot = {k: sum(p[k] for p in per) for k in keys}
    tot['letter_accuracy'] = tot['letters_recognized'] / tot['letters'] if tot['letters'] else None
    tot['non_letter_rejection'] = tot['non_letters_rejected'] / tot['non_letters'] if tot['non_letters'] else None
    tot['false_letters_per_non_letter'] = tot['false_letters'] / tot['non_letters'] if tot['non_letters'] else None
    tot['false_letters_per_hour'] = tot['false_letters'] / (duration_s / 3600.0) if duration_s > 0 else None
    tot['duration_s'] = duration_s
    return tot


def house_outcomes(decisions: Sequence[Decision],
                   cameras: Mapping[str, tuple[Sequence[SkeletonFrame], Sequence[Tag]]],
                   duration_s: float | None = None) -> dict:
    """Letters once per real movement: accepted decisions against the movements of every actor, merged over
    cameras (a movement = actor + origin in the tags' source). A letter counts if exactly one accepted decision
    overlaps it with its label, from a view of that actor; a second one is a duplicate."""
    truth: dict[tuple[str, str], dict] = {}
    actor_of: dict[tuple[str, str], str] = {}
    for cam, (_, tags) in cameras.items():
        for t in tags:
            f = tag_source_fields(t.source)
            key = (f.get('actor', ''), f"{f['origin']};{f.get('action', '')}")
            item = truth.setdefault(key, {'label': t.label, 'start': t.start_s, 'end': t.end_s, 'cams': set()})
            item['start'], item['end'] = min(item['start'], t.start_s), max(item['end'], t.end_s)
            item['cams'].add(cam)
            if 'body' in f:
                actor_of[(cam, f['body'])] = f.get('actor', '')
    accepted = [d for d in decisions if d.accepted]
    keys = sorted(truth, key=lambda k: truth[k]['start'])
    n_letters = sum(is_letter_label(truth[k]['label']) for k in keys)
    n_others = len(keys) - n_letters
    correct = duplicates = wrong_body = false_letters = 0
    others_hit = set()
    used = set()
    for k in keys:
        item = truth[k]
        hits = [i for i, d in enumerate(accepted) if overlap(d.start_s, d.end_s, item['start'], item['end']) > 0
                and actor_of.get((d.camera, d.body_id), actor_of.get((d.camera, d.body_id.split('_')[0]), k[0]))
                == k[0]]
        used.update(hits)
        if is_letter_label(item['label']):
            if any(accepted[i].label == item['label'] for i in hits):
                correct += 1
            duplicates += max(0, len(hits) - 1)
        elif hits:
            others_hit.add(k)
            false_letters += len(hits)
    for i, d in enumerate(accepted):
        if i not in used and any(overlap(d.start_s, d.end_s, truth[k]['start'], truth[k]['end']) > 0 for k in keys):
            wrong_body += 1
    insertions = len(accepted) - len(used) - wrong_body
    duration = duration_s if duration_s is not None else max((fr[-1].stamp_ns - fr[0].stamp_ns) * 1e-9
                                                             for fr, _ in cameras.values())
    return {'letters': n_letters, 'letters_recognized': correct,
            'letter_accuracy': correct / n_letters if n_letters else None, 'duplicates': duplicates,
            'non_letters': n_others, 'non_letters_rejected': n_others - len(others_hit),
            'non_letter_rejection': (n_others - len(others_hit)) / n_others if n_others else None,
            'false_letters': false_letters,
            'false_letters_per_non_letter': false_letters / n_others if n_others else None,
            'false_letters_per_hour': false_letters / (duration / 3600.0) if duration > 0 else None,
            'wrong_body': wrong_body, 'insertions': insertions, 'decisions': len(decisions),
            'accepted': len(accepted), 'duration_s': duration}


def letters_by_tag(results: Sequence[BodyResult], tags: Sequence[Tag], recognizer: str) -> dict[int, str | None]:
    """Tag index -> the recognizer's label from the tag's own body (None: no segment there)."""
    out: dict[int, str | None] = {j: None for j in range(len(tags))}
    for b in results:
        mine = [j for j, t in enumerate(tags) if body_of_tag(t) in (None, b.body_id)]
        outputs = _body_outputs(b, recognizer)
        m = match_by_overlap([(a, e) for a, e, _ in outputs], [tags[j] for j in mine])
        for i, jj in m.items():
            out[mine[jj]] = outputs[i][2]
    return out


def summary_line(name: str, d: dict) -> str:
    def pct(v):
        return 'n/a' if v is None else f'{100 * v:.1f} %'
    per_hour = d['false_letters_per_hour']
    text = (f'{name}: letters {d["letters_recognized"]}/{d["letters"]} ({pct(d["letter_accuracy"])}), non-letters '
            f'rejected {d["non_letters_rejected"]}/{d["non_letters"]} ({pct(d["non_letter_rejection"])}), false '
            f'letters {d["false_letters"]} ({"n/a" if per_hour is None else f"{per_hour:.1f}"} per hour), '
            f'insertions {d["insertions"]}')
    text += f', duplicates {d["duplicates"]}' if 'duplicates' in d else ''
    if 'letter_events' in d:
        text += (f'; events: {d["letter_events"]} LETTER ({d["extra_letter_events"]} a second one for a movement), '
                 f'{d["movement_ended"]} MOVEMENT_ENDED ({d["extra_movement_ended"]} a second one)')
    if d.get('corrections') or d.get('retractions'):
        text += f', corrections {d["corrections"]}, retractions {d["retractions"]}'
    return text
