"""Run one node per process the same way everywhere: init, spin in the main thread, clean exit codes.

Exit codes: 0 on a normal end (Ctrl-C, SIGTERM, or the node asked to stop),
:data:`START_FAILURE` (78, ``EX_CONFIG`` of sysexits.h) when the node could not start (missing/corrupt model
file, out-of-range parameter): one clear ``[FATAL]`` line, never a traceback. A supervisor tells the two kinds of
death apart by it: a restart repeats a configuration error (the launch file's exit handler ends the launch on
78), while a crash or a kill later on (1, a signal) is worth a respawn.

Executor (parameter ``executor`` of every node, read-only): ``events``, rclpy's C++ ``EventsExecutor``, or
``single``, the pure-Python ``SingleThreadedExecutor``. Measured on the demo at rate 10 (300 frames/s
through the whole graph), the Python executor's wait-set rebuilding was 20-80 % of each node's CPU
(docs/scale.md). The events executor runs callbacks in arrival order, so a recognizer that falls behind
would make a movement's segment wait behind every hand sample queued before it; the Python executor takes
one message per subscription per turn, segments first. So the recognizers default to ``single`` (the
final first) and every other node to ``events``. The events executor is spun with ``spin_once`` in a loop:
its ``spin()`` fired no timers here (rclpy 9.1.2) and ignored SIGTERM. After start-up the objects made so far (the
models, the modules) are frozen out of the garbage collector (``gc.freeze``), so collections do not walk
them between messages.
"""

from __future__ import annotations

import faulthandler
import gc
import signal
import sys
from collections.abc import Callable

from movement_common.model_io import ModelFileError

from .connections import ensure_ready_flag
from .params import Param, ParameterRangeError, declare_all

EXECUTORS = ('events', 'single')
#: Exit status of a node that cannot start (a configuration error): EX_CONFIG.
START_FAILURE = 78
#: Longest wait of one spin step: how soon a shutdown (Ctrl-C, SIGTERM) is noticed when nothing arrives.
SPIN_STEP_S = 0.5
#: A teardown still running after this long dumps every thread's stack to stderr (before the launcher's SIGKILL).
TEARDOWN_DUMP_S = 4.0

#: Errors that stop a node at start with one message.
START_ERRORS: tuple[type[BaseException], ...] = (ModelFileError, ParameterRangeError, FileNotFoundError)


class StopNode(Exception):
    """Raised from a callback to end the node's spin normally (e.g. the replay is over)."""


def spin(executor) -> None:
    """Spin until shutdown, in steps (the events executor's own ``spin()`` fires no timers here)."""
    import rclpy

    while rclpy.ok():
        executor.spin_once(timeout_sec=SPIN_STEP_S)


def executor_param(default: str) -> Param:
    return Param('executor', default, 'events (rclpy\'s C++ EventsExecutor: less CPU per message, callbacks in '
                 'arrival order) or single (the Python SingleThreadedExecutor: one message per input per turn)',
                 choices=EXECUTORS)


class _Stop:
    """Whether a stop signal came: SIGINT/SIGTERM raise KeyboardInterrupt in the main thread, but one that lands
    while rclpy's C++ builds a message (``take_message``) comes out of the spin as a RuntimeError instead
    (pybind11: "Unable to convert call argument"); after a stop signal that is still the stop, not a crash."""

    requested = False


def _interrupt(signum, frame) -> None:
    _Stop.requested = True
    raise KeyboardInterrupt


def stopping(exc: BaseException) -> bool:
    """``exc``, out of the spin, is how the stop signal surfaced (not a failure of the node)."""
    return isinstance(exc, KeyboardInterrupt) or _Stop.requested


def run_node(make_node: Callable[[], object], name: str, argv: list[str] | None = None,
             run: Callable[[object, object], None] | None = None, executor: str = 'events') -> int:
    """Create the node with ``make_node`` and spin it (or ``run(node, executor)``) until done; return the exit code.

    ``executor``: the default of the node's ``executor`` parameter."""
    one = None if run is None else (lambda nodes, spinner: run(nodes[0], spinner))
    return run_nodes(lambda: [make_node()], name, argv, executor, run=one)


def run_nodes(make_nodes: Callable[[], list], name: str, argv: list[str] | None = None, executor: str = 'events',
              run: Callable[[list, object], None] | None = None) -> int:
    """Several nodes in one process on one executor (as a component container does in C++), else as
    :func:`run_node`: one DDS participant and one wake-up serve them all, which is what a machine with many
    low-rate inputs (a house's cameras) runs out of first. The first node's ``executor`` parameter decides."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    extra_errors: tuple[type[BaseException], ...] = ()
    try:
        from movement_common.bags import BagError
        from movement_common.house import HouseError
        extra_errors = (BagError, HouseError)
    except ImportError:
        pass
    from rclpy.signals import SignalHandlerOptions

    # Our own Ctrl-C and SIGTERM (KeyboardInterrupt in the main thread, seen between spin steps), not rclpy's:
    # its handler shuts the context down at once, and the nodes destroyed after that hung once in rcl's node fini.
    rclpy.init(args=sys.argv if argv is None else argv, signal_handler_options=SignalHandlerOptions.NO)
    _Stop.requested = False
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    nodes: list = []
    spinner = None
    code = 0
    try:
        try:
            nodes = list(make_nodes())
        except (*START_ERRORS, *extra_errors) as exc:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {exc}')
            return START_FAILURE
        try:
            kinds = [declare_all(node, (executor_param(executor),))['executor'] for node in nodes]
        except ParameterRangeError as exc:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {exc}')
            return START_FAILURE
        if kinds and kinds[0] == 'events':
            from rclpy.experimental import EventsExecutor

            spinner = EventsExecutor()
        else:
            spinner = SingleThreadedExecutor()
        for node in nodes:
            ensure_ready_flag(node)  # ~/ready (latched): what launchers and tests wait for
            spinner.add_node(node)
        gc.collect()
        gc.freeze()  # the models and modules loaded at start-up are never garbage: collections skip them
        try:
            if run is None:
                spin(spinner)
            else:
                run(nodes, spinner)
        except StopNode:
            pass
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception as exc:
            if not stopping(exc):
                raise
            rclpy.logging.get_logger(name).debug(f'stop signal inside rclpy: {exc}')
    finally:
        # A second Ctrl-C (a shell, or a supervisor signalling the whole process group) must not interrupt the
        # closing summary: the node is stopping anyway.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        # If the teardown ever hangs, the stacks of every thread go to stderr (the launcher's log) before the
        # launcher's SIGKILL (5 s after its SIGINT), so the hang can be diagnosed.
        faulthandler.dump_traceback_later(TEARDOWN_DUMP_S, exit=False)
        if spinner is not None:
            # The executor lets go of the nodes first (rclpy's order: executor, nodes, context); before, the
            # nodes were destroyed while the events executor still had their timers and subscription callbacks.
            # Not the whole story of the exit hang: the dump above caught one (dmp_recognizer, 'single'
            # executor, a loaded machine) in Node.destroy_node -> destroy_when_not_in_use (rcl/rmw node fini),
            # after rclpy's own SIGINT handler had already shut the context down; hence rclpy.init above without
            # rclpy's signal handlers: the nodes are destroyed while the context is still valid.
            spinner.shutdown(timeout_sec=SPIN_STEP_S * 4)
        for node in nodes:
            close = getattr(node, 'close', None)
            if close is not None:
                try:
                    close()
                except Exception as exc:  # a failing summary must not turn a clean stop into a crash
                    print(f'[{node.get_name()}] error while closing: {exc}', file=sys.stderr)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        del spinner
    return code
