"""What the HMM recognizer learns, named: its class models, background, calibration and online models.

Every array keeps the shape and the name it has in model files (:meth:`HmmState.to_arrays`), so files written
before these types existed load unchanged (:meth:`HmmState.from_arrays` checks their shapes against each
other). Covariances are always stored as full matrices, diagonal ones with zero off-diagonals (hmmlearn's
``covars_`` of any covariance type).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class GaussianHmms(NamedTuple):
    """Gaussian HMMs stacked over a leading model axis: C models of K states over D features (or, without the
    model axis, one model: what EM fits for a class)."""

    start: np.ndarray
    """Start probabilities (C, K)."""
    trans: np.ndarray
    """Transition matrices (C, K, K), rows summing to 1."""
    means: np.ndarray
    """State means (C, K, D)."""
    covars: np.ndarray
    """State covariances (C, K, D, D)."""

    @classmethod
    def stack(cls, models: Sequence[GaussianHmms], k: int, d: int) -> GaussianHmms:
        """Single models stacked; none gives C = 0 of K states over D features."""
        shapes = ((k,), (k, k), (k, d), (k, d, d))
        return cls(*(np.stack([m[i] for m in models]) if models else np.zeros((0, *shape))
                     for i, shape in enumerate(shapes)))

    @property
    def n_models(self) -> int:
        return len(self.start)

    def model(self, i: int) -> GaussianHmms:
        """The ``i``-th model alone (no model axis)."""
        return GaussianHmms(*(a[i] for a in self))

    def concat(self, other: GaussianHmms) -> GaussianHmms:
        return GaussianHmms(*(np.concatenate([a, b]) for a, b in zip(self, other, strict=True)))

    def to_arrays(self, prefix: str = '') -> dict[str, np.ndarray]:
        return {f'{prefix}startprob': self.start, f'{prefix}transmat': self.trans, f'{prefix}means': self.means,
                f'{prefix}covars': self.covars}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], prefix: str, n: int, k: int, d: int) -> GaussianHmms:
        """``n`` models of ``k`` states over ``d`` features (a ValueError when the arrays are of other shapes);
        prefixed arrays a file lacks are no models (older files had no beginning models)."""
        shapes = {'startprob': (k,), 'transmat': (k, k), 'means': (k, d), 'covars': (k, d, d)}
        return cls(*(np.asarray(arrays.get(prefix + name, np.zeros((0, *shape))), dtype=float).reshape(n, *shape)
                     for name, shape in shapes.items()))


class Gaussian(NamedTuple):
    """One Gaussian density: mean (D,) and covariance (D, D)."""

    mean: np.ndarray
    cov: np.ndarray


class OnlineHmms(NamedTuple):
    """The online class models (:mod:`hmm_recognizer.online`), diagonal: C models of K states over D features."""

    start: np.ndarray
    """(C, K)"""
    trans: np.ndarray
    """(C, K, K)"""
    means: np.ndarray
    """(C, K, D)"""
    variances: np.ndarray
    """Diagonal covariances (C, K, D)."""


class DiagonalGaussian(NamedTuple):
    """A Gaussian density with a diagonal covariance: mean (D,), variances (D,)."""

    mean: np.ndarray
    var: np.ndarray


class OnlineState(NamedTuple):
    """What incremental early recognition learned: class models, background density, score temperature."""

    models: OnlineHmms
    background: DiagonalGaussian
    temperature: float

    def to_arrays(self) -> dict[str, np.ndarray]:
        m, bg = self.models, self.background
        return {'online_startprob': m.start, 'online_transmat': m.trans, 'online_means': m.means,
                'online_vars': m.variances, 'online_bg_mean': bg.mean, 'online_bg_var': bg.var,
                'online_temperature': np.array(self.temperature)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], n_classes: int) -> OnlineState | None:
        """The online state a model file holds; None when it has none (older files, the thesis configuration)."""
        if 'online_means' not in arrays:
            return None
        means = np.asarray(arrays['online_means'], dtype=float)
        if means.ndim != 3 or len(means) != n_classes:
            raise ValueError('online models do not match the classes')
        k, d = means.shape[1:]
        models = OnlineHmms(np.asarray(arrays['online_startprob'], dtype=float).reshape(n_classes, k),
                            np.asarray(arrays['online_transmat'], dtype=float).reshape(n_classes, k, k), means,
                            np.asarray(arrays['online_vars'], dtype=float).reshape(n_classes, k, d))
        background = DiagonalGaussian(np.asarray(arrays['online_bg_mean'], dtype=float).reshape(d),
                                      np.asarray(arrays['online_bg_var'], dtype=float).reshape(d))
        return cls(models, background, float(np.asarray(arrays['online_temperature'])))


@dataclass(frozen=True)
class HmmState:
    """Everything a fitted :class:`~hmm_recognizer.recognizer.HmmRecognizer` learned (its model file's arrays)."""

    classes: GaussianHmms
    """One whole-letter model per class, in ``class_names`` order."""
    background: Gaussian
    """The broad density over all training frames mixed into every emission (``outlier_prob``)."""
    noise_baseline: np.ndarray
    """Per coordinate, the white-noise variance of clean training letters (noise compensation adds the excess)."""
    temperature: float
    """Of the score softmax."""
    prefixes: GaussianHmms
    """The beginning models (``prefix_fractions``), each of class ``prefix_class[i]``."""
    prefix_class: np.ndarray
    online: OnlineState | None = None
    """Incremental early recognition; None without (thesis, files older than it)."""

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The model file's arrays (their names and shapes are the file format)."""
        return {**self.classes.to_arrays(), 'bg_mean': self.background.mean, 'bg_cov': self.background.cov,
                'noise_baseline': self.noise_baseline, 'temperature': np.array(self.temperature),
                **self.prefixes.to_arrays('prefix_'), 'prefix_class': self.prefix_class,
                **(self.online.to_arrays() if self.online is not None else {})}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], n_classes: int) -> HmmState:
        """Read and check a model file's arrays (a ValueError, KeyError or IndexError names what is wrong)."""
        means = np.asarray(arrays['means'], dtype=float)
        c, k, d = means.shape
        if c != n_classes:
            raise ValueError(f'{c} class models for {n_classes} class names')
        classes = GaussianHmms.from_arrays(arrays, '', c, k, d)
        n = len(np.asarray(arrays.get('prefix_class', np.zeros(0))).reshape(-1))  # absent in older model files
        prefix_class = np.asarray(arrays.get('prefix_class', np.zeros(0)), dtype=int).reshape(n)
        if np.any((prefix_class < 0) | (prefix_class >= c)):
            raise ValueError('prefix models of unknown classes')
        return cls(classes=classes,
                   background=Gaussian(np.asarray(arrays['bg_mean'], dtype=float).reshape(d),
                                       np.asarray(arrays['bg_cov'], dtype=float).reshape(d, d)),
                   noise_baseline=np.asarray(arrays['noise_baseline'], dtype=float).reshape(-1),
                   temperature=float(np.asarray(arrays['temperature'])),
                   prefixes=GaussianHmms.from_arrays(arrays, 'prefix_', n, k, d), prefix_class=prefix_class,
                   online=OnlineState.from_arrays(arrays, c))
