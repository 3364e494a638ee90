"""Health of a node's input streams, judged afresh every period: what ``/diagnostics`` says and at which level.

ROS-free (``movement_ros.diagnostics`` publishes it). Every level follows a cause that is still there, so it
clears when the cause clears: a WARN for a lag counts only the messages of the last period (a lag that was
seen once and never again is no reason to warn forever), a burst of bad inputs warns for the period it came
in. Causes, per input:

- **stale** (STALE): a streaming input (``stale_after_s`` set: a camera's skeletons) had no message for that long,
  or never had one since the node started;
- **lag** (WARN): a message of the period arrived more than ``max_lag_s`` after its stamp (node clock at
  receipt minus stamp: a slow graph, a sensor clock behind);
- **future stamps** (WARN): a stamp more than ``max_future_s`` ahead of the node clock (a sensor clock ahead,
  a wrong time base such as an hour's offset): the lag is then negative and would look fine;
- **dropped frames** (WARN): gaps in a stream's stamps (per ``frame_id``, a camera) longer than 1.5 sensor
  periods and shorter than ``max_gap_s`` (longer is silence: nobody in view), counted as the frames the gap
  holds; the period is the median of the stream's last 64 stamp steps, so no parameter has to know the camera.

Stamps are not judged while the node clock is zero (sim time before the first ``/clock``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


class GapCounter:
    """Frames missing from one periodic stream, from its stamps alone."""

    def __init__(self, max_gap_s: float = 1.0, history: int = 64):
        self.max_gap_s = max_gap_s
        self.steps: deque[float] = deque(maxlen=history)
        self.last: float | None = None
        self.dropped = 0

    @property
    def period_s(self) -> float | None:
        """Median step between distinct stamps; None until 8 steps were seen."""
        if len(self.steps) < 8:
            return None
        s = sorted(self.steps)
        return s[len(s) // 2]

    def add(self, stamp_s: float) -> int:
        """Take one stamp; return how many frames the gap before it holds (0 for the next frame)."""
        last = self.last
        if last is not None and stamp_s < last - self.max_gap_s:
            last = None  # the stamps jumped back (a looping bag, a corrected clock): a new time base
        self.last = stamp_s if last is None else max(last, stamp_s)
        if last is None or stamp_s <= last:
            return 0  # the first, another body of the same frame, or out of order (counted elsewhere)
        step = stamp_s - last
        period = self.period_s
        if step <= self.max_gap_s:
            self.steps.append(step)
        if period is None or step <= 1.5 * period or step > self.max_gap_s:
            return 0
        lost = max(0, round(step / period) - 1)
        self.dropped += lost
        return lost


@dataclass
class InputHealth:
    """One input's counters; ``period_*`` fields cover the current period only."""

    name: str
    stale_after_s: float | None = None
    """A streaming input: STALE after this long without a message. None: an event input (segments, results)."""
    max_lag_s: float | None = 1.0
    """WARN above this lag; None: stamps that are not sensor time of arrival (a movement's end) are not judged."""
    count_gaps: bool = False
    messages: int = 0
    last_wall: float | None = None
    last_lag_s: float | None = None
    future: int = 0
    late: int = 0
    dropped: int = 0
    period_messages: int = 0
    period_max_lag_s: float | None = None
    period_future: int = 0
    period_max_ahead_s: float = 0.0
    period_late: int = 0
    period_dropped: int = 0
    gaps: dict[str, GapCounter] = field(default_factory=dict)


