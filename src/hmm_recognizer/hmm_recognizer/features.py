"""Observation features for the HMM recognizer, and what white noise does to them.

The thesis HMM observes raw 2-D positions. The default configuration observes
Gaussian-smoothed positions and smoothed velocities: the velocity tells apart
shapes whose strokes pass through the same places in different directions, and
the smoothing removes most of the white sensor noise before it reaches the
emission densities. Both are linear filters of the positions, so the variance
that white noise of variance s^2 adds to each feature is s^2 times the filter's
squared gain (:func:`noise_gains`), which lets the recognizer widen its
emission densities by exactly that amount for a noisy query.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from movement_common.open_set import white_noise_variance


def extract(x: np.ndarray, smooth: float, velocity_scale: float) -> np.ndarray:
    """Features of one preprocessed trajectory (n, d).

    ``smooth`` is the Gaussian's standard deviation in samples (0 = raw
    positions only, the thesis observation); ``velocity_scale`` > 0 appends the
    smoothed first derivative, in range units per trajectory length times the
    scale, so that it is about as large as the positions.
    """
    x = np.asarray(x, dtype=float)
    pos = gaussian_filter1d(x, smooth, axis=0, mode='nearest') if smooth > 0 else x
    if velocity_scale <= 0:
        return np.ascontiguousarray(pos)
    vel = _derivative(x, smooth) * (velocity_scale * max(len(x) - 1, 1))
    return np.ascontiguousarray(np.hstack([pos, vel]))


def _derivative(x: np.ndarray, smooth: float) -> np.ndarray:
    if smooth > 0:
        return gaussian_filter1d(x, smooth, axis=0, order=1, mode='nearest')
    return np.gradient(x, axis=0) if len(x) > 1 else np.zeros_like(x)


def noise_gains(n_points: int, n_dims: int, smooth: float, velocity_scale: float) -> np.ndarray:
    """Variance each feature gets from unit-variance white noise on each position dimension.

    Measured as the squared impulse response of the feature filters at the
    middle of a trajectory (edges differ a little; the middle is the typical case).
    """
    n = max(int(n_points), 3)
    impulse = np.zeros((n, 1))
    impulse[n // 2] = 1.0
    response = extract(impulse, smooth, velocity_scale)
    per_feature = np.sum(response ** 2, axis=0)
    return np.repeat(per_feature, n_dims)


#: Robust per-dimension white-noise variance of a smooth trajectory (n, d): one estimator for the DMP's open set
#: and the HMM's noise compensation (second differences' median absolute value; corners and broken-pen jumps
#: are the few large ones).
estimate_noise_var = white_noise_variance
