"""How complete the movement in progress is, as the running recognition sees it (ROS-free).

The detector's end decision waits for the hand to be still ``end_hold_s`` (0.3 s: people pause inside a letter
with the pen down) or for the virtual pen to lift (0.27-0.43 s after the letter's last point for a writer who
lowers the arm at once). Neither the stillness nor the first 0.2 s of the arm's lowering tells a letter's end
from a pause or a downward stroke inside it (a Kinect's depth noise is 1.5 cm per frame, the lowering moves
back 1-2 cm in that time); the shape written so far does. :class:`LetterCompletion` feeds the movement's hand
points, as the recognizer nodes get them (``motion/samples`` from the movement's start, the letter's start
trimmed as :class:`movement_common.online.OnlineMovement` does), into a recognizer's incremental stream and
reads how likely the movement so far is a whole letter: for the default HMM the forward posterior of the best
class's last states (:meth:`hmm_recognizer.online.HmmStream.completion`). On ``bags/lasa_demo`` it is near 1
from 0.3-0.5 s before a letter's end (the letters' slow last creep) and near 0 earlier.
:class:`motion_detector.detection.MotionSegmenter` then decides the end sooner (``complete_at``).

A recognizer whose stream has no ``completion`` (the DMP's buffered prefix) gives no judgement: the detector
behaves as without one.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from movement_common.online import OnlineMovement
from movement_common.recognizer import Recognizer

#: As the recognizer nodes' partials (``movrec_bringup/config/recognition.yaml``): the letter's start is found
#: within this much of the movement's first point, and a judgement needs this many points and seconds.
TRIM_S, MIN_POINTS, MIN_DURATION_S = 0.3, 8, 0.25


class Completion(Protocol):
    """The segmenter's view of a judge: a new movement, its points, the probability that it is complete."""

    def start(self) -> None: ...

    def add(self, t: float, p: np.ndarray) -> None: ...

    def probability(self) -> float | None: ...


class LetterCompletion:
    """A recognizer's running judgement of one body's movement in progress (one instance per body)."""

    def __init__(self, recognizer: Recognizer, trim_s: float = TRIM_S, min_points: int = MIN_POINTS,
                 min_duration_s: float = MIN_DURATION_S):
        self.recognizer = recognizer
        self._args = (trim_s, min_points, min_duration_s)
        self._movement: OnlineMovement | None = None

    @staticmethod
    def supported(recognizer: Recognizer) -> bool:
        """Whether the recognizer's incremental stream can say how complete a movement is."""
        return callable(getattr(recognizer.online_stream(), 'completion', None))

    def start(self) -> None:
        self._movement = OnlineMovement(self.recognizer, *self._args)

    def add(self, t: float, p: np.ndarray) -> None:
        if self._movement is None:
            self.start()
        try:
            self._movement.add(t, p)
        except ValueError:  # a repeated stamp or a non-finite point: the nodes skip it too
            pass

    def probability(self) -> float | None:
        if self._movement is None or not self._movement.ready():
            return None
        completion = getattr(self._movement.stream, 'completion', None)
        return completion() if completion is not None else None
