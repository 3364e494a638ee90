"""Autotag motion detection (thesis chapter II) applied to one skeleton joint, as a streaming segmenter.

Autotag found actions in video from frame differences of pixels, a sliding
average filter over those differences and a threshold. Here the "pixels" are
one joint (the right hand): each frame gives a frame-to-frame velocity
``(p_k - p_{k-1}) / dt``; a sliding average over ``window_s`` of sensor time
filters it, and the magnitude of the average is compared with a threshold.
Averaging the velocity *vectors* (not their magnitudes) lets sensor jitter
cancel: a still hand that trembles by a few millimetres has a near-zero mean
velocity, while a stroke of a letter keeps its direction over the window.

Positions are expected in the person frame (:mod:`motion_detector.person_frame`):
letters are written in the air in a plane in front of the body, so

- **writing plane**: only the in-plane (x, y) velocity counts (``plane_only``), and a
  **virtual pen** (``pen_depth_m``, as air-writing systems do) is down only while the
  hand is that far in front of the shoulders: raising the arm to the letter and
  lowering it afterwards are not part of the letter;
- **automatic threshold**: ``noise_factor`` times the noise floor (a low percentile of
  the filtered signal while no movement is in progress, over ``noise_window_s``; with the pen down only
  frames slower than ``min_threshold`` count, faster ones are movement, not noise),
  never below ``min_threshold``; the fixed ``threshold`` is used until a floor is known;
- **hysteresis**: a movement starts above the threshold and ends below
  ``hysteresis`` times it;
- **boundary refinement**: strokes are delimited by velocity minima, so each boundary
  snaps to the slowest instant (3-D speed, centred ``refine_window_s`` average) within
  ``refine_s`` of it: the end of the arm's rise and the start of its lowering;
  ``lag_fraction`` of a window and ``pad_s`` can move boundaries further;
- **speed from displacement**: the filtered velocity is the displacement over the last ``window_s`` divided by
  its time base (at least ``window_s``), not a mean of frame-to-frame velocities: frames that arrive bunched
  (a driver that stalls and catches up, 4-8 ms apart) weigh by the time they span, so their jitter is no speed;
- **early end, revisions**: the end is published once the hand has been still for ``end_hold_s`` and the
  boundary refinement has its data (about 0.15-0.3 s after the hand stopped, or after the pen lifted), not
  after ``merge_gap_s``; if the hand moves on within ``merge_gap_s`` (pen down) the movement goes on, and its
  end is published again, extended, with ``revision`` + 1 (offline, :func:`detect_segments` keeps the last
  revision: the full merge). Lifting the pen for longer than a flicker ends a movement for good;
- **the running recognition** (:mod:`motion_detector.completion`, the node's ``completion_model``): once it holds
  the movement a whole letter (``complete_at``), a still hand ends it after ``complete_hold_s`` instead of
  ``end_hold_s``, and a hand that moves on without a pause (the arm lowered at once) ends it where it was slowest,
  before the pen lifts; a wrong judgement costs a revision, not a letter cut short;
- **minimum / maximum duration**: shorter movements are dropped, longer ones are cut;
- **untracked frames** (``None``) inside a movement are bridged by linear
  interpolation when the gap is at most ``max_bridge_s``; a movement with a longer
  gap, or more than ``max_missing_fraction`` missing frames, is dropped with its reason.

Defaults were tuned on synthesised recordings (``movement_synthesis.synth``): F1 1.0 of
segments against the tags at 0.3 s tolerance, boundaries within 0.2 s.

:class:`MotionSegmenter` is fed one frame at a time (the node);
:func:`detect_segments` runs it over a whole recording (the tag editor, offline evaluation).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from movement_common.trajectory import window_speed

if TYPE_CHECKING:
    from .completion import Completion

#: What a detector can follow (:attr:`DetectorConfig.signal`).
SIGNALS = ('hand', 'body')


@dataclass
class DetectorConfig:
    window_s: float = 0.3
    threshold: float = 0.08
    """Fixed threshold on the filtered speed (m/s); the start value when ``auto_threshold``."""
    auto_threshold: bool = True
    noise_factor: float = 4.0
    min_threshold: float = 0.05
    noise_window_s: float = 20.0
    hysteresis: float = 0.5
    min_duration_s: float = 0.5
    merge_gap_s: float = 1.0
    """A pause shorter than this does not end a movement for good: the movement is published as soon as the hand
    is still (``end_hold_s``) and re-published extended (``revision`` + 1) if the hand moves on within this time."""
    end_hold_s: float = 0.3
    """The hand must have been below the off threshold this long (and half ``refine_window_s``, so the refined
    end is final) before a movement's end is published."""
    lift_onset_m: float = 0.04
    """When the pen lifts, the movement's end is set back to the last instant the hand was within this of the
    movement's own writing depth (the median depth of its frames): where the arm's lowering began, so the lowering
    is not in the segment however far forward the letter was written; 0 = off. (0.02 m cut the slow last part of
    some letters: one DMP letter of 39 lost on a 13-room scene.) (Deciding the end at that onset,
    before the pen lifts, cut 2 of 40 letters of bags/house_everyday short even at 0.1 m behind the writing depth:
    a Kinect's depth noise is 1.5 cm per frame with 5 cm outliers, and writers' planes drift.)"""
    complete_at: float = 0.9
    """With a completion judge (:mod:`motion_detector.completion`: the running recognition), a movement at least
    this likely a whole letter has its end decided early: after ``complete_hold_s`` of stillness instead of
    ``end_hold_s``, or, while the hand moves on (the arm's lowering), at the slowest instant it left once the
    refined speed shows it leaving (``revision`` + 1 if the movement turns out to go on); 0 = never."""
    complete_leave_m: float = 0.05
    """A movement held complete whose hand moves on ends where it was slowest once the hand is this far from there
    (the mean of its last 3 frames)."""
    complete_hold_s: float = 0.1
    """The stillness that ends a movement the judge holds complete (``complete_at``)."""
    max_duration_s: float = 10.0
    pad_s: float = 0.0
    max_bridge_s: float = 0.6
    """A Kinect loses a hand for a few frames up to half a second (occlusion, fast strokes); the thesis's
    broken pen removes 5 % portions, ~0.25 s each of a letter and 0.5 s when two touch. At 0.35 s the
    graph dropped 20 of 120 broken-pen letters, at 0.6 s one."""
    max_missing_fraction: float = 0.3
    lag_fraction: float = 0.0
    """Boundaries move back by this fraction of ``window_s`` (the trailing average's lag is half a window)."""
    refine_s: float = 0.3
    """Snap each boundary to the slowest instant (3-D speed) within this distance of it; 0 = off."""
    refine_window_s: float = 0.3
    plane_only: bool = True
    """Measure displacement in the writing plane only (x, y of the person frame), not in depth."""
    pen_depth_m: float = 0.3
    """Virtual pen: the hand must be this far in front of the shoulders (person frame -z) to write; 0 = off."""
    pen_window_s: float = 0.1
    """The pen depth is averaged over this much time (short: the pen must lift as soon as the hand retracts)."""
    max_depth_ratio: float = 0.0
    """Frames whose filtered depth speed exceeds this times the in-plane speed are reaching, not writing; 0 = off."""
    max_threshold: float = 0.0
    """The automatic threshold never goes above this (m/s); 0 = no bound. A person who never keeps still (an
    actions recording: one action after the other) raises the noise floor with movement, not jitter."""
    split_penalty: float = 0.0
    """``body`` signal: split a movement where the kind of movement changes (walking, rising or sitting, arm work,
    posture; :mod:`motion_detector.changes`) when the split lowers the squared error of the kind stream by more
    than this ((m/s)^2 s); 0 = off."""
    near_pause_ratio: float = 0.0
    """``body`` signal: a stretch of at least ``near_pause_s`` in which the activity stays below this times the
    movement's own high activity (its 90th percentile) is a near pause, and the movement is cut there
    (:mod:`motion_detector.kinds`: people who step from one action to the next without keeping still); 0 = off."""
    near_pause_s: float = 1.2
    """How long the activity must stay low for a near pause (``near_pause_ratio``), s."""
    near_pause_active_s: float = 1.2
    """A near pause cuts only where each side holds at least this much time (s) of activity above the pause's
    level: an action on either side, not the raise or the lowering of an arm around slow writing."""
    near_pause_rest: float = 0.0
    """A near pause needs both forearms near rest: their raise (:func:`motion_detector.kinds.arm_raise`: 0 hanging,
    1 level, 2 up) at most this, so a held posture (hands together, at another person) is no pause; and a return
    to rest between arm actions is one after ``near_pause_rest_s``; 0 = off (the pause as the activity alone)."""
    near_pause_rest_s: float = 0.6
    """How long a return to rest between arm actions must last for a near pause (``near_pause_rest``), s."""
    signal: str = 'hand'
    """What moves: ``hand`` (the joint followed, the right hand: letters) or ``body`` (the largest movement of
    the hands, elbows, head and knees relative to the torso: actions, :mod:`motion_detector.actions`)."""

    def __post_init__(self) -> None:
        if self.window_s <= 0 or self.threshold <= 0 or not 0 < self.hysteresis <= 1:
            raise ValueError('window_s and threshold must be positive and hysteresis in (0, 1]')
        if self.min_duration_s > self.max_duration_s:
            raise ValueError('min_duration_s must not exceed max_duration_s')
        if self.signal not in SIGNALS:
            raise ValueError(f'signal must be one of {", ".join(SIGNALS)}, not {self.signal!r}')

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]


