"""Trajectories and the thesis preprocessing (section 4.1.1).

A trajectory is a pair of arrays: times ``t`` of shape (n,) in seconds and
positions ``x`` of shape (n, d). Recognizers compare trajectories only after
:func:`preprocess`, which removes what should not matter for the class of a
movement: its sampling, its duration, where it starts and how big it is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

#: Thesis 4.1.1: "the number of data points were fixed at 150".
N_POINTS = 150
#: Thesis 4.1.1: "the time duration were scaled to a constant value of 10".
DURATION = 10.0
#: A dimension whose range is below this fraction of the largest range is
#: treated as flat: scaling it to range 1 would only magnify sensor noise.
FLAT_RANGE_FRACTION = 1e-6
_TINY = float(np.finfo(float).tiny)
#: Largest magnitude of a time or coordinate: far beyond any unit, small enough that ranges and differences
#: stay finite (1e308 - (-1e308) is infinite).
MAX_COORDINATE = 1e100


class TrajectoryError(ValueError):
    """A trajectory that cannot be used (too short, non-finite, bad time axis)."""


@dataclass
class Sample:
    """One labelled movement: what datasets yield and recognizers train on."""

    label: str
    t: np.ndarray
    x: np.ndarray
    source: str = ''
    meta: dict = field(default_factory=dict)

    @property
    def dims(self) -> int:
        return int(self.x.shape[1])


def check_trajectory(t: np.ndarray, x: np.ndarray, min_points: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Return ``t`` and ``x`` as float arrays, or raise :class:`TrajectoryError` saying why."""
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] != t.shape[0]:
        raise TrajectoryError(f'times ({t.shape[0]}) and positions {x.shape} do not match')
    if t.shape[0] < min_points:
        raise TrajectoryError(f'{t.shape[0]} points, at least {min_points} needed')
    if not (np.isfinite(t).all() and np.isfinite(x).all()):
        raise TrajectoryError('non-finite time or coordinate')
    if np.abs(x).max() > MAX_COORDINATE or np.abs(t).max() > MAX_COORDINATE:
        raise TrajectoryError(f'a time or coordinate beyond +-{MAX_COORDINATE:g} (differences would overflow)')
    if (t[1:] <= t[:-1]).any():
        raise TrajectoryError('time is not strictly increasing')
    return t, x


def window_speed(t: np.ndarray, x: np.ndarray, window_s: float, undefined: float = np.nan) -> np.ndarray:
    """Speed at each sample over the window of ``window_s`` centred on it: the displacement between the window's
    first and last samples over their time apart, so frames that arrive bunched do not spike it; ``undefined``
    where the window holds one instant. The motion detector's boundary refinement and the online letter start
    both measure slowness with it."""
    h = window_s / 2
    lo = np.searchsorted(t, t - h)
    hi = np.minimum(np.searchsorted(t, t + h, side='right') - 1, len(t) - 1)
    dt = t[hi] - t[lo]
    d = x[hi] - x[lo]
    # np.linalg.norm(d, axis=1)'s own sum, and the division only where the window spans time, without the dispatch
    # and error-state switching that were half of a call (the refinement of every movement start makes one).
    distance = np.sqrt(np.add.reduce(d * d, axis=1))
    return np.divide(distance, dt, out=np.full(dt.shape, undefined, dtype=float), where=dt > 0)


@lru_cache(maxsize=16)
def _unit_grid(n_points: int) -> np.ndarray:
    grid = np.linspace(0.0, 1.0, n_points)
    grid.flags.writeable = False
    return grid


def resample_uniform(t: np.ndarray, x: np.ndarray, n_points: int) -> np.ndarray:
    """Linearly interpolate ``x`` at ``n_points`` equally spaced times over ``[t0, t_end]``."""
    tq = t[0] + (t[-1] - t[0]) * _unit_grid(n_points)
    out = np.empty((n_points, x.shape[1]))
    for k in range(x.shape[1]):
        out[:, k] = np.interp(tq, t, x[:, k])
    return out


