"""house_fusion node: one typed letter per real movement, from every recognizer on every camera and body.

Subscribes the final ``Recognition`` of each recognizer (parameter ``recognition_topics``, relative names,
default ``dmp_recognizer/recognition`` and ``hmm_recognizer/recognition``; partial ones only say that the
recognizer is alive), the detectors' ``MovementSegment`` (``segment_topics``: shape, body position,
revision) and ``MotionSample`` (``sample_topics``: which movements are still open).
:class:`movement_common.fusion.HouseFusion` groups the views of one movement across the cameras that share a
view in the house file (``house_file``, :mod:`movement_common.house`) and stand at one place, fuses DMP and
HMM and rejects what is not a letter; without a house file every camera is its own room, never merged.

Publishes on ``letters`` (``movement_interfaces/LetterEvent``) a MOVEMENT_ENDED event as soon as a segment
arrives, then LETTER once the movement is judged a letter, and CORRECTION / RETRACTION (same ``event_id``)
if a later revision or another camera changes the decision; ``recognized_letter`` (std_msgs/String) carries
the labels of LETTER and CORRECTION only. Both reliable and volatile: a robot acts on new letters, not on a
replay of old ones. Rejected movements are logged with the reason.

Decisions are made on events (the last final in; no camera sharing the view still has a nearby movement open,
for at most ``open_wait_s``), on the node's steady clock, so a camera or recognizer that falls silent never
holds the others back: a missing recognizer is waited for at most ``answer_timeout_s`` (0.09 s, polled every
10 ms: at most 0.1 s), not at all once it missed two answers in a row or its topic has no publisher. Bad input
(no class scores, a non-finite score, a second answer for one movement) is logged once per kind and counted; the
node goes on.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import OrderedDict

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

from movement_common.fusion import (
    CORRECTION,
    KIND_NAMES,
    LETTER,
    MOVEMENT_ENDED,
    NO_ANSWER,
    RETRACTION,
    Decision,
    Evidence,
    GateConfig,
    HouseFusion,
    LetterGate,
    SegmentInfo,
    shape_of,
)
from movement_common.house import HouseModel, load_house
from movement_common.stats import percentile
from movement_interfaces.msg import LetterEvent, MotionSample, MovementSegment, Recognition

from . import qos
from .conversions import s_to_stamp, stamp_to_s
from .diagnostics import NodeDiagnostics, event_input
from .faults import FaultLog
from .params import Param, declare_all, on_set_parameters
from .runner import run_node
from .tf import StaticTfBroadcaster

_G = GateConfig()
RW = {'read_only': False}   # the gate and its timing: tunable on a running house
#: Recognition messages kept to be attached to their LetterEvent (bounded: a recognizer's answers for views that
#: are never decided must not grow the node).
MAX_KEPT_MESSAGES = 20000
PARAMS = (
    Param('recognition_topics', ['dmp_recognizer/recognition', 'hmm_recognizer/recognition'],
          'Recognition topics of the recognizers to fuse (one per recognizer and camera namespace)'),
    Param('segment_topics', ['motion/segments'],
          "MovementSegment topics of the detectors: shape tests, the body's position, revisions, MOVEMENT_ENDED"),
    Param('sample_topics', ['motion/samples'],
          'MotionSample topics of the detectors: movements still open on other cameras (empty: not watched)'),
    Param('house_file', '', 'house model YAML (cameras, rooms, poses, shared views; movement_common/house.py); '
          'empty: every camera is its own room and no two cameras are merged'),
    Param('recognizers', ['dmp', 'hmm'], 'recognizer kinds a movement waits for before it is decided'),
    Param('min_confidence', _G.min_confidence, 'fused confidence a letter needs', (0.0, 1.0), **RW),
    Param('min_each', _G.min_each, "each recognizer's own score for the fused label", (0.0, 1.0), **RW),
    Param('require_agreement', _G.require_agreement, 'every recognizer must have the fused label on top', **RW),
    Param('min_duration_s', _G.min_duration_s, 'shortest letter (with segment_topics)', (0.0, 60.0), **RW),
    Param('max_duration_s', _G.max_duration_s, 'longest letter (with segment_topics)', (0.0, 600.0), **RW),
    Param('min_extent_m', _G.min_extent_m, 'smallest letter, larger of width and height', (0.0, 5.0), **RW),
    Param('max_extent_m', _G.max_extent_m, 'largest letter', (0.0, 5.0), **RW),
    Param('max_planarity', _G.max_planarity, 'depth range over extent above this is a reach, not a letter',
          (0.0, 100.0), **RW),
    Param('min_iou', _G.min_iou, 'views of two cameras sharing a view must overlap this much in time (IoU) ...',
          (0.01, 1.0), **RW),
    Param('min_cover', _G.min_cover, '... or the shorter must lie this much (of its duration) within the longer '
          '(a camera that cut the movement in two)', (0.01, 1.0), **RW),
    Param('merge_same_label_only', _G.merge_same_label_only, 'views of two cameras merge only if their own best '
          'classes agree too', **RW),
    Param('open_set', _G.open_set, 'no letter when any (or all) recognizers of the best view say unknown (a shape '
          'none of their classes explains); off: ignore their labels', choices=('any', 'all', 'off'), **RW),
    Param('answer_timeout_s', 0.09, 'longest wall time a movement waits for a missing recognizer (less once its '
          'answer times are known; none once it missed two in a row or has no publisher); with the 10 ms poll '
          'at most 0.1 s', (0.0, 10.0), **RW),
    Param('open_wait_s', 0.3, 'longest wall time a movement waits for a nearby movement still open on a camera '
          'sharing its view', (0.0, 10.0), **RW),
    Param('keep_s', 30.0, 'wall time a decided movement is kept for corrections (later revisions, late views)',
          (0.1, 3600.0), **RW),
)
#: The parameters that make the GateConfig; they and the timing ones can change on a running house
#: (``ros2 param set /house_fusion min_confidence 0.6``): the next decision uses them.
GATE_FIELDS = tuple(p.name for p in PARAMS if p.name in {f.name for f in dataclasses.fields(GateConfig)})
TIMING = ('answer_timeout_s', 'open_wait_s', 'keep_s')


def gate_config(values: dict) -> GateConfig:
    """The GateConfig of a node's parameter values; ValueError naming the conflict when they do not fit."""
    for lo, hi in (('min_duration_s', 'max_duration_s'), ('min_extent_m', 'max_extent_m')):
        if values[lo] > values[hi]:
            raise ValueError(f'{lo} ({values[lo]}) above {hi} ({values[hi]})')
    return GateConfig(**{k: values[k] for k in GATE_FIELDS})