class StreamHealth:
    """The inputs of one node; :meth:`seen` per message, :meth:`judge` once a period."""

    def __init__(self, inputs: list[InputHealth], started: float, max_future_s: float = 1.0,
                 max_gap_s: float = 1.0):
        self.inputs = {i.name: i for i in inputs}
        self.started = started
        self.max_future_s = max_future_s
        self.max_gap_s = max_gap_s
        self.unchecked = 0
        self._since = started

    def seen(self, name: str, wall: float, clock_s: float, stamp_s: float | None = None, stream: str = '') -> None:
        """One message on input ``name`` at ``wall`` (monotonic), node clock ``clock_s``, sensor ``stamp_s``."""
        i = self.inputs.get(name)
        if i is None:
            i = self.inputs[name] = InputHealth(name)
        i.messages += 1
        i.period_messages += 1
        i.last_wall = wall
        if stamp_s is None or not math.isfinite(stamp_s):
            return
        if clock_s <= 0.0:
            self.unchecked += 1
            return
        if i.count_gaps:
            gaps = i.gaps.get(stream)
            if gaps is None:
                gaps = i.gaps[stream] = GapCounter(self.max_gap_s)
            lost = gaps.add(stamp_s)
            i.dropped += lost
            i.period_dropped += lost
        lag = clock_s - stamp_s
        if i.max_lag_s is None:
            return
        i.last_lag_s = lag
        if -lag > self.max_future_s:
            i.future += 1
            i.period_future += 1
            i.period_max_ahead_s = max(i.period_max_ahead_s, -lag)
            return
        i.period_max_lag_s = lag if i.period_max_lag_s is None else max(i.period_max_lag_s, lag)
        if lag > i.max_lag_s:
            i.late += 1
            i.period_late += 1

    def judge(self, wall: float, new_faults: int = 0) -> tuple[int, list[str], dict[str, object]]:
        """(level, causes, values) of the period that ends now; the next period starts from zero."""
        span = max(1e-6, wall - self._since)
        level, causes = OK, []
        values: dict[str, object] = {}
        if new_faults:
            level = WARN
            causes.append(f'{new_faults} bad inputs in the last {span:.0f} s')
        for i in self.inputs.values():
            values[f'{i.name} rate (Hz)'] = f'{i.period_messages / span:.1f}'
            values[f'{i.name} messages'] = i.messages
            silent = wall - (i.last_wall if i.last_wall is not None else self.started)
            if i.stale_after_s is not None and silent > i.stale_after_s:
                level = max(level, STALE)
                causes.append(f'no {i.name} for {silent:.0f} s' if i.last_wall is not None
                              else f'no {i.name} since the start ({silent:.0f} s)')
            if i.period_future:
                level = max(level, WARN)
                causes.append(f'{i.period_future} {i.name} stamps up to {i.period_max_ahead_s:.1f} s in the future')
            if i.period_late and i.period_max_lag_s is not None:
                level = max(level, WARN)
                causes.append(f'{i.name} lag {i.period_max_lag_s:.2f} s')
            if i.period_dropped:
                level = max(level, WARN)
                causes.append(f'{i.period_dropped} {i.name} frames dropped')
            if i.max_lag_s is not None:
                values[f'{i.name} future stamps'] = i.future
                values[f'{i.name} late stamps'] = i.late
            if i.count_gaps:
                values[f'{i.name} dropped frames'] = i.dropped
                periods = [g.period_s for g in i.gaps.values() if g.period_s is not None]
                if periods:
                    values[f'{i.name} sensor period (s)'] = f'{min(periods):.4f}'
            i.period_messages = i.period_future = i.period_late = i.period_dropped = 0
            i.period_max_lag_s, i.period_max_ahead_s = None, 0.0
        if self.unchecked:
            values['stamps not checked (clock at zero)'] = self.unchecked
        self._since = wall
        return level, causes, values

    @property
    def last_lag_s(self) -> float | None:
        """The newest lag of any input whose lag is judged (for ``lag (s)``)."""
        lags = [(i.last_wall, i.last_lag_s) for i in self.inputs.values()
                if i.last_lag_s is not None and i.last_wall is not None]
        return max(lags)[1] if lags else None

    @property
    def last_wall(self) -> float | None:
        walls = [i.last_wall for i in self.inputs.values() if i.last_wall is not None]
        return max(walls) if walls else None
