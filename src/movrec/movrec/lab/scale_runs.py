"""A house's worth of cameras in real time: the graph with K camera streams, what it costs and where it breaks.

Each camera is a bag of its own (one or two synthesised people writing LASA letters in the air, seeded per
camera; all on one sensor clock), played together by one ``skeleton_source`` (``together``, one Skeleton
topic per camera) at real-time speed, as live cameras would deliver. Every camera has its own
``motion_detector`` process (``camera`` set, its Skeleton topic remapped); the detectors publish on the shared
``motion/samples`` and ``motion/segments`` topics, whose messages carry camera and body, so one DMP and one HMM
recognizer serve the whole house. A ``recognition_recorder`` writes what comes out.

Per K it reports, per camera stream, the latency from the end of the hand's movement (the tag's end) to its final
Recognition, split into the detector's decision (sensor time) and segment to Recognition through DDS (wall time),
and the
segment-to-Recognition part alone (what the recognizers and DDS cost; the goal is p99 <= 20 ms), frames each
detector lost against the frames its bag holds (its latched ``~/frames_received`` count, which the recorder
records), whether the input kept up (:func:`input_verdict`: frames sent per camera by the player against those
received, the player's lateness, how far behind real time the detectors decided; a run that did not keep up is
no real-time figure), CPU % and peak RSS of every node process (from /proc), and
the largest K sustained with 0 dropped frames and p99 <= 20 ms. ROS-free except for the processes it starts.
"""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from movement_common import stats
from movement_common.bags import SkeletonBagWriter
from movement_common.tags import tags_to_csv, tags_to_xml

#: Lateral distance (m, camera x) between two people in one camera's view.
SECOND_PERSON_OFFSET_M = 0.9


def camera_bag(out: Path, camera: int, people: int, duration_s: float, seed: int,
               phase: bool = True) -> tuple[Path, int, int]:
    """The bag of camera ``camera`` (made once, then reused): ``people`` persons writing LASA test letters for at
    least ``duration_s`` of sensor time. Returns (path, frames, letters).

    ``phase``: the camera's frames start at a random fraction of a frame period (seeded per camera), as free-running
    cameras do; without it every camera's frame n has the same stamp (cameras locked to one trigger), which makes
    every frame period begin with a burst of K frames."""
    from dataclasses import replace as dc_replace

    from movement_common.datasets import load_lasa_split
    from movement_common.layouts import KINECT_V1
    from movement_synthesis.synth import SynthConfig, synthesize

    path = out / f'cam{camera:02d}_p{people}_{int(duration_s)}s_seed{seed}{"" if phase else "_locked"}'
    meta = path / 'scale.json'
    if meta.is_file():
        info = json.loads(meta.read_text())
        return path, int(info['frames']), int(info['letters'])
    letters = load_lasa_split('test')
    rng = np.random.default_rng(seed * 1000 + camera)
    per_person = max(1, int(np.ceil(duration_s / 6.0)))   # ~7 s per letter with its pauses: enough to fill
    frames, tags = [], []
    for person in range(people):
        pick = [letters[int(i)] for i in rng.choice(len(letters), size=per_person, replace=False)]
        rec = synthesize(pick, layout=KINECT_V1, seed=int(rng.integers(2**31)), body_id=person + 1)
        for f in rec.frames:
            if person:
                pos = f.positions.copy()
                pos[:, 0] += SECOND_PERSON_OFFSET_M * person
                f = dc_replace(f, positions=pos)
            frames.append(f)
        tags += rec.tags
    if phase:
        shift_ns = int(np.random.default_rng([seed, camera, 1]).uniform(0.0, 1e9 / SynthConfig().rate_hz))
        frames = [dc_replace(f, stamp_ns=f.stamp_ns + shift_ns) for f in frames]
    t0 = min(f.stamp_ns for f in frames)
    end_ns = t0 + int(duration_s * 1e9)
    frames = sorted((f for f in frames if f.stamp_ns <= end_ns), key=lambda f: (f.stamp_ns, f.body_id))
    tags = [t for t in tags if t.end_s * 1e9 <= end_ns]
    if path.exists():
        import shutil

        shutil.rmtree(path)
    with SkeletonBagWriter(path, custom_data={'movrec.synthesised': 'true',
                                              'movrec.note': 'synthesised for movrec scale-bench'}) as w:
        for f in frames:
            w.write(f)
        w.add_file('tags.xml', tags_to_xml(tags))
        w.add_file('tags.csv', tags_to_csv(tags))
    meta.write_text(json.dumps({'frames': len(frames), 'letters': len(tags)}))
    return path, len(frames), len(tags)


