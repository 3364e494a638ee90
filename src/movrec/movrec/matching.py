"""Which detected movement is which tagged one: the matching rule of ``movrec demo`` and ``movrec replay-eval``."""

from __future__ import annotations

from movement_common.intervals import most_overlapping

#: Boundary tolerance when segments are compared with tags (the issue's F1 criterion).
TOLERANCE_S = 0.3


def match_tags(segments: list[tuple[float, float]], tags, tolerance: float = TOLERANCE_S) -> dict[int, int]:
    """Segment index -> tag index, one to one, boundaries both within ``tolerance`` (closest first)."""
    pairs = []
    for i, (a, b) in enumerate(segments):
        for j, tag in enumerate(tags):
            err = max(abs(a - tag.start_s), abs(b - tag.end_s))
            if err <= tolerance:
                pairs.append((err, i, j))
    out: dict[int, int] = {}
    used: set[int] = set()
    for _, i, j in sorted(pairs):
        if i not in out and j not in used:
            out[i] = j
            used.add(j)
    return out


def overlap_tag(a: float, b: float, tags) -> int | None:
    """The tag overlapping [a, b] most, for labelling a segment whose boundaries are off."""
    return most_overlapping(a, b, ((tag.start_s, tag.end_s) for tag in tags))
