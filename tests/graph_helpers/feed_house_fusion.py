"""Feed house_fusion the segments and final Recognitions of three cameras (two sharing a view), a non-letter,
a dead recognizer, a revision that changes the letter and bad input; print what it publishes (JSON)."""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from movement_interfaces.msg import ClassHypothesis, LetterEvent, MovementSegment, Recognition
from movement_ros import qos
from movement_ros.conversions import s_to_stamp as stamp

CLASSES = ('A', 'B', 'C')


def recognition(rec, cam, body, mid, scores, start, end, frame='', partial=False, revision=0) -> Recognition:
    m = Recognition()
    m.header.stamp, m.header.frame_id = stamp(end), frame or f'body_{body}_skeleton_frame'
    m.recognizer, m.camera, m.body_id, m.movement_id = rec, cam, body, mid
    m.results = [ClassHypothesis(class_id=c, score=float(s)) for c, s in zip(CLASSES, scores, strict=True)]
    k = max(range(len(scores)), key=lambda i: scores[i])
    m.label, m.confidence = CLASSES[k], float(scores[k])
    m.movement_start, m.movement_end, m.partial = stamp(start), stamp(end), partial
    m.revision = revision
    return m


def segment(cam, body, mid, start, end, body_position, revision=0) -> MovementSegment:
    """A letter-sized path written in a plane, the body at ``body_position`` (camera skeleton frame)."""
    from geometry_msgs.msg import Point

    m = MovementSegment()
    m.header.stamp, m.header.frame_id = stamp(end), f'body_{body}_skeleton_frame'
    m.camera, m.body_id, m.movement_id, m.revision = cam, body, mid, revision
    m.start, m.end = stamp(start), stamp(end)
    n = 30
    m.times = [(end - start) * k / (n - 1) for k in range(n)]
    m.positions = [Point(x=0.2 * (k / n), y=0.3 * ((k % 10) / 10), z=-0.35) for k in range(n)]
    m.body_position.x, m.body_position.y, m.body_position.z = body_position
    return m


def main() -> int:
    rclpy.init()
    node = Node('house_fusion_feeder')
    pubs = {r: node.create_publisher(Recognition, f'{r}_recognizer/recognition', qos.RECOGNITION)
            for r in ('dmp', 'hmm')}
    seg_pub = node.create_publisher(MovementSegment, 'motion/segments', qos.SEGMENT)
    got: dict[str, list] = {'letters': [], 'labels': []}
    node.create_subscription(LetterEvent, 'letters', lambda m: got['letters'].append(
        {'kind': m.kind, 'label': m.label, 'body': m.body_id, 'camera': m.camera, 'room': m.room, 'n': len(m.evidence),
         'id': m.event_id, 'revision': m.revision, 'frame': m.header.frame_id,
         'position': [m.position.x, m.position.y, m.position.z], 'cams': sorted({e.camera for e in m.evidence})}),
        qos.RECOGNITION)
    node.create_subscription(String, 'recognized_letter', lambda m: got['labels'].append(m.data), qos.RECOGNITION)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and (any(p.get_subscription_count() == 0 for p in pubs.values())
                                           or seg_pub.get_subscription_count() == 0):
        rclpy.spin_once(node, timeout_sec=0.1)
    # House (tests/test_house_fusion_node.py): front at the origin looking along +x, side at (2, -2) looking
    # along +y, both kinect_v2 at 1 m high; a writer at (2, 0, 1) is (0, 0, 2) for front and (0, 0, 2) for side.
    sent = [
        # letter A by body b1 seen by the front camera and by body b9 of the side camera at the same place
        segment('front', 'b1', 1, 100.0, 104.0, (0.0, 0.0, 2.0)),
        segment('side', 'b9', 4, 100.05, 104.1, (0.05, 0.0, 2.05)),
        recognition('dmp', 'front', 'b1', 1, (0.95, 0.03, 0.02), 100.0, 104.0),
        recognition('hmm', 'front', 'b1', 1, (0.90, 0.05, 0.05), 100.0, 104.0),
        recognition('dmp', 'side', 'b9', 4, (0.93, 0.04, 0.03), 100.05, 104.1),
        recognition('hmm', 'side', 'b9', 4, (0.91, 0.05, 0.04), 100.05, 104.1),
        # at the same time, in the kitchen (a camera the house file does not name), the same body id: letter B
        segment('kitchen', 'b1', 1, 100.1, 104.0, (0.0, 0.0, 2.0)),
        recognition('dmp', 'kitchen', 'b1', 1, (0.03, 0.95, 0.02), 100.1, 104.0),
        recognition('hmm', 'kitchen', 'b1', 1, (0.05, 0.90, 0.05), 100.1, 104.0),
        # a partial: skipped
        recognition('dmp', 'front', 'b1', 2, (0.1, 0.8, 0.1), 110.0, 111.0, partial=True),
        # a wave: low confidence on both, no letter
        recognition('dmp', 'front', 'b1', 2, (0.30, 0.40, 0.30), 110.0, 112.0),
        recognition('hmm', 'front', 'b1', 2, (0.34, 0.33, 0.33), 110.0, 112.0),
        # bad: no scores; non-finite confidence
        Recognition(recognizer='dmp', camera='front', body_id='b1', movement_id=3),
        recognition('hmm', 'front', 'b1', 3, (float('nan'), 0.5, 0.5), 120.0, 121.0),
        # the same body id on the other camera, later, letter C, and the HMM never answers: a letter of its own
        segment('side', 'b1', 5, 130.0, 133.0, (0.0, 0.0, 2.0)),
        recognition('dmp', 'side', 'b1', 5, (0.02, 0.03, 0.95), 130.0, 133.0),
        # the lone camera ('') writes A, then the movement goes on (revision 1) and is B: a correction
        segment('', 'b2', 1, 140.0, 142.0, (0.0, 0.0, 2.0)),
        recognition('dmp', '', 'b2', 1, (0.95, 0.03, 0.02), 140.0, 142.0),
        recognition('hmm', '', 'b2', 1, (0.90, 0.05, 0.05), 140.0, 142.0),
        'pause',
        segment('', 'b2', 1, 140.0, 143.0, (0.0, 0.0, 2.0), revision=1),
        recognition('dmp', '', 'b2', 1, (0.03, 0.95, 0.02), 140.0, 143.0, revision=1),
        recognition('hmm', '', 'b2', 1, (0.05, 0.90, 0.05), 140.0, 143.0, revision=1),
    ]
    for m in sent:
        if m == 'pause':   # the lone camera's first letter is out before the movement goes on
            end = time.monotonic() + 20.0
            while time.monotonic() < end and not any(e['camera'] == '' and e['kind'] == 0 for e in got['letters']):
                rclpy.spin_once(node, timeout_sec=0.05)
            continue
        (seg_pub if isinstance(m, MovementSegment) else pubs[m.recognizer]).publish(m)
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
