"""Feed house_fusion final Recognitions of two cameras, a non-letter and bad ones; print what it publishes (JSON)."""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from movement_interfaces.msg import ClassHypothesis, LetterEvent, Recognition
from movement_ros import qos
from movement_ros.conversions import s_to_stamp as stamp

CLASSES = ('A', 'B', 'C')


def recognition(rec, cam, body, mid, scores, start, end, frame='', partial=False) -> Recognition:
    m = Recognition()
    m.header.stamp, m.header.frame_id = stamp(end), frame or f'{cam}_link'
    m.recognizer, m.camera, m.body_id, m.movement_id = rec, cam, body, mid
    m.results = [ClassHypothesis(class_id=c, score=float(s)) for c, s in zip(CLASSES, scores, strict=True)]
    k = max(range(len(scores)), key=lambda i: scores[i])
    m.label, m.confidence = CLASSES[k], float(scores[k])
    m.movement_start, m.movement_end, m.partial = stamp(start), stamp(end), partial
    return m


def main() -> int:
    rclpy.init()
    node = Node('house_fusion_feeder')
    pubs = {r: node.create_publisher(Recognition, f'{r}_recognizer/recognition', qos.RECOGNITION)
            for r in ('dmp', 'hmm')}
    got: dict[str, list] = {'letters': [], 'labels': []}
    node.create_subscription(LetterEvent, 'letters', lambda m: got['letters'].append(
        {'label': m.label, 'body': m.body_id, 'camera': m.camera, 'n': len(m.evidence),
         'cams': sorted({e.camera for e in m.evidence})}), qos.RECOGNITION)
    node.create_subscription(String, 'recognized_letter', lambda m: got['labels'].append(m.data), qos.RECOGNITION)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(p.get_subscription_count() == 0 for p in pubs.values()):
        rclpy.spin_once(node, timeout_sec=0.1)
    sent = [
        # letter A by body b1 seen by the front camera and by body b9 of the side camera: one letter
        recognition('dmp', 'front', 'b1', 1, (0.95, 0.03, 0.02), 100.0, 104.0),
        recognition('hmm', 'front', 'b1', 1, (0.90, 0.05, 0.05), 100.0, 104.0),
        recognition('dmp', 'side', 'b9', 4, (0.93, 0.04, 0.03), 100.05, 104.1),
        recognition('hmm', 'side', 'b9', 4, (0.91, 0.05, 0.04), 100.05, 104.1),
        # a partial: skipped
        recognition('dmp', 'front', 'b1', 2, (0.1, 0.8, 0.1), 110.0, 111.0, partial=True),
        # a wave: low confidence on both, no letter
        recognition('dmp', 'front', 'b1', 2, (0.30, 0.40, 0.30), 110.0, 112.0),
        recognition('hmm', 'front', 'b1', 2, (0.34, 0.33, 0.33), 110.0, 112.0),
        # bad: no scores; non-finite confidence
        Recognition(recognizer='dmp', camera='front', body_id='b1', movement_id=3),
        recognition('hmm', 'front', 'b1', 3, (float('nan'), 0.5, 0.5), 120.0, 121.0),
        # the same body id on the other camera, later, letter C: a letter of its own
        recognition('dmp', 'side', 'b1', 5, (0.02, 0.03, 0.95), 130.0, 133.0),
        recognition('hmm', 'side', 'b1', 5, (0.05, 0.05, 0.90), 130.0, 133.0),
    ]
    for m in sent:
        pubs[m.recognizer].publish(m)
        rclpy.spin_once(node, timeout_sec=0.02)
    end = time.monotonic() + float(sys.argv[1] if len(sys.argv) > 1 else 4.0)
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(got), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