def evidence_of(msg: Recognition) -> Evidence:
    """A final Recognition as fusion evidence; ValueError when it cannot be used.

    A recognizer that does not number movements (``movement_id`` 0) gets the movement's start stamp
    as its number, so two movements of one body never share a view. ``camera`` is the camera's name as the
    detector's ``camera`` parameter ('' for a lone camera), never a frame id.
    """
    if not msg.results:
        raise ValueError('no class scores')
    scores = {h.class_id: float(h.score) for h in msg.results}
    if not all(math.isfinite(v) for v in scores.values()) or not math.isfinite(msg.confidence):
        raise ValueError('non-finite score')
    start, end = stamp_to_s(msg.movement_start), stamp_to_s(msg.movement_end)
    if not end >= start:
        raise ValueError(f'movement ends ({end:.3f} s) before it starts ({start:.3f} s)')
    return Evidence(msg.recognizer, msg.camera, msg.body_id, _movement(msg.movement_id, msg.movement_start),
                    msg.label, float(msg.confidence), scores, start, end, int(getattr(msg, 'revision', 0)))


def _movement(movement_id: int, start) -> int:
    return int(movement_id) or int(start.sec) * 1000 + int(start.nanosec) // 1_000_000


def segment_of(msg: MovementSegment) -> SegmentInfo:
    """A MovementSegment as fusion input (shape when the path allows one); ValueError when it cannot be used."""
    if len(msg.times) != len(msg.positions):
        raise ValueError(f'{len(msg.positions)} positions, {len(msg.times)} times')
    start, end = stamp_to_s(msg.start), stamp_to_s(msg.end)
    if not end >= start:
        raise ValueError(f'segment ends ({end:.3f} s) before it starts ({start:.3f} s)')
    shape = None
    if len(msg.positions) >= 2:
        t = start + np.asarray(msg.times, float)
        x = np.array([(p.x, p.y, p.z) for p in msg.positions], float)
        if np.all(np.isfinite(x)) and np.all(np.isfinite(t)):
            shape = shape_of(t, x)
    bp = getattr(msg, 'body_position', None)
    position = None if bp is None else (float(bp.x), float(bp.y), float(bp.z))
    return SegmentInfo(msg.camera, msg.body_id, _movement(msg.movement_id, msg.start), start, end,
                       int(getattr(msg, 'revision', 0)), shape, position)


