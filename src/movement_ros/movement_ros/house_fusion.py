"""house_fusion node: one typed letter per real movement, from every recognizer on every camera and body.

Subscribes the final ``Recognition`` of each recognizer (parameter ``recognition_topics``, relative names,
default ``dmp_recognizer/recognition`` and ``hmm_recognizer/recognition``; partial ones are skipped) and,
if ``segment_topics`` names any, the detectors' ``MovementSegment`` (for duration, extent and planarity).
:class:`movement_common.fusion.HouseFusion` groups the views of one movement across cameras, fuses DMP
and HMM and rejects what is not a letter. Publishes each accepted letter once on ``letters``
(``movement_interfaces/LetterEvent``: label, fused confidence, body, camera, times, every Recognition it
used) and its label on ``recognized_letter`` (std_msgs/String), both reliable and volatile: a robot acts on
new letters, not on a replay of old ones. Rejected movements are logged with the reason.

Decisions are made on the node's steady (wall) clock, so a camera or recognizer that falls silent never
holds the others back: a view waits at most ``view_timeout_s`` for its missing recognizers.
Bad input (no class scores, a non-finite score, a second answer for one movement) is logged once per kind
and counted; the node goes on.
"""

from __future__ import annotations

import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from movement_common.fusion import Evidence, GateConfig, HouseFusion, Shape, shape_of
from movement_interfaces.msg import LetterEvent, MovementSegment, Recognition

from . import qos
from .conversions import s_to_stamp, stamp_to_s
from .faults import FaultLog
from .params import Param, declare_all
from .runner import run_node

_G = GateConfig()
PARAMS = (
    Param('recognition_topics', ['dmp_recognizer/recognition', 'hmm_recognizer/recognition'],
          'Recognition topics of the recognizers to fuse (one per recognizer and camera namespace)'),
    Param('segment_topics', Parameter.Type.STRING_ARRAY,
          'MovementSegment topics of the detectors (shape tests); empty: judge on the recognitions alone'),
    Param('recognizers', ['dmp', 'hmm'], 'recognizer kinds a movement waits for before it is decided'),
    Param('min_confidence', _G.min_confidence, 'fused confidence a letter needs', (0.0, 1.0)),
    Param('min_each', _G.min_each, "each recognizer's own score for the fused label", (0.0, 1.0)),
    Param('require_agreement', _G.require_agreement, 'every recognizer must have the fused label on top'),
    Param('min_duration_s', _G.min_duration_s, 'shortest letter (with segment_topics)', (0.0, 60.0)),
    Param('max_duration_s', _G.max_duration_s, 'longest letter (with segment_topics)', (0.0, 600.0)),
    Param('min_extent_m', _G.min_extent_m, 'smallest letter, larger of width and height', (0.0, 5.0)),
    Param('max_extent_m', _G.max_extent_m, 'largest letter', (0.0, 5.0)),
    Param('max_planarity', _G.max_planarity, 'depth range over extent above this is a reach, not a letter',
          (0.0, 100.0)),
    Param('min_iou', _G.min_iou, 'views of two cameras with this time overlap (IoU) are one movement', (0.01, 1.0)),
    Param('merge_same_label_only', _G.merge_same_label_only, 'views of two cameras merge only if their own best '
          'classes agree (two people writing different letters at once on two cameras stay two letters)'),
    Param('open_set', _G.open_set, 'no letter when any (or all) recognizers of the best view say unknown (a shape '
          'none of their classes explains); off: ignore their labels', choices=('any', 'all', 'off')),
    Param('hold_s', 0.5, 'wall time a movement waits for another camera after its last answer', (0.0, 30.0)),
    Param('view_timeout_s', 5.0, 'wall time a view waits for a missing recognizer', (0.1, 600.0)),
)


def evidence_of(msg: Recognition) -> Evidence:
    """A final Recognition as fusion evidence; ValueError when it cannot be used.

    A recognizer that does not number movements (``movement_id`` 0) gets the movement's start stamp
    as its number, so two movements of one body never share a view.
    """
    if not msg.results:
        raise ValueError('no class scores')
    scores = {h.class_id: float(h.score) for h in msg.results}
    if not all(math.isfinite(v) for v in scores.values()) or not math.isfinite(msg.confidence):
        raise ValueError('non-finite score')
    start, end = stamp_to_s(msg.movement_start), stamp_to_s(msg.movement_end)
    if not end >= start:
        raise ValueError(f'movement ends ({end:.3f} s) before it starts ({start:.3f} s)')
    start_ms = int(msg.movement_start.sec) * 1000 + int(msg.movement_start.nanosec) // 1_000_000
    movement = int(msg.movement_id) or start_ms
    camera = msg.camera or msg.header.frame_id
    return Evidence(msg.recognizer, camera, msg.body_id, movement, msg.label, float(msg.confidence), scores,
                    start, end)


