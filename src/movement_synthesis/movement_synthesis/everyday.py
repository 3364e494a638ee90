"""Everyday right-arm movements that are not letters, for the synthesiser: reaching, pointing, waving, ...

Why: in a house most arm movements are not letters, and a recognizer that only ever
saw letters calls each of them some letter. To measure (and tune) how well the graph
rejects them, the synthesiser mixes these movements with letters; their ground-truth
tags are labelled ``_other:<kind>`` (:data:`movement_common.tags.OTHER_PREFIX`) so an evaluation can tell
them apart from letters (:func:`movement_common.tags.is_letter_label`).

Each kind is a seeded generator of the right hand's path in the common axes of
:mod:`movement_common.layouts` (x the person's right, y up, z from the sensor to the
person, so "forward" for the person is -z), relative to the right shoulder, from the
rest pose back to the rest pose. Its random parameters (targets, hold times, amplitudes,
frequencies, number of cycles) are drawn from ranges that :class:`EverydayParams` scales:

- ``reach``: to a point 0.40-0.58 m away in front, hold (grasp), back;
- ``point``: arm almost straight towards a direction, hold, maybe sweep to a second one;
- ``wave``: hand up beside the head, 2-5 side-to-side cycles at 1.5-3 Hz;
- ``scratch_head``: hand to the head, small fast back-and-forth;
- ``stretch``: the hand (and the left one) high above the head, hold;
- ``gesture``: talking with the hands: smooth random excursions in front of the chest;
- ``pick_up``: down and forward to a low table, lift the object to the chest, put it down;
- ``drink``: cup from the table to the mouth, hold, back;
- ``wipe``: table-height back-and-forth strokes in front;
- ``phone``: hand to the ear, hold;
- ``check_watch``: right hand to the left wrist in front of the belly, hold;
- ``smooth_hair``: 1-3 strokes over the head from front to back;
- ``beckon``: "come here": the hand in front curls up and back 2-4 times;
- ``push_door``: forward to chest height, push, back;
- ``swipe``: 2-4 fast sideways strokes in front of the chest (a tablet, a fly);
- ``raise_hand``: up high beside the head as to ask a question, hold.

Two presets (:data:`PRESETS`) draw from different ranges: ``tune`` (the thresholds of the
letter gate are chosen on it) and ``test`` (evaluation only: faster and slower, larger,
further forward).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from movement_common.tags import OTHER_PREFIX

from .synth import Person, rest_hand


def other_label(kind: str) -> str:
    return f'{OTHER_PREFIX}{kind}'


@dataclass(frozen=True)
class EverydayParams:
    """Scales of the drawn parameters: each is a (low, high) range a factor is drawn from per movement."""

    name: str = 'tune'
    #: Multiplies durations (holds, transfers, oscillation cycle times): < 1 is faster.
    tempo: tuple[float, float] = (0.8, 1.2)
    #: Multiplies amplitudes of oscillations and excursions.
    size: tuple[float, float] = (0.8, 1.1)
    #: Extra forward distance (m) of targets in front of the body.
    forward_m: tuple[float, float] = (0.0, 0.05)


PRESETS = {
    'tune': EverydayParams('tune'),
    'test': EverydayParams('test', tempo=(0.65, 1.45), size=(0.9, 1.35), forward_m=(-0.03, 0.1)),
}

#: Offset of the resting right hand from the right shoulder.
_REST = rest_hand(Person(), +1)
#: Joint-space reach limit (shoulder to hand) the targets stay within.
_REACH = 0.60


class _Path:
    """Builds a right-hand path (shoulder-relative) from minimum-jerk transfers, holds and oscillations."""

    def __init__(self, rate_hz: float, rng: np.random.Generator, p: EverydayParams):
        self.rate, self.rng = rate_hz, rng
        self.tempo = float(rng.uniform(*p.tempo))
        self.size = float(rng.uniform(*p.size))
        self.fwd = float(rng.uniform(*p.forward_m))
        self.pts: list[np.ndarray] = [_REST[None].copy()]

    @property
    def here(self) -> np.ndarray:
        return self.pts[-1][-1]

    def _n(self, seconds: float) -> int:
        return max(2, round(seconds * self.tempo * self.rate))

    def to(self, target, seconds: float) -> _Path:
        target = _within_reach(np.asarray(target, float))
        n = self._n(seconds)
        s = np.arange(1, n + 1) / n
        s = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
        self.pts.append(self.here + s[:, None] * (target - self.here))
        return self

    def hold(self, seconds: float, tremor_m: float = 0.004) -> _Path:
        n = self._n(seconds)
        t = np.arange(n) / self.rate
        drift = np.column_stack([tremor_m * np.sin(2 * np.pi * f * t + ph) for f, ph in
                                 zip(self.rng.uniform(0.3, 1.2, 3), self.rng.uniform(0, 2 * np.pi, 3), strict=True)])
        self.pts.append(self.here + drift - drift[0])
        return self

    def oscillate(self, axis, amp_m: float, freq_hz: float, cycles: float, second_axis=None,
                  second_amp_m: float = 0.0) -> _Path:
        """Sinusoidal back-and-forth about the current point (a ramped envelope: starts and ends still)."""
        freq = freq_hz / self.tempo
        n = max(2, round(cycles / freq * self.rate))
        t = np.arange(1, n + 1) / self.rate
        env = np.sin(np.pi * np.arange(1, n + 1) / (n + 1)) ** 0.5
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        move = (amp_m * self.size * env * np.sin(2 * np.pi * freq * t))[:, None] * a
        if second_axis is not None:
            b = np.asarray(second_axis, float) / np.linalg.norm(second_axis)
            move += (second_amp_m * self.size * env * np.sin(4 * np.pi * freq * t))[:, None] * b
        self.pts.append(np.array([_within_reach(q) for q in self.here + move]))
        return self

    def wander(self, seconds: float, amp_m: float, plane=((1, 0, 0), (0, 1, 0), (0, 0, 1)),
               weights=(1.0, 1.0, 0.5)) -> _Path:
        """Smooth random excursions (sum of sinusoids of random frequency and phase per axis)."""
        n = self._n(seconds)
        t = np.arange(1, n + 1) / self.rate
        env = np.sin(np.pi * np.arange(1, n + 1) / (n + 1))
        move = np.zeros((n, 3))
        for axis, w in zip(plane, weights, strict=True):
            sig = sum(self.rng.uniform(0.3, 1.0) * np.sin(2 * np.pi * f * t + ph)
                      for f, ph in zip(self.rng.uniform(0.4, 1.8, 3), self.rng.uniform(0, 2 * np.pi, 3), strict=True))
            move += (w * amp_m * self.size * env * sig / 2)[:, None] * np.asarray(axis, float)
        self.pts.append(np.array([_within_reach(q) for q in self.here + move]))
        return self

    def rest(self, seconds: float) -> np.ndarray:
        self.to(_REST, seconds)
        return np.concatenate(self.pts[1:])


def _within_reach(q: np.ndarray) -> np.ndarray:
    d = float(np.linalg.norm(q))
    return q if d <= _REACH else q * (_REACH / d)


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _reach(b: _Path, r: np.random.Generator) -> np.ndarray:
    target = (_u(r, -0.2, 0.3), _u(r, -0.35, 0.05), -_u(r, 0.40, 0.55) - b.fwd)
    b.to(target, _u(r, 0.6, 1.0)).hold(_u(r, 0.2, 0.9), 0.01)
    return b.rest(_u(r, 0.6, 1.0))


def _point(b: _Path, r: np.random.Generator) -> np.ndarray:
    direction = np.array([_u(r, -0.4, 0.8), _u(r, -0.1, 0.4), -1.0])
    b.to(0.6 * direction / np.linalg.norm(direction), _u(r, 0.5, 0.9)).hold(_u(r, 0.8, 2.0))
    if r.random() < 0.5:
        second = direction + np.array([_u(r, -0.6, 0.6), _u(r, -0.2, 0.2), 0.0])
        b.to(0.6 * second / np.linalg.norm(second), _u(r, 0.5, 1.0)).hold(_u(r, 0.5, 1.5))
    return b.rest(_u(r, 0.6, 1.0))


def _wave(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, 0.1, 0.3), _u(r, 0.15, 0.35), -_u(r, 0.1, 0.35) - b.fwd), _u(r, 0.5, 0.9))
    b.oscillate((1, 0, 0.2), _u(r, 0.08, 0.16), _u(r, 1.5, 3.0), int(r.integers(2, 6)), (0, 1, 0), 0.02)
    return b.rest(_u(r, 0.6, 1.0))


def _scratch_head(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.15, -0.05), _u(r, 0.22, 0.3), _u(r, -0.05, 0.05)), _u(r, 0.6, 0.9))
    b.oscillate((_u(r, -1, 1), 1, 0.3), _u(r, 0.015, 0.035), _u(r, 3.0, 5.0), int(r.integers(4, 12)))
    return b.rest(_u(r, 0.6, 0.9))


def _stretch(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.05, 0.15), _u(r, 0.5, 0.6), -_u(r, 0.0, 0.2)), _u(r, 0.8, 1.3)).hold(_u(r, 0.8, 2.0), 0.01)
    return b.rest(_u(r, 0.8, 1.3))


def _gesture(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.1, 0.15), _u(r, -0.35, -0.15), -_u(r, 0.2, 0.42) - b.fwd), _u(r, 0.4, 0.8))
    b.wander(_u(r, 2.0, 6.0), _u(r, 0.06, 0.14))
    return b.rest(_u(r, 0.5, 0.9))


def _pick_up(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.1, 0.2), -_u(r, 0.45, 0.55), -_u(r, 0.2, 0.3) - b.fwd), _u(r, 0.8, 1.2)).hold(_u(r, 0.2, 0.6))
    b.to((_u(r, -0.2, 0.0), _u(r, -0.3, -0.15), -_u(r, 0.25, 0.35)), _u(r, 0.6, 1.0)).hold(_u(r, 0.5, 1.5))
    b.to((_u(r, -0.1, 0.2), -_u(r, 0.45, 0.55), -_u(r, 0.2, 0.3) - b.fwd), _u(r, 0.6, 1.0)).hold(_u(r, 0.2, 0.5))
    return b.rest(_u(r, 0.6, 0.9))


def _drink(b: _Path, r: np.random.Generator) -> np.ndarray:
    table = (_u(r, -0.05, 0.15), -_u(r, 0.35, 0.45), -_u(r, 0.3, 0.4) - b.fwd)
    b.to(table, _u(r, 0.7, 1.0)).hold(_u(r, 0.2, 0.4))
    b.to((_u(r, -0.15, -0.1), _u(r, 0.12, 0.18), -_u(r, 0.1, 0.16)), _u(r, 0.8, 1.2)).hold(_u(r, 1.0, 2.5), 0.008)
    b.to(table, _u(r, 0.8, 1.1)).hold(_u(r, 0.2, 0.4))
    return b.rest(_u(r, 0.6, 0.9))


def _wipe(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.05, 0.15), -_u(r, 0.3, 0.42), -_u(r, 0.3, 0.42) - b.fwd), _u(r, 0.6, 1.0))
    b.oscillate((1, 0, _u(r, -0.4, 0.4)), _u(r, 0.1, 0.22), _u(r, 0.8, 1.8), int(r.integers(2, 6)), (0, 0, 1), 0.04)
    return b.rest(_u(r, 0.6, 0.9))


def _phone(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.12, -0.08), _u(r, 0.18, 0.24), _u(r, -0.03, 0.03)), _u(r, 0.7, 1.0)).hold(_u(r, 2.0, 5.0), 0.006)
    return b.rest(_u(r, 0.7, 1.0))


def _check_watch(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.32, -0.25), _u(r, -0.35, -0.25), -_u(r, 0.25, 0.33)), _u(r, 0.6, 0.9)).hold(_u(r, 0.8, 2.0))
    return b.rest(_u(r, 0.6, 0.9))


def _smooth_hair(b: _Path, r: np.random.Generator) -> np.ndarray:
    for _ in range(int(r.integers(1, 4))):
        b.to((_u(r, -0.15, -0.08), _u(r, 0.3, 0.35), -_u(r, 0.05, 0.12)), _u(r, 0.4, 0.7))
        b.to((_u(r, -0.15, -0.08), _u(r, 0.25, 0.3), _u(r, 0.08, 0.14)), _u(r, 0.4, 0.7))
    return b.rest(_u(r, 0.6, 0.9))


def _beckon(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, 0.0, 0.15), _u(r, -0.25, -0.1), -_u(r, 0.35, 0.45) - b.fwd), _u(r, 0.5, 0.8))
    b.oscillate((0, 0.6, 1), _u(r, 0.05, 0.1), _u(r, 1.2, 2.2), int(r.integers(2, 5)))
    return b.rest(_u(r, 0.5, 0.8))


def _push_door(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, -0.05, 0.15), _u(r, -0.2, 0.0), -_u(r, 0.38, 0.45) - b.fwd), _u(r, 0.6, 0.9)).hold(_u(r, 0.2, 0.4))
    b.to(b.here + np.array([0.0, 0.0, -_u(r, 0.06, 0.12)]), _u(r, 0.5, 0.8)).hold(_u(r, 0.2, 0.6))
    return b.rest(_u(r, 0.6, 0.9))


def _swipe(b: _Path, r: np.random.Generator) -> np.ndarray:
    y, z = _u(r, -0.3, -0.1), -_u(r, 0.33, 0.45) - b.fwd
    b.to((_u(r, 0.15, 0.25), y, z), _u(r, 0.5, 0.8))
    for _ in range(int(r.integers(2, 5))):
        b.to((_u(r, -0.15, -0.05), y + _u(r, -0.04, 0.04), z), _u(r, 0.2, 0.35)).hold(_u(r, 0.1, 0.3))
        b.to((_u(r, 0.15, 0.25), y + _u(r, -0.04, 0.04), z), _u(r, 0.35, 0.6))
    return b.rest(_u(r, 0.5, 0.8))


def _raise_hand(b: _Path, r: np.random.Generator) -> np.ndarray:
    b.to((_u(r, 0.0, 0.1), _u(r, 0.45, 0.58), -_u(r, 0.05, 0.2)), _u(r, 0.6, 1.0)).hold(_u(r, 1.0, 3.0), 0.008)
    return b.rest(_u(r, 0.6, 1.0))


#: Every kind and its generator.
KINDS: dict[str, Callable[[_Path, np.random.Generator], np.ndarray]] = {
    'reach': _reach, 'point': _point, 'wave': _wave, 'scratch_head': _scratch_head, 'stretch': _stretch,
    'gesture': _gesture, 'pick_up': _pick_up, 'drink': _drink, 'wipe': _wipe, 'phone': _phone,
    'check_watch': _check_watch, 'smooth_hair': _smooth_hair, 'beckon': _beckon, 'push_door': _push_door,
    'swipe': _swipe, 'raise_hand': _raise_hand,
}


def movement_path(kind: str, rng: np.random.Generator, params: EverydayParams, rate_hz: float) -> np.ndarray:
    """The right hand's path (n, 3), relative to the right shoulder, common axes, for one movement of ``kind``.

    It starts just after the rest pose and ends at it (the frames at rest before and after are the caller's).
    """
    if kind not in KINDS:
        raise ValueError(f'unknown everyday movement {kind!r}; known: {", ".join(KINDS)}')
    return KINDS[kind](_Path(rate_hz, rng, params), rng)


def kind_sequence(n: int, rng: np.random.Generator) -> list[str]:
    """``n`` kinds, every kind about equally often, in a seeded order."""
    kinds = list(KINDS)
    out = [kinds[k % len(kinds)] for k in range(n)]
    return [out[int(k)] for k in rng.permutation(n)]