class HouseFusionNode(Node):
    def __init__(self) -> None:
        super().__init__('house_fusion')
        self.p = declare_all(self, PARAMS)
        gate = gate_config(self.p)
        self.house = load_house(self.p['house_file']) if self.p['house_file'] else HouseModel.empty()
        # Each camera's skeleton frame in the house frame, so /tf places every body (the detectors' body frames).
        self.n_static = StaticTfBroadcaster(self).send(self.house.static_transforms())
        self.fusion = HouseFusion(self.p['recognizers'], gate, self.house, answer_timeout_s=self.p['answer_timeout_s'],
                                  open_wait_s=self.p['open_wait_s'], keep_s=self.p['keep_s'],
                                  expect_segments=bool(self.p['segment_topics']))
        on_set_parameters(self, PARAMS, self.apply_parameters)
        self.faults = FaultLog(self.get_logger().warning)
        self.messages: OrderedDict[tuple, Recognition] = OrderedDict()
        self.cameras_seen: set[str] = set()
        self.letter_pub = self.create_publisher(LetterEvent, 'letters', qos.RECOGNITION)
        self.label_pub = self.create_publisher(String, 'recognized_letter', qos.RECOGNITION)
        self.topic_kind: dict[str, str] = {}
        self.no_publisher: dict[str, int] = {}
        for topic in self.p['recognition_topics']:
            self.create_subscription(Recognition, topic, lambda m, t=topic: self.on_recognition(m, t), qos.RECOGNITION)
            kind = next((k for k in self.p['recognizers'] if topic.split('/')[0].startswith(k)), None)
            if kind is not None:
                self.topic_kind[topic] = kind
        for topic in self.p['segment_topics']:
            self.create_subscription(MovementSegment, topic, lambda m, t=topic: self.on_segment(m, t), qos.SEGMENT)
        for topic in self.p['sample_topics']:
            self.create_subscription(MotionSample, topic, self.on_sample, qos.SAMPLES)
        self.diagnostics = NodeDiagnostics(
            self, self.faults, [event_input(t) for t in (*self.p['recognition_topics'], *self.p['segment_topics'])],
            extra=self.diagnostic_values)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.01, self.poll, clock=steady)
        self.create_timer(0.5, self.check_publishers, clock=steady)
        self.create_timer(10.0, self.faults.summary, clock=steady)
        self.n_letters = self.n_rejected = self.n_corrections = self.n_retractions = 0
        #: Fusion's own delay per LETTER: wall time from the last input it used to the event (seconds).
        self.delays: list[float] = []
        where = (f'house {self.p["house_file"]} ({len(self.house.cameras)} cameras, '
                 f'{len(self.house.shared)} shared views)' if self.p['house_file'] else
                 'no house file: every camera is its own room')
        self.get_logger().info(f'fusing {", ".join(self.p["recognition_topics"])}; {where}; letters need confidence '
                               f'>= {gate.min_confidence:.2f}'
                               f'{" and DMP-HMM agreement" if gate.require_agreement else ""}; ready')

    def apply_parameters(self, changes: dict) -> str | None:
        """A new gate (checked whole: a change that leaves min above max is refused) and timing for the next
        decision."""
        values = {**self.p, **changes}
        try:
            gate = gate_config(values)
        except ValueError as exc:
            return str(exc)
        self.fusion.gate = LetterGate(gate)
        for name in TIMING:
            setattr(self.fusion, name, float(values[name]))
        return None

    # -- input ------------------------------------------------------------------------------------------
    def _camera(self, camera: str) -> None:
        if camera in self.cameras_seen:
            return
        self.cameras_seen.add(camera)
        if self.p['house_file'] and not self.house.knows(camera):
            self.get_logger().warning(f'camera {camera or "(lone, unnamed)"!r} is not in the house file '
                                      f'{self.p["house_file"]}: it is its own room and merged with nobody')

    def on_recognition(self, msg: Recognition, topic: str = '') -> None:
        self.diagnostics.input(topic)
        now = time.monotonic()
        if msg.recognizer:
            self.topic_kind.setdefault(topic, msg.recognizer)
        self.fusion.heard(msg.recognizer)
        if msg.partial:
            return
        try:
            ev = evidence_of(msg)
        except ValueError as exc:
            self.faults.report('unusable recognition', f'{msg.recognizer} on {msg.camera or "?"}: {exc}')
            return
        self._camera(ev.camera)
        problem = self.fusion.add(ev, now)
        if problem:
            self.faults.report('late or duplicate recognition', problem)
            return
        self.messages[(ev.view, ev.recognizer, ev.revision)] = msg
        while len(self.messages) > MAX_KEPT_MESSAGES:
            self.messages.popitem(last=False)
        self.poll()

    def on_segment(self, msg: MovementSegment, topic: str = '') -> None:
        self.diagnostics.input(topic)
        try:
            seg = segment_of(msg)
        except ValueError as exc:
            self.faults.report('unusable segment', str(exc))
            return
        self._camera(seg.camera)
        problem = self.fusion.add_segment(seg, time.monotonic())
        if problem:
            self.faults.report('late segment', problem)
        self.poll()

    def on_sample(self, msg: MotionSample) -> None:
        self.fusion.add_activity(msg.camera, msg.body_id, int(msg.movement_id), msg.state == MotionSample.ACTIVE,
                                 time.monotonic())

    def check_publishers(self) -> None:
        """A recognizer whose topic has had no publisher at two checks in a row (never started, or gone; one check
        may fall in discovery's first moments) is not waited for; heard from again, it is."""
        for topic, kind in self.topic_kind.items():
            if self.count_publishers(topic) > 0:
                self.no_publisher[topic] = 0
                self.fusion.set_present(kind, True)
            else:
                self.no_publisher[topic] = self.no_publisher.get(topic, 0) + 1
                if self.no_publisher[topic] >= 2:
                    self.fusion.set_present(kind, False)

    # -- output -----------------------------------------------------------------------------------------
    def poll(self) -> None:
        for d in self.fusion.poll(time.monotonic()):
            if d.kind == -1:
                if d.reason == NO_ANSWER:
                    self.get_logger().info(f'movement {d.start_s:.2f}-{d.end_s:.2f} s of {d.body_id or "?"} on '
                                           f'{d.camera or "?"}: no recognizer answered within the wait (judged '
                                           'if an answer still comes)')
                elif not d.accepted:
                    self.n_rejected += 1
                    best = f'; best {d.label} {d.confidence:.2f}' if d.label else ''
                    self.get_logger().info(f'movement {d.start_s:.2f}-{d.end_s:.2f} s of {d.body_id or "?"} on '
                                           f'{d.camera or "?"}: no letter ({d.reason}{best})')
                continue
            self.publish(d)

    def publish(self, d: Decision) -> None:
        ev = LetterEvent()
        ev.header.stamp = s_to_stamp(d.end_s)
        ev.header.frame_id = self.house.frame
        ev.kind, ev.event_id, ev.room, ev.revision = d.kind, d.event_id, d.room, int(d.revision)
        ev.label, ev.confidence, ev.body_id, ev.camera = d.label, float(d.confidence), d.body_id, d.camera
        p = d.position if d.position is not None else (math.nan,) * 3
        ev.position.x, ev.position.y, ev.position.z = (float(v) for v in p)
        ev.movement_start, ev.movement_end = s_to_stamp(d.start_s), s_to_stamp(d.end_s)
        ev.evidence = [m for e in d.evidence if (m := self.messages.get((e.view, e.recognizer, e.revision)))]
        self.letter_pub.publish(ev)
        if d.kind == MOVEMENT_ENDED:
            return
        if d.kind in (LETTER, CORRECTION):
            self.label_pub.publish(String(data=d.label))
        if d.kind == LETTER:
            self.n_letters += 1
            self.delays.append(d.decided_at - d.last_input_at)
        self.n_corrections += d.kind == CORRECTION
        self.n_retractions += d.kind == RETRACTION
        self.get_logger().info(f'{KIND_NAMES[d.kind]} {d.label} ({d.confidence:.2f}) by {d.body_id or "?"} on '
                               f'{d.camera or "?"} in {d.room or "?"}, {len(d.views)} view(s), '
                               f'{len(ev.evidence)} recognitions, event {d.event_id}, fusion delay '
                               f'{1e3 * (d.decided_at - d.last_input_at):.1f} ms')

    def diagnostic_values(self) -> dict[str, object]:
        g = self.fusion.gate.cfg
        return {'letters': self.n_letters, 'corrections': self.n_corrections, 'retractions': self.n_retractions,
                'movements rejected': self.n_rejected, 'min_confidence': g.min_confidence,
                'require_agreement': g.require_agreement}

    def close(self) -> None:
        delay = ''
        if self.delays:
            ms = 1e3 * np.asarray(self.delays)
            delay = f'; fusion delay after the last input p50 {percentile(ms, 50):.1f} ms, ' \
                    f'p99 {percentile(ms, 99):.1f} ms'
        missed = ', '.join(f'{r} {n}' for r, n in self.fusion.n_missed.items() if n)
        f = self.fusion
        unanswered = f', {f.n_unanswered} with no answer within the wait' if f.n_unanswered else ''
        superseded = f'; {f.n_superseded} answers overtaken by a newer revision kept until its own came' \
            if f.n_superseded else ''
        self.get_logger().info(f'{self.n_letters} letters, {self.n_corrections} corrections, {self.n_retractions} '
                               f'retractions, {self.n_rejected} movements rejected{unanswered}'
                               f'{"; decided without " + missed if missed else ""}{superseded}{delay}')
        self.faults.summary(final=True)


def main(argv: list[str] | None = None) -> int:
    return run_node(HouseFusionNode, 'house_fusion', argv)


if __name__ == '__main__':
    raise SystemExit(main())
