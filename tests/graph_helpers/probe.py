"""A probe node of the test itself on its own context (the test's domain; the run's loopback discovery), spun in
this thread."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def probe_node(name: str, domain: int) -> Iterator[tuple[object, Callable[[Callable[[], bool], float], bool]]]:
    """(node, spin_until) in ROS ``domain`` (the test's ``ros_env``): ``spin_until(cond, seconds)`` spins the node
    until ``cond()`` or the time is up."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(domain))
    node = rclpy.create_node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)

    def spin_until(cond: Callable[[], bool], seconds: float) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not cond():
            executor.spin_once(timeout_sec=0.05)
        return cond()

    try:
        yield node, spin_until
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
