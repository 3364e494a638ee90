"""Every tracked body on its own: one person frame and one segmenter per (camera frame, sensor body id).

ROS-free, so the node stays a thin wrapper. Body trackers (Kinect v1/v2, Azure
Kinect) hand out transient integer ids: a body that is lost and found again, or
whose id jumps, comes back under a new sensor id, and ids are only unique per
camera. As REP-155 (ROS4HRI) does, each appearance gets a string id of its own,
``<sensor id>_<n>`` with ``n`` counting appearances in this detector, so two
cameras reporting the same sensor id, or one sensor id reused later, never share
a state. A state expires when its body has not been seen for ``timeout_s`` (node
clock: sensor time when replaying, wall time live); a body that reappears later
starts clean (new id, new frame, new threshold, no movement in progress).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from movement_common.layouts import Layout

from .actions import ActionSegmenter, action_joints
from .detection import IDLE, Event, MotionSegmenter
from .person_frame import PersonFrame, torso_point
from .skeleton_input import FrameInput

DUPLICATE, OUT_OF_ORDER, CLOCK_JUMP = 'duplicate stamp', 'stamp out of order', 'clock jump'


@dataclass
class BodyState:
    """One appearance of one body on one camera: what the detector knows of it."""

    camera_frame: str
    sensor_id: int
    body_id: str
    segmenter: MotionSegmenter
    frame: PersonFrame
    last_seen: float
    """Node clock time (s) of its last frame: drives the expiry."""
    heard_at: float = -math.inf
    """Steady (monotonic) time (s) at which its last frame arrived: a silent camera is judged on it, as a
    replay's simulated clock stops when the replay does."""
    last_t: float | None = None
    """Sensor time (s) of its last accepted frame."""
    movement_id: int = 0
    """Number of its current (in a movement) or last movement; 0 before the first. A movement that goes on after
    it was published (a revision) keeps its number."""
    layout: Layout | None = None
    frame_name: str = ''
    """Frame of the body's camera coordinates (the message's frame id, else the camera's default)."""
    n_frames: int = 0
    detected: list[tuple[float, float]] = field(default_factory=list)
    hand: np.ndarray | None = None
    """The hand of the last frame in the person frame (None when it was not usable)."""
    sampled_active: bool | None = None
    """Whether the last MotionSample sent for this body was ACTIVE (None: none sent yet)."""
    sampled_t: float = -math.inf
    """Sensor time (s) of that sample."""
    torso_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    torso_n: int = 0
    """Sum and count of the torso points (common axes) since the current or last movement started."""

    @property
    def in_movement(self) -> bool:
        return self.segmenter.in_movement

    def sample_due(self, t: float, idle_period_s: float) -> bool:
        """Whether frame ``t`` gets a MotionSample: every frame of a movement, the first idle frame after one (the
        edge consumers close the movement on), and while idle one frame per ``idle_period_s`` (0: every frame).

        Why: a house's people mostly stand still; idle samples every frame were most of the graph's messages."""
        if self.in_movement or self.sampled_active is not False or idle_period_s <= 0:
            return True
        return t - self.sampled_t >= idle_period_s or t < self.sampled_t

    def sampled(self, t: float, active: bool) -> None:
        """Note the sample just sent."""
        self.sampled_active, self.sampled_t = active, t

    def check_stamp(self, t: float, clock_jump_s: float,
                    closed: Callable[[list[Event]], None] | None = None) -> str | None:
        """None if ``t`` follows the last frame; else the kind of problem (a clock jump also restarts the body:
        a looping bag or a restarted driver; the frame is then used). At a clock jump the movement in progress
        is closed first (:meth:`finish`: the last action before a bag loops) and its events go to ``closed``."""
        if self.last_t is None or t > self.last_t:
            return None
        if t == self.last_t:
            return DUPLICATE
        if t < self.last_t - clock_jump_s:
            events = self.finish()
            if closed is not None:
                closed(events)
            self.restart()
            return CLOCK_JUMP
        return OUT_OF_ORDER

    def restart(self) -> None:
        """Forget the signal and the frame (a movement in progress is abandoned)."""
        self.segmenter.reset()
        self.frame.reset()
        self.last_t = None

    def step(self, t: float, frame: FrameInput) -> list[Event]:
        """Feed one checked frame: update the person frame, push the hand (person frame), return the events.

        A movement's frame is frozen from its start to its end, so one movement is expressed in one frame.
        """
        self.last_t = t
        self.n_frames += 1
        if frame.layout is not None:
            self.layout = frame.layout
        if frame.torso is not None:
            self.frame.update(t, *frame.torso)
        hand = None if frame.hand is None else self.frame.to_person(frame.hand[None, :])[0]
        self.hand = hand
        if isinstance(self.segmenter, ActionSegmenter):
            events = self._step_actions(t, frame, hand)
        else:
            events = self._note_letters(self.segmenter.push(t, hand))
        if frame.torso is not None and (self.in_movement or any(e.kind == 'end' for e in events)):
            self.torso_sum = self.torso_sum + torso_point(frame.torso[2], frame.torso[3])
            self.torso_n += 1
        return events

    def finish(self) -> list[Event]:
        """The stream stopped (end of a replay, a camera silent for longer than the gap limit, the body lost, a
        clock jump, the node shutting down): the movement in progress is closed as at the end of a recording
        (:meth:`MotionSegmenter.finish`, the same boundaries, minimum duration and checks as offline) instead of
        being lost; a ROS user expects the last action of a clip to be recognized. Returns its events."""
        if self.segmenter.state == IDLE:
            return []
        events = self.segmenter.finish()
        if isinstance(self.segmenter, ActionSegmenter):
            return self._note_actions(events)
        return self._note_letters(events)

    def _note_letters(self, events: list[Event]) -> list[Event]:
        for event in events:
            if event.kind in ('start', 'resume'):
                self.movement_id += event.kind == 'start'  # a resumed movement keeps its number
                self.frame.frozen = True
                if event.kind == 'start':
                    self.torso_sum, self.torso_n = np.zeros(3), 0
            elif event.kind == 'end' and event.segment is not None:
                self._record(event)
                self.frame.frozen = not event.final  # a movement that may go on stays in its frame
            else:
                self.frame.frozen = False
        return events

    def _record(self, event: Event) -> None:
        """A published movement's span; a revision replaces the movement's earlier one."""
        span = (event.segment.start, event.segment.end)
        if event.revision > 0 and self.detected:
            self.detected[-1] = span
        else:
            self.detected.append(span)

    def body_position(self) -> np.ndarray:
        """Mean torso point (common axes) over the current or last movement; NaN when it was never tracked.
        Where the person stood, which the house's fusion needs to tell two people at once apart."""
        return self.torso_sum / self.torso_n if self.torso_n else np.full(3, np.nan)

    def _step_actions(self, t: float, frame: FrameInput, hand: np.ndarray | None) -> list[Event]:
        """The ``actions`` profile: every action joint in the person frame, which is never frozen (an action may
        move the torso itself: sitting down, bending)."""
        points = None
        if frame.joints is not None and frame.layout is not None:
            cols = [frame.layout.index(j) for j in action_joints(frame.layout)]
            points = self.frame.to_person(frame.joints[cols])
        body = None if frame.torso is None else torso_point(frame.torso[2], frame.torso[3])
        return self._note_actions(self.segmenter.push(t, points, hand, body))

    def _note_actions(self, events: list[Event]) -> list[Event]:
        for event in events:
            if event.kind == 'start':
                self.movement_id += 1
                self.torso_sum, self.torso_n = np.zeros(3), 0
            elif event.kind == 'end' and event.segment is not None:
                self._record(event)
        return events


