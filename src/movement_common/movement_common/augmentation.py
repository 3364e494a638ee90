"""Seeded training-data augmentation: the same movement performed with a different timing.

People never write a letter twice with the same speed profile. A recognizer
that compares trajectories point by point (as the DMP's reproduction metric
does) learns that invariance from a few time-warped copies of each training
example, instead of paying for time warping at every recognition as DTW does.
"""

from __future__ import annotations

import numpy as np

from .trajectory import normalize_positions


def smooth_warp(n: int, rng: np.random.Generator, strength: float, harmonics: int = 3) -> np.ndarray:
    """A random monotone map of [0, 1] onto itself: u + sum_k a_k sin(k pi u), a_k ~ N(0, strength / k)."""
    u = np.linspace(0.0, 1.0, n)
    for _ in range(20):
        a = rng.normal(0.0, strength, harmonics) / np.arange(1, harmonics + 1)
        w = u + sum(a[k] * np.sin((k + 1) * np.pi * u) for k in range(harmonics))
        if np.all(np.diff(w) > 0):
            return w
    return u


def piecewise_warp(n: int, rng: np.random.Generator, strength: float, segments: int = 8) -> np.ndarray:
    """A random monotone map with a different speed in each of ``segments`` pieces (log-normal speeds)."""
    speeds = np.exp(rng.normal(0.0, strength, segments))
    knots = np.concatenate([[0.0], np.cumsum(speeds)])
    return np.interp(np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, segments + 1), knots / knots[-1])


def time_warp(x: np.ndarray, warp: np.ndarray) -> np.ndarray:
    """Resample ``x`` (n, d), taken at equally spaced times on [0, 1], at the warped times ``warp``."""
    u = np.linspace(0.0, 1.0, x.shape[0])
    return np.column_stack([np.interp(warp, u, x[:, k]) for k in range(x.shape[1])])


def gaps_warp(n: int, rng: np.random.Generator, max_gaps: int = 3, max_fraction: float = 0.08) -> np.ndarray:
    """A map that skips 1..``max_gaps`` random stretches (each up to ``max_fraction``), as lost frames do.

    The kept samples are spread over the whole duration again, so the result jumps where
    data went missing, like a recording with tracking drop-outs.
    """
    keep = np.ones(n, dtype=bool)
    for _ in range(int(rng.integers(1, max_gaps + 1))):
        length = round(rng.uniform(0.01, max_fraction) * n)
        start = int(rng.integers(0, max(1, n - length)))
        keep[start:start + length] = False
    kept = np.flatnonzero(keep) / (n - 1)
    return np.interp(np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, kept.size), kept)


def random_time_warps(x: np.ndarray, copies: int, strength: float, rng: np.random.Generator,
                      gaps: bool = True) -> list[np.ndarray]:
    """``copies`` re-timed versions of ``x``: smooth speed changes, piecewise ones and (optionally) gaps.

    ``strength`` is the amplitude of the smooth warps (fraction of the duration); the
    piecewise warps use log-speed deviations of ``6 * strength``. The kinds take turns.
    """
    kinds = 3 if gaps else 2
    out = []
    for i in range(copies):
        kind = i % kinds
        if kind == 0:
            w = smooth_warp(x.shape[0], rng, strength)
        elif kind == 1:
            w = piecewise_warp(x.shape[0], rng, 6.0 * strength)
        else:
            w = gaps_warp(x.shape[0], rng)
        out.append(time_warp(x, w))
    return out


def writer_variations(x: np.ndarray, copies: int, rng: np.random.Generator, degrees: float = 30.0,
                      log_scale: float = 0.25, warp: float = 0.1, translate: str = 'start',
                      scale: str = 'range') -> list[np.ndarray]:
    """``copies`` versions of a preprocessed trajectory as other people might write it: re-timed by a smooth
    warp, turned by up to ``degrees`` in the plane of its first two coordinates, each coordinate scaled by
    exp(N(0, ``log_scale``)) (another aspect ratio), then normalised again (``translate``, ``scale``).

    A model trained on a few people's examples otherwise knows only their slant, proportions and speed
    profile; these copies teach it what changes between writers, at no cost at recognition time.
    """
    out = []
    for _ in range(int(copies)):
        y = time_warp(x, smooth_warp(x.shape[0], rng, warp))
        if y.shape[1] >= 2 and degrees > 0:
            a = np.deg2rad(rng.uniform(-degrees, degrees))
            turn = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
            y = np.hstack([y[:, :2] @ turn, y[:, 2:]])
        y = y * np.exp(rng.normal(0.0, log_scale, y.shape[1]))
        out.append(normalize_positions(y, translate, scale))
    return out
