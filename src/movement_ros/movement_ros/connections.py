"""Say once when a node's inputs are connected, so a replay starts only when nothing would be lost.

DDS matches a new subscription with its publishers some time after both exist
(tens of ms on an idle machine, seconds on a loaded one). A volatile topic
drops what is published before the match, so a bag replay started too early
loses the first movement's ``motion/active`` edge and hand points. Each node
that must not miss the start logs :data:`CONNECTED_MARK` once every watched
subscription has a matched publisher, and turns its ``~/ready`` true.

Every node started by :mod:`movement_ros.runner` has ``~/ready`` (std_msgs/Bool, latched): false while it
starts, true once it can work (a node with an :class:`InputWatch`: once its inputs are connected).
``movrec launch`` (:class:`ReadyWatch`) and the tests wait for these topics before they start the skeleton
source, never for log lines; under ``ros2 launch`` the source waits for the recognizers' ``~/ready`` itself.
Nothing waits inside the node: it works as before when a publisher comes late.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence

CONNECTED_MARK = 'inputs connected'


READY_TOPIC = 'ready'


class ReadyFlag:
    """A node's ``~/ready``: latched std_msgs/Bool, false from creation until :meth:`set` (True)."""

    def __init__(self, node):
        from std_msgs.msg import Bool

        from . import qos

        self._bool = Bool
        self.value = False
        self.pub = node.create_publisher(Bool, f'~/{READY_TOPIC}', qos.LATCHED)
        self.pub.publish(Bool(data=False))

    def set(self, value: bool = True) -> None:
        self.value = bool(value)
        self.pub.publish(self._bool(data=self.value))


def ensure_ready_flag(node) -> ReadyFlag:
    """The node's :class:`ReadyFlag` (attribute ``ready_flag``); a node that made none gets one that is true now:
    built is ready (the runner calls this once the node is constructed)."""
    flag = getattr(node, 'ready_flag', None)
    if flag is None:
        flag = node.ready_flag = ReadyFlag(node)
        flag.set(True)
    return flag


class ReadyWatch:
    """Follow the ``~/ready`` topics of named nodes from outside (the launcher, tests), on a private context.

    ``env`` gives the domain (``ROS_DOMAIN_ID``); the discovery range, RMW and log directory are read by rcl
    from this process's environment, so they are set there from ``env`` when missing or different (the
    launcher's children get the same values; the log directory only when none is set). Spin with :meth:`poll`
    from the thread that owns the watch."""

    def __init__(self, env: dict[str, str], names: Sequence[str] = ()):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
            if env.get(key) and os.environ.get(key) != env[key]:
                os.environ[key] = env[key]
        if env.get('ROS_LOG_DIR') and not os.environ.get('ROS_LOG_DIR'):
            os.environ['ROS_LOG_DIR'] = env['ROS_LOG_DIR']  # rclpy's logging starts once per process
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=int(env.get('ROS_DOMAIN_ID') or 0))
        self.node = rclpy.create_node(f'ready_watch_{os.getpid()}_{id(self) & 0xffff:x}', context=self.context,
                                      enable_rosout=False, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.values: dict[str, bool] = {}
        self._subs: dict[str, object] = {}
        for name in names:
            self.watch(name)

    def watch(self, name: str) -> None:
        """Follow ``/<name>/ready`` (a node name, or a namespaced ``ns/node``)."""
        from std_msgs.msg import Bool

        from . import qos

        if name in self._subs:
            return
        self.values.setdefault(name, False)
        topic = '/' + name.strip('/') + '/' + READY_TOPIC

        def on_ready(msg, n=name) -> None:
            self.values[n] = bool(msg.data)

        self._subs[name] = self.node.create_subscription(Bool, topic, on_ready, qos.LATCHED)

    def is_ready(self, name: str) -> bool:
        return self.values.get(name, False)

    def poll(self, timeout_s: float = 0.05) -> None:
        """Handle what arrived, waiting at most ``timeout_s`` for the first message."""
        self.executor.spin_once(timeout_sec=timeout_s)
        while True:  # drain the rest without waiting
            before = dict(self.values)
            self.executor.spin_once(timeout_sec=0.0)
            if self.values == before:
                break

    def wait(self, names: Sequence[str], timeout_s: float) -> list[str]:
        """Wait until every named node is ready; the names still not ready when ``timeout_s`` ran out."""
        for name in names:
            self.watch(name)
        deadline = time.monotonic() + timeout_s
        while True:
            late = [n for n in names if not self.is_ready(n)]
            if not late or time.monotonic() >= deadline:
                return late
            self.poll(min(0.1, max(0.0, deadline - time.monotonic())))

    def close(self) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)

    def __enter__(self) -> ReadyWatch:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InputWatch:
    """Poll the matched-publisher count of some subscriptions on a steady timer (ROS time may not run yet:
    with ``use_sim_time`` it starts with the replay's ``/clock``) until all have one."""

    def __init__(self, node, subscriptions: Sequence, period_s: float = 0.05, warn_after_s: float = 10.0,
                 on_connected: Callable[[], None] | None = None):
        from rclpy.clock import Clock, ClockType

        self.node = node
        self.on_connected = on_connected
        self.subscriptions = list(subscriptions)
        self.connected = not self.subscriptions
        self._since = time.monotonic()
        self._warn_after_s = warn_after_s
        self._warned = False
        self._timer = None
        if self.connected:
            self._announce()
        else:
            self._timer = node.create_timer(period_s, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def unmatched(self) -> list[str]:
        return [s.topic_name for s in self.subscriptions if s.get_publisher_count() < 1]

    def check(self) -> bool:
        if self.connected:
            return True
        missing = self.unmatched()
        if not missing:
            self.connected = True
            self._timer.cancel()
            self.node.destroy_timer(self._timer)
            self._announce()
        elif not self._warned and time.monotonic() - self._since > self._warn_after_s:
            self._warned = True
            self.node.get_logger().info(f'still no publisher on {", ".join(missing)}')
        return self.connected

    def _announce(self) -> None:
        topics = ', '.join(s.topic_name for s in self.subscriptions) or 'none watched'
        self.node.get_logger().info(f'{CONNECTED_MARK}: {topics}')
        if self.on_connected is not None:
            self.on_connected()
