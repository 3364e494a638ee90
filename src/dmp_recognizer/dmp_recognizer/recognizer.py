"""Movement recognition with DMPs: fit a DMP to the movement, compare it with the learned ones.

Two configurations:

``thesis`` - section 4.3.1 exactly: one DMP per dimension with K = 53000, D = 401,
27 Gaussians of width h = 3.5 equally spaced in phase (alpha = 1), forcing scaled by
(g - x0), weights by locally weighted regression (eq. 10-15); every weight vector
min-max scaled to [0, 1]; the class template is the weight vector of the class's mean
training trajectory; the class with the smallest L1 distance wins.

``default`` - this project's DMP recognizer. What each choice is and what it bought
(measured on the canonical LASA split and on leave-demos-out cross-validation inside
the training demos, where the choices were made; see ``movrec experiment thesis``):

- forcing not scaled by (g - x0) (``amplitude='none'``): with the scaling, a dimension
  that starts and ends near the same value divides every weight by ~0, weights reach
  1e14 and flip sign between demonstrations of one letter;
- a soft, critically damped system (K = 25, D = 2 sqrt(K) = 10) with 12 Gaussians equally
  spaced in time (widths from their spacing): the weights then describe the shape rather
  than a smoothed copy of the position, and 12 are enough for a letter;
- weights by least squares on *positions* through the integrated DMP, with the start and
  goal estimated too (``fit='trajectory'``, ``fit_endpoints``): no numerical derivatives,
  so noise is not amplified; at 1 dB SNR this alone took accuracy from ~30 % (LWR on
  f_target) to the level of Euclidean nearest neighbour;
- the distance between two DMPs is the distance between the trajectories they reproduce
  (``feature='reproduction'``, a fixed linear map of the parameters): plain weight-space
  distance weighs badly conditioned directions as much as well determined ones;
- nearest training example instead of the class mean, with 20 time-warped copies of each
  training example (``augment``): the invariance to writing speed that DTW buys at every
  query is learned once; it closed the gap to DTW on broken-pen data.

- early recognition (``recognize(..., partial=True)``) compares the part of a movement seen
  so far, preprocessed on its own, with the beginnings (20 %, 25 %, ... 95 %, 100 %) of the training
  examples: on the canonical split 85.8 % correct at half of a letter (point by point, ``movrec evaluate
  --early``), against 23 % when the half is compared with whole letters. Beginnings keep their
  aspect ratio (``prefix_scale='joint'``: one factor for all coordinates, made from the raw training
  examples): a stroke that goes mostly right is no longer blown up into a diagonal by scaling its
  small vertical range to 1.
  A beginning's squared distance is multiplied by ``fraction ** -prefix_length_prior``
  (:func:`prefix_length_weights`): when a movement in progress matches the first half of one letter
  about as well as the first quarter of another, the one that explains more of its letter wins
  (the errors at half a letter were mostly the beginning of another class a third to a half as far in).

- scores: softmax(-log(distance) / T) with T fitted on the training examples left out one at a
  time; the confidence of a right answer is about 0.99, of a wrong one 0.45 (canonical test
  letters; a fixed temperature on distances gave 1.00 to both);
- open set: a final whose nearest template is much farther than the held-out training letters' own
  class is (:mod:`movement_common.open_set`, calibrated on those same held-out distances) is ``unknown``;
- raw trajectories are smoothed (Gaussian, 0.05 s) before preprocessing, against sensor jitter.

``auto`` - ``default`` with its hyperparameters chosen on the training data by cross-validation
(:mod:`movement_common.selection`; the stages are :meth:`DmpRecognizer.selection_grid`): what
``movrec train --data DIR`` uses for a user's own movements, which need not be smooth 2-D letters.

Both compute weights with closed-form linear algebra; the default's whole feature
extraction is one (28 x 150) matrix product, so recognition takes microseconds.
"""

from __future__ import annotations

import math
import time
from typing import ClassVar

import numpy as np

