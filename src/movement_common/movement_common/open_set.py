"""Open-set rejection: is a movement any of the known classes at all?

Why: class scores are a softmax over the known classes, so they say which class fits *best*, never whether
any fits. A circle gets a letter with a high confidence when one letter happens to be less bad than the
others. An absolute fit measure can tell: how far the best class's raw statistic (the recognizer's logit
before the temperature: -log squared distance to the nearest template for the DMP, the per-frame
log-likelihood for the HMM) falls below what that statistic is for training letters the model did not see.

Calibration uses training data only, and the held-out logits each recognizer already computes for its
temperature (every training letter scored by a model fitted without it):

- ``reference``: the median of the held-out letters' logit for their own class; a query's **novelty** is
  ``reference - max(logits)`` (0 for a typical letter of a known class, larger the worse the best class fits:
  for the DMP twice the log of the distance ratio, for the HMM nats per frame);
- ``threshold = kappa * q90`` of the held-out letters' novelty (their spread above the typical letter):
  a movement beyond it is ``unknown``. ``kappa`` (:data:`KAPPA`, or a recognizer's ``open_set_kappa``) is the
  one number chosen on a development set (``movrec experiment open-set``, LASA training demonstrations only):
  where the share of generated shapes outside the vocabulary it rejects equals the share of held-out known
  letters, rewritten with the same human-like variability, it keeps; never on the shapes it is judged on;
- for the record: how many held-out letters the threshold would reject (``known_rejected``) and how many
  training letters scored *without their own class* (leave-class-out: a shape the model never learned) it
  rejects (``held_out_class_rejected``);
- ``min_closure``: a second, shape-level test. A movement that ends where it started (a circle, a triangle, a
  star) while every training letter goes from a start to somewhere else is none of them, however well its
  curvature fits one class (the DMP matches a circle to DoubleBendedLine, the HMM to GShape). The
  **closure** of a path is the distance from its start to its end over its largest extent; the bound is
  :data:`CLOSURE_FACTOR` x the smallest closure among the training letters, so a vocabulary with a closed
  letter (an O) gets a bound near 0 and the test never fires. The factor was chosen on the development sets
  (docs/open_set.md); a final below the bound has novelty ``inf``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Threshold in units of the held-out training letters' 90th-percentile novelty (the DMP's; chosen on the
#: development set, docs/open_set.md).
KAPPA = 3.0
#: A spread below this (nats or log-distance units) is taken as this: a perfectly repeatable training set must
#: not make the threshold zero.
MIN_SPREAD = 0.05
#: A final whose closure is below this share of the training letters' smallest closure is novel (closed where
#: no letter is). On the development folds 0.3-0.8 turned no rewritten known letter unknown; 0.5 keeps a margin.
CLOSURE_FACTOR = 0.5
#: Share of a path's points at each end whose line fit gives its start and end for :func:`closure`.
CLOSURE_END_SHARE = 0.05
#: A closure counts as closed only this many noise standard deviations (:func:`closure_noise`) below the bound.
CLOSURE_NOISE_Z = 2.0
#: The model-file array holding the calibration: reference, threshold, q90, known rejected, held-out rejected,
#: min closure (absent in older files: no closure test).
ARRAY = 'open_set'


@dataclass(frozen=True)
class OpenSetCalibration:
    """Novelty reference and threshold of one trained model."""

    reference: float
    threshold: float
    q90: float = math.nan
    known_rejected: float = math.nan
    held_out_class_rejected: float = math.nan
    #: Closure (:func:`closure`) below which a final is novel; NaN: no closure test.
    min_closure: float = math.nan

    def novelty(self, logits: np.ndarray) -> float:
        """How far the best class's logit falls below the typical held-out training letter's (0: typical)."""
        return float(self.reference - np.max(np.asarray(logits, dtype=float)))

    def is_closed(self, x: np.ndarray) -> bool:
        """Whether the whole movement ``x`` ends near its start where no training letter does (the recognizer
        then gives it novelty ``inf``), beyond doubt: its closure plus twice what its white noise can take off
        the start-to-end distance (:func:`closure_noise`) is below the bound. Noise can bring the two ends of a
        letter together; it cannot make a letter of a closed stroke."""
        if not math.isfinite(self.min_closure):
            return False
        c = closure(x)
        return math.isfinite(c) and c + CLOSURE_NOISE_Z * closure_noise(x) < self.min_closure

    def is_novel(self, novelty: float) -> bool:
        return not math.isnan(novelty) and novelty > self.threshold   # inf: closed where no letter is

    def to_array(self) -> np.ndarray:
        return np.array([self.reference, self.threshold, self.q90, self.known_rejected,
                         self.held_out_class_rejected, self.min_closure], dtype=float)

    @classmethod
    def from_array(cls, a: np.ndarray) -> OpenSetCalibration:
        v = np.asarray(a, dtype=float).reshape(-1)
        if len(v) < 2 or not np.all(np.isfinite(v[:2])):
            raise ValueError('open_set needs a finite reference and threshold')
        return cls(*(float(x) for x in v[:6]))

    def summary(self) -> dict:
        return {k: round(float(v), 4) for k, v in (
            ('reference', self.reference), ('threshold', self.threshold), ('q90', self.q90),
            ('known_rejected', self.known_rejected), ('held_out_class_rejected', self.held_out_class_rejected),
            ('min_closure', self.min_closure))
            if math.isfinite(v)}


def _end_point(x: np.ndarray) -> np.ndarray:
    """Where a path starts (its first point), from a straight line fitted to its first :data:`CLOSURE_END_SHARE`
    of points: less noisy than the point itself, and unbiased where the path curves (a mean would move it
    along the curve)."""
    k = max(2, round(CLOSURE_END_SHARE * len(x)))
    i = np.arange(k, dtype=float)
    a = np.vstack([np.ones(k), i]).T
    coef, *_ = np.linalg.lstsq(a, x[:k], rcond=None)
    return coef[0]


def closure(x: np.ndarray) -> float:
    """Distance from a path's start to its end over its largest extent: ~0 for a closed stroke, about 1 for a
    stroke from one side to the other. Scale- and translation-free (the raw and the preprocessed movement give
    the same value); robust to sensor noise: the ends are line fits over a few points (:func:`_end_point`), the
    extent is per coordinate between the 2nd and 98th percentiles."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or len(x) < 3:
        return math.nan
    lo, hi = np.percentile(x, 2, axis=0), np.percentile(x, 98, axis=0)
    extent = float(np.max(hi - lo))
    return float(np.linalg.norm(_end_point(x[::-1]) - _end_point(x)) / extent) if extent > 0 else math.nan