def bag_frame_counts(bags: Sequence[Path]) -> list[int]:
    return [int(json.loads((b / 'scale.json').read_text())['frames']) for b in bags]


@dataclass
class ProcStats:
    cpu_s: list[tuple[float, float]] = field(default_factory=list)   # (wall, cpu seconds)
    rss_mb: list[tuple[float, float]] = field(default_factory=list)  # (wall, MB)


class ProcSampler:
    """CPU time and RSS of named processes from /proc, sampled every ``period_s`` in a thread."""

    def __init__(self, period_s: float = 1.0):
        import os

        self.period_s = period_s
        self.pids: dict[str, int] = {}
        self.stats: dict[str, ProcStats] = {}
        self._ticks = os.sysconf('SC_CLK_TCK')
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def watch(self, name: str, pid: int) -> None:
        self.pids[name] = pid
        self.stats.setdefault(name, ProcStats())

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def sample(self) -> None:
        now = time.monotonic()
        for name, pid in list(self.pids.items()):
            try:
                stat = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
                status = Path(f'/proc/{pid}/status').read_text()
            except OSError:
                continue
            cpu = (int(stat[11]) + int(stat[12])) / self._ticks
            rss = next((int(ln.split()[1]) / 1024 for ln in status.splitlines() if ln.startswith('VmRSS:')), 0.0)
            if stat[0] == 'Z' or rss <= 0.0:
                continue   # ended (a zombie until reaped): no sample, or it would read as zero memory
            self.stats[name].cpu_s.append((now, cpu))
            self.stats[name].rss_mb.append((now, rss))

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self.sample()

    def summary(self, warmup_s: float | None = None) -> dict[str, dict[str, float]]:
        """Per process: mean CPU % after the warm-up, RSS after warm-up, at the end and at most (MB), and the RSS
        every minute. The warm-up is ``warmup_s``, by default 10 % of the run but at least 5 s and at most 300 s
        (models loaded, allocator arenas grown)."""
        out = {}
        for name, st in self.stats.items():
            if len(st.cpu_s) < 2:
                continue
            run_s = st.cpu_s[-1][0] - st.cpu_s[0][0]
            warm = warmup_s if warmup_s is not None else min(300.0, max(5.0, 0.1 * run_s))
            t_start = st.cpu_s[0][0] + warm
            cpu = [(t, c) for t, c in st.cpu_s if t >= t_start] or st.cpu_s
            rss = [r for t, r in st.rss_mb if t >= t_start] or [r for _, r in st.rss_mb]
            span = cpu[-1][0] - cpu[0][0]
            out[name] = {'cpu_pct': round(100.0 * (cpu[-1][1] - cpu[0][1]) / span, 1) if span > 0 else 0.0,
                         'rss_mb_warm': round(rss[0], 1), 'rss_mb_end': round(rss[-1], 1),
                         'rss_mb_max': round(max(rss), 1), 'warmup_s': round(warm, 1),
                         'rss_mb_per_minute': [round(r, 1) for t, r in st.rss_mb
                                               if int(t - st.rss_mb[0][0]) % 60 == 0][:600]}
        return out


def percentile(values: Sequence[float], q: float) -> float | None:
    return stats.percentile(values, q, 2)


