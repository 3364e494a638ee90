"""dmp_recognizer_node: the shared recognizer node (movement_ros.recognizer_node) with the DMP recognizer."""

from __future__ import annotations

import sys

from movement_ros.recognizer_node import main as recognizer_main


def main(argv: list[str] | None = None) -> int:
    return recognizer_main('dmp', 'dmp_recognizer.recognizer:DmpRecognizer', argv)


if __name__ == '__main__':
    sys.exit(main())
