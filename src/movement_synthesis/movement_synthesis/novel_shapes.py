"""Shapes outside the LASA vocabulary, written with human-like variability: the open-set development set.

Why: a recognizer trained on 30 letters must say ``unknown`` for a circle, a star or a bracket, and its
rejection threshold has to be chosen on shapes it never learned. These are made here, never taken from
the recordings the project is judged on. Each family is a single stroke given by corner points or a
parametric curve; every example draws its own:

- geometry: rotation (+-20 deg), aspect ratio (x0.7-1.4), shear, each corner moved by up to 8 % of the
  size, corners rounded by a random radius, a random start (closed curves) and direction where people
  differ (clockwise or not), sometimes a small hook at the start or end;
- timing: speed following the two-thirds power law of human drawing (slower in curves and corners) with a
  random tempo, 1-4 s long, sampled at 30 Hz with +-20 % jitter (a Kinect-like stream);
- sensor: white jitter of 0.2-1 % of the size and a slow drift.

``NEAR_VOCABULARY`` names the families that are nearly a LASA shape (a caret is LASA's Angle, a left
square bracket its Sharpc, a check mark close to Khamesh): they may fairly pass as that letter and are
reported apart.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from movement_common.trajectory import Sample

from .everyday import other_label

Points = np.ndarray


def _polyline(*pts: tuple[float, float]) -> Callable[[np.random.Generator], Points]:
    return lambda rng: np.array(pts, dtype=float)


def _curve(f: Callable[[np.ndarray], Points], closed: bool = False, turns: float = 1.0):
    def make(rng: np.random.Generator) -> Points:
        u = np.linspace(0.0, 1.0, 200)
        if closed:  # people start a closed curve anywhere and go either way
            u = (u + rng.uniform(0.0, 1.0)) % 1.0 if rng.random() < 0.5 else u
            u = u[::-1] if rng.random() < 0.5 else u
            u = np.unwrap(2 * np.pi * u) / (2 * np.pi)
        return f(u * turns)
    return make


def _circle(u):
    return np.column_stack([np.cos(2 * np.pi * u), np.sin(2 * np.pi * u)])


def _infinity(u):
    a = 2 * np.pi * u
    return np.column_stack([np.sin(a), np.sin(a) * np.cos(a)])


def _heart(u):
    a = 2 * np.pi * u
    return np.column_stack([16 * np.sin(a) ** 3, 13 * np.cos(a) - 5 * np.cos(2 * a) - 2 * np.cos(3 * a)
                            - np.cos(4 * a)]) / 16


def _star(rng):
    a = np.pi / 2 + np.arange(6) * 4 * np.pi / 5
    return np.column_stack([np.cos(a), np.sin(a)])


def _spiral_make(rng):
    turns = rng.uniform(1.8, 3.0)
    u = np.linspace(0.0, turns, 300)
    r = 0.1 + 0.9 * u / turns
    pts = np.column_stack([r * np.cos(2 * np.pi * u), r * np.sin(2 * np.pi * u)])
    return pts[::-1] if rng.random() < 0.5 else pts


def _zigzag(rng):
    n = int(rng.integers(4, 7))
    return np.column_stack([np.arange(n + 1) / n, np.arange(n + 1) % 2])


def _pigtail(rng):
    u = np.linspace(0.0, 1.0, 200)
    x = u + 0.35 * np.sin(2 * np.pi * u) * (np.abs(u - 0.5) < 0.5)
    y = 0.6 * np.sin(np.pi * u) + 0.35 * (1 - np.cos(2 * np.pi * u))
    return np.column_stack([x, y])


def _question(rng):
    a = np.linspace(np.pi, -np.pi / 2, 120)
    top = np.column_stack([0.5 * np.cos(a), 0.6 + 0.4 * np.sin(a)])
    return np.vstack([top, [[0.0, 0.05]]])


#: Family name -> generator of its clean control shape (points in the order they are drawn).
FAMILIES: dict[str, Callable[[np.random.Generator], Points]] = {
    'circle': _curve(_circle, closed=True),
    'ellipse': lambda rng: _curve(_circle, closed=True)(rng) * [1.0, 0.45],
    'triangle': _polyline((0, 0), (0.5, 0.9), (1, 0), (0, 0)),
    'square': _polyline((0, 1), (0, 0), (1, 0), (1, 1), (0, 1)),
    'rectangle': _polyline((0, 0.55), (1, 0.55), (1, 0), (0, 0), (0, 0.55)),
    'diamond': _polyline((0.5, 1), (0, 0.5), (0.5, 0), (1, 0.5), (0.5, 1)),
    'star': _star,
    'right_square_bracket': _polyline((0, 1), (0.45, 1), (0.45, 0), (0, 0)),
    'left_curly_brace': lambda rng: _brace(rng, -1.0),
    'right_curly_brace': lambda rng: _brace(rng, 1.0),
    'right_parenthesis': _curve(lambda u: np.column_stack([0.35 * np.sin(np.pi * u), 1 - u])),
    'spiral': _spiral_make,
    'zigzag': _zigzag,
    'x_stroke': _polyline((0, 1), (1, 0), (1, 1), (0, 0)),
    'arrow_right': _polyline((0, 0.5), (1, 0.5), (0.75, 0.8), (1, 0.5), (0.75, 0.2)),
    'pigtail': _pigtail,
    'infinity': _curve(_infinity),
    'heart': _curve(_heart),
    'digit_0': _curve(lambda u: np.column_stack([0.6 * np.sin(-2 * np.pi * u), np.cos(2 * np.pi * u)])),
    'digit_1': _polyline((0.2, 0.75), (0.55, 1), (0.55, 0)),
    'digit_3': _curve(lambda u: _three(u)),
    'digit_4': _polyline((0.6, 1), (0, 0.35), (0.85, 0.35)),
    'digit_6': _curve(lambda u: _six(u)),
    'digit_8': _curve(lambda u: np.column_stack([0.5 * np.sin(4 * np.pi * u), 0.5 * np.cos(2 * np.pi * u)])),
    'digit_9': _curve(lambda u: _nine(u)),
    'question_mark': _question,
    'lightning': _polyline((0.6, 1), (0.2, 0.5), (0.7, 0.5), (0.3, 0)),
    'loop_line': _curve(lambda u: np.column_stack([u * 2 + 0.3 * np.sin(6 * np.pi * u),
                                                    0.3 - 0.3 * np.cos(6 * np.pi * u)])),
    # nearly a vocabulary shape (see NEAR_VOCABULARY)
    'caret': _polyline((0, 0), (0.5, 1), (1, 0)),
    'v_mark': _polyline((0, 1), (0.5, 0), (1, 1)),
    'check_mark': _polyline((0, 0.45), (0.3, 0), (1, 1)),
    'left_square_bracket': _polyline((0.45, 1), (0, 1), (0, 0), (0.45, 0)),
    'left_parenthesis': _curve(lambda u: np.column_stack([-0.35 * np.sin(np.pi * u), 1 - u])),
}

NEAR_VOCABULARY = {'caret': 'Angle', 'check_mark': 'Khamesh', 'left_square_bracket': 'Sharpc',
                   'left_parenthesis': 'CShape', 'v_mark': 'Angle'}


def _brace(rng, side: float) -> Points:
    u = np.linspace(0.0, 1.0, 200)
    x = side * (0.12 * np.cos(2 * np.pi * u) - 0.3 * np.exp(-((u - 0.5) / 0.06) ** 2))
    return np.column_stack([x, 1 - u])


def _three(u):
    a = np.where(u < 0.5, np.pi * (0.8 - 3.2 * u), np.pi * (0.8 - 3.2 * (u - 0.5)))
    y0 = np.where(u < 0.5, 0.75, 0.25)
    return np.column_stack([0.4 * np.cos(a), y0 + 0.25 * np.sin(a)])


def _six(u):
    top = np.column_stack([0.3 - 0.6 * u / 0.4, 1 - 0.7 * u / 0.4])
    b = np.pi + 2 * np.pi * (u - 0.4) / 0.6
    loop = np.column_stack([0.3 * np.cos(b), 0.3 + 0.3 * np.sin(b)])
    return np.where((u < 0.4)[:, None], top, loop)


def _nine(u):
    b = 2 * np.pi * np.clip(u / 0.6, 0, 1)
    loop = np.column_stack([0.3 + 0.3 * np.cos(b), 0.7 + 0.3 * np.sin(b)])
    stem = np.column_stack([0.6 * np.ones_like(u), 0.7 - 0.7 * (u - 0.6) / 0.4])
    return np.where((u < 0.6)[:, None], loop, stem)


def _round_corners(p: Points, radius: float) -> Points:
    """Resample the path by arc length and smooth it with a Gaussian of ``radius`` (fraction of its length)."""
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = 400
    grid = np.linspace(0.0, s[-1], n)
    q = np.column_stack([np.interp(grid, s, p[:, k]) for k in range(2)])
    sigma = max(radius * n, 0.5)
    k = np.arange(-int(3 * sigma), int(3 * sigma) + 1)
    w = np.exp(-0.5 * (k / sigma) ** 2)
    w /= w.sum()
    padded = np.vstack([np.repeat(q[:1], len(k) // 2, 0), q, np.repeat(q[-1:], len(k) // 2, 0)])
    return np.column_stack([np.convolve(padded[:, d], w, mode='valid') for d in range(2)])


def _power_law_times(p: Points, duration: float, rng: np.random.Generator) -> np.ndarray:
    """Times of the path's points: speed proportional to curvature^(-1/3) (two-thirds power law), bell-shaped
    at the start and end, normalised to ``duration``."""
    d1 = np.gradient(p, axis=0)
    d2 = np.gradient(d1, axis=0)
    speed_geo = np.linalg.norm(d1, axis=1) + 1e-12
    curvature = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed_geo ** 3
    u = np.linspace(0.0, 1.0, len(p))
    v = (curvature + 0.5) ** (-1.0 / 3.0) * (0.15 + np.sin(np.pi * u) ** rng.uniform(0.3, 0.8))
    v *= np.exp(np.convolve(rng.normal(0, 0.15, len(p)), np.ones(25) / 25, mode='same'))
    dt = speed_geo / v
    t = np.concatenate([[0.0], np.cumsum(0.5 * (dt[1:] + dt[:-1]))])
    return t * duration / t[-1]


def write_shape(family: str, rng: np.random.Generator, rate_hz: float = 30.0) -> Sample:
    """One example of ``family`` as a raw 2-D trajectory (metres, seconds; label ``_novel:<family>``)."""
    p = np.asarray(FAMILIES[family](rng), dtype=float)
    p = p - p.mean(axis=0)
    size = float(np.ptp(p, axis=0).max()) or 1.0
    p = p / size
    if len(p) < 20:  # corner points: move each corner a little
        p = p + rng.normal(0.0, 0.04, p.shape)
    if rng.random() < 0.3:  # a small hook where the pen comes in or leaves
        end = rng.random() < 0.5
        th = rng.uniform(0, 2 * np.pi)
        hook = (p[-1] if end else p[0]) + 0.06 * np.array([[np.cos(th), np.sin(th)]])
        p = np.vstack([p, hook]) if end else np.vstack([hook, p])
    p = _round_corners(p, rng.uniform(0.005, 0.03))
    return Sample(f'_novel:{family}', *_write_path(p, rng, rate_hz))


def rewrite(sample: Sample, rng: np.random.Generator, rate_hz: float = 30.0) -> Sample:
    """A known letter written again with the variability of :func:`write_shape` (rotation, aspect, shear, size,
    power-law timing, jitter, drift): what the open-set threshold must still accept of another writer."""
    p = np.asarray(sample.x, dtype=float)[:, :2]
    return Sample(sample.label, *_write_path(p - p.mean(axis=0), rng, rate_hz), source=sample.source)


def _write_path(p: Points, rng: np.random.Generator, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and positions of a person writing the path ``p`` (in drawing order) in the air, as a sensor sees it."""
    angle = np.deg2rad(rng.uniform(-20, 20))
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    shear = np.array([[1.0, rng.uniform(-0.15, 0.15)], [0.0, 1.0]])
    aspect = np.exp(rng.uniform(np.log(0.7), np.log(1.4)))
    p = p @ (rot @ shear @ np.diag([aspect, 1.0])).T
    scale = rng.uniform(0.15, 0.5)  # metres
    p = p / np.ptp(p, axis=0).max() * scale
    duration = rng.uniform(1.0, 4.0)
    t_path = _power_law_times(p, duration, rng)
    n = max(12, round(duration * rate_hz))
    t = np.sort(np.clip(np.linspace(0.0, duration, n) + rng.uniform(-0.2, 0.2, n) / rate_hz, 0.0, duration))
    t[0], t[-1] = 0.0, duration
    t = np.unique(t)
    x = np.column_stack([np.interp(t, t_path, p[:, k]) for k in range(2)])
    x += rng.normal(0.0, rng.uniform(0.002, 0.01) * scale, x.shape)
    x += np.outer(t / duration, rng.normal(0.0, 0.02 * scale, 2))
    return t, x