def analyse_recording(jsonl: Path, recognizers: Sequence[str], tags: dict[str, Sequence] | None = None) -> dict:
    """Per camera and recognizer: latency from the end of the hand's movement (the tag's end, when ``tags`` names
    the camera's tags) to the final Recognition, split into the detector's decision (tag end to the segment's
    decision stamp, sensor time) and the recognition (segment to final Recognition, wall time), and movements
    without a final Recognition (lost). A final Recognition belongs to the latest segment of its (camera, body,
    movement) key and the same revision: a revision replaces its movement's older one; keys that recur (a
    looping replay) are counted each time."""
    from ..matching import overlap_tag

    segments: list[dict] = []
    latest: dict[tuple, int] = {}
    for line in jsonl.read_text(encoding='utf-8').splitlines():
        if not line.strip():
            continue
        rec = json.loads(line)
        key = (rec.get('camera', ''), rec.get('body_id', ''), rec.get('movement_id', 0))
        if rec['kind'] == 'segment' and rec.get('n'):
            if rec.get('revision', 0) > 0 and key in latest:
                segments[latest[key]] = dict(rec, finals={})   # the same movement, extended
                continue
            latest[key] = len(segments)
            segments.append(dict(rec, finals={}))
        elif rec['kind'] == 'recognition' and not rec['partial'] and key in latest:
            seg = segments[latest[key]]
            if rec.get('revision', 0) == seg.get('revision', 0):
                seg['finals'].setdefault(rec['recognizer'], rec)
    out: dict = {'cameras': {}, 'n_segments': len(segments),
                 'revised': sum(1 for s in segments if s.get('revision', 0) > 0)}
    pooled: dict[str, dict[str, list[float]]] = {r: {'seg': [], 'hand': [], 'decision': []} for r in recognizers}
    for cam in sorted({s['camera'] for s in segments}):
        mine = [s for s in segments if s['camera'] == cam]
        cam_tags = list((tags or {}).get(cam, ()))
        per: dict = {'movements': len(mine), 'bodies': len({s['body_id'] for s in mine})}
        for r in recognizers:
            seg_ms, end_ms, hand_ms, decision_ms, lost = [], [], [], [], 0
            for seg in mine:
                f = seg['finals'].get(r)
                if f is None:
                    lost += 1
                    continue
                dds = 1000.0 * (f['recv'] - seg['recv'])
                seg_ms.append(dds)
                if seg.get('decided') is None:
                    continue
                end_ms.append(1000.0 * (seg['decided'] - seg['end']) + dds)
                j = overlap_tag(seg['start'], seg['end'], cam_tags) if cam_tags else None
                if j is not None:
                    decision_ms.append(1000.0 * (seg['decided'] - cam_tags[j].end_s))
                    hand_ms.append(decision_ms[-1] + dds)
            for name, values in (('seg', seg_ms), ('hand', hand_ms), ('decision', decision_ms)):
                pooled[r][name] += values
            per[r] = {'lost': lost, 'segment_to_final_ms_p50': percentile(seg_ms, 50),
                      'segment_to_final_ms_p99': percentile(seg_ms, 99),
                      'end_to_final_ms_p50': percentile(end_ms, 50), 'end_to_final_ms_p99': percentile(end_ms, 99),
                      'hand_end_to_final_ms_p50': percentile(hand_ms, 50),
                      'hand_end_to_final_ms_p99': percentile(hand_ms, 99),
                      'decision_ms_p50': percentile(decision_ms, 50), 'decision_ms_p99': percentile(decision_ms, 99)}
        out['cameras'][cam] = per
    for r in recognizers:
        p = pooled[r]
        out[r] = {'segment_to_final_ms_p50': percentile(p['seg'], 50),
                  'segment_to_final_ms_p99': percentile(p['seg'], 99),
                  'hand_end_to_final_ms_p50': percentile(p['hand'], 50),
                  'hand_end_to_final_ms_p99': percentile(p['hand'], 99),
                  'decision_ms_p50': percentile(p['decision'], 50), 'decision_ms_p99': percentile(p['decision'], 99),
                  'lost': sum(c[r]['lost'] for c in out['cameras'].values())}
    return out


def detector_counts(jsonl: Path) -> dict[str, int]:
    """Input messages each detector received: the last ``~/frames_received`` count the recorder got from it
    (kind ``count``; the topic's first part is the detector's node name)."""
    out: dict[str, int] = {}
    for line in jsonl.read_text(encoding='utf-8').splitlines():
        if '"count"' not in line:
            continue
        rec = json.loads(line)
        if rec.get('kind') == 'count':
            name = rec['topic'].lstrip('/').split('/')[0]
            out[name] = max(out.get(name, 0), int(rec['data']))
    return out


_CLOSING_COUNT = re.compile(r'\[(motion_detector\w*)\]: (\d+) input messages')


def closing_counts(lines: Sequence[str]) -> dict[str, int]:
    """Input messages each detector node received, from its closing summary line (``N input messages, ...``):
    the count that does not depend on the last ``~/frames_received`` reaching the recorder before it stops."""
    out: dict[str, int] = {}
    for line in lines:
        m = _CLOSING_COUNT.search(line)
        if m:
            out[m.group(1)] = max(out.get(m.group(1), 0), int(m.group(2)))
    return out


