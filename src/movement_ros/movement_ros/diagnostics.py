"""``/diagnostics`` for the graph's nodes: one DiagnosticStatus per node, once a second, as diagnostic_updater does.

Each status (name: the node's fully qualified name without the leading slash;
hardware_id: the camera, if any) carries the input rate of every input
(messages per second of wall time over the last period), the lag (node clock
at receipt minus the sensor stamp of the newest input: sim time when replaying,
wall time live; the age of the newest input is ``last input age (s)``), the
bad-input counts of the node's :class:`~movement_ros.faults.FaultLog` and
whatever the node adds (``extra``). Level: WARN when bad inputs arrived in the
last period or the lag exceeds ``max_lag_s``, else OK. The timer runs on the
steady clock, so diagnostics go out also before a replay's ``/clock`` starts.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from . import qos
from .faults import FaultLog


class NodeDiagnostics:
    def __init__(self, node, faults: FaultLog, inputs: tuple[str, ...], hardware_id: str = '',
                 extra: Callable[[], dict[str, object]] | None = None, period_s: float = 1.0,
                 max_lag_s: float = 1.0):
        self.node = node
        self.faults = faults
        self.hardware_id = hardware_id
        self.extra = extra
        self.max_lag_s = max_lag_s
        self.counts = {name: 0 for name in inputs}
        self._counted = dict(self.counts)
        self._faults_seen = 0
        self._since = time.monotonic()
        self.last_lag_s: float | None = None
        self.last_input: float | None = None
        self.pub = node.create_publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def input(self, name: str, stamp_s: float | None = None) -> None:
        """Count one message on input ``name``; ``stamp_s`` (its sensor time) feeds the lag."""
        self.counts[name] = self.counts.get(name, 0) + 1
        self.last_input = time.monotonic()
        if stamp_s is not None:
            self.last_lag_s = self.node.get_clock().now().nanoseconds * 1e-9 - stamp_s

    def status(self) -> DiagnosticStatus:
        now = time.monotonic()
        span = max(1e-6, now - self._since)
        values: dict[str, object] = {}
        for name, n in self.counts.items():
            values[f'{name} rate (Hz)'] = f'{(n - self._counted.get(name, 0)) / span:.1f}'
            values[f'{name} messages'] = n
        self._counted, self._since = dict(self.counts), now
        lag = self.last_lag_s
        if lag is not None:
            values['lag (s)'] = f'{lag:.3f}'
        if self.last_input is not None:
            values['last input age (s)'] = f'{now - self.last_input:.1f}'
        total = sum(self.faults.counts.values())
        values['bad inputs'] = total
        for kind, n in sorted(self.faults.counts.items()):
            values[f'bad input: {kind}'] = n
        if self.extra is not None:
            values.update(self.extra())
        new_faults = total - self._faults_seen
        self._faults_seen = total
        problems = []
        if new_faults:
            problems.append(f'{new_faults} bad inputs in the last {span:.0f} s')
        if lag is not None and lag > self.max_lag_s:
            problems.append(f'lag {lag:.2f} s')
        st = DiagnosticStatus(level=DiagnosticStatus.WARN if problems else DiagnosticStatus.OK,
                              name=self.node.get_fully_qualified_name().lstrip('/'),
                              message='; '.join(problems) or 'ok', hardware_id=self.hardware_id)
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return st

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self.pub.publish(msg)
