"""ROS4HRI (REP-155) body ids for the detector's bodies: short random ids, never handed out twice.

The detector names each appearance of a body ``<sensor id>_<n>`` (``n`` counts appearances in that detector run),
so after a detector restart ``1_1`` means another person than before. REP-155 ids must never be reused, so
the bridge gives every appearance a fresh random id (:meth:`BodyIds.new_id`, never one it issued before) and
forgets it when the body is gone (unseen for ``timeout_s``). A restarted detector is silent for longer than that
(a respawn waits 1 s, a start takes seconds), so its bodies come back as new appearances with new ids. (The
appearance numbers cannot tell a restart: the first frames of two bodies reach the bridge in any order.)
"""

from __future__ import annotations

import random
import string
from dataclasses import dataclass

ID_CHARS = string.ascii_lowercase
ID_LENGTH = 5

@dataclass
class Tracked:
    hri_id: str
    camera: str
    body_id: str
    last_seen: float


class BodyIds:
    """(camera, detector body id) -> REP-155 id; ``rng`` only for tests that want a seed."""

    def __init__(self, timeout_s: float = 1.0, rng: random.Random | None = None):
        self.timeout_s = timeout_s
        self.rng = rng or random.SystemRandom()
        self.tracked: dict[tuple[str, str], Tracked] = {}
        self.issued: set[str] = set()

    def new_id(self) -> str:
        while True:
            candidate = ''.join(self.rng.choice(ID_CHARS) for _ in range(ID_LENGTH))
            if candidate not in self.issued:
                self.issued.add(candidate)
                return candidate

    def seen(self, camera: str, body_id: str, now: float) -> Tracked:
        """The body's id: the one it has while tracked, a new one for a new appearance."""
        key = (camera, body_id)
        t = self.tracked.get(key)
        if t is None:
            t = self.tracked[key] = Tracked(self.new_id(), camera, body_id, now)
        t.last_seen = now
        return t

    def expire(self, now: float) -> list[Tracked]:
        gone = [t for t in self.tracked.values() if now - t.last_seen > self.timeout_s]
        for t in gone:
            del self.tracked[(t.camera, t.body_id)]
        return gone

    @property
    def ids(self) -> list[str]:
        return sorted(t.hri_id for t in self.tracked.values())
