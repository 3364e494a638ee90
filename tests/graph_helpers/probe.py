"""A probe node of the test itself on its own context (the test's ROS_DOMAIN_ID, loopback), spun in this thread."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path


def node_env(tmp: Path) -> dict[str, str]:
    """The environment of a node the test starts: loopback discovery, the test's domain, logs under ``tmp``."""
    return dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', '57'), ROS_LOG_DIR=str(tmp / 'log'),
                PYTHONUNBUFFERED='1')


@contextmanager
def probe_node(name: str) -> Iterator[tuple[object, Callable[[Callable[[], bool], float], bool]]]:
    """(node, spin_until): ``spin_until(cond, seconds)`` spins the node until ``cond()`` or the time is up."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ.get('ROS_DOMAIN_ID', '57')))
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