@dataclass
class Segment:
    """One detected movement: sample times and positions (gaps bridged), plus what was bridged."""

    t: np.ndarray
    x: np.ndarray
    n_bridged: int = 0
    cut: bool = False
    """True when the movement was cut at ``max_duration_s``."""
    decided: float = float('nan')
    """Sensor time of the frame at which this (revision of the) movement was published."""
    first_decided: float = float('nan')
    """Sensor time at which the movement's first revision was published."""

    @property
    def start(self) -> float:
        return float(self.t[0])

    @property
    def end(self) -> float:
        return float(self.t[-1])


@dataclass
class Event:
    kind: str
    """``start`` (a movement began), ``end`` (``segment`` holds it), ``drop`` (``reason`` says why), ``resume`` (a
    published movement goes on) or ``close`` (a published movement is over for good, unchanged)."""
    t: float
    segment: Segment | None = None
    reason: str = ''
    span: tuple[float, float] = field(default=(0.0, 0.0))
    revision: int = 0
    """``end``: 0 for the first publication of the movement, + 1 for each extended one."""
    final: bool = True
    """``end``: no further revision can follow (pen lifted, cut, or no merging)."""


#: Percentile of the idle signal taken as the noise floor.
NOISE_PERCENTILE = 20.0

IDLE, ACTIVE, ENDING, HOLDING, REFRACTORY = 'idle', 'active', 'ending', 'holding', 'refractory'
#: A continuation must move the end by this much to be published as a revision (less is the same movement).
MIN_EXTENSION_S = 0.1
UNCHANGED = 'the continuation changes nothing'
#: Frames averaged for where the hand is now when judging that it left a complete letter's end.
DEPARTURE_FRAMES = 3
#: Leaving a complete letter's end: the refined speed since at least this times the slowest (plus the off
#: threshold); the arm's lowering accelerates from rest, a stroke's shallow dip does not.
DEPARTURE_SPEEDUP = 2.0


class TimedValues:
    """(time, value) pairs in time order, appended at the end and dropped from the front, kept in arrays.

    The noise floor's window (``noise_window_s``, some 600 frames): a deque of pairs was turned into arrays and
    back at every idle block of :meth:`MotionSegmenter.advance_idle`, most of the time of a block that a
    movement ends soon after it began (the actions profile has many)."""

    def __init__(self, t: np.ndarray | None = None, v: np.ndarray | None = None) -> None:
        n = 0 if t is None else len(t)
        self._t, self._v = np.empty(max(64, 2 * n)), np.empty(max(64, 2 * n))
        if n:
            self._t[:n], self._v[:n] = t, v
        self._lo, self._hi = 0, n

    def __len__(self) -> int:
        return self._hi - self._lo

    def append(self, t: float, v: float) -> None:
        if self._hi == self._t.size:
            n = len(self)
            grown = TimedValues(self.times(), self.values())
            self._t, self._v, self._lo, self._hi = grown._t, grown._v, 0, n
        self._t[self._hi], self._v[self._hi] = t, v
        self._hi += 1

    def drop_before(self, t0: float) -> None:
        """Drop the pairs from the front whose time is before ``t0``."""
        self._lo += int(np.searchsorted(self._t[self._lo:self._hi], t0, side='left'))

    def times(self) -> np.ndarray:
        return self._t[self._lo:self._hi]

    def values(self) -> np.ndarray:
        return self._v[self._lo:self._hi]