def sustained(row: dict, recognizers: Sequence[str], p99_ms: float = 20.0) -> bool:
    """Real time held: the input kept up (:func:`input_verdict`, when known), no frame lost, no movement lost,
    p99 segment -> final Recognition within ``p99_ms``."""
    if row.get('failed') or row['dropped_frames'] != 0 or not row.get('input', {}).get('kept_up', True):
        return False
    for r in recognizers:
        st = row['latency'][r]
        if st['lost'] or st['segment_to_final_ms_p99'] is None or st['segment_to_final_ms_p99'] > p99_ms:
            return False
    return True


def analyse_letters(jsonl: Path, truth: dict[str, list] | None = None, duration_s: float | None = None) -> dict:
    """What ``house_fusion`` published (its LetterEvents, recorded with ``letter_events_topic``): per LETTER the
    fusion's own part of the latency (its receipt minus the receipt of the last final Recognition it used: the
    decision time after the last final) and segment -> LETTER (from the first segment of the movement), segment
    -> MOVEMENT_ENDED; corrections and retractions, and how many first LETTERs were later changed (a robot acts
    on the first). With ``truth`` (camera -> tags, as a scene directory's bags hold them) also the letters against
    the real movements (:func:`movrec.lab.house_analysis.house_outcomes`: correct, false, duplicates), how many
    name their camera's room, and per first LETTER the latency a robot sees, from the end of the hand's movement
    (the tag's end) to the LETTER, split into the detector's decision (sensor time: the segment's stamp minus the
    tag's end), the recognition (segment -> the last final Recognition used, receipt times) and the fusion (that
    final -> the LETTER)."""
    from types import SimpleNamespace

    from ..matching import overlap_tag

    recs = [json.loads(line) for line in jsonl.read_text(encoding='utf-8').splitlines() if line.strip()]
    finals: dict[tuple, dict] = {}
    segs: dict[tuple, dict] = {}
    by_revision: dict[tuple, dict] = {}
    for r in recs:
        key = (r.get('camera', ''), r.get('body_id', ''), r.get('movement_id', 0))
        if r['kind'] == 'segment' and r.get('n'):
            segs.setdefault(key, r)
            by_revision.setdefault((*key, r.get('revision', 0)), r)
        elif r['kind'] == 'recognition' and not r['partial']:
            finals[(*key, r['recognizer'])] = r
    events = [r for r in recs if r['kind'] == 'letter_event']
    fusion_ms, seg_letter_ms, seg_ended_ms = [], [], []
    hand: dict[str, list[float]] = {'letter': [], 'decision': [], 'recognition': [], 'fusion': []}
    for e in events:
        views = {tuple(v[:3]) for v in e['evidence']}
        if e['event_kind'] == 0:
            used = [finals[tuple(v)]['recv'] for v in e['evidence'] if tuple(v) in finals]
            if used:
                fusion_ms.append(1000.0 * (e['recv'] - max(used)))
            first = [segs[v]['recv'] for v in views if v in segs]
            if first:
                seg_letter_ms.append(1000.0 * (e['recv'] - min(first)))
            # The view whose segment (the revision the LETTER was decided on) came first, against its tag.
            seen = sorted((by_revision.get((*v, e.get('revision', 0)), segs.get(v)) for v in views if v in segs),
                          key=lambda sg: sg['recv'])
            tags = (truth or {}).get(seen[0]['camera'], ()) if seen else ()
            j = overlap_tag(seen[0]['start'], seen[0]['end'], list(tags)) if tags else None
            if j is not None and seen[0].get('decided') is not None and used:
                decision = 1000.0 * (seen[0]['decided'] - list(tags)[j].end_s)
                hand['decision'].append(decision)
                hand['recognition'].append(1000.0 * (max(used) - seen[0]['recv']))
                hand['fusion'].append(1000.0 * (e['recv'] - max(used)))
                hand['letter'].append(decision + 1000.0 * (e['recv'] - seen[0]['recv']))
        elif e['event_kind'] == 3:
            seg = next((s for k, s in segs.items() if k[:2] == (e['camera'], e['body_id'])
                        and abs(s['start'] - e['start']) < 2e-3), None)
            if seg is not None:
                seg_ended_ms.append(1000.0 * (e['recv'] - seg['recv']))
    last: dict[str, dict | None] = {}
    for e in events:
        if e['event_kind'] in (0, 1):
            last[e['event_id']] = e
        elif e['event_kind'] == 2:
            last[e['event_id']] = None
    kept = [e for e in last.values() if e is not None]
    lettered = {e['event_id'] for e in events if e['event_kind'] == 0}
    changed = {e['event_id'] for e in events if e['event_kind'] in (1, 2) and e['event_id'] in lettered}
    out = {'letter_events': sum(e['event_kind'] == 0 for e in events),
           'first_letters_changed': len(changed),
           'corrections': sum(e['event_kind'] == 1 for e in events),
           'retractions': sum(e['event_kind'] == 2 for e in events),
           'movement_ended': sum(e['event_kind'] == 3 for e in events), 'letters_kept': len(kept),
           'fusion_after_last_final_ms_p50': percentile(fusion_ms, 50),
           'fusion_after_last_final_ms_p99': percentile(fusion_ms, 99),
           'fusion_after_last_final_ms_max': round(max(fusion_ms), 2) if fusion_ms else None,
           'segment_to_letter_ms_p50': percentile(seg_letter_ms, 50),
           'segment_to_letter_ms_p99': percentile(seg_letter_ms, 99),
           'segment_to_movement_ended_ms_p50': percentile(seg_ended_ms, 50),
           'segment_to_movement_ended_ms_p99': percentile(seg_ended_ms, 99)}
    for name, values in hand.items():
        out[f'hand_end_{name}_ms_p50' if name != 'letter' else 'hand_end_to_letter_ms_p50'] = percentile(values, 50)
        out[f'hand_end_{name}_ms_p99' if name != 'letter' else 'hand_end_to_letter_ms_p99'] = percentile(values, 99)
    if truth is not None:
        from .house_analysis import house_outcomes

        decisions = [SimpleNamespace(start_s=e['start'], end_s=e['end'], label=e['label'], camera=e['camera'],
                                     body_id=e['body_id'], accepted=True) for e in kept]
        out['house'] = house_outcomes(decisions, {c: ((), tags) for c, tags in truth.items()},
                                      duration_s if duration_s is not None else 0.0)
        out['rooms'] = sorted({e['room'] for e in kept})
    return out


