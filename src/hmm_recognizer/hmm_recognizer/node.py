"""hmm_recognizer_node: the shared recognizer node (movement_ros.recognizer_node) with the HMM recognizer."""

from __future__ import annotations

import sys

from movement_ros.recognizer_node import main as recognizer_main


def main(argv: list[str] | None = None) -> int:
    return recognizer_main('hmm', 'hmm_recognizer.recognizer:HmmRecognizer', argv)


if __name__ == '__main__':
    sys.exit(main())