def resample_index(x: np.ndarray, n_points: int) -> np.ndarray:
    """Stretch a sequence to ``n_points`` by linear interpolation over its index (no time axis)."""
    n = x.shape[0]
    if n == n_points:
        return x.copy()
    src = np.linspace(0.0, 1.0, n)
    dst = np.linspace(0.0, 1.0, n_points)
    return np.column_stack([np.interp(dst, src, x[:, k]) for k in range(x.shape[1])])


#: How :func:`normalize_positions` may move a trajectory: ``start`` (thesis: first point at 0), ``mean``
#: (centroid at 0) or ``none`` (absolute level kept: an accelerometer's gravity, a height above the floor).
TRANSLATIONS = ('start', 'mean', 'none')
#: How :func:`normalize_positions` may scale it: ``range`` (thesis: every channel to range 1), ``floor``
#: (every channel to range 1, but no channel magnified more than a channel of :data:`SCALE_FLOOR` of the
#: largest range), ``joint`` (one factor for all channels: the largest range becomes 1) or ``none``.
SCALINGS = ('range', 'floor', 'joint', 'none')
#: ``scale='floor'``: a channel's range counts as at least this fraction of the largest channel's range.
SCALE_FLOOR = 0.1


def normalize_positions(x: np.ndarray, translate: str = 'start', scale: str = 'range') -> np.ndarray:
    """Translate the start to 0 and scale each dimension to range 1 (thesis 4.1.1), or a variant of it.

    The thesis form (``translate='start'``, ``scale='range'``) suits pen or hand positions, whose place
    and size do not matter. It throws away information other data carry:

    - ``scale='range'`` blows an almost flat channel (a hand moving in a plane, seen in depth; a quiet
      gyroscope axis) up to the size of the movement, so its noise weighs as much as the real signal, and
      it forgets which channel moved more. ``floor`` magnifies no channel more than one of
      :data:`SCALE_FLOOR` of the largest range; ``joint`` keeps the channels' relative sizes.
    - ``translate='start'`` forgets the absolute level, which for an accelerometer is gravity, i.e. the
      orientation of the device; ``mean`` keeps less of the start's noise; ``none`` keeps the level.

    A flat dimension (range below :data:`FLAT_RANGE_FRACTION` of the largest range, or exactly zero) is
    never scaled, so it stays flat instead of turning rounding noise into a full-size signal.
    """
    if translate not in TRANSLATIONS:
        raise ValueError(f'translate must be one of {TRANSLATIONS}, not {translate!r}')
    if scale not in SCALINGS:
        raise ValueError(f'scale must be one of {SCALINGS}, not {scale!r}')
    if translate == 'start':
        x = x - x[0]
    elif translate == 'mean':
        x = x - x.mean(axis=0)
    else:
        x = np.array(x, dtype=float)
    if scale == 'none':
        return x
    ranges = x.max(axis=0) - x.min(axis=0)
    largest = float(ranges.max()) if ranges.size else 0.0
    threshold = max(largest * FLAT_RANGE_FRACTION, _TINY)
    if scale == 'joint':
        ranges = np.full_like(ranges, largest if largest > threshold else 1.0)
    else:
        flat = ranges <= threshold
        if scale == 'floor':
            ranges = np.maximum(ranges, SCALE_FLOOR * largest)
        ranges[flat] = 1.0
    x /= ranges
    return x


#: How :func:`preprocess` spaces the points: ``time`` (thesis: equal times) or ``arc`` (equal path lengths:
#: :func:`resample_arc`).
RESAMPLINGS = ('time', 'arc')


