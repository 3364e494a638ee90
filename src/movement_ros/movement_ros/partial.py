"""Where the letter begins in a movement in progress (ROS-free): early recognition starts there.

The motion detector's state goes active when the filtered hand speed crosses its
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

import numpy as np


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
    h = window_s / 2
    lo = np.searchsorted(t, t - h)
    hi = np.minimum(np.searchsorted(t, t + h, side='right') - 1, len(t) - 1)
    dt = t[hi] - t[lo]
    with np.errstate(invalid='ignore', divide='ignore'):
        speed = np.where(dt > 0, np.linalg.norm(x[hi] - x[lo], axis=1) / dt, np.inf)
    seen = t + h <= t[-1]
    cand = np.nonzero((t <= t[0] + search_s) & seen & np.isfinite(speed))[0]
    if not cand.size:
        return 0
    slow = cand[speed[cand] <= speed[cand].min() + slack_mps]
    return int(slow[-1])
