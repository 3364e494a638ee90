"""One movement in progress, recognized online (ROS-free): hand points in one by one, partial read-outs, a final.

:class:`OnlineMovement` is what a recognizer node keeps per body: it takes the hand points of the
movement in progress as they arrive, finds where the letter begins (:func:`letter_start`), feeds the
points from there on into the recognizer's incremental state (:meth:`Recognizer.online_stream`) and
answers a partial Recognition from that state at any time; the final Recognition of the whole movement is
the ordinary offline :meth:`Recognizer.recognize`, so the final labels of a running graph are those of
``movrec evaluate``. A recognizer with incremental early recognition (the default HMM) pays per new point
(microseconds) and reads out in microseconds; the others buffer the points and recognize the prefix at
read-out time (:class:`BufferedStream`, the DMP's prefix templates: well under a millisecond).

Where the letter begins: the motion detector's state goes active when the filtered hand speed crosses its
threshold, typically 0.2 s before the letter: the end of the arm's rise towards the
letter's first point is still in the writing plane. The final segment's start is
snapped to the velocity minimum between rise and letter (the detector's boundary
refinement); a partial recognition must do the same with what it has seen so far,
or the beginning it compares with the beginnings of training letters carries a hook
of the approach. Measured offline on the hand points the graph published for the 120
letters of ``bags/lasa_demo`` (``movrec replay-eval``): the DMP's accuracy with half of
a letter seen is 38 % from the first active sample, 65 % from :func:`letter_start`
(60 % from the tag's exact start). The defaults were chosen by the start error against
the tags (median 0, mean absolute 45 ms), not by accuracy.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Protocol

import numpy as np

from .trajectory import TrajectoryError, window_speed

if TYPE_CHECKING:  # annotations only: the recognizer base imports this module (its fallback stream)
    from .recognizer import Recognition, Recognizer


def letter_start(t: np.ndarray, x: np.ndarray, search_s: float = 0.3, window_s: float = 0.2,
                 slack_mps: float = 0.01) -> int:
    """Index of the latest instant, within ``search_s`` of the first sample, about as slow as the slowest one.

    Speed: 3-D, a centred ``window_s`` average (as the detector's refinement); only instants whose whole window
    has been seen count. "About": within ``slack_mps`` of the minimum, so a hand at rest before the stroke gives
    the instant just before it moves. 0 when too little has been seen.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if search_s <= 0 or len(t) < 4:
        return 0
    speed = window_speed(t, x, window_s, undefined=np.inf)
    seen = t + window_s / 2 <= t[-1]
    cand = np.nonzero((t <= t[0] + search_s) & seen & np.isfinite(speed))[0]
    if not cand.size:
        return 0
    slow = cand[speed[cand] <= speed[cand].min() + slack_mps]
    return int(slow[-1])


class PartialStream(Protocol):
    """A recognizer's state for one movement in progress (:meth:`Recognizer.online_stream`)."""

    def add(self, t: float, p: np.ndarray) -> None:
        """One more point (time in seconds, strictly increasing; the recognizer's ``n_dims`` coordinates)."""

    def scores(self) -> np.ndarray | None:
        """Class scores of the part seen so far (sum 1), or None while too little is known."""


class BufferedStream:
    """The fallback: keep the points, recognize the prefix (``recognize(partial=True)``) at read-out time."""

    def __init__(self, recognizer: Recognizer):
        self.recognizer = recognizer
        self._t: list[float] = []
        self._x: list[np.ndarray] = []

    def add(self, t: float, p: np.ndarray) -> None:
        self._t.append(float(t))
        self._x.append(np.asarray(p, dtype=float))

    def scores(self) -> np.ndarray | None:
        if len(self._t) < 3:
            return None
        try:
            return self.recognizer.recognize(np.asarray(self._t), np.asarray(self._x), partial=True).scores
        except TrajectoryError:
            return None


class OnlineMovement:
    """One body's movement in progress: points in with :meth:`add`, :meth:`partial` read-outs, :meth:`final`.

    ``trim_s`` > 0: the partials start where the letter does (:func:`letter_start` within ``trim_s`` of
    the first point); points before that decision are only buffered (the decision is final after
    ``trim_s`` + 0.1 s of movement). A partial needs ``min_points`` points and ``min_duration_s`` of
    movement from the letter's start. Adding a point costs what the recognizer's stream costs per point;
    a read-out does not depend on how long the movement is for an incremental stream.
    """

    def __init__(self, recognizer: Recognizer, trim_s: float = 0.0, min_points: int = 3,
                 min_duration_s: float = 0.0):
        self.recognizer = recognizer
        self.dims = int(recognizer.n_dims or 2)
        self.trim_s = float(trim_s)
        self.min_points = int(min_points)
        self.min_duration_s = float(min_duration_s)
        self._t: list[float] = []
        self._x: list[np.ndarray] = []
        self._start: int | None = None if self.trim_s > 0 else 0
        self._fed = 0
        self.stream: PartialStream = recognizer.online_stream()

    @property
    def n_points(self) -> int:
        return len(self._t)

    @property
    def letter_start_time(self) -> float | None:
        """Time of the first point the partials use (None until decided)."""
        return None if self._start is None else self._t[self._start]

    def add(self, t: float, p) -> None:
        """One hand point; raises ValueError for a non-finite point or a time not after the previous one."""
        t = float(t)
        p = np.asarray(p, dtype=float).reshape(-1)  # all coordinates for the letter's start (3-D hand speed)
        if not (math.isfinite(t) and np.all(np.isfinite(p))):
            raise ValueError('non-finite hand point')
        if self._t and t <= self._t[-1]:
            raise ValueError(f'{t:.3f} s after {self._t[-1]:.3f} s')
        self._t.append(t)
        self._x.append(p)
        if self._start is None and t >= self._t[0] + self.trim_s + 0.1:
            self._start = letter_start(np.asarray(self._t), np.asarray(self._x), self.trim_s)
            self._fed = self._start
        if self._start is not None:
            while self._fed < len(self._t):
                self.stream.add(self._t[self._fed], self._x[self._fed][: self.dims])
                self._fed += 1

    def ready(self) -> bool:
        """Enough of the letter seen for a partial read-out."""
        if self._start is None:
            return False
        return (len(self._t) - self._start >= self.min_points
                and self._t[-1] - self._t[self._start] >= self.min_duration_s)

    def partial(self) -> Recognition | None:
        """The partial Recognition of what has been seen (None when not :meth:`ready`)."""
        if not self.ready():
            return None
        started = time.perf_counter()
        scores = self.stream.scores()
        if scores is None:
            return None
        return self.recognizer.decide(scores, time.perf_counter() - started)

    def final(self, t: np.ndarray | None = None, x: np.ndarray | None = None) -> Recognition:
        """The whole movement recognized offline (``t``, ``x``: the detector's segment; default: the points added)."""
        if t is None:
            t, x = np.asarray(self._t), np.asarray(self._x)
        return self.recognizer.recognize(np.asarray(t, dtype=float), np.asarray(x, dtype=float)[:, : self.dims])
