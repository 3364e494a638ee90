"""Calibration of class scores: the temperature that turns a recognizer's raw class statistics into
probabilities that mean what they say (a confidence of 0.9 right about nine times in ten)."""

from __future__ import annotations

import numpy as np


def fit_temperature(logits: np.ndarray, true: np.ndarray, bounds: tuple[float, float] = (1e-3, 1e3)) -> float:
    """The temperature T that makes ``softmax(logits / T)`` the best probabilities for held-out examples.

    ``logits`` (n, classes) are a recognizer's raw class statistics (negative distances,
    per-frame log-likelihoods) for examples it was not fitted on, ``true`` their class
    indices. T minimises the mean negative log-likelihood of the true classes (temperature
    scaling, Guo et al. 2017; targets lightly smoothed), searched over log T within ``bounds`` times the
    logits' spread:
    a confidence of 0.9 then means about nine right in ten, instead of the 1.00 or 0.1 that a
    fixed temperature gives whatever the data.
    """
    from scipy.optimize import minimize_scalar

    z = np.asarray(logits, dtype=float)
    y = np.asarray(true, dtype=int)
    if z.ndim != 2 or len(z) != len(y) or not len(y) or z.shape[1] < 2:
        return 1.0
    z = z - z.max(axis=1, keepdims=True)
    spread = float(np.median(-np.sort(z, axis=1)[:, -2]))  # gap between the best two: the logits' unit
    if not np.isfinite(spread) or spread <= 0:
        spread = 1.0

    # Targets smoothed by a Laplace-like pseudo-count: n held-out examples all right do not prove an error rate
    # below about 1/(n + 2), so T does not run to zero (confidence 1.00 for everything) when none is wrong.
    alpha = 1.0 / (len(y) + 2)

    def nll(log_t: float) -> float:
        a = z / np.exp(log_t)
        log_p = a - (np.log(np.exp(a - a.max(axis=1, keepdims=True)).sum(axis=1)) + a.max(axis=1))[:, None]
        return float(-np.mean((1.0 - alpha) * log_p[np.arange(len(y)), y] + alpha * log_p.mean(axis=1)))

    lo, hi = np.log(spread * bounds[0]), np.log(spread * bounds[1])
    best = minimize_scalar(nll, bounds=(lo, hi), method='bounded', options={'xatol': 1e-3})
    return float(np.exp(best.x))
