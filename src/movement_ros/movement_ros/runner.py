"""Run one node per process the same way everywhere: init, spin in the main thread, clean exit codes.

Exit codes: 0 on a normal end (Ctrl-C, SIGTERM, or the node asked to stop),
1 when the node could not start (missing/corrupt model file, out-of-range
parameter): one clear ``[FATAL]`` line, never a traceback.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

from movement_common.model_io import ModelFileError

from .params import ParameterRangeError

#: Errors that stop a node at start with one message.
START_ERRORS: tuple[type[BaseException], ...] = (ModelFileError, ParameterRangeError, FileNotFoundError)


class StopNode(Exception):
    """Raised from a callback to end the node's spin normally (e.g. the replay is over)."""


def run_node(make_node: Callable[[], object], name: str, argv: list[str] | None = None,
             run: Callable[[object, object], None] | None = None) -> int:
    """Create the node with ``make_node`` and spin it (or ``run(node, executor)``) until done; return the exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    extra_errors: tuple[type[BaseException], ...] = ()
    try:
        from movement_common.bags import BagError
        extra_errors = (BagError,)
    except ImportError:
        pass
    rclpy.init(args=sys.argv if argv is None else argv)
    node = None
    code = 0
    try:
        try:
            node = make_node()
        except (*START_ERRORS, *extra_errors) as exc:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {exc}')
            return 1
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            if run is None:
                executor.spin()
            else:
                run(node, executor)
        except StopNode:
            pass
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    finally:
        # A second Ctrl-C (``timeout`` forwards a signal to the child and then to its whole group) must not
        # interrupt the closing summary: the node is stopping anyway.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                try:
                    close()
                except Exception as exc:  # a failing summary must not turn a clean stop into a crash
                    print(f'[{name}] error while closing: {exc}', file=sys.stderr)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code