class MotionSegmenter:
    """Streaming segmenter: :meth:`push` one frame, get the events it causes."""

    def __init__(self, config: DetectorConfig | None = None, completion: Completion | None = None):
        """``completion``: the running recognition's judge of the movement in progress (``complete_at``); None:
        the end waits for stillness (``end_hold_s``) or the pen's lift."""
        self.cfg = config or DetectorConfig()
        self.completion = completion
        self.reset()

    def reset(self) -> None:
        """Forget everything (used after a clock jump, e.g. a looping bag)."""
        self.state = IDLE
        self._hist_t: deque[float] = deque()
        self._hist_x: deque[np.ndarray | None] = deque()
        self._hist_f: deque[float] = deque()
        self._pts: deque[tuple[float, np.ndarray]] = deque()
        """Tracked frames since the last unbridgeable gap; the first is the reference ``window_s`` back."""
        self._pos: deque[tuple[float, float]] = deque()
        self._depth_sum = 0.0
        self._last_valid: tuple[float, np.ndarray] | None = None
        self._noise = TimedValues()
        self._noise_floor = None
        self._below_since = 0.0
        self._start = 0.0
        self._end = 0.0
        self.revision = -1
        """Revision of the movement's last publication; -1 while it has none."""
        self._published_end: float | None = None
        self._first_decided = float('nan')
        self._complete_since = np.inf
        """Sensor time at which the judge first held the movement in progress complete."""
        self._depths: list[float] = []
        """Depth (person frame -z) of each tracked frame of the movement in progress: its writing depth."""
        self._started = 0.0
        """Sensor time of the frame that started the movement."""
        self.filtered = 0.0
        self.ungated = 0.0
        self.pen_up = False
        self.last_t: float | None = None
        self._final_drop: tuple | None = None
        """(what a drop of :meth:`_segment` was decided from, the drop) once no later frame can change it."""

    # -- the signal ---------------------------------------------------------------------------
    @property
    def _noise_floor(self) -> float | None:
        """The noise floor (None before there is one); an idle block leaves it as the window it is the
        percentile of, computed when read: the next frame usually computes a floor of its own."""
        if self._floor_window is not None:
            self._floor = noise_percentile(self._floor_window)
            self._floor_window = None
        return self._floor

    @_noise_floor.setter
    def _noise_floor(self, floor: float | None) -> None:
        self._floor, self._floor_window = floor, None

    @property
    def on_threshold(self) -> float:
        if self.cfg.auto_threshold and self._noise_floor is not None:
            return self.auto_threshold_of(self._noise_floor)
        return self.cfg.threshold

    def auto_threshold_of(self, floor: float) -> float:
        """The automatic threshold for a noise floor: ``noise_factor`` times it, within the configured bounds."""
        on = max(self.cfg.min_threshold, self.cfg.noise_factor * floor)
        return min(on, self.cfg.max_threshold) if self.cfg.max_threshold > 0 else on

    @property
    def off_threshold(self) -> float:
        return self.cfg.hysteresis * self.on_threshold

    @property
    def in_movement(self) -> bool:
        return self.state in (ACTIVE, ENDING)

    def _update_filter(self, t: float, x: np.ndarray | None) -> None:
        w = self.cfg.window_s
        if x is not None:
            if self._last_valid is not None and t - self._last_valid[0] > self.cfg.max_bridge_s + 1e-9:
                self._pts.clear()  # an unbridgeable gap: no velocity across it
            self._pts.append((t, x))
            while len(self._pts) > 1 and self._pts[1][0] <= t - w:
                self._pts.popleft()
            self._last_valid = (t, x)
            self._pos.append((t, -float(x[2])))
            self._depth_sum += -float(x[2])
        while self._pos and self._pos[0][0] <= t - self.cfg.pen_window_s:
            self._depth_sum -= self._pos.popleft()[1]
        self.filtered = self._signal() if len(self._pts) > 1 else 0.0

    def _signal(self) -> float:
        """The filtered speed that the threshold sees (0 when the pen is up).

        Displacement from the last frame at least ``window_s`` back, over the time between (at least
        ``window_s``): with regular frames the mean of the frame-to-frame velocities, with irregular ones
        robust (a bunch of frames 4 ms apart made jitter read as 0.29 m/s as a mean of per-frame velocities).
        """
        (t0, x0), (t1, x1) = self._pts[0], self._pts[-1]
        mean = (x1 - x0) / max(t1 - t0, self.cfg.window_s)
        cfg = self.cfg
        # The in-plane speed only where something reads it (the letters' plane, the depth ratio); the 3-D one as
        # sqrt(mean . mean), what np.linalg.norm computes for a vector, without its dispatch (half of this call).
        planar = float(np.hypot(mean[0], mean[1])) if cfg.plane_only or cfg.max_depth_ratio > 0 else 0.0
        self.ungated = planar if cfg.plane_only else math.sqrt(mean.dot(mean))
        self.pen_up = bool(cfg.pen_depth_m > 0 and self._pos and self._depth_sum / len(self._pos) < cfg.pen_depth_m)
        if self.pen_up:
            return 0.0  # the (briefly averaged) hand is not forward enough: pen up
        if cfg.max_depth_ratio > 0 and abs(mean[2]) > cfg.max_depth_ratio * planar:
            return 0.0
        return self.ungated  # the same value, its norm computed once (two per frame were 8 % of a movement's)

    def _update_noise(self, t: float) -> None:
        if len(self._pts) < 2:
            return
        if self.cfg.pen_depth_m > 0 and not self.pen_up and self.ungated >= self.cfg.min_threshold:
            # A hand forward (pen down) and faster than any jitter is a movement below the threshold (slow
            # writing, a body walking in: its person frame lags the walk), not noise. Counted, it raised the
            # threshold above the letters' own speed, and the letters written meanwhile kept it there (0 of 8
            # letters detected for 40 s after a writer walked in). On one-person bags the segments are identical.
            return
        self._noise.append(t, self.ungated)  # jitter is there whether the pen is up or down
        self._noise.drop_before(t - self.cfg.noise_window_s)
        times = self._noise.times()
        if times[-1] - times[0] >= min(2.0, self.cfg.noise_window_s / 2):
            # A low percentile: slow movements below the threshold must not raise the floor.
            self._noise_floor = noise_percentile(self._noise.values())

    # -- the state machine --------------------------------------------------------------------
    def push(self, t: float, x: np.ndarray | None) -> list[Event]:
        """Feed one frame: sensor time ``t`` (s, increasing) and the joint position, or ``None`` if untracked."""
        if self.last_t is not None and t <= self.last_t:
            raise ValueError(f'time must increase ({t} after {self.last_t})')
        self.last_t = t
        x = None if x is None else np.asarray(x, dtype=float).reshape(3)
        if x is not None and not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])):
            x = None  # (three math.isfinite: np.isfinite(x).all() was a tenth of a frame's push)
        self._hist_t.append(t)
        self._hist_x.append(x)
        cfg, lag = self.cfg, self.cfg.window_s * self.cfg.lag_fraction
        events: list[Event] = []
        if x is None:
            # Untracked: hold the filter and the state; a movement whose hand stays lost too long is dropped
            # (a published one stays as published: only its continuation is lost).
            self._hist_f.append(self.filtered)
            lost = t - self._last_valid[0] if self._last_valid is not None else 0.0
            if self.state in (ACTIVE, ENDING, HOLDING) and lost > cfg.max_bridge_s:
                why = f'hand untracked for more than {cfg.max_bridge_s:.2f} s'
                events.append(Event('close', t, reason=why) if self._published_end is not None
                              else Event('drop', t, reason=why, span=(self._start, t)))
                self.state = IDLE
                self._pts.clear()
                self._last_valid = None
                self.filtered = 0.0
            if self.state == IDLE:
                self._trim(t)
            return events
        self._update_filter(t, x)
        self._hist_f.append(self.filtered)
        f = self.filtered
        if self.state in (ACTIVE, ENDING, HOLDING):
            self._depths.append(-float(x[2]))
            if self.completion is not None:
                self.completion.add(t, x[:2])
        if self.state == IDLE:
            self._update_noise(t)
            if f > self.on_threshold:
                self.state = ACTIVE
                self._start = self._onset_time(t) - lag - cfg.pad_s
                self.revision, self._published_end = -1, None
                self._depths, self._started = [], t
                self._complete_since = np.inf
                if self.completion is not None:
                    self.completion.start()
                    self.completion.add(t, x[:2])
                events.append(Event('start', t))
            else:
                self._trim(t)
        elif self.state == ACTIVE:
            if t - self._start > cfg.max_duration_s:
                self._end = t
                events.append(self._finish(cut=True))
                self.state = REFRACTORY
            elif f < self.off_threshold:
                self.state = ENDING
                self._below_since = t
                self._end = t - lag + cfg.pad_s
                if self.pen_up:
                    self._end = min(self._end, self._lift_onset())
            elif self.held_complete():
                events += self._departure(t)
        elif self.state == ENDING:
            if f > self.on_threshold:
                self.state = ACTIVE  # a short pause: merge with what follows
            elif self._end_decided(t):
                final = cfg.merge_gap_s <= 0
                event = self._finish(final=final)
                waited = t - self._below_since
                if event.kind == 'drop' and not final and waited < (
                        min(cfg.merge_gap_s, self._pen_up_wait) if self.pen_up else cfg.merge_gap_s):
                    pass  # too short so far (the end of the arm's rise?): the letter may follow, wait as before
                elif event.kind == 'close' and event.reason == UNCHANGED and not final:
                    self.state = HOLDING  # a blip: the published movement may still go on
                elif event.kind in ('drop', 'close') or final:
                    events.append(event)
                    self.state = IDLE
                    self._trim(t)
                else:
                    events.append(event)
                    self.state = HOLDING
        elif self.state == HOLDING:
            # Published; a movement that goes on within merge_gap_s (pen down) is the same movement, extended.
            if f > self.on_threshold and t - self._below_since < cfg.merge_gap_s:
                self.state = ACTIVE
                events.append(Event('resume', t))
            elif t - self._below_since >= (min(cfg.merge_gap_s, self._pen_up_wait) if self.pen_up else cfg.merge_gap_s):
                # The pen lifted (for longer than a flicker of the depth): the movement is over for good.
                self.state = IDLE
                events.append(Event('close', t))
                self._trim(t)
        elif self.state == REFRACTORY and f < self.off_threshold:
            self.state = IDLE
        return events

    def held_complete(self) -> bool:
        """Whether the completion judge holds the movement so far a whole letter (``complete_at``); the first
        time it does is noted (the end is looked for from a little before it)."""
        if self.completion is None or self.cfg.complete_at <= 0:
            return False
        p = self.completion.probability()
        held = p is not None and p >= self.cfg.complete_at
        if held and self._complete_since == np.inf and self.last_t is not None:
            self._complete_since = self.last_t
        return held

    def _departure(self, t: float) -> list[Event]:
        """A movement held complete whose hand moves on without a pause (the arm lowered at once): its end is
        published at the slowest instant of the last ``refine_s`` once the hand is leaving it, i.e. the refined
        speed (final up to half ``refine_window_s`` ago) is ``DEPARTURE_SPEEDUP`` times that instant's plus the off
        threshold and the hand is ``complete_leave_m`` from there. The state stays active: the pen's lift then
        changes nothing (the same refined end, or less than ``MIN_EXTENSION_S`` later), more writing is a
        revision."""
        cfg = self.cfg
        if cfg.refine_s <= 0:
            return []
        h = cfg.refine_window_s / 2
        ts = np.asarray(self._hist_t)
        first = int(np.searchsorted(ts, t - h - cfg.refine_s - cfg.refine_window_s, side='left'))
        idx = [i for i in range(first, ts.size) if self._hist_x[i] is not None]
        if len(idx) < 4:
            return []
        vt = ts[idx]
        xs = np.stack([self._hist_x[i] for i in idx])
        speed = window_speed(vt, xs, cfg.refine_window_s)
        # Where it may have ended: the last refine_s, from a little before the judge first held it complete (its
        # features lag the hand), not before min_duration_s.
        lo = max(t - h - cfg.refine_s, self._start + cfg.min_duration_s, self._complete_since - cfg.refine_window_s)
        if self._published_end is not None:
            lo = max(lo, self._published_end + MIN_EXTENSION_S)
        final = np.flatnonzero((vt >= lo) & (vt <= t - h + 1e-9) & np.isfinite(speed))
        if final.size < 3:
            return []
        b = self._slowest(vt[final], speed[final], lo, t, latest=False)
        if b is None or b >= vt[final[-1]]:
            return []
        k = int(np.searchsorted(vt, b))
        if speed[final[-1]] < DEPARTURE_SPEEDUP * speed[k] + self.off_threshold:
            return []  # not clearly faster since: a stroke's shallow dip, or still slowing down
        # Left: the newest frames (mean of the last few, against jitter) are far from where the hand was at b.
        here = xs[-DEPARTURE_FRAMES:].mean(axis=0)
        there = xs[max(0, k - 1):k + 2].mean(axis=0)
        if float(np.linalg.norm(here - there)) < cfg.complete_leave_m:
            return []
        self._end = b
        event = self._finish(final=False)
        return [event] if event.kind == 'end' else []

    def _lift_onset(self) -> float:
        """The pen lifted: the last instant the hand was still at the movement's writing depth (within
        ``lift_onset_m`` of the median depth of its frames), where the lowering began; the end of the hand's
        history when the test is off or finds nothing."""
        cfg = self.cfg
        if cfg.lift_onset_m <= 0 or len(self._depths) < 6:
            return self._hist_t[-1]
        writing = float(np.median(self._depths))
        for ti, xi in zip(reversed(self._hist_t), reversed(self._hist_x), strict=True):
            if ti < self._started:
                break
            if xi is not None and -float(xi[2]) >= writing - cfg.lift_onset_m:
                return ti
        return self._hist_t[-1]

    @property
    def _pen_up_wait(self) -> float:
        """How long after the hand went below the threshold a lifted pen ends a movement for good (the pen depth
        flickers: a brief lift inside a letter must not split it)."""
        return self.cfg.refine_s + self.cfg.refine_window_s / 2

    def _end_decided(self, t: float) -> bool:
        """Whether a movement ENDING at ``t`` can be published now: the hand has been still ``end_hold_s`` (or
        the pen lifted) and the refined boundaries are final.

        The refined end is the slowest instant before the hand went below the off threshold; its speed is a
        centred average over ``refine_window_s``, so it is final once half that window has passed (likewise
        for the start); when the pen lifted, once half that window has passed the refined end. That is the
        whole wait, about 0.15-0.3 s after the hand stopped, not ``merge_gap_s``.
        A movement still too short to keep waits ``merge_gap_s`` as before: it may be the end of the arm's
        rise, and the letter follows (:meth:`push`)."""
        cfg = self.cfg
        waited = t - self._below_since
        hold = cfg.complete_hold_s if self.held_complete() else cfg.end_hold_s
        if waited < max(0.0 if self.pen_up else hold, cfg.pad_s):
            return False
        if cfg.refine_s <= 0:
            return True
        h = cfg.refine_window_s / 2
        if t < self._start + cfg.refine_s + h - 1e-9:
            return False
        if t >= self._end + h - 1e-9:
            return True
        if not self.pen_up:
            return False
        # The pen lifted: the hand is on its way down, fast, so the speeds not final yet (within h of now) are
        # no minimum; the end is final once the refined one has its half window.
        _, b = self._refine(np.asarray(self._hist_t), self._start, self._end)
        return t >= b + h - 1e-9

    def advance_idle(self, t: np.ndarray, x: np.ndarray) -> int:
        """Push frames while they leave the segmenter idle, as array operations; return how many were consumed.

        The same arithmetic as :meth:`push` in the idle state (the displacement over the window, the sliding
        average of the pen depth, the noise floor, the threshold), computed for a whole block
        of frames at once: stops before the first frame at which :meth:`push` would start a
        movement, with the segmenter in exactly the state that :meth:`push` would have left (running
        sums are summed afresh, equal to rounding). ``x`` rows with a NaN are untracked frames.
        Nothing idle is skipped: a recording is :meth:`advance_idle`, then :meth:`push` through the
        movement until :attr:`state` is idle again, and so on (:mod:`motion_detector.batch`).
        """
        if self.state != IDLE:
            raise ValueError('advance_idle needs the segmenter idle')
        t = np.asarray(t, dtype=float)
        n = t.size
        if n == 0:
            return 0
        x = np.asarray(x, dtype=float).reshape(n, 3)
        if (self.last_t is not None and t[0] <= self.last_t) or (t[1:] <= t[:-1]).any():
            raise ValueError('time must increase')
        cfg = self.cfg
        filtered_before = self.filtered
        valid = np.isfinite(x).all(axis=1)
        vi = np.flatnonzero(valid)
        tv, xv = t[vi], x[vi]
        nv = vi.size
        # Tracked frames since the last unbridgeable gap (the segmenter's own first), then the block's.
        old_pt = np.array([e[0] for e in self._pts])
        old_px = np.array([e[1] for e in self._pts]).reshape(-1, 3)
        n_old = old_pt.size
        e_t = np.concatenate([old_pt, tv])
        e_x = np.concatenate([old_px, xv])
        own = n_old + np.arange(nv)
        prev_t = np.concatenate([[self._last_valid[0] if self._last_valid is not None else np.nan], tv[:-1]])[:nv]
        gap = ~(tv - prev_t <= cfg.max_bridge_s + 1e-9)  # also the very first tracked frame (prev NaN)
        start = np.maximum.accumulate(np.where(gap, own, 0)) if nv else own
        # The reference: the last frame at least window_s back, not before the gap.
        ref = np.maximum(start, np.searchsorted(e_t, tv - cfg.window_s, side='right') - 1)
        count = own - ref
        base = np.maximum(tv - e_t[ref], cfg.window_s)
        mean = (xv - e_x[ref]) / base[:, None]
        # As push(): the in-plane speed only where it is read; the 3-D one as np.linalg.norm(mean, axis=1) computes
        # it (the same sum of squares), without its dispatch.
        planar = np.hypot(mean[:, 0], mean[:, 1]) if cfg.plane_only or cfg.max_depth_ratio > 0 else None
        ungated = planar if cfg.plane_only else np.sqrt(np.add.reduce(mean * mean, axis=1))
        # Pen depth: the (briefly averaged) hand must be forward enough (no pen: the window is only kept).
        old_pt = np.array([e[0] for e in self._pos])
        old_pd = np.array([e[1] for e in self._pos])
        ep_t = np.concatenate([old_pt, tv])
        hip = len(self._pos) + np.arange(1, nv + 1)
        lop = np.searchsorted(ep_t, tv - cfg.pen_window_s, side='right')
        pen_up = np.zeros(nv, dtype=bool)
        if cfg.pen_depth_m > 0:
            cp = np.concatenate([[0.0], np.cumsum(np.concatenate([old_pd, -xv[:, 2]]))])
            countp = hip - lop
            with np.errstate(invalid='ignore', divide='ignore'):
                pen_up = (countp > 0) & ((cp[hip] - cp[lop]) / np.maximum(countp, 1) < cfg.pen_depth_m)
        f = np.where(pen_up, 0.0, ungated)
        if cfg.max_depth_ratio > 0:
            f = np.where(np.abs(mean[:, 2]) > cfg.max_depth_ratio * planar, 0.0, f)
        has_vel = count > 0
        f = np.where(has_vel, f, 0.0)
        # Noise floor: a low percentile of the ungated signal of idle frames over noise_window_s.
        old_nt, old_nv = self._noise.times(), self._noise.values()
        noise_t = np.concatenate([old_nt, tv[has_vel]])
        noise_v = np.concatenate([old_nv, ungated[has_vel]])
        hin = len(self._noise) + np.cumsum(has_vel)  # entries after frame i (own entry at hin - 1)
        lon = np.searchsorted(noise_t, tv - cfg.noise_window_s, side='left')
        if noise_t.size:
            span_ok = has_vel & (tv - noise_t[np.minimum(lon, noise_t.size - 1)] >= min(2.0, cfg.noise_window_s / 2))
        else:  # no velocity yet at all (a part of one frame, after a clock jump): no noise floor to judge
            span_ok = np.zeros(nv, dtype=bool)
        last_ok = np.maximum.accumulate(np.where(span_ok, np.arange(nv), -1)) if nv else np.zeros(0, int)
        floors: dict[int, float] = {}

        def floor_at(i: int) -> float | None:
            j = int(last_ok[i])
            if j < 0:
                return self._noise_floor
            if j not in floors:
                floors[j] = noise_percentile(noise_v[lon[j]:hin[j]])
            return floors[j]

        # The first tracked frame above the threshold starts a movement: find it among the candidates.
        stop = nv
        if cfg.auto_threshold:
            known = (last_ok >= 0) | (self._floor is not None or self._floor_window is not None)
            # Known floor: the threshold is at least min_threshold; unknown: the fixed threshold.
            candidates = np.flatnonzero(f > np.where(known, cfg.min_threshold, cfg.threshold))
            for i in candidates.tolist():
                j = int(last_ok[i])
                if j >= 0 and j not in floors:
                    # Most candidates are decided by the two values the percentile lies between (a partition,
                    # not a percentile each: that was most of the actions profile's idle time).
                    above = _above_floor_bounds(f[i], noise_v[lon[j]:hin[j]], self.auto_threshold_of)
                    if above is not None:
                        if above:
                            stop = i
                            break
                        continue
                floor = floor_at(i)
                on = cfg.threshold if floor is None else self.auto_threshold_of(floor)
                if f[i] > on:
                    stop = i
                    break
        else:
            above = np.flatnonzero(f > cfg.threshold)
            stop = int(above[0]) if above.size else nv
        m = int(vi[stop]) if stop < nv else n
        # The state push() would have left after frames [0, m).
        q = stop - 1  # last tracked frame consumed
        if q >= 0:
            self._last_valid = (float(tv[q]), xv[q].copy())
            self._pts = deque((float(e_t[k]), e_x[k].copy()) for k in range(ref[q], own[q] + 1))
            pos_d = np.concatenate([old_pd, -xv[:, 2]])
            self._pos = deque((float(ep_t[k]), float(pos_d[k])) for k in range(lop[q], hip[q]))
            self._depth_sum = float(pos_d[lop[q]:hip[q]].sum())
            self.filtered = float(f[q])
            with_vel = np.flatnonzero(has_vel[:q + 1])
            if with_vel.size:
                r = int(with_vel[-1])
                self.ungated, self.pen_up = float(ungated[r]), bool(pen_up[r])
                self._noise = TimedValues(noise_t[lon[r]:hin[r]], noise_v[lon[r]:hin[r]])
                j = int(last_ok[r])
                if j in floors:
                    self._noise_floor = floors[j]
                elif j >= 0:
                    self._floor_window = noise_v[lon[j]:hin[j]]  # floor_at(r), when it is read
        # Untracked frames hold the filtered value of the last tracked one (before the block: the old one).
        last_tracked = np.searchsorted(vi, np.arange(m), side='right') - 1
        f_held = np.where(last_tracked >= 0, f[np.maximum(last_tracked, 0)] if nv else 0.0, filtered_before)
        self._extend_history(t[:m], x[:m], valid[:m], f_held)
        self.last_t = float(t[m - 1]) if m else self.last_t
        return m

    def _extend_history(self, t: np.ndarray, x: np.ndarray, valid: np.ndarray, f: np.ndarray) -> None:
        """Append idle frames to the history and trim it as :meth:`push` does in the idle state."""
        if not t.size:
            return
        keep = self.cfg.window_s + self.cfg.pad_s + 1.0
        s = int(np.searchsorted(t, t[-1] - keep, side='left'))
        # Whole runs at once (a frame at a time was a sixth of an idle block's time); the rows are views of one
        # copy, which nothing writes to.
        kept = x[s:].copy()
        if s > 0:  # the block alone spans what is kept: every older frame goes (what _trim would pop one by one)
            self._hist_t.clear()
            self._hist_x.clear()
            self._hist_f.clear()
        self._hist_t.extend(t[s:].tolist())
        self._hist_x.extend(row if ok else None for row, ok in zip(kept, valid[s:].tolist(), strict=True))
        self._hist_f.extend(f[s:].tolist())
        self._trim(float(t[-1]))

    def finish(self) -> list[Event]:
        """End of the recording: close a movement in progress (a published one: its continuation, if any)."""
        if self.state == HOLDING:
            self.state = IDLE
            return [Event('close', self.last_t or 0.0)]
        if self.state not in (ACTIVE, ENDING) or self.last_t is None:
            return []
        if self.state == ACTIVE:
            self._end = self.last_t
        self.state = IDLE
        return [self._finish()]

    def _onset_time(self, t: float) -> float:
        """Going back from the crossing, the last time the filtered signal was still below the off threshold."""
        off = self.off_threshold
        for ti, fi in zip(reversed(self._hist_t), reversed(self._hist_f), strict=True):
            if fi < off:
                return ti
        return self._hist_t[0] if self._hist_t else t

    def _trim(self, t: float) -> None:
        keep = self.cfg.window_s + self.cfg.pad_s + 1.0
        while self._hist_t and self._hist_t[0] < t - keep:
            self._hist_t.popleft()
            self._hist_x.popleft()
            self._hist_f.popleft()

    def _finish(self, cut: bool = False, final: bool = True) -> Event:
        """The movement from its start to its end as an ``end`` event (revision + 1 when one was published), a
        ``drop``, or for a continuation that changes nothing (or cannot be used) a ``close``."""
        event = self._segment(cut)
        if self._published_end is not None:
            if event.kind != 'end':
                return Event('close', event.t, reason=event.reason)  # the published movement stays as it was
            if event.segment.end < self._published_end + MIN_EXTENSION_S:
                return Event('close', event.t, reason=UNCHANGED)
        if event.kind == 'end':
            self.revision += 1
            if self.revision == 0:
                self._first_decided = self.last_t
            event.segment.decided, event.segment.first_decided = self.last_t, self._first_decided
            self._published_end = event.segment.end
            event.revision, event.final = self.revision, final or cut
        return event

    def _segment(self, cut: bool = False) -> Event:
        """:meth:`_segment_of_history`, whose drop of a movement too short is asked for again at every frame of
        the wait for what may follow it (``merge_gap_s``): once the history holds a frame past every speed the
        boundary refinement reads (each speed is centred on its frame, over ``refine_window_s``) the drop cannot
        change until the movement does (start, end, threshold), so it is given again as it was."""
        cfg = self.cfg
        key = (self._start, self._end, cut, self.off_threshold)
        final = self._final_drop
        if final is not None and final[0] is cfg and final[1] == key:
            return replace(final[2])
        event = self._segment_of_history(cut)
        if event.kind == 'drop' and self._hist_t:
            settled = max(self._end, self._start + cfg.refine_s) + cfg.refine_window_s / 2
            refined = cfg.refine_s <= 0 or sum(x is not None for x in self._hist_x) >= 4  # else _refine waits
            if self._hist_t[-1] > settled + 1e-9 and refined:
                self._final_drop = (cfg, key, event)
        return event

    def _segment_of_history(self, cut: bool = False) -> Event:
        cfg = self.cfg
        t0, t1 = self._start, self._end
        ts = np.asarray(self._hist_t)
        if cfg.refine_s > 0:
            t0, t1 = self._refine(ts, t0, t1)
        sel = np.nonzero((ts >= t0 - 1e-9) & (ts <= t1 + 1e-9))[0]
        span = (t0, t1)
        if t1 - t0 < cfg.min_duration_s or sel.size < 2:
            return Event('drop', t1, reason=f'shorter than min_duration_s ({t1 - t0:.2f} s)', span=span)
        t = ts[sel]
        xs = [self._hist_x[i] for i in sel]
        valid = np.array([x is not None for x in xs])
        missing = 1.0 - valid.mean()
        if valid.sum() < 2:
            return Event('drop', t1, reason='hand not tracked', span=span)
        vt = t[valid]
        if missing > cfg.max_missing_fraction:
            return Event('drop', t1, reason=f'{100 * missing:.0f} % of frames untracked', span=span)
        gaps = np.diff(vt)
        if gaps.size and gaps.max() > cfg.max_bridge_s + 1e-9:
            return Event('drop', t1, reason=f'hand untracked for {gaps.max():.2f} s', span=span)
        # Drop leading/trailing untracked frames, interpolate the inner ones.
        lo, hi = np.nonzero(valid)[0][[0, -1]]
        t, valid = t[lo:hi + 1], valid[lo:hi + 1]
        vx = _rows(x for x in xs[lo:hi + 1] if x is not None)
        x = np.column_stack([np.interp(t, t[valid], vx[:, k]) for k in range(3)])
        return Event('end', t1, segment=Segment(even_out_bunches(t), x, int((~valid).sum()), cut), span=span)


    def _slowest(self, ts: np.ndarray, speed: np.ndarray, lo: float, hi: float, latest: bool) -> float | None:
        """In [lo, hi], the latest (start) or earliest (end) instant about as slow as the slowest one.

        "About": within half the off threshold of the minimum, so that a still hand before a
        stroke gives the instant just before it moves, not any instant of the rest.
        """
        sel = np.nonzero((ts >= lo) & (ts <= hi) & np.isfinite(speed))[0]
        if not sel.size:
            return None
        slow = sel[speed[sel] <= speed[sel].min() + 0.5 * self.off_threshold]
        return float(ts[slow[-1] if latest else slow[0]])

    def _refine(self, ts: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
        """Boundaries at the speed minima next to them: strokes are delimited by velocity minima."""
        xs = self._hist_x
        valid = np.array([x is not None for x in xs])
        if valid.sum() < 4:
            return t0, t1
        vt = ts[valid]
        vx = _rows(x for x in xs if x is not None)
        speed = window_speed(vt, vx, self.cfg.refine_window_s)
        r = self.cfg.refine_s
        # The coarse start may lie before the stroke (pen down while the arm still rises) or after
        # its slow beginning; the coarse end lies after the stroke (the trailing average lags).
        a = self._slowest(vt, speed, t0 - r, t0 + r, latest=True)
        b = self._slowest(vt, speed, t1 - r, t1, latest=False)
        a = t0 if a is None else a
        b = t1 if b is None else b
        return (a, b) if b > a else (t0, t1)


def _rows(points) -> np.ndarray:
    """Tracked positions (3,) of the history as one (M, 3) array: ``np.stack``'s result, for a fraction of its
    per-call cost (the boundary refinement of every movement start, most of them noise, does it)."""
    return np.concatenate(list(points)).reshape(-1, 3)


def noise_percentile(values: np.ndarray, q: float = NOISE_PERCENTILE) -> float:
    """``np.percentile(values, q)`` (its default linear method, bit for bit) for a 1-D array of finite values.

    The noise floor is the percentile of some 600 values, once per movement start and per idle block;
    ``np.percentile``'s own dispatch (about 60 us) was most of that, a partition is a few microseconds. The
    same virtual index, neighbours and interpolation (numpy's ``_lerp``) as numpy's, so the floor, and every
    threshold decided from it, is unchanged."""
    n = values.size
    at = (n - 1) * (q / 100)
    lower = math.floor(at)
    upper = min(lower + 1, n - 1)
    part = np.partition(values, [lower, upper]) if upper > lower else np.partition(values, lower)
    a, b = float(part[lower]), float(part[upper])
    gamma = at - lower
    diff = b - a
    return b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma


def _above_floor_bounds(f: float, window: np.ndarray, threshold_of) -> bool | None:
    """Whether ``f`` is above ``threshold_of`` the noise floor of ``window`` (its :data:`NOISE_PERCENTILE`),
    decided from the two order statistics the (linearly interpolated) percentile lies between, widened by a
    few ulps for its rounding: ``threshold_of`` is non-decreasing, so a bound that decides is exact. None when
    ``f`` lies between the two bounds' thresholds (the percentile itself decides)."""
    n = window.size
    at = NOISE_PERCENTILE / 100 * (n - 1)
    lower, upper = max(int(at) - 1, 0), min(int(at) + 2, n - 1)  # a rank of room either side
    part = np.partition(window, [lower, upper]) if upper > lower else np.partition(window, lower)
    lo, hi = float(part[lower]), float(part[upper])
    if f <= threshold_of(lo - 4 * np.spacing(abs(lo))):
        return False
    if f > threshold_of(hi + 4 * np.spacing(abs(hi))):
        return True
    return None


def even_out_bunches(t: np.ndarray) -> np.ndarray:
    """Sample times with the frames a stalled driver sent bunched spread evenly over the stall.

    A driver that stalls and catches up stamps the frames it held on arrival, a few ms apart, after a gap: the
    hand's path is the sensor's, its timing is not, and recognizers that resample in time would see a jump. A run
    of frames closer than half the median frame period after a gap longer than 1.5 of it is re-timed linearly
    from the last frame before the gap to the last frame of the run (where the driver had caught up). Regular
    streams, dropped frames and untracked gaps are left as they are."""
    t = np.array(t, dtype=float)
    if t.size < 4:
        return t
    dt = np.diff(t)
    nominal = float(np.median(dt))
    short = dt < 0.5 * nominal
    k = 0
    while k < dt.size:
        if short[k]:
            j = k
            while j < dt.size and short[j]:
                j += 1              # frames k+1 .. j arrived bunched after frame k
            a = k - 1 if k >= 1 and dt[k - 1] > 1.5 * nominal else k
            t[a:j + 1] = np.linspace(t[a], t[j], j - a + 1)
            k = j
        k += 1
    return t


def detect_segments(t: np.ndarray, x: np.ndarray, config: DetectorConfig | None = None,
                    ) -> tuple[list[Segment], list[Event]]:
    """Run the streaming segmenter over a whole recording (NaN rows = untracked); return segments and drops.

    Offline there is no hurry: each movement is its last revision (the full merge)."""
    seg = MotionSegmenter(config)
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    segments: list[Segment] = []
    drops: list[Event] = []
    events = [ev for ti, xi in zip(t, x, strict=True) for ev in seg.push(float(ti), xi if np.all(np.isfinite(xi))
                                                                          else None)]
    for ev in events + seg.finish():
        if ev.kind == 'end':
            keep_revision(segments, ev.segment, ev.revision)
        elif ev.kind == 'drop':
            drops.append(ev)
    return segments, drops


def keep_revision(segments: list[Segment], segment: Segment, revision: int) -> None:
    """Offline: a movement is its last revision, which replaces the earlier publication of the same movement."""
    if revision > 0 and segments:
        segments[-1] = segment
    else:
        segments.append(segment)


# -- detection profiles ------------------------------------------------------------------------------------

#: Named sets of detector settings; one home for the node, ``movrec autotag`` and the tag editor.
#: ``letters``: the recognition graph's (a letter written in the air by the right hand: the virtual pen, the
#: writing plane), the defaults of :class:`DetectorConfig`. ``actions``: Autotag's, any movement of the hands,
#: arms, head or legs relative to the torso, either side (:mod:`motion_detector.actions`): no pen, no plane;
#: a pause of 0.3 s ends an action (two actions in a row get a tag each, a person draws the boundary there);
#: actions last up to a minute (walking across a room, brushing teeth). The displacement window is 0.6 s: a
#: joint's jitter does not grow with it, a movement does (a Kinect's hand jitter of about 1 cm is 0.1 m/s over
#: 0.3 s, where the synthesised letters' rests never fell below the end threshold). The automatic threshold
#: stays within 0.12-0.25 m/s (a hand carried to the mouth moves at 0.3-0.5 m/s): a person who keeps moving
#: between actions (UTKinect-Action3D) raised the noise floor with movement until no action started.
#: A movement is split where the kind of movement changes (:mod:`motion_detector.changes`) at a penalty of 1.5
#: (m/s)^2 s: the smallest of those tried (0.05-1.5) that splits none of the whole-recording actions of MHAD, SFU
#: and CMU; lower ones tag more of UTKinect's touching actions apart but cut a cartwheel or a skip in two.
PROFILES: dict[str, dict[str, object]] = {
    'letters': {},
    'actions': {
        'signal': 'body', 'window_s': 0.6, 'threshold': 0.15, 'noise_factor': 4.0, 'min_threshold': 0.12,
        'max_threshold': 0.25, 'hysteresis': 0.6, 'min_duration_s': 0.5, 'merge_gap_s': 0.3, 'max_duration_s': 60.0,
        'refine_s': 0.2, 'refine_window_s': 0.2, 'plane_only': False, 'pen_depth_m': 0.0, 'split_penalty': 1.5,
        'near_pause_ratio': 0.5, 'near_pause_s': 1.2, 'near_pause_active_s': 1.2, 'near_pause_rest': 0.5,
        'near_pause_rest_s': 0.6,
    },
}
#: The node's and the graph's profile (recognition of letters), and Autotag's (finding every action).
GRAPH_PROFILE, AUTOTAG_PROFILE = 'letters', 'actions'


def profile_settings(name: str, overrides: dict | None = None) -> dict:
    """Every :class:`DetectorConfig` field of profile ``name`` with ``overrides`` on top (checked: unknown names
    and values the config refuses are a ``ValueError`` that says which)."""
    if name not in PROFILES:
        raise ValueError(f'unknown detection profile {name!r} (known: {", ".join(PROFILES)})')
    unknown = sorted(set(overrides or {}) - set(DetectorConfig.names()))
    if unknown:
        raise ValueError(f'unknown detector parameter(s) {", ".join(unknown)} '
                         f'(known: {", ".join(DetectorConfig.names())})')
    merged = {**vars(DetectorConfig()), **PROFILES[name], **(overrides or {})}
    for key, value in merged.items():
        default = getattr(DetectorConfig, key)
        if isinstance(default, bool | str):
            ok = type(value) is type(default)
        else:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            value = float(value) if ok else value
        if not ok:
            raise ValueError(f'detector parameter {key}: {value!r} is not a {type(default).__name__}')
        merged[key] = value
    DetectorConfig(**merged)
    return merged


def profile_config(name: str, overrides: dict | None = None) -> DetectorConfig:
    """:func:`profile_settings` as a :class:`DetectorConfig`."""
    return DetectorConfig(**profile_settings(name, overrides))
