"""``/diagnostics`` for the graph's nodes: one DiagnosticStatus per node, once a second, as diagnostic_updater does.

Each status (name: the node's fully qualified name without the leading slash;
hardware_id: the camera, if any) carries the input rate of every input
(messages per second of wall time over the last period), the lag (node clock
at receipt minus the sensor stamp of the newest input: sim time when replaying,
wall time live; the age of the newest input is ``last input age (s)``), the
stamps seen in the future or late, dropped frames of streaming inputs, the
bad-input counts of the node's :class:`~movement_ros.faults.FaultLog` and
whatever the node adds (``extra``). The level is judged afresh each period by
:class:`movement_common.stream_health.StreamHealth` (see there): STALE when a
streaming input fell silent, WARN for bad inputs, lag, future stamps or dropped
frames of this period, else OK; so a level clears when its cause does. The
timer runs on the steady clock, so diagnostics go out also before a replay's
``/clock`` starts and after the input stopped.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from movement_common.stream_health import InputHealth, StreamHealth

from . import qos
from .faults import FaultLog

#: diagnostic_msgs levels are bytes in rclpy.
LEVEL_BYTES = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR,
               3: DiagnosticStatus.STALE}


def sensor_input(name: str, stale_after_s: float = 5.0) -> InputHealth:
    """A camera's stream: STALE after ``stale_after_s`` of silence, lag and dropped frames judged."""
    return InputHealth(name, stale_after_s=stale_after_s, count_gaps=True)


def event_input(name: str) -> InputHealth:
    """Messages that come per movement, stamped with its end (segments, recognitions): rate and count only."""
    return InputHealth(name, max_lag_s=None)


class NodeDiagnostics:
    def __init__(self, node, faults: FaultLog, inputs: Sequence[str | InputHealth], hardware_id: str = '',
                 extra: Callable[[], dict[str, object]] | None = None, period_s: float = 1.0,
                 max_lag_s: float = 1.0, max_future_s: float = 1.0):
        self.node = node
        self.faults = faults
        self.hardware_id = hardware_id
        self.extra = extra
        specs = [i if isinstance(i, InputHealth) else InputHealth(i, max_lag_s=max_lag_s) for i in inputs]
        self.health = StreamHealth(specs, time.monotonic(), max_future_s=max_future_s)
        self._faults_seen = 0
        self.last = DiagnosticStatus()
        self.pub = node.create_publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def input(self, name: str, stamp_s: float | None = None, stream: str = '') -> None:
        """Count one message on input ``name``; ``stamp_s`` (its sensor time) is judged against the node clock,
        ``stream`` (a camera's frame id) keeps the dropped-frame count of each camera apart."""
        self.health.seen(name, time.monotonic(), self.node.get_clock().now().nanoseconds * 1e-9, stamp_s, stream)

    @property
    def last_lag_s(self) -> float | None:
        return self.health.last_lag_s

    def status(self) -> DiagnosticStatus:
        now = time.monotonic()
        total = sum(self.faults.counts.values())
        level, causes, values = self.health.judge(now, total - self._faults_seen)
        self._faults_seen = total
        lag = self.health.last_lag_s
        if lag is not None:
            values['lag (s)'] = f'{lag:.3f}'
        last = self.health.last_wall
        if last is not None:
            values['last input age (s)'] = f'{now - last:.1f}'
        values['bad inputs'] = total
        for kind, n in sorted(self.faults.counts.items()):
            values[f'bad input: {kind}'] = n
        if self.extra is not None:
            values.update(self.extra())
        st = DiagnosticStatus(level=LEVEL_BYTES[level], name=self.node.get_fully_qualified_name().lstrip('/'),
                              message='; '.join(causes) or 'ok', hardware_id=self.hardware_id)
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        self.last = st
        return st

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self.pub.publish(msg)
