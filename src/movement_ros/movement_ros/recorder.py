"""recognition_recorder: writes what the graph produced as JSON lines, for ``movrec demo`` and the tests.

One line per message on ``motion/segment`` (kind ``segment``), on each
``<recognizer>/recognition`` topic (kind ``recognition``, partial or final) and on
``/recognized_letter`` (kind ``letter``). Every line has ``recv`` (wall time,
``time.time()``, on receipt in this process), so ``recv`` of a final Recognition
minus ``recv`` of its segment is the segment-end to recognition latency through DDS.
The file is flushed per line so a reader can follow it while the graph runs.
"""

from __future__ import annotations

import json
import sys
import time

from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from std_msgs.msg import String

from movement_interfaces.msg import Recognition

from . import qos
from .conversions import stamp_to_s
from .params import Param, declare_all
from .runner import run_node

PARAMS = (
    Param('out', '', 'JSON-lines file to write (required)'),
    Param('recognizers', ['dmp', 'hmm'], 'recognizer node names whose ~/recognition to record'),
    Param('letter_topic', '/recognized_letter', 'label topic of the primary recognizer'),
)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__('recognition_recorder')
        self.p = declare_all(self, PARAMS)
        if not self.p['out']:
            raise FileNotFoundError('parameter out (the JSON-lines file) is required')
        self.fh = open(self.p['out'], 'a', encoding='utf-8')
        self.create_subscription(PathMsg, 'motion/segment', self.on_segment, qos.SEGMENT)
        for name in self.p['recognizers']:
            self.create_subscription(Recognition, f'{name}_recognizer/recognition',
                                     lambda m, n=name: self.on_recognition(n, m), qos.RECOGNITION)
        self.create_subscription(String, self.p['letter_topic'], self.on_letter, qos.STATE)
        self.write({'kind': 'ready'})
        self.get_logger().info(f'recording to {self.p["out"]}; ready')

    def write(self, rec: dict) -> None:
        rec['recv'] = time.time()
        self.fh.write(json.dumps(rec) + '\n')
        self.fh.flush()

    def on_segment(self, msg: PathMsg) -> None:
        if not msg.poses:
            self.write({'kind': 'segment', 'n': 0})
            return
        self.write({'kind': 'segment', 'start': stamp_to_s(msg.poses[0].header.stamp),
                    'end': stamp_to_s(msg.poses[-1].header.stamp), 'n': len(msg.poses)})

    def on_recognition(self, name: str, msg: Recognition) -> None:
        self.write({'kind': 'recognition', 'recognizer': msg.recognizer or name, 'label': msg.label,
                    'confidence': msg.confidence, 'partial': msg.partial,
                    'start': stamp_to_s(msg.movement_start), 'end': stamp_to_s(msg.movement_end),
                    'processing_ms': 1000.0 * (msg.processing_time.sec + 1e-9 * msg.processing_time.nanosec)})

    def on_letter(self, msg: String) -> None:
        self.write({'kind': 'letter', 'label': msg.data})

    def close(self) -> None:
        self.fh.close()


def main(argv: list[str] | None = None) -> int:
    return run_node(RecorderNode, 'recognition_recorder', argv)


if __name__ == '__main__':
    sys.exit(main())
