"""letter_listener: the smallest robot-side consumer of the graph, an example to copy.

Subscribes to ``recognized_letter`` (std_msgs/String; relative, so ``-r __ns:=/house`` or
``-r recognized_letter:=...`` point it elsewhere) with the publisher's QoS (reliable, volatile: a
listener that starts late gets no old letters) and logs each letter. A typed consumer that must
know who wrote it and when subscribes to ``<recognizer>/recognition`` (movement_interfaces/Recognition:
camera, body_id, movement stamps, confidence) instead.
"""

from __future__ import annotations

import sys

from rclpy.node import Node
from std_msgs.msg import String

from . import qos
from .runner import run_node


class LetterListener(Node):
    def __init__(self) -> None:
        super().__init__('letter_listener')
        self.create_subscription(String, 'recognized_letter', self.on_letter, qos.LETTER)

    def on_letter(self, msg: String) -> None:
        if msg.data != 'unknown':  # a rejected movement: nothing to act on
            self.get_logger().info(f'letter {msg.data}')


def main(argv: list[str] | None = None) -> int:
    return run_node(LetterListener, 'letter_listener', argv)


if __name__ == '__main__':
    sys.exit(main())