def bag_skeleton_count(bag: Path) -> int:
    """Skeleton frames in a bag (every message of its skeleton topics, from metadata.yaml)."""
    import yaml

    info = yaml.safe_load((bag / 'metadata.yaml').read_text(encoding='utf-8'))['rosbag2_bagfile_information']
    return sum(int(t['message_count']) for t in info['topics_with_message_count']
               if t['topic_metadata']['type'] == 'movement_interfaces/msg/Skeleton')


#: A real-time run kept up when every frame its bags hold was sent and received, the player sent 99 % of its frames
#: within this many ms of their due time ...
MAX_SEND_LATE_P99_MS = 50.0
#: ... and the detectors decided each movement (the segment's decision stamp, sensor time) within this many ms of
#: wall time after the frame that decided it was due (their backlog, plus DDS to the recorder), p99.
MAX_DETECTOR_LATE_P99_MS = 100.0

_REPLAY_RECORD = re.compile(r'\[skeleton_source\]: replay sent .*; stats (\{.*\})\s*$')


def replay_record(lines: Sequence[str]) -> dict | None:
    """The player's closing record (``skeleton_source``'s ``stats {...}`` line): frames sent per bag, how late
    (p50/p99/max ms), its pacing origin (``wall0`` for bag time ``bag0``) and rate; None if it never got there."""
    for line in reversed(lines):
        m = _REPLAY_RECORD.search(line)
        if m:
            try:
                return json.loads(m.group(1))
            except json.JSONDecodeError:
                return None
    return None


def detector_lateness_ms(jsonl: Path, record: dict | None) -> dict[str, list[float]]:
    """Per camera, how far behind real time each detector decided its movements: the recorder's receipt of the
    segment (wall) minus the wall time at which the player was due to send the frame of the segment's decision
    stamp (``wall0 + (decided - bag0) / rate``; played live, the stamp itself). A few ms when the detector keeps up;
    its queue's backlog when not."""
    if not record or record.get('wall0') is None or record.get('bag0') is None:
        return {}
    wall0, bag0, rate = float(record['wall0']), float(record['bag0']), float(record.get('rate') or 1.0)
    if record.get('live'):   # the frames carry their wall-clock capture times: the decision stamp is one
        wall0, bag0, rate = 0.0, 0.0, 1.0
    out: dict[str, list[float]] = {}
    for line in jsonl.read_text(encoding='utf-8').splitlines():
        if '"segment"' not in line:
            continue
        rec = json.loads(line)
        if rec.get('kind') == 'segment' and rec.get('n') and rec.get('decided') is not None:
            due = wall0 + (float(rec['decided']) - bag0) / rate
            out.setdefault(rec.get('camera', ''), []).append(1000.0 * (float(rec['recv']) - due))
    return out