class BodyTracks:
    """The live body states of one detector, created on first sight and expired after ``timeout_s`` unseen."""

    def __init__(self, make_segmenter: Callable[[], MotionSegmenter], frame_tau_s: float = 1.0,
                 timeout_s: float = 1.0, max_bodies: int = 16):
        self.make_segmenter = make_segmenter
        self.frame_tau_s = frame_tau_s
        self.timeout_s = timeout_s
        self.max_bodies = max_bodies
        self._states: dict[tuple[str, int], BodyState] = {}
        self.n_appearances = 0

    def __iter__(self) -> Iterator[BodyState]:
        return iter(list(self._states.values()))

    def __len__(self) -> int:
        return len(self._states)

    def get(self, camera_frame: str, sensor_id: int, now: float) -> tuple[BodyState, list[BodyState]]:
        """The state of this body (created if new) and the states evicted to make room for it (oldest first)."""
        key = (camera_frame, int(sensor_id))
        state = self._states.get(key)
        evicted: list[BodyState] = []
        if state is None:
            while len(self._states) >= self.max_bodies:
                oldest = min(self._states, key=lambda k: self._states[k].last_seen)
                evicted.append(self._states.pop(oldest))
            self.n_appearances += 1
            state = BodyState(camera_frame, int(sensor_id), f'{int(sensor_id)}_{self.n_appearances}',
                              self.make_segmenter(), PersonFrame(self.frame_tau_s), now)
            self._states[key] = state
        state.last_seen = max(state.last_seen, now)
        return state, evicted

    def expire(self, now: float) -> list[BodyState]:
        """Remove and return the states not seen for more than ``timeout_s`` of node clock time.

        A clock that jumps back (a looping replay) makes no state older; it expires ``timeout_s`` after its
        last sighting on the new time line.
        """
        gone = []
        for key, state in list(self._states.items()):
            if now < state.last_seen:
                state.last_seen = now
            elif now - state.last_seen > self.timeout_s:
                gone.append(self._states.pop(key))
        return gone

    def find(self, body_id: str) -> BodyState | None:
        return next((s for s in self._states.values() if s.body_id == body_id), None)