class HouseFusionNode(Node):
    def __init__(self) -> None:
        super().__init__('house_fusion')
        self.p = declare_all(self, PARAMS)
        gate = GateConfig(**{k: self.p[k] for k in ('min_confidence', 'min_each', 'require_agreement',
                                                     'min_duration_s', 'max_duration_s', 'min_extent_m',
                                                     'max_extent_m', 'max_planarity', 'min_iou',
                                                     'merge_same_label_only', 'open_set')})
        self.fusion = HouseFusion(self.p['recognizers'], gate, self.p['hold_s'], self.p['view_timeout_s'])
        self.faults = FaultLog(self.get_logger().warning)
        self.messages: dict[tuple[str, str, int], list[Recognition]] = {}
        self.frames: dict[tuple[str, str, int], str] = {}
        self.letter_pub = self.create_publisher(LetterEvent, 'letters', qos.RECOGNITION)
        self.label_pub = self.create_publisher(String, 'recognized_letter', qos.RECOGNITION)
        for topic in self.p['recognition_topics']:
            self.create_subscription(Recognition, topic, self.on_recognition, qos.RECOGNITION)
        for topic in self.p['segment_topics']:
            self.create_subscription(MovementSegment, topic, self.on_segment, qos.SEGMENT)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.poll, clock=steady)
        self.create_timer(10.0, self.faults.summary, clock=steady)
        self.n_letters = self.n_rejected = 0
        self.get_logger().info(f'fusing {", ".join(self.p["recognition_topics"])}; letters need confidence >= '
                               f'{gate.min_confidence:.2f}{" and DMP-HMM agreement" if gate.require_agreement else ""}'
                               '; ready')

    def on_recognition(self, msg: Recognition) -> None:
        if msg.partial:
            return
        try:
            ev = evidence_of(msg)
        except ValueError as exc:
            self.faults.report('unusable recognition', f'{msg.recognizer} on {msg.camera or "?"}: {exc}')
            return
        problem = self.fusion.add(ev, time.monotonic())
        if problem:
            self.faults.report('late or duplicate recognition', problem)
            return
        self.messages.setdefault(ev.view, []).append(msg)
        self.frames[ev.view] = msg.header.frame_id

    def on_segment(self, msg: MovementSegment) -> None:
        import numpy as np

        if len(msg.positions) < 2 or len(msg.times) != len(msg.positions):
            self.faults.report('unusable segment', f'{len(msg.positions)} positions, {len(msg.times)} times')
            return
        t = np.asarray(msg.times, float)
        x = np.array([(p.x, p.y, p.z) for p in msg.positions], float)
        try:
            shape: Shape = shape_of(t, x)
        except ValueError as exc:
            self.faults.report('unusable segment', str(exc))
            return
        self.fusion.add_shape(msg.camera or msg.header.frame_id, msg.body_id, int(msg.movement_id), shape)

    def poll(self) -> None:
        for d in self.fusion.poll(time.monotonic()):
            msgs = [m for v in d.views for m in self.messages.pop(v, [])]
            frame = next((self.frames.get(v, '') for v in d.views if v[:2] == (d.camera, d.body_id)), '')
            for v in d.views:
                self.frames.pop(v, None)
            if not d.accepted:
                self.n_rejected += 1
                self.get_logger().info(f'movement {d.start_s:.2f}-{d.end_s:.2f} s of {d.body_id or "?"} on '
                                       f'{d.camera or "?"}: no letter ({d.reason}; best {d.label} {d.confidence:.2f})')
                continue
            self.n_letters += 1
            ev = LetterEvent()
            ev.header.stamp = s_to_stamp(d.end_s)
            ev.header.frame_id = frame
            ev.label, ev.confidence, ev.body_id, ev.camera = d.label, float(d.confidence), d.body_id, d.camera
            ev.movement_start, ev.movement_end = s_to_stamp(d.start_s), s_to_stamp(d.end_s)
            ev.evidence = msgs
            self.letter_pub.publish(ev)
            self.label_pub.publish(String(data=d.label))
            self.get_logger().info(f'letter {d.label} ({d.confidence:.2f}) by {d.body_id or "?"} on '
                                   f'{d.camera or "?"}, {len(d.views)} view(s), {len(msgs)} recognitions')

    def close(self) -> None:
        self.get_logger().info(f'{self.n_letters} letters, {self.n_rejected} movements rejected')
        self.faults.summary(final=True)


def main(argv: list[str] | None = None) -> int:
    return run_node(HouseFusionNode, 'house_fusion', argv)


if __name__ == '__main__':
    raise SystemExit(main())