def closure_noise(x: np.ndarray) -> float:
    """Standard deviation of :func:`closure` that the path's white noise (:func:`white_noise_variance`) alone
    causes: each end is a line fit's intercept over k points (variance 2(2k-1)/(k(k+1)) of a point's), the
    distance the difference of two ends, over the same extent."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or len(x) < 3:
        return math.nan
    k = max(2, round(CLOSURE_END_SHARE * len(x)))
    var_end = white_noise_variance(x) * 2 * (2 * k - 1) / (k * (k + 1))
    lo, hi = np.percentile(x, 2, axis=0), np.percentile(x, 98, axis=0)
    extent = float(np.max(hi - lo))
    return float(np.sqrt(2 * var_end.sum()) / extent) if extent > 0 else math.nan


#: Median absolute deviation of a standard normal variable.
MAD_TO_SIGMA = 0.6744897501960817


def white_noise_variance(x: np.ndarray) -> np.ndarray:
    """Per-coordinate variance of white noise on a smooth trajectory (n, d), from the median absolute second
    difference (6 s^2 for white noise of variance s^2; the median ignores corners). A fit measure that grows
    with noise (a distance) subtracts what the noise is expected to add, so a noisy known letter is not
    taken for a shape of its own. The HMM's noise compensation uses it too (hmm_recognizer.features)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or len(x) < 3:
        return np.zeros(x.shape[-1] if x.ndim == 2 else 1)
    mad = np.median(np.abs(np.diff(x, n=2, axis=0)), axis=0)
    return (mad / MAD_TO_SIGMA / np.sqrt(6.0)) ** 2


def calibrate(logits: np.ndarray, true: np.ndarray, kappa: float = KAPPA, closures: np.ndarray | None = None,
              closure_factor: float = CLOSURE_FACTOR) -> OpenSetCalibration | None:
    """The calibration from held-out logits (n, classes) of training letters and their class indices (and the
    training letters' ``closures``, for the closure bound); None when there is too little to calibrate on
    (fewer than 5 letters)."""
    z = np.asarray(logits, dtype=float)
    y = np.asarray(true, dtype=int)
    if z.ndim != 2 or len(z) != len(y) or len(y) < 5 or not np.all(np.isfinite(z)):
        return None
    own = z[np.arange(len(y)), y]
    reference = float(np.median(own))
    known = reference - own
    q90 = max(float(np.quantile(known, 0.9)), MIN_SPREAD)
    threshold = kappa * q90
    others = z.copy()
    others[np.arange(len(y)), y] = -np.inf
    held_out = reference - others.max(axis=1) if z.shape[1] > 1 else np.zeros(0)
    c = np.asarray(closures, dtype=float) if closures is not None else np.zeros(0)
    c = c[np.isfinite(c)]
    min_closure = closure_factor * float(c.min()) if c.size else math.nan
    return OpenSetCalibration(reference, threshold, q90, float(np.mean(known > threshold)),
                              float(np.mean(held_out > threshold)) if held_out.size else math.nan, min_closure)
