"""recognition_recorder: writes what the graph produced as JSON lines, for ``movrec demo`` and the tests.

One line per message on ``motion/segments`` (kind ``segment``, with its camera, body and
movement number), on each ``<recognizer>/recognition`` topic (kind ``recognition``, partial or
final, with the same key), on ``recognized_letter`` (kind ``letter``) and on each of ``count_topics``
(kind ``count``: ``topic`` and ``data``, e.g. a detector's ``~/frames_received``). Every line has ``recv`` (wall time,
``time.time()``, on receipt in this process), so ``recv`` of a final Recognition
minus ``recv`` of its segment is the segment-end to recognition latency through DDS.
The file is flushed per line so a reader can follow it while the graph runs.

With ``bag`` set it is also the ``ros2 bag record`` of the graph (written with
rosbags, mcap): every topic the graph publishes (``record_topics``; the skeleton
stream itself only with ``record_skeleton``), as received, with the receive wall
time as the bag time, as ``ros2 bag record`` does. High-rate topics are taken as
raw CDR bytes, so recording costs no deserialisation.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import String, UInt64

from movement_common.bags import typestore
from movement_interfaces.msg import MotionSample, MovementSegment, Recognition

from . import qos
from .connections import InputWatch, ReadyFlag
from .conversions import segment_to_arrays, stamp_to_s
from .params import Param, declare_all
from .runner import run_node

PARAMS = (
    Param('out', '', 'JSON-lines file to write (required)'),
    Param('recognizers', ['dmp', 'hmm'], 'recognizer node names whose ~/recognition to record'),
    Param('letter_topic', 'recognized_letter', 'label topic of the primary recognizer'),
    Param('bag', '', 'if set, also record the graph\'s topics into this new bag directory (mcap)'),
    Param('record_skeleton', False, 'also record the skeleton stream (large: 30 frames/s of 20 joints)'),
    Param('letter_events_topic', '', 'if set, house_fusion\'s LetterEvents there are recorded too (kind '
          'letter_event: event kind, id, label, camera, body, room, the evidence\'s views)'),
    Param('count_topics', Parameter.Type.STRING_ARRAY, 'std_msgs/UInt64 counters to record (kind count, '
          'latched), e.g. the detectors\' ~/frames_received: frames lost = frames sent - the last count'),
)

#: Topics of the graph besides segments and recognitions (which go through the JSON path too): topic, type, QoS.
RAW_TOPICS = (
    ('motion/samples', 'movement_interfaces/msg/MotionSample', 'SAMPLES'),
    ('skeleton_source/stats', 'std_msgs/msg/String', 'STATE'),
    ('motion_detector/frames_received', 'std_msgs/msg/UInt64', 'LATCHED'),
)
#: Raw topics whose publisher (the motion detector) runs before the replay starts.
DETECTOR_TOPICS = ('motion/samples', 'motion_detector/frames_received')


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__('recognition_recorder')
        self.p = declare_all(self, PARAMS)
        if not self.p['out']:
            raise FileNotFoundError('parameter out (the JSON-lines file) is required')
        self.fh = open(self.p['out'], 'a', encoding='utf-8')
        self.writer = None
        self.conns: dict[str, object] = {}
        self.n_recorded = 0
        if self.p['bag']:
            self._open_bag(Path(self.p['bag']))
        watched = [self.create_subscription(MovementSegment, 'motion/segments', self.on_segment, qos.SEGMENT)]
        for name in self.p['recognizers']:
            watched.append(self.create_subscription(Recognition, f'{name}_recognizer/recognition',
                                                    lambda m, n=name: self.on_recognition(n, m), qos.RECOGNITION))
        self.create_subscription(String, self.p['letter_topic'], self.on_letter, qos.LETTER)
        if self.p['letter_events_topic']:
            from movement_interfaces.msg import LetterEvent

            self.create_subscription(LetterEvent, self.p['letter_events_topic'], self.on_letter_event, qos.RECOGNITION)
        for topic in self.p['count_topics']:
            self.create_subscription(UInt64, topic, lambda m, t=topic: self.write(
                {'kind': 'count', 'topic': t, 'data': int(m.data)}), qos.LATCHED)
        if self.writer is not None:
            classes = {'movement_interfaces/msg/MotionSample': MotionSample, 'std_msgs/msg/UInt64': UInt64,
                       'std_msgs/msg/String': String}
            raw = list(RAW_TOPICS)
            if self.p['record_skeleton']:
                from movement_interfaces.msg import Skeleton

                classes['movement_interfaces/msg/Skeleton'] = Skeleton
                raw.append(('skeleton', 'movement_interfaces/msg/Skeleton', 'SKELETON'))
            for topic, msgtype, profile in raw:
                sub = self.create_subscription(classes[msgtype], topic, lambda b, t=topic: self.record(t, b),
                                               getattr(qos, profile), raw=True)
                if topic in DETECTOR_TOPICS:
                    watched.append(sub)
        self.write({'kind': 'ready'})
        self.get_logger().info(f'recording to {self.p["out"]}; ready')
        # recognized_letter has a publisher only if the primary recognizer runs, the skeleton source starts
        # after this: neither is waited for.
        self.ready_flag = ReadyFlag(self)  # true once the graph's outputs are connected
        self.input_watch = InputWatch(self, watched, on_connected=self.ready_flag.set)

    def _open_bag(self, path: Path) -> None:
        from rosbags.rosbag2 import Writer
        from rosbags.rosbag2.enums import StoragePlugin

        store = typestore()
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        topics = [('motion/segments', 'movement_interfaces/msg/MovementSegment'), *((t, ty) for t, ty, _ in RAW_TOPICS),
                  *((f'{n}_recognizer/recognition', 'movement_interfaces/msg/Recognition')
                    for n in self.p['recognizers']),
                  (self.p['letter_topic'], 'std_msgs/msg/String')]
        if self.p['record_skeleton']:
            topics.append(('skeleton', 'movement_interfaces/msg/Skeleton'))
        for topic, msgtype in topics:
            name = topic if topic.startswith('/') else '/' + topic
            self.conns[topic] = self.writer.add_connection(name, msgtype, typestore=store)

    def record(self, topic: str, data: bytes) -> None:
        """Append one message (CDR bytes) to the bag with its receive time, as ros2 bag record."""
        if self.writer is not None:
            self.writer.write(self.conns[topic], time.time_ns(), bytes(data))
            self.n_recorded += 1

    def record_msg(self, topic: str, msg) -> None:
        """:meth:`record` for a deserialised message: serialised only when a bag is written."""
        if self.writer is not None:
            self.record(topic, serialize_message(msg))

    def write(self, rec: dict) -> None:
        rec['recv'] = time.time()
        self.fh.write(json.dumps(rec) + '\n')
        self.fh.flush()

    def on_segment(self, msg: MovementSegment) -> None:
        self.record_msg('motion/segments', msg)
        key = {'camera': msg.camera, 'body_id': msg.body_id, 'movement_id': int(msg.movement_id),
               'revision': int(msg.revision)}
        if not msg.positions or len(msg.times) != len(msg.positions):
            self.write({'kind': 'segment', 'n': 0, **key})
            return
        t, _ = segment_to_arrays(msg)
        self.write({'kind': 'segment', 'start': float(t[0]), 'end': float(t[-1]), 'n': len(t),
                    'decided': stamp_to_s(msg.header.stamp), **key})

    def on_recognition(self, name: str, msg: Recognition) -> None:
        self.record_msg(f'{name}_recognizer/recognition', msg)
        self.write({'kind': 'recognition', 'recognizer': msg.recognizer or name, 'label': msg.label,
                    'camera': msg.camera, 'body_id': msg.body_id, 'movement_id': int(msg.movement_id),
                    'revision': int(msg.revision), 'confidence': msg.confidence, 'partial': msg.partial,
                    'start': stamp_to_s(msg.movement_start), 'end': stamp_to_s(msg.movement_end),
                    'processing_ms': 1000.0 * (msg.processing_time.sec + 1e-9 * msg.processing_time.nanosec)})

    def on_letter(self, msg: String) -> None:
        self.record_msg(self.p['letter_topic'], msg)
        self.write({'kind': 'letter', 'label': msg.data})

    def on_letter_event(self, msg) -> None:
        self.write({'kind': 'letter_event', 'event_kind': int(msg.kind), 'event_id': msg.event_id, 'label': msg.label,
                    'camera': msg.camera, 'body_id': msg.body_id, 'room': msg.room, 'revision': int(msg.revision),
                    'start': stamp_to_s(msg.movement_start), 'end': stamp_to_s(msg.movement_end),
                    'position': [msg.position.x, msg.position.y, msg.position.z],
                    'evidence': [[e.camera, e.body_id, int(e.movement_id), e.recognizer] for e in msg.evidence]})

    def close(self) -> None:
        self.fh.close()
        if self.writer is not None:
            self.writer.close()
            self.get_logger().info(f'{self.n_recorded} messages recorded to {self.p["bag"]}')


def main(argv: list[str] | None = None) -> int:
    # The Python executor takes a segment before the Recognition of it when both wait (segments are subscribed
    # first); in the events executor's arrival order a fast final could come first, and the demo's collector
    # (which pairs a final with a segment already seen) counted 4 of 120 DMP finals as lost at rate 4.
    return run_node(RecorderNode, 'recognition_recorder', argv, executor='single')


if __name__ == '__main__':
    sys.exit(main())