def input_verdict(cams: Sequence[str], expected: Sequence[int], received: dict[str, int | None],
                  record: dict | None, detector_late: dict[str, list[float]]) -> dict:
    """Whether a real-time run's input kept up, per camera and overall, and why not: frames the bag holds, the
    player sent (its record) and the camera's detector received; the player's lateness; the detectors' lateness
    at their decisions. A run that did not keep up measured an overloaded graph, not the recognition: its
    letter figures are no accuracy figures."""
    sent = list((record or {}).get('published_by_bag') or [])
    per: dict[str, dict] = {}
    reasons: list[str] = []
    if record is None:
        reasons.append('the player\'s record is missing (it did not finish)')
    for k, (cam, exp) in enumerate(zip(cams, expected, strict=True)):
        s = sent[k] if k < len(sent) else None
        r = received.get(cam)
        late = detector_late.get(cam, [])
        per[cam] = {'frames': exp, 'sent': s, 'received': r,
                    'lost': None if s is None or r is None else max(0, s - r),
                    'detector_late_ms_p99': percentile(late, 99), 'detector_late_ms_max':
                    round(max(late), 1) if late else None}
        if s is not None and s < exp:
            reasons.append(f'{cam}: {exp - s} of {exp} frames never sent')
        if r is None:
            reasons.append(f'{cam}: its detector\'s count is missing')
        elif s is not None and r < s:
            reasons.append(f'{cam}: {s - r} of {s} frames sent were not received')
    p99 = (record or {}).get('late_ms_p99')
    if p99 is not None and p99 > MAX_SEND_LATE_P99_MS:
        reasons.append(f'the player sent late: p99 {p99:.0f} ms > {MAX_SEND_LATE_P99_MS:.0f} ms')
    pooled = [v for vs in detector_late.values() for v in vs]
    det99 = percentile(pooled, 99)
    if det99 is not None and det99 > MAX_DETECTOR_LATE_P99_MS:
        reasons.append(f'the detectors decided late: p99 {det99:.0f} ms behind real time > '
                       f'{MAX_DETECTOR_LATE_P99_MS:.0f} ms')
    return {'kept_up': not reasons, 'reasons': reasons, 'cameras': per,
            'frames': int(sum(expected)), 'sent': int(sum(v for v in sent if v is not None)),
            'received': int(sum(v for v in received.values() if v is not None)),
            'send_late_ms_p50': (record or {}).get('late_ms_p50'), 'send_late_ms_p99': p99,
            'send_late_ms_max': (record or {}).get('late_ms_max'),
            'detector_late_ms_p50': percentile(pooled, 50), 'detector_late_ms_p99': det99,
            'detector_late_ms_max': round(max(pooled), 1) if pooled else None}


def format_input(v: dict) -> str:
    """One line: did the input keep up (sent/received per camera, lateness), and if not why."""
    def ms(x):
        return '-' if x is None else f'{x:.0f}'
    head = 'input kept up' if v['kept_up'] else 'INPUT DID NOT KEEP UP (not a real-time run: its letters are no ' \
                                                  'accuracy figure)'
    def n(x):
        return '?' if x is None else str(x)
    cams = ', '.join(f'{c} {n(d["sent"])}/{n(d["received"])}' for c, d in v['cameras'].items())
    text = (f'  {head}: frames {v["frames"]} in the bags, {v["sent"]} sent, {v["received"]} received; player late '
            f'p50/p99/max {ms(v["send_late_ms_p50"])}/{ms(v["send_late_ms_p99"])}/{ms(v["send_late_ms_max"])} ms; '
            f'detectors behind real time at their decisions p50/p99/max {ms(v["detector_late_ms_p50"])}/'
            f'{ms(v["detector_late_ms_p99"])}/{ms(v["detector_late_ms_max"])} ms\n  sent/received per camera: {cams}')
    if v['reasons']:
        text += '\n  why: ' + '; '.join(v['reasons'])
    return text
