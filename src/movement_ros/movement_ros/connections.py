"""Say once when a node's inputs are connected, so a replay starts only when nothing would be lost.

DDS matches a new subscription with its publishers some time after both exist
(tens of ms on an idle machine, seconds on a loaded one). A volatile topic
drops what is published before the match, so a bag replay started too early
loses the first movement's ``motion/active`` edge and hand points. Each node
that must not miss the start logs :data:`CONNECTED_MARK` once every watched
subscription has a matched publisher; ``movrec launch`` waits for that line
before it starts the skeleton source; under ``ros2 launch`` the source waits
for the recognizers' ``~/ready`` (latched true, published by ``on_connected``).
Nothing waits inside the node: it works as before when a publisher comes late.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

CONNECTED_MARK = 'inputs connected'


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
