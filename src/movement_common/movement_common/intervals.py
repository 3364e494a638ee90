"""Time intervals (start, end in seconds): how much two overlap, and which of many overlaps one most.

One definition for every place that matches detected movements, recognitions or tags by time (Autotag's
suggestions and merge, the replay and house evaluations, the scale bench, the demo's labels).
"""

from __future__ import annotations

from collections.abc import Iterable


def overlap(a0: float, a1: float, b0: float, b1: float) -> float:
    """Length of the overlap of [a0, a1] and [b0, b1]; 0 for intervals that do not overlap (or only touch)."""
    return max(0.0, min(a1, b1) - max(a0, b0))


def most_overlapping(start: float, end: float, intervals: Iterable[tuple[float, float]]) -> int | None:
    """Index of the interval that overlaps [start, end] most (the first of equals), None if none overlaps it."""
    best, best_ov = None, 0.0
    for k, (a, b) in enumerate(intervals):
        ov = overlap(start, end, a, b)
        if ov > best_ov:
            best, best_ov = k, ov
    return best