def novel_shapes(per_family: int = 10, seed: int = 0, families: Sequence[str] | None = None) -> list[Sample]:
    """``per_family`` seeded examples of every family (all of :data:`FAMILIES` by default)."""
    rng = np.random.default_rng(seed)
    return [write_shape(f, rng) for f in (families or FAMILIES) for _ in range(per_family)]


def novel_movements(n: int, seed: int = 0, shapes: Sequence[Sample] | None = None) -> list[Sample]:
    """``n`` shapes, the families in turn, labelled as non-letters (``_other:novel_<family>``: the house
    evaluations count an answer on them as a false letter) for a synthesised scene (``make-bag --scene novel``).
    Generated here by default; from ``shapes`` (labelled ``_novel:<family>``, e.g. other people's gesture logs,
    :mod:`movrec.gesture_logs`) when given: a seeded choice, each family's examples before any is repeated."""
    rng = np.random.default_rng([seed, 7])
    if shapes is None:
        names = list(FAMILIES)
        chosen = [write_shape(names[i % len(names)], rng) for i in range(n)]
    else:
        by_family: dict[str, list[Sample]] = {}
        for s in shapes:
            by_family.setdefault(s.label.split(':', 1)[-1], []).append(s)
        if not by_family:
            raise ValueError('no shapes to choose from')
        order = [sorted(by_family)[int(k)] for k in rng.permutation(len(by_family))]
        left = {f: [by_family[f][int(k)] for k in rng.permutation(len(by_family[f]))] for f in order}
        chosen = []
        while len(chosen) < n:
            for f in order:
                if len(chosen) < n:
                    chosen.append(left[f].pop() if left[f] else by_family[f][int(rng.integers(len(by_family[f])))])
    out = []
    for i, s in enumerate(chosen):
        family = s.label.split(':', 1)[-1]
        out.append(Sample(other_label(f'novel_{family}'), s.t, s.x, source=s.source or f'novel:{family}:{i}'))
    return out