from movement_common import open_set
from movement_common.augmentation import random_time_warps, writer_variations
from movement_common.calibration import fit_temperature
from movement_common.recognizer import Recognizer, softmax
from movement_common.selection import PREPROCESSING_CHOICES, RESAMPLING_CHOICES
from movement_common.trajectory import DURATION, N_POINTS, RESAMPLINGS, head, preprocess, preprocess_sample

from .dmp import Dmp, DmpParameters, TrajectoryFitter, fit

THESIS = {
    'n_basis': 27, 'K': 53000.0, 'D': 401.0, 'alpha': 1.0, 'width': 3.5, 'spacing': 'phase',
    'amplitude': 'goal', 'amplitude_floor': 1e-10,
    'fit': 'lwr', 'ridge': 0.0, 'fit_endpoints': False,
    'feature': 'weights', 'weight_scaling': 'minmax', 'distance': 'l1',
    'template': 'mean_trajectory', 'augment': 0, 'warp_strength': 0.0,
    'prefix_fractions': [], 'prefix_copies': 0, 'smooth_s': 0.0, 'prefix_scale': 'range',
    'prefix_length_prior': 0.0, 'augment_writers': 0, 'writer_degrees': 30.0,
}
#: Beginnings compared with a movement in progress (``prefix_scale`` other than ``scale``: 1.0 too, since
#: the whole templates are then in other units). Every 5 %: the one nearest to how much of the movement was
#: written is in the search, whatever the writer's speed. Chosen on random 3/4 LASA splits (seeds 100-102,
#: never the canonical test letters), correct at 30 / 50 / 70 % seen: in the joint scale every 10 % 66.7 /
#: 89.2 / 90.0 %, every 5 % 68.3 / 89.2 / 90.0 % (range-scaled every 10 %, seeds 100-101: 53.8 / 76.7 / 89.2 %;
#: also tried, no better: arc-length resampling, writer-variation copies, a prior on the elapsed time).
#: From 20 % (issue 24): the 10 and 15 % beginnings, nearly straight strokes, were the nearest beginning of
#: letters that a prefix was not; without them the mean curve on random splits (seeds 100-104) and within
#: the training demonstrations (each left out in turn) went 55.6 / 68.1 / 79.8 -> 57.2 / 69.9 / 80.2 % at
#: 20 / 30 / 40 %, the same from 50 % on.
PREFIX_FRACTIONS = [round(0.05 * k, 2) for k in range(4, 20)]
#: Exponent of the penalty on short beginnings (:func:`prefix_length_weights`). Chosen with the fractions above,
#: on the same splits (never the canonical test letters), as the largest one whose mean curve is nowhere
#: below the curve before issue 24 (55.6 / 68.1 / 79.8 / 87.7 / 92.1 / 93.4 / 93.5 / 94.1 % at 20 ... 90 %):
#: 0.25 gave 56.0 / 69.5 / 80.3 / 88.9 / 92.1 / 93.8 / 94.0 / 94.3 % (without it, from 20 %: 57.2 / 69.9 / 80.2 /
#: 87.7 / 92.1 / 93.4 / 93.5 / 94.1; 0.5: 54.3 / 69.1 / 80.5 / 89.2; 0.75: 53.2 / 68.2 / 80.0 / 90.0: later
#: fractions gain what early ones lose). Also tried, no better: the k nearest
#: training examples per class, per-class distance scales, weighting the recent points, the distance of the
#: prefix's first half added (its beginning at half the fraction), a prior on the elapsed time against the
#: class's durations (a gain on LASA, a loss where durations vary: lasa-transformed 53 -> 47 % at 100 %).
PREFIX_LENGTH_PRIOR = 0.25
DEFAULT = {
    'n_basis': 12, 'K': 25.0, 'D': 10.0, 'alpha': math.log(100.0), 'width': 0.0, 'spacing': 'time',
    'amplitude': 'none', 'amplitude_floor': 1e-10,
    'fit': 'trajectory', 'ridge': 1e-8, 'fit_endpoints': True,
    'feature': 'reproduction', 'weight_scaling': 'none', 'distance': 'l2',
    'template': 'examples', 'augment': 42, 'warp_strength': 0.08,
    'prefix_fractions': PREFIX_FRACTIONS, 'prefix_copies': 4, 'smooth_s': 0.05, 'prefix_scale': 'joint',
    'prefix_length_prior': PREFIX_LENGTH_PRIOR, 'augment_writers': 0, 'writer_degrees': 30.0,
}
CONFIGS = {'thesis': THESIS, 'default': DEFAULT}
TEMPLATES = ('mean_trajectory', 'class_mean_weights', 'examples')
_DMP_KEYS = ('n_basis', 'K', 'D', 'alpha', 'width', 'spacing', 'amplitude', 'amplitude_floor')