def preprocess(
    t: np.ndarray,
    x: np.ndarray,
    n_points: int = N_POINTS,
    duration: float = DURATION,
    smooth_s: float = 0.0,
    translate: str = 'start',
    scale: str = 'range',
    resample: str = 'time',
) -> tuple[np.ndarray, np.ndarray]:
    """Thesis 4.1.1: equal-time resampling to ``n_points``, duration ``duration``, start 0, range 1.

    ``translate`` and ``scale`` choose a variant of the last two steps (:func:`normalize_positions`);
    ``resample='arc'`` then spaces the points equally along the path instead (:func:`resample_arc`).

    ``smooth_s`` > 0 first smooths the resampled positions with a Gaussian of that standard
    deviation in the input's own seconds: sensor jitter (a Kinect hand jitters by millimetres
    at 30 Hz) is otherwise scaled up with the trajectory, most of all for the small beginning
    of a movement in progress. Returns the new times (``linspace(0, duration, n_points)``)
    and positions (n_points, d).
    """
    if resample not in RESAMPLINGS:
        raise ValueError(f'resample must be one of {RESAMPLINGS}, not {resample!r}')
    xr = resample_smooth(t, x, n_points, smooth_s)
    if resample == 'arc':
        xr = resample_arc(xr)
    return duration * _unit_grid(n_points), normalize_positions(xr, translate, scale)


def resample_arc(x: np.ndarray) -> np.ndarray:
    """The same number of points, equally spaced along the path of ``x`` (its own units) instead of in time.

    Two people doing one action move at their own speed profiles (one pauses at the top of a wave, one
    accelerates late); in time the same place along the path then falls at different points, which a
    point-by-point comparison (the DMP's templates) counts as a different shape. Along the path the
    comparison sees the shape alone; how fast it was drawn is lost. A path without length stays as it is."""
    step = np.linalg.norm(np.diff(x, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(step)])
    if not s[-1] > 0:
        return x.copy()
    q = s[-1] * _unit_grid(len(x))
    return np.column_stack([np.interp(q, s, x[:, k]) for k in range(x.shape[1])])


def resample_smooth(t: np.ndarray, x: np.ndarray, n_points: int = N_POINTS, smooth_s: float = 0.0) -> np.ndarray:
    """The first steps of :func:`preprocess`: equal-time resampling to ``n_points``, Gaussian smoothing over
    ``smooth_s`` seconds; positions keep their units (no translation, no range scaling)."""
    t, x = check_trajectory(t, x)
    if n_points < 2:
        raise TrajectoryError('n_points must be at least 2')
    xr = resample_uniform(t, x, n_points)
    span = float(t[-1] - t[0])
    if smooth_s > 0 and span > 0:
        xr = smooth_gaussian(xr, smooth_s * (n_points - 1) / span)
    return xr


def smooth_gaussian(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along the samples (``sigma`` in samples), with the ends extended point-symmetrically:
    a hand moving at the start or end of a trajectory keeps its start and end point (a constant extension
    would drag them towards the inside)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma <= 0 or len(x) < 3:
        return x
    k = min(len(x) - 1, int(np.ceil(4 * sigma)))
    padded = np.concatenate([2 * x[:1] - x[k:0:-1], x, 2 * x[-1:] - x[-2:-k - 2:-1]])
    return gaussian_filter1d(padded, sigma, axis=0, mode='nearest')[k:k + len(x)]


def preprocess_sample(sample: Sample, n_points: int = N_POINTS, duration: float = DURATION,
                      smooth_s: float = 0.0, translate: str = 'start', scale: str = 'range',
                      resample: str = 'time') -> np.ndarray:
    """Preprocessed positions of one sample (the times are always the same and not returned).

    A :class:`TrajectoryError` names the sample's file (its ``source``), so a bad file among thousands is found.
    """
    try:
        return preprocess(sample.t, sample.x, n_points, duration, smooth_s, translate, scale, resample)[1]
    except TrajectoryError as exc:
        raise TrajectoryError(f'{sample.source or sample.label}: {exc}') from None


def head(x: np.ndarray, fraction: float, duration: float = DURATION, translate: str = 'start',
         scale: str = 'range') -> np.ndarray:
    """The first ``fraction`` of a preprocessed trajectory, preprocessed on its own (same number of points).

    That is what a recognizer sees of a movement in progress (early recognition): the part
    written so far, resampled, started at 0 and scaled to range 1 as if it were a whole letter.
    """
    n = len(x)
    m = min(n, max(3, round(float(fraction) * n)))
    return preprocess(duration * _unit_grid(n)[:m], x[:m], n, duration, translate=translate, scale=scale)[1]