class DmpRecognizer(Recognizer):
    """Scaled nearest-neighbour recognition in DMP space (thesis section 4.3.1, and an improved default)."""

    kind = 'dmp'
    config_names = ('thesis', 'default', 'auto')
    #: Cross-validation scores whole movements only: no prefix templates.
    cv_overrides: ClassVar[dict] = {'prefix_fractions': [], 'prefix_copies': 0}
    #: ``auto`` adds 30 writer variations of each example when clearly better on held-out letters as other people
    #: write them (:mod:`movement_common.selection`).
    auto_prefer: ClassVar[dict] = {'augment_writers': 30}

    @classmethod
    def selection_grid(cls) -> list[tuple[str, list[dict]]]:
        """``auto``: preprocessing, resampling in time or along the path, number of basis functions (their width
        follows from their spacing), stiffness (critically damped), raw-trajectory smoothing, time-warp
        augmentation; then writer variations (``auto_prefer``)."""
        return [
            ('preprocessing', PREPROCESSING_CHOICES),
            ('resampling', RESAMPLING_CHOICES),
            ('basis', [{'n_basis': n} for n in (12, 6, 24, 40)]),
            ('stiffness', [{'K': k, 'D': 2.0 * math.sqrt(k)} for k in (25.0, 100.0, 400.0)]),
            ('smoothing', [{'smooth_s': s} for s in (0.05, 0.0, 0.15)]),
            ('time warps', [{'augment': 42, 'warp_strength': 0.08}, {'augment': 0, 'warp_strength': 0.0},
                            {'augment': 42, 'warp_strength': 0.16}]),
        ]

    @classmethod
    def cross_validated_logits(cls, base, overrides, xs, labels, folds, k, probes=()) -> np.ndarray:
        """Cross-validation of nearest-template recognition in one go: the templates of every training example
        (with its time-warped copies) are made once, and each held-out example is compared with the templates
        of the examples outside its fold. Same decision as fitting per fold, ``k`` times cheaper."""
        rec = cls(base, **overrides)
        c = rec.config
        if c['template'] != 'examples':
            return super().cross_validated_logits(base, overrides, xs, labels, folds, k, probes)
        rec.n_dims = int(xs[0].shape[1])
        rec.class_names = sorted(set(labels))
        rng = np.random.default_rng(int(c['seed']))
        owner_of = np.array([rec.class_names.index(label) for label in labels])
        feats, owners, groups = [], [], []
        for i, x in enumerate(xs):
            for xi in [x, *random_time_warps(x, int(c['augment']), float(c['warp_strength']), rng),
                       *writer_variations(x, int(c['augment_writers']), rng, float(c['writer_degrees']),
                                          translate=c['translate'], scale=c['scale'])]:
                feats.append(rec.features(xi))
                owners.append(owner_of[i])
                groups.append(i)
        order = np.argsort(owners, kind='stable')
        templates = np.asarray(feats)[order]
        t_class, t_fold = np.asarray(owners)[order], folds[np.asarray(groups)[order]]
        queries = np.array([rec.features(x) for x in [*xs, *(p for _, p in probes)]])
        q_folds = np.concatenate([folds, folds[[i for i, _ in probes]]]).astype(int) if len(probes) else folds
        logits = np.zeros((len(queries), len(rec.class_names)))
        for f in range(k):
            keep = t_fold != f
            tk, ck = templates[keep], t_class[keep]
            offsets = np.concatenate([[0], np.cumsum(np.bincount(ck, minlength=len(rec.class_names)))[:-1]])
            for block in np.array_split(np.flatnonzero(q_folds == f), max(1, int(np.sum(q_folds == f)) // 64)):
                q = queries[block]
                if c['distance'] == 'l2':
                    d = (tk * tk).sum(axis=1)[None, :] - 2.0 * q @ tk.T + (q * q).sum(axis=1)[:, None]
                else:
                    d = np.abs(q[:, None, :] - tk[None]).sum(axis=2)
                logits[block] = cls._logits(np.maximum(np.minimum.reduceat(d, offsets, axis=1), 0.0))
        return logits

    @classmethod
    def make_config(cls, name: str, **overrides) -> dict:
        if name not in CONFIGS:
            raise ValueError(f'unknown dmp configuration {name!r}; use one of {", ".join(CONFIGS)}')
        config = {**CONFIGS[name], 'n_points': N_POINTS, 'duration': DURATION, 'seed': 0,
                  'translate': 'start', 'scale': 'range', 'resample': 'time'}
        unknown = set(overrides) - set(config)
        if unknown:
            raise ValueError(f'unknown dmp option(s) {sorted(unknown)}')
        config.update(overrides)
        if config['resample'] not in RESAMPLINGS:
            raise ValueError(f'resample must be one of {RESAMPLINGS}')
        if config['template'] not in TEMPLATES:
            raise ValueError(f'template must be one of {TEMPLATES}')
        if config['feature'] == 'reproduction' and config['fit'] != 'trajectory':
            raise ValueError('feature="reproduction" needs fit="trajectory"')
        prior = float(config['prefix_length_prior'])
        if not (math.isfinite(prior) and prior >= 0.0):
            raise ValueError(f'prefix_length_prior must be a finite number >= 0, not {config["prefix_length_prior"]!r}')
        if any(not 0.0 < float(f) <= 1.0 for f in config['prefix_fractions']):
            raise ValueError('prefix_fractions must lie in (0, 1]')
        DmpParameters(**{k: config[k] for k in _DMP_KEYS})  # validates
        return config

    # -- feature extraction ---------------------------------------------------------------------
    @property
    def params(self) -> DmpParameters:
        return DmpParameters(**{k: self.config[k] for k in _DMP_KEYS})

    @property
    def times(self) -> np.ndarray:
        return np.linspace(0.0, float(self.config['duration']), int(self.config['n_points']))

    def _linear_map(self) -> np.ndarray | None:
        """(F, T) matrix giving features from positions, when the features are linear in them."""
        cached = getattr(self, '_map_cache', None)
        if cached is not None:
            return cached[0]
        c = self.config
        linear = c['fit'] == 'trajectory' and c['amplitude'] == 'none' and c['weight_scaling'] == 'none'
        result = None
        if linear:
            fitter = TrajectoryFitter.make(self.times, self.params, c['ridge'], c['fit_endpoints'])
            if c['feature'] == 'reproduction':
                # ||R (theta_a - theta_b)|| = ||design (theta_a - theta_b)||: distance of the reproductions.
                r = np.linalg.qr(fitter.design, mode='r')
                result = r @ fitter.projector
            else:
                result = fitter.projector[2:] if c['fit_endpoints'] else fitter.projector
        self._map_cache = (result,)
        return result

    def fit_dmp(self, x: np.ndarray) -> Dmp:
        """The DMP of one preprocessed trajectory under this configuration."""
        c = self.config
        if c['fit'] == 'trajectory':
            return fit(self.times, x, self.params, 'trajectory', ridge=c['ridge'], fit_endpoints=c['fit_endpoints'])
        if c['fit'] == 'least_squares':
            return fit(self.times, x, self.params, 'least_squares', ridge=c['ridge'] or 1e-8)
        return fit(self.times, x, self.params, 'lwr')

    def features(self, x: np.ndarray) -> np.ndarray:
        """The vector compared between movements: (scaled) weights or reproduction coordinates, all dims."""
        x = np.asarray(x, dtype=float)
        linear = self._linear_map()
        if linear is not None:
            if x.shape[0] != linear.shape[1]:
                raise ValueError(f'expected {linear.shape[1]} points, got {x.shape[0]}')
            return (linear @ x).T.reshape(-1)
        w = self.fit_dmp(x).weights                          # (N, d)
        if self.config['weight_scaling'] == 'minmax':
            w = minmax_scale(w)
        return w.T.reshape(-1)

    # -- learning and scoring -------------------------------------------------------------------
    def _fit(self, trajectories, labels) -> dict:
        c = self.config
        self._map_cache = None  # the configuration is final now
        labels_arr = np.array(labels)
        rng = np.random.default_rng(int(c['seed']))
        feats, owners = [], []
        if c['template'] == 'mean_trajectory':
            for k, name in enumerate(self.class_names):
                members = [x for x, lab in zip(trajectories, labels) if lab == name]
                feats.append(self.features(np.mean(members, axis=0)))
                owners.append(k)
            groups = list(range(len(self.class_names)))
        elif c['template'] == 'class_mean_weights':
            for k, name in enumerate(self.class_names):
                w = [self.fit_dmp(x).weights for x, lab in zip(trajectories, labels) if lab == name]
                mean_w = np.mean(w, axis=0)
                if c['weight_scaling'] == 'minmax':
                    mean_w = minmax_scale(mean_w)
                feats.append(mean_w.T.reshape(-1))
                owners.append(k)
            groups = list(range(len(self.class_names)))
        else:
            groups = []
            for i, (x, lab) in enumerate(zip(trajectories, labels)):
                k = self.class_names.index(lab)
                for xi in [x, *random_time_warps(x, int(c['augment']), float(c['warp_strength']), rng),
                           *writer_variations(x, int(c['augment_writers']), rng, float(c['writer_degrees']),
                                              translate=c['translate'], scale=c['scale'])]:
                    feats.append(self.features(xi))
                    owners.append(k)
                    groups.append(i)
        order = np.argsort(owners, kind='stable')
        self._templates = np.asarray(feats, dtype=float)[order]
        self._template_class = np.asarray(owners, dtype=int)[order]
        self._prefix_scale = c['scale']  # until _fit_online makes them from the raw examples in prefix_scale
        self._prefix_templates, self._prefix_class, self._prefix_fraction = self._make_prefix_templates(
            trajectories, labels, rng)
        self._prepare()
        self._temperature = self._calibrate(trajectories, labels_arr, np.asarray(groups)[order])
        return {'templates': len(self._templates), 'prefix_templates': len(self._prefix_templates),
                'features': int(self._templates.shape[1]),
                'temperature': self._temperature,
                'max_abs_weight': float(np.max(np.abs(self._templates))) if self._templates.size else 0.0}

    def _fit_online(self, samples: list) -> dict:
        """Prefix templates in ``prefix_scale`` when it is not ``scale``: the range of a whole preprocessed
        letter is lost, so they are made again from the raw examples."""
        c = self.config
        scale = c.get('prefix_scale', c['scale'])
        if not c['prefix_fractions'] or scale == c['scale']:
            return {}
        xs = [preprocess_sample(s, **{**self.preprocessing, 'scale': scale}) for s in samples]
        rng = np.random.default_rng(int(c['seed']) + 1)
        self._prefix_templates, self._prefix_class, self._prefix_fraction = self._make_prefix_templates(
            xs, [s.label for s in samples], rng, scale)
        self._prefix_scale = scale
        self._prepare()
        return {'prefix_templates': len(self._prefix_templates), 'prefix_scale': scale}

    def recognize(self, t: np.ndarray, x: np.ndarray, partial: bool = False):
        """As :meth:`Recognizer.recognize`; a beginning is preprocessed in the prefix templates' scale."""
        if not partial or self._prefix_scale == self.config['scale']:
            return super().recognize(t, x, partial)
        started = time.perf_counter()
        _, xp = preprocess(t, x, **{**self.preprocessing, 'scale': self._prefix_scale})
        result = self.classify(xp, partial=True)
        result.processing_time_s = time.perf_counter() - started
        return result

    def _make_prefix_templates(self, trajectories, labels, rng, scale: str | None = None
                               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Templates of the beginnings of each training example, for early recognition: features, classes and
        the fraction of its example each one is.

        The first fraction f of a movement, preprocessed on its own (resampled, start at 0,
        range 1), is what a recognizer sees of a movement in progress; these templates are
        exactly that, for every fraction in ``prefix_fractions`` and a few re-timed copies.
        """
        c = self.config
        scale = scale or c['scale']
        fractions = [*c['prefix_fractions'], *([1.0] if scale != c['scale'] else [])]
        feats, owners, seen = [], [], []
        for x, lab in zip(trajectories, labels):
            k = self.class_names.index(lab)
            copies = [x, *random_time_warps(x, int(c['prefix_copies']), float(c['warp_strength']), rng)]
            for xi in copies:
                for fraction in fractions:
                    feats.append(self.features(head(xi, fraction, float(c['duration']), c['translate'], scale)))
                    owners.append(k)
                    seen.append(float(fraction))
        if not feats:
            return np.zeros((0, self._templates.shape[1])), np.zeros(0, dtype=int), np.zeros(0)
        order = np.argsort(owners, kind='stable')
        return (np.asarray(feats, dtype=float)[order], np.asarray(owners, dtype=int)[order],
                np.asarray(seen, dtype=float)[order])

    def _prepare(self) -> None:
        """Derived lookup state: class offsets for a per-class minimum, squared template norms."""
        if len(self._template_class) == 0 or np.any(np.diff(self._template_class) < 0):
            raise ValueError('templates must be sorted by class')
        counts = np.bincount(self._template_class, minlength=len(self.class_names))
        if np.any(counts == 0):
            raise ValueError('every class needs at least one template')
        self._offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        # Distances in float32: half the memory traffic of the (templates x features) product, and
        # far more precision than the 1-nearest-neighbour decision needs.
        self._templates32 = self._templates.astype(np.float32)
        self._sq_norms = np.einsum('ij,ij->i', self._templates, self._templates).astype(np.float32)
        # Early recognition searches the beginnings and the whole movements together.
        self._partial = None
        if len(self._prefix_templates):
            own_scale = self._prefix_scale != self.config['scale']  # whole templates are in other units then
            both = self._prefix_templates if own_scale else np.concatenate([self._templates, self._prefix_templates])
            owner = self._prefix_class if own_scale else np.concatenate([self._template_class, self._prefix_class])
            seen = self._prefix_fraction if own_scale else np.concatenate(
                [np.ones(len(self._templates)), self._prefix_fraction])
            order = np.argsort(owner, kind='stable')
            both, owner, seen = both[order], owner[order], seen[order]
            offsets = np.concatenate([[0], np.cumsum(np.bincount(owner, minlength=len(self.class_names)))[:-1]])
            # As the final distances: float32, ||t||^2 - 2 t.f per template (one matrix-vector product), ||f||^2
            # added to the per-class minima. With length weights w (None when all are 1) the weighted squared
            # distance w ||t||^2 - 2 (w t).f + w ||f||^2 is made from w t and w ||t||^2, computed here once.
            weights = prefix_length_weights(seen, float(self.config.get('prefix_length_prior', 0.0)))
            sq_norms = np.einsum('ij,ij->i', both, both)
            if np.all(weights == 1.0):
                self._partial = (both, offsets, both.astype(np.float32), sq_norms.astype(np.float32), None)
            else:
                self._partial = (both, offsets, (weights[:, None] * both).astype(np.float32),
                                 (weights * sq_norms).astype(np.float32), weights.astype(np.float32))

    def _class_distances(self, f: np.ndarray) -> np.ndarray:
        """Distance from features ``f`` to each class: to its nearest template."""
        if self.config['distance'] == 'l2':
            # ||t - f||^2 = ||t||^2 - 2 t.f + ||f||^2; the last term is the same for every template,
            # so it is added after the per-class minimum (30 values instead of thousands).
            f32 = f.astype(np.float32)
            partial = self._sq_norms - 2.0 * (self._templates32 @ f32)
            best = np.minimum.reduceat(partial, self._offsets).astype(float)
            return np.maximum(best + float(f32 @ f32), 0.0)
        return np.minimum.reduceat(np.abs(self._templates - f).sum(axis=1), self._offsets)

    def _calibrate(self, trajectories, labels: np.ndarray, groups: np.ndarray) -> float:
        """Score temperature, fitted on the training examples left out one at a time.

        Each example's distance to its own class is taken over the other examples' templates
        (its time-warped copies are its own), to every other class as usual; the temperature
        of softmax(-log(distance) / T) is then the one that gives these held-out examples the most
        likely probabilities (:func:`fit_temperature`).
        """
        leave_out = self.config['template'] == 'examples'
        logits, true, held_out = [], [], []
        seen: dict[str, int] = {}
        for i, x in enumerate(trajectories):
            seen[labels[i]] = seen.get(labels[i], 0) + 1
            if seen[labels[i]] > 20:  # enough per class; large training sets stay fast
                continue
            f = self.features(x)
            k = self.class_names.index(labels[i])
            d = self._class_distances(f)
            own = (self._template_class == k) & (groups != i) if leave_out else self._template_class == k
            if not np.any(own):
                continue
            diff = self._templates[own] - f
            d[k] = float((np.sum(diff ** 2, axis=1) if self.config['distance'] == 'l2'
                          else np.abs(diff).sum(axis=1)).min())
            logits.append(self._logits(d))
            true.append(k)
            held_out.append(self._logits(self._without_noise(d, x)))
        self._held_out = (np.asarray(held_out), np.asarray(true)) if logits else None  # open-set calibration
        return fit_temperature(np.asarray(logits), np.asarray(true)) if logits else 1.0

    @staticmethod
    def _logits(d: np.ndarray) -> np.ndarray:
        """Class logits from distances: -log d, so that scores compare distance ratios (proportional to
        d^(-1/T)). Noise that moves a query away from every template lowers the confidence; with -d the
        confidence was 1.00 for right and wrong answers alike."""
        return -np.log(np.maximum(d, 1e-12))

    def class_scores(self, x: np.ndarray) -> np.ndarray:
        return softmax(self._logits(self._class_distances(self.features(x))) / self._temperature)

    def scores_and_novelty(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """Scores and novelty from one distance computation: the novelty is the log of the squared distance to
        the nearest template over the held-out training letters' typical one (movement_common.open_set)."""
        d = self._class_distances(self.features(x))
        return softmax(self._logits(d) / self._temperature), self._novelty(self._logits(self._without_noise(d, x)))

    def _without_noise(self, d: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Squared distances less what white noise on ``x`` adds to them on average (its variance times the
        feature map's squared norm), floored at a tenth: noise moves a letter away from every template alike,
        which the scores' distance ratios ignore but an absolute fit measure must not count as novelty."""
        linear = self._linear_map()
        if linear is None or self.config['distance'] != 'l2':
            return d
        gain = float(np.sum(linear * linear))
        return np.maximum(d - gain * float(np.sum(open_set.white_noise_variance(x))), 0.1 * d)

    def partial_class_scores(self, x: np.ndarray) -> np.ndarray:
        if self._partial is None:
            return self.class_scores(x)
        templates, offsets, templates32, sq_norms, weights = self._partial  # weighted ones with weights
        f = self.features(x)
        if self.config['distance'] == 'l2':
            f32 = f.astype(np.float32)
            partial = sq_norms - 2.0 * (templates32 @ f32)
            if weights is None:
                best = np.minimum.reduceat(partial, offsets).astype(float)
                d = np.maximum(best + float(f32 @ f32), 0.0)
            else:
                partial += float(f32 @ f32) * weights
                d = np.maximum(np.minimum.reduceat(partial, offsets).astype(float), 0.0)
        else:
            d = np.abs(templates - f).sum(axis=1)
            d = np.minimum.reduceat(d if weights is None else d * weights, offsets)
        return softmax(self._logits(d) / self._temperature)

    # -- persistence ------------------------------------------------------------------------------
    def get_arrays(self) -> dict[str, np.ndarray]:
        return {'templates': self._templates, 'template_class': self._template_class,
                'prefix_templates': self._prefix_templates, 'prefix_class': self._prefix_class,
                'prefix_fraction': self._prefix_fraction, 'temperature': np.array([self._temperature]),
                'prefix_own_scale': np.array([float(self._prefix_scale != self.config['scale'])])}

    def set_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self._map_cache = None  # built from the loaded configuration on first use
        self._templates = np.asarray(arrays['templates'], dtype=float)
        self._template_class = np.asarray(arrays['template_class'], dtype=int)
        self._temperature = float(np.asarray(arrays['temperature']).reshape(-1)[0])
        self._prefix_templates = np.asarray(arrays['prefix_templates'], dtype=float)
        self._prefix_class = np.asarray(arrays['prefix_class'], dtype=int)
        # Absent in model files made before the length prior: every beginning weighs 1 there, as it did.
        self._prefix_fraction = np.asarray(arrays.get('prefix_fraction', np.ones(len(self._prefix_class))),
                                           dtype=float).reshape(-1)
        own = float(np.asarray(arrays.get('prefix_own_scale', [0.0])).reshape(-1)[0])  # absent in older files
        self._prefix_scale = str(self.config.get('prefix_scale', self.config['scale'])) if own else self.config['scale']
        if self._templates.ndim != 2 or len(self._templates) != len(self._template_class):
            raise ValueError('templates and their classes do not match')
        if len(self._prefix_templates) != len(self._prefix_class) or len(self._prefix_fraction) != len(
                self._prefix_class):
            raise ValueError('prefix templates, their classes and fractions do not match')
        if np.any(~np.isfinite(self._prefix_fraction)) or np.any(self._prefix_fraction <= 0.0):
            raise ValueError('prefix fractions must be positive')
        self._prepare()

    def n_learned_parameters(self) -> int:
        """Thesis equation 19: N_Gaussians x d (per class)."""
        return int(self.config['n_basis']) * int(self.n_dims or 2)


def prefix_length_weights(fractions: np.ndarray, prior: float) -> np.ndarray:
    """Factor on the squared distance to a beginning that is ``fraction`` of its letter: ``fraction ** -prior``
    (1 for a whole letter, more for a shorter beginning).

    Why: a short beginning is a simple stroke that many letters share, so some class's short beginning is
    often nearer to a movement in progress by chance than the right class's longer one; the factor prefers,
    among beginnings that match about as well, the one that explains more of its letter. It uses no time
    and no size, so it holds for writers of any speed and scale.
    """
    fractions = np.asarray(fractions, dtype=float)
    if prior < 0 or np.any(fractions <= 0):
        raise ValueError('prefix fractions must be positive and the prior at least 0')
    return fractions ** -float(prior)


def minmax_scale(w: np.ndarray) -> np.ndarray:
    """Scale each column (one DMP's weight vector) to [0, 1] (thesis 4.3.1.2); a flat one becomes 0."""
    w = np.asarray(w, dtype=float)
    lo = w.min(axis=0)
    span = w.max(axis=0) - lo
    with np.errstate(invalid='ignore', over='ignore'):
        scaled = (w - lo) / np.where(span > 0, span, 1.0)
    return np.where(np.isfinite(scaled), scaled, 0.0)
