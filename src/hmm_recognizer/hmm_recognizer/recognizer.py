"""Gaussian-HMM movement recognizer: one HMM per class, the class whose model explains the query best wins.

``thesis`` reproduces the thesis (4.2.1-4.3): 5 states, full-covariance
Gaussians on the 2-D positions, random ergodic initialisation (seeded), EM
with a light covariance prior (pmtk3 does MAP estimation), exact log-domain
forward log-likelihood.

``default`` is this project's best HMM, chosen by cross-validation on five
random 3/4 LASA splits (seeds 100-104, never the canonical test demos). Each
choice below with what it bought there (mean accuracy %, original / snr:10 / snr:1):

* left-right (Bakis) topology, means initialised from equal parts of every
  sequence, start state fixed: a letter is drawn in order, so the states follow
  the stroke (this, with the features, is most of the gain over ``thesis``);
* observations = Gaussian-smoothed positions (sigma 5 samples) + smoothed
  velocities x 0.2: velocity +1.3 on original (94.2 -> 95.5); sigma 5 instead
  of 3 +1 at snr:1;
* noise compensation: the query's white-noise variance is estimated from its
  second differences and added, through the feature filters' known gains, to
  every emission variance (as in noisy speech recognition); on the first,
  full-covariance 16-state variant: snr:10 51.5 -> 92.3,
  snr:1 14.3 -> 82.0, clean unchanged;
* diagonal covariances: +2.5 on original over full ones (95.7 vs 93.2) and faster;
* 12 states: 10 to 24 states are within 0.5 of each other; 12 is the cheapest;
* an eps = 1e-3 broad background in every emission: same accuracy, but bounds
  the emission ratios so that the fast scaled forward pass stays exact (no
  log-domain fallback: 4 ms instead of 17 ms a letter);
* variance floor in every M-step, retries with another seed when EM fails.
  Tried and not kept: multi-condition training on noisy / broken-pen copies
  (-1 on original, no gain under noise), forcing the end in the last states (no effect).

* raw trajectories are smoothed (Gaussian, 0.05 s) before preprocessing, against sensor jitter
  (``Recognizer.recognize``; offline LASA results unchanged, the graph's Kinect stream gains).

Early recognition (``partial=True``): one more HMM per class and fraction 0.3, 0.45, 0.6, 0.75
and 0.9, trained on those beginnings of the class's letters, each preprocessed on its own (what a
movement in progress looks like); each class scores its best model. Half a letter: 37.5 -> 78.3 %
on the canonical split, 23.5 -> 84.2 % on random splits (seeds 100-104); denser or sparser grids
were worse between their fractions.

``auto`` is ``default`` with its hyperparameters chosen on the training data by cross-validation
(:mod:`movement_common.selection`, stages in :meth:`HmmRecognizer.selection_grid`): what
``movrec train --data DIR`` uses for a user's own movements.

Scores are a softmax of per-frame log-likelihoods divided by a temperature fitted
on the training letters left out one at a time (:func:`fit_temperature`): about
0.99 for a right answer and 0.6 for a wrong one on the canonical test letters.

Settings: :class:`hmm_recognizer.config.HmmConfig` (types, ranges, defaults; docs/hmm_config.md). What a fit
learns: :class:`hmm_recognizer.state.HmmState` (class models, background, calibration, beginning and online
models), the model file's arrays.

Open set: a final whose best per-frame log-likelihood falls far below those held-out letters' own
(:mod:`movement_common.open_set`, calibrated on them) is ``unknown``, its scores kept.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from hmmlearn.hmm import GaussianHMM

from movement_common.augmentation import writer_variations
from movement_common.calibration import fit_temperature
from movement_common.corruption import add_white_noise, broken_pen
from movement_common.recognizer import Recognizer, softmax
from movement_common.selection import PREPROCESSING_CHOICES, RESAMPLING_CHOICES
from movement_common.trajectory import head

from . import features, online
from .config import HmmConfig, preset
from .state import DiagonalGaussian, Gaussian, GaussianHmms, HmmState, OnlineHmms, OnlineState

try:  # hmmlearn's compiled forward pass (private, so optional: NumPy does the same more slowly)
    from hmmlearn import _hmmc
except ImportError:  # pragma: no cover
    _hmmc = None

log = logging.getLogger(__name__)


@contextlib.contextmanager
def _quiet_hmmlearn():
    """hmmlearn logs every non-monotone EM step as a warning; convergence is in the training summary instead."""
    logger = logging.getLogger('hmmlearn.base')
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)

#: Query coordinates are clipped to this magnitude (preprocessed letters span 1), so any finite input scores finitely.
_CLIP = 1e3
#: A model whose scaled forward pass needs a normaliser below 1/this (per frame in hmmlearn's pass, over the
#: frames between two rescalings in _forward_banded) is recomputed in the log domain.
_SCALE_LIMIT = 1e100
_LOG_ZERO = -1e30
#: Scaled log emissions are raised to this before the exponential: exp(-700) = 1e-304 instead of a far smaller
#: value or a subnormal number, which made the exponential and the forward pass ten times slower. It only touches
#: emissions below 1e-304 of the frame's largest, which the exponential already rounded (subnormals) or lost (0):
#: they add at most 1e-204 of the frame's mass (its normaliser is at least 1e-100, else the model is redone), so
#: a path through them would have to be favoured 1e195 times over the rest afterwards to move a log-likelihood by
#: 1e-9 (the tests compare with hmmlearn's exact log-domain pass on clean, noisy, reversed and rotated letters).
_EXP_FLOOR = -700.0
#: The scaled forward pass rescales its variables to sum to this every _RESCALE_EVERY frames (see _forward_banded).
_RESCALE_TO = 2.0 ** 500
_RESCALE_EVERY = 8
#: Transitions with more used diagonals than this (ergodic) run per model in hmmlearn's compiled forward pass.
_BANDED_MAX_DIAGONALS = 5
_LOG_2PI = float(np.log(2.0 * np.pi))
#: At most this many letters per class are left out for the score calibration (one EM refit each).
_CALIBRATION_PER_CLASS = 10


class HmmRecognizer(Recognizer):
    """One Gaussian HMM per class; arrays are stacked over classes (all classes share the state count)."""

    kind: ClassVar[str] = 'hmm'
    #: Every setting typed and validated (:mod:`hmm_recognizer.config`, docs/hmm_config.md); what was learned is
    #: :attr:`state` (:mod:`hmm_recognizer.state`).
    config: HmmConfig
    config_names: ClassVar[tuple[str, ...]] = ('thesis', 'default', 'auto')
    #: Cross-validation scores whole movements by their best class: no beginning models, no calibration, and
    #: EM shortened to 10 steps and one attempt (the left-right start is good; what matters is the ranking).
    cv_overrides: ClassVar[dict] = {'prefix_fractions': [], 'temperature': 1.0, 'n_iter': 10, 'max_attempts': 1}
    #: EM fits are the cost of selection: three folds (fits on 2/3 of the data) instead of five.
    cv_max_folds: ClassVar[int] = 3
    #: Wider than the DMP's: another hand's timing and small deformations lower the per-frame log-likelihood of a
    #: known letter far more than they move the DMP's distances (chosen as the DMP's, docs/open_set.md).
    open_set_kappa: ClassVar[float] = 5.0
    #: ``auto`` adds 4 writer variations of each example when clearly better on held-out letters as other people
    #: write them (:mod:`movement_common.selection`).
    auto_prefer: ClassVar[dict] = {'augment_writers': 4}

    @classmethod
    def selection_grid(cls) -> list[tuple[str, list[dict]]]:
        """``auto``: preprocessing, resampling in time or along the path, raw-trajectory smoothing, features
        (smoothing, velocity; before the states, since a fast oscillation smoothed away needs no states), number
        of states, topology, covariance, and the covariance prior: wider emissions, which new people's own ways
        of moving fall into (MSR Action3D, folds by person: 72.5 % at LASA's 0.01, 77-78 % at 0.1-1).

        The raw smoothing (``smooth_s``, seconds) is searched as the DMP's is: the default's 0.05 s takes the
        Kinect's jitter off letters of a few seconds, but a Gaussian of 0.05 s keeps 0.7 % of a 10 Hz
        oscillation (six cycles in 0.6 s), so on quick movements it erases what tells the classes apart.
        """
        return [
            ('preprocessing', PREPROCESSING_CHOICES),
            ('resampling', RESAMPLING_CHOICES),
            ('smoothing', [{'smooth_s': s} for s in (0.05, 0.0)]),
            ('features', [{'smooth': 5.0, 'velocity_scale': 0.2}, {'smooth': 5.0, 'velocity_scale': 0.0},
                          {'smooth': 2.0, 'velocity_scale': 0.2}, {'smooth': 2.0, 'velocity_scale': 0.5}]),
            ('states', [{'n_states': n} for n in (12, 6, 20, 30)]),
            ('topology', [{'topology': 'left-right'}, {'topology': 'ergodic'}]),
            ('covariance', [{'covariance_type': 'diag'}, {'covariance_type': 'full'}]),
            ('covariance prior', [{'covars_prior': p} for p in (1e-2, 0.1, 0.3, 1.0)]),
        ]

    @classmethod
    def make_config(cls, name: str, **overrides) -> HmmConfig:
        """The named configuration (:data:`hmm_recognizer.config.PRESETS`) with ``overrides``, validated: a
        wrong name, type or range is a :class:`~movement_common.hyperparameters.ConfigError` naming it."""
        return preset(name, **overrides)

    # -- features ---------------------------------------------------------------------------
    def _features(self, x: np.ndarray) -> np.ndarray:
        return features.extract(x, self.config.smooth, self.config.velocity_scale)

    @property
    def n_features(self) -> int:
        d = int(self.n_dims or 2)
        return d * (2 if self.config.velocity_scale > 0 else 1)

    # -- training ---------------------------------------------------------------------------
    def _fit(self, trajectories: list[np.ndarray], labels: list[str]) -> dict:
        rng = np.random.default_rng(self.config.seed)
        k = self.config.n_states
        dim = self.n_features
        models: list[GaussianHmms] = []
        report = {'retries': 0, 'regularised_covariances': 0, 'unvisited_states': 0, 'not_converged': [],
                  'fallback_classes': [], 'short_sequences': 0, 'augmented_sequences': 0}
        train_feats: list[np.ndarray] = []
        for name in self.class_names:
            raw = [x for x, label in zip(trajectories, labels, strict=True) if label == name]
            seqs = raw + self._augment(raw, rng)
            report['augmented_sequences'] += len(seqs) - len(raw)
            feats = [self._features(x) for x in seqs]
            train_feats += feats[:len(raw)]
            report['short_sequences'] += sum(len(f) < k for f in feats)
            params, info = self._fit_class(feats, rng)
            models.append(params)
            report['retries'] += info['retries']
            report['regularised_covariances'] += info['regularised']
            report['unvisited_states'] += info['unvisited']
            if not info['converged']:
                report['not_converged'].append(name)
            if info['fallback']:
                report['fallback_classes'].append(name)
        self._classes = GaussianHmms.stack(models, k, dim)
        self._fit_background(train_feats)
        self._fit_prefixes(trajectories, labels, rng)
        self._prepare_scoring()
        report['prefix_models'] = len(self._prefix_class)
        self._noise_baseline = self._baseline_noise(trajectories)
        self._temperature = self._calibrate_temperature(trajectories, labels, rng)
        report['temperature'] = float(self._temperature)
        for key, what in (('retries', 'EM restarts after a failed fit'),
                          ('regularised_covariances', 'covariances raised to the floor'),
                          ('unvisited_states', 'states left unvisited')):
            if report[key]:
                log.info('hmm training: %d %s', report[key], what)
        if report['fallback_classes']:
            warnings.warn(f'hmm: EM failed for {report["fallback_classes"]}; used the regularised initial model',
                          RuntimeWarning, stacklevel=3)
        return report

    def _fit_prefixes(self, trajectories: list[np.ndarray], labels: list[str], rng: np.random.Generator) -> None:
        """One more HMM per class and fraction f in ``prefix_fractions``, trained on the first f of each of the
        class's training letters preprocessed on their own: what early recognition is given of a movement in
        progress. A half letter scaled to range 1 is not the first half of a whole-letter model's states."""
        cfg = self.config
        duration = self.preprocessing['duration']
        models: list[GaussianHmms] = []
        owners = []
        for f in cfg.prefix_fractions:
            for ci, name in enumerate(self.class_names):
                heads = [head(x, f, duration, cfg.translate, cfg.scale)
                         for x, label in zip(trajectories, labels, strict=True) if label == name]
                models.append(self._fit_class([self._features(h) for h in heads], rng)[0])
                owners.append(ci)
        self._prefix = GaussianHmms.stack(models, cfg.n_states, self.n_features)
        self._prefix_class = np.asarray(owners, dtype=int)

    def _fit_online(self, samples: list) -> dict:
        """Class HMMs on the causal features of the raw training letters (:mod:`hmm_recognizer.online`), for
        incremental early recognition; the temperature of their scores from a two-fold split of the letters."""
        cfg = self.config.online
        self._online = None
        if cfg is None:
            return {}
        options = cfg.features()
        dims = int(self.n_dims or 2)
        rng = np.random.default_rng(self.config.seed)
        rate = online.rate_for(samples, options)
        if rate is None:
            warnings.warn('hmm: some class has no training example long enough for the online features; '
                          'partials rescore the movement so far instead (the offline models are trained)',
                          RuntimeWarning, stacklevel=3)
            return {'skipped': 'examples too short for the online features'}
        if rate != options['rate_hz']:
            warnings.warn(f'hmm: online features at {rate:.0f} Hz instead of {options["rate_hz"]:.0f} Hz, so that '
                          f'every class has an example of {online.MIN_FRAMES} frames or more', RuntimeWarning,
                          stacklevel=3)
            options['rate_hz'] = rate
            cfg = cfg.replace(rate_hz=rate)
            self.config = self.config.replace(online=cfg)
        feats, labels = [], []
        for s in samples:
            x = np.asarray(s.x, dtype=float)[:, :dims]
            copies = [(s.t, x)] + [online.sensor_copy(s.t, x, cfg.jitter, rng)
                                   for _ in range(cfg.jitter_copies)]
            feats += [online.causal_features(t, xc, **options) for t, xc in copies]
            labels += [s.label] * len(copies)
        saved = self.config
        self.config = saved.replace(n_states=cfg.n_states)
        try:
            models, bg = self._fit_online_models(feats, labels, rng)
            logits, true = [], []
            for fold in (0, 1):  # score each letter with models fitted without it
                seen: dict[str, int] = {}
                part = []
                for label in labels:
                    seen[label] = seen.get(label, 0) + 1
                    part.append(seen[label] % 2 == fold)
                if all(part) or not any(part):
                    continue
                held = [i for i, p in enumerate(part) if not p]
                if len({labels[i] for i in held}) < len(self.class_names) or \
                        len({labels[i] for i, p in enumerate(part) if p}) < len(self.class_names):
                    continue
                try:
                    fold_models, fold_bg = self._fit_online_models([f for f, p in zip(feats, part) if p],
                                                                   [lab for lab, p in zip(labels, part) if p], rng)
                except ValueError:  # a class whose long-enough examples are all held out: no fold
                    continue
                for i in held:
                    for fraction in (0.3, 0.5, 0.7, 1.0):
                        n = max(1, round(fraction * len(feats[i])))
                        state = online.ForwardState(fold_models, fold_bg, self.config.outlier_prob)
                        for f in feats[i][:n]:
                            state.advance(f)
                        logits.append(state.frame_loglik())
                        true.append(self.class_names.index(labels[i]))
        finally:
            self.config = saved
        temperature = fit_temperature(np.asarray(logits), np.asarray(true)) if logits else 1.0
        self._online = OnlineState(models, bg, float(temperature))
        return {'models': len(self.class_names), 'n_states': cfg.n_states, 'temperature': float(temperature)}

    def _fit_online_models(self, feats: list[np.ndarray], labels: list[str],
                           rng: np.random.Generator) -> tuple[OnlineHmms, DiagonalGaussian]:
        """One diagonal HMM per class, stacked, and the background density."""
        params = []
        for name in self.class_names:
            own = [f for f, label in zip(feats, labels, strict=True) if label == name and len(f)]
            if not own:
                raise ValueError(f'class {name!r}: no training letter long enough for the online features')
            params.append(self._fit_class(own, rng)[0])
        variances = np.stack([np.diagonal(p.covars, axis1=1, axis2=2) for p in params])
        frames = np.concatenate([f for f in feats if len(f)])
        models = OnlineHmms(np.stack([p.start for p in params]), np.stack([p.trans for p in params]),
                            np.stack([p.means for p in params]), variances)
        return models, DiagonalGaussian(frames.mean(axis=0), 4.0 * frames.var(axis=0) + 1e-2)

    def online_stream(self):
        """Incremental early recognition (:class:`hmm_recognizer.online.HmmStream`) when the model has its online
        HMMs, else the fallback that rescoring the prefix (:meth:`partial_class_scores`) at each read-out."""
        if getattr(self, '_online', None) is None:
            return super().online_stream()
        models, bg, temperature = self._online
        return online.HmmStream(int(self.n_dims or 2), self.config.online.features(), models, bg,
                                self.config.outlier_prob, temperature)

    def _prepare_scoring(self) -> None:
        """Derived state for scoring, made whenever the learned models change: the background density's weights,
        the whole-letter models and, for early recognition, the whole-letter and beginning models stacked for one
        forward pass, and the class each belongs to."""
        self._stack = _ModelStack.of(*self._classes)
        self._bg_weights = _full_weights(self._background.mean[None], self._background.cov[None])
        self._partial_stack = _ModelStack.of(*self._classes.concat(self._prefix))
        self._partial_owner = np.concatenate([np.arange(len(self.class_names)), self._prefix_class])

    def _augment(self, seqs: list[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
        """Multi-condition training copies: broken pen and/or white noise at a random SNR; and
        ``augment_writers`` copies of each as other people write it (turned, proportions, speed profile)."""
        cfg = self.config
        copies = cfg.augment_copies
        lo, hi = cfg.augment_snr_db
        out = [y for x in seqs for y in writer_variations(x, cfg.augment_writers, rng, cfg.writer_degrees,
                                                          translate=cfg.translate, scale=cfg.scale)]
        for x in seqs:
            for j in range(copies):
                y = x
                if j % 2 == 1 and len(y) >= 60:
                    y = broken_pen(y, rng)[0]
                out.append(add_white_noise(y, rng.uniform(lo, hi), rng))
        return out

    def _fit_class(self, feats: list[np.ndarray], rng: np.random.Generator) -> tuple[GaussianHmms, dict]:
        """EM for one class, retried with fresh seeds; falls back to the initial model if every try fails."""
        cfg = self.config
        x_all = np.concatenate(feats)
        lengths = [len(f) for f in feats]
        info = {'retries': 0, 'regularised': 0, 'unvisited': 0, 'converged': False, 'fallback': False}
        good: list[tuple[float, GaussianHmms, bool]] = []
        usable: list[tuple[float, GaussianHmms, bool]] = []
        for attempt in range(max(cfg.max_attempts, cfg.n_restarts)):
            model = self._make_model(int(rng.integers(2 ** 31 - 1)), self._initial_params(feats, rng))
            try:
                with warnings.catch_warnings(), _quiet_hmmlearn():
                    warnings.simplefilter('ignore')
                    model.fit(x_all, lengths)
                    ll = float(model.score(x_all, lengths))
                params = self._params_of(model)
                ok = np.isfinite(ll) and all(np.all(np.isfinite(p)) for p in params)
                unvisited = self._unvisited(model, x_all, lengths) if ok else 0
            except (ValueError, np.linalg.LinAlgError, FloatingPointError) as exc:
                log.debug('hmm EM attempt %d failed: %s', attempt, exc)
                ok, unvisited = False, 0
            if ok:
                (usable if unvisited else good).append((ll, params, bool(model.monitor_.converged)))
            if not ok or unvisited:
                info['retries'] += 1
                info['unvisited'] += unvisited
            if len(good) >= cfg.n_restarts:
                break
        candidates = good or usable
        if candidates:
            _, best, info['converged'] = max(candidates, key=lambda item: item[0])
        else:
            info['fallback'] = True
            best = self._initial_params(feats, rng)
        covars, n_reg = _floor_covariances(best.covars, cfg.covar_floor)
        info['regularised'] = n_reg
        return best._replace(covars=covars), info

    def _refit(self, params: GaussianHmms, feats: list[np.ndarray], rng: np.random.Generator,
               n_iter: int = 5) -> GaussianHmms:
        """``params`` re-estimated on ``feats`` by a few EM steps starting from them (``params`` if EM fails)."""
        model = self._make_model(int(rng.integers(2 ** 31 - 1)), params)
        model.n_iter = n_iter
        try:
            with warnings.catch_warnings(), _quiet_hmmlearn():
                warnings.simplefilter('ignore')
                model.fit(np.concatenate(feats), [len(f) for f in feats])
            new = self._params_of(model)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            return params
        if not all(np.all(np.isfinite(p)) for p in new):
            return params
        return new._replace(covars=_floor_covariances(new.covars, self.config.covar_floor)[0])

    def _make_model(self, seed: int, init: GaussianHmms) -> _FastGaussianHMM:
        cfg = self.config
        ctype = cfg.covariance_type
        model = _FastGaussianHMM(
            n_components=cfg.n_states, covariance_type=ctype, min_covar=cfg.covar_floor,
            covars_prior=cfg.covars_prior, n_iter=cfg.n_iter, tol=cfg.tol, random_state=seed, init_params='',
            params='stmc' if cfg.topology == 'ergodic' else 'tmc', implementation=cfg.em_implementation)
        start, trans, means, covars = init
        model.startprob_, model.transmat_, model.means_ = start, trans, means
        model.covars_ = covars if ctype == 'full' else np.diagonal(covars, axis1=1, axis2=2).copy()
        return model

    def _initial_params(self, feats: list[np.ndarray], rng: np.random.Generator) -> GaussianHmms:
        cfg = self.config
        k = cfg.n_states
        x_all = np.concatenate(feats)
        dim = x_all.shape[1]
        floor = cfg.covar_floor
        global_cov = np.atleast_2d(np.cov(x_all.T)) if len(x_all) > 1 else np.zeros((dim, dim))
        global_cov = global_cov + floor * np.eye(dim)
        if cfg.topology == 'ergodic':
            # Thesis: random start vector and transition rows (summing to 1), random emissions.
            start = rng.dirichlet(np.ones(k))
            trans = rng.dirichlet(np.ones(k), size=k)
            means = x_all[rng.choice(len(x_all), size=k, replace=len(x_all) < k)]
            covars = np.repeat(global_cov[None], k, axis=0)
            return GaussianHmms(start, trans, means.copy(), covars)
        # Left-right: equal segments of every sequence give the state means and covariances.
        segments: list[list[np.ndarray]] = [[] for _ in range(k)]
        for f in feats:
            bounds = np.linspace(0, len(f), k + 1)
            for s in range(k):
                lo, hi = int(np.floor(bounds[s])), int(np.ceil(bounds[s + 1]))
                lo = min(lo, len(f) - 1)
                segments[s].append(f[lo:max(hi, lo + 1)])
        means = np.zeros((k, dim))
        covars = np.zeros((k, dim, dim))
        for s in range(k):
            seg = np.concatenate(segments[s])
            means[s] = seg.mean(axis=0)
            cov = np.atleast_2d(np.cov(seg.T)) if len(seg) > dim else 0.1 * global_cov
            covars[s] = cov + floor * np.eye(dim) + 1e-2 * np.diag(np.diag(global_cov))
        mean_len = float(np.mean([len(f) for f in feats]))
        stay = float(np.clip(1.0 - k / max(mean_len, 1.0), 0.05, 0.98))
        start = np.zeros(k)
        start[0] = 1.0
        trans = _left_right(k, stay)
        return GaussianHmms(start, trans, means, covars)

    def _params_of(self, model: GaussianHMM) -> GaussianHmms:
        covars = np.asarray(model.covars_, dtype=float)  # hmmlearn returns full matrices for every type
        return GaussianHmms(np.asarray(model.startprob_, float).copy(), np.asarray(model.transmat_, float).copy(),
                            np.asarray(model.means_, float).copy(), covars.copy())

    @staticmethod
    def _unvisited(model: GaussianHMM, x_all: np.ndarray, lengths: list[int]) -> int:
        occupancy = model.predict_proba(x_all, lengths).sum(axis=0)
        return int(np.sum(occupancy < 0.5))

    def _fit_background(self, feats: list[np.ndarray]) -> None:
        """A broad Gaussian over all training frames: the outlier component of every emission."""
        x_all = np.concatenate(feats)
        dim = x_all.shape[1]
        cov = np.atleast_2d(np.cov(x_all.T)) if len(x_all) > 1 else np.eye(dim)
        cov, _ = _floor_covariances(4.0 * cov[None], 1e-2)
        self._background = Gaussian(x_all.mean(axis=0), cov[0])

    @staticmethod
    def _baseline_noise(trajectories: list[np.ndarray]) -> np.ndarray:
        """Noise-variance estimate on clean training letters: only the excess over it is compensated."""
        return np.median([features.estimate_noise_var(x) for x in trajectories], axis=0)

    def _calibrate_temperature(self, trajectories: list[np.ndarray], labels: list[str],
                               rng: np.random.Generator) -> float:
        """Score temperature, fitted on the training letters left out one at a time.

        Each letter is scored by the other classes' models and by its own class's model refitted
        without it (a few EM steps from the class's model; fresh fits took 20 s for the thesis HMM);
        the temperature of softmax(per-frame log-likelihood / T) is the one that gives these
        held-out letters the most likely probabilities (:func:`fit_temperature`). Classes with a
        single letter are only scored, never left out.
        """
        if self.config.temperature is not None:
            return self.config.temperature
        if len(self.class_names) < 2:
            return 1.0
        logits, true = [], []
        for ci, name in enumerate(self.class_names):
            own = [x for x, label in zip(trajectories, labels, strict=True) if label == name]
            if len(own) < 2:
                continue
            full = self._classes.model(ci)
            for j, x in enumerate(own[:_CALIBRATION_PER_CLASS]):
                params = self._refit(full, [self._features(o) for i, o in enumerate(own) if i != j], rng)
                ll = self._frame_loglik(x)
                ll[ci] = self._frame_loglik(x, _ModelStack.of(*(p[None] for p in params)))[0]
                logits.append(ll)
                true.append(ci)
        self._held_out = (np.asarray(logits), np.asarray(true)) if logits else None  # open-set calibration
        t = fit_temperature(np.asarray(logits), np.asarray(true)) if logits else 1.0
        return t if np.isfinite(t) and t > 1e-6 else 1.0

    # -- scoring ----------------------------------------------------------------------------
    def _frame_loglik(self, x: np.ndarray, stack: _ModelStack | None = None) -> np.ndarray:
        """Forward log-likelihood of the query under every class model (or under the models of ``stack``),
        divided by its length."""
        stack = self._stack if stack is None else stack
        x = np.clip(np.asarray(x, dtype=float), -_CLIP, _CLIP)
        f = self._features(x)
        log_b = stack.log_emissions(f, self._added_variance(x))  # (T, K, C)
        eps = self.config.outlier_prob
        bg = (_full_terms(f) @ self._bg_weights)[:, 0] if eps > 0 else None
        ends = self.config.end_states
        if self.config.forward == 'log':
            total = _forward_log(stack.start, stack.trans, _with_background(log_b.transpose(2, 0, 1), bg, eps), ends)
        else:
            total = _forward_scaled(stack, log_b, bg, eps, ends)
        return np.nan_to_num(total / len(f), nan=-1e300, neginf=-1e300, posinf=1e300)

    def _added_variance(self, x: np.ndarray) -> np.ndarray | None:
        """Noise compensation: the query's white-noise variance in excess of the training letters', through the
        feature filters' gains, per feature (added to every emission variance); None when it is off."""
        if not self.config.noise_compensation:
            return None
        excess = np.maximum(features.estimate_noise_var(x) - self._noise_baseline, 0.0)
        return self._noise_gains(len(x), len(excess)) * np.tile(excess, self.n_features // len(excess))

    def _noise_gains(self, n: int, d: int) -> np.ndarray:
        cache = self.__dict__.setdefault('_gain_cache', {})
        if (n, d) not in cache:
            cache[(n, d)] = features.noise_gains(n, d, self.config.smooth, self.config.velocity_scale)
        return cache[(n, d)]

    def class_scores(self, x: np.ndarray) -> np.ndarray:
        return softmax(self._frame_loglik(x) / self._temperature)

    def scores_and_novelty(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """Scores and novelty from one forward pass: the novelty is how many nats per frame the best class's
        log-likelihood falls below the held-out training letters' typical one (movement_common.open_set)."""
        ll = self._frame_loglik(x)
        return softmax(ll / self._temperature), self._novelty(ll)

    def partial_class_scores(self, x: np.ndarray) -> np.ndarray:
        """Each class scores its best model among the whole-letter one and its beginnings (``prefix_fractions``)."""
        if not len(self._prefix_class):
            return self.class_scores(x)
        ll = self._frame_loglik(x, self._partial_stack)
        best = np.full(len(self.class_names), -np.inf)
        np.maximum.at(best, self._partial_owner, ll)
        return softmax(best / self._temperature)

    def log_likelihoods(self, x: np.ndarray) -> np.ndarray:
        """Total forward log-likelihood per class (the thesis decision statistic)."""
        return self._frame_loglik(x) * len(x)

    # -- model file -------------------------------------------------------------------------
    @property
    def state(self) -> HmmState:
        """What this recognizer learned, named (:class:`hmm_recognizer.state.HmmState`)."""
        return HmmState(self._classes, self._background, self._noise_baseline, self._temperature, self._prefix,
                        self._prefix_class, getattr(self, '_online', None))

    def _set_state(self, state: HmmState) -> None:
        self._classes, self._background = state.classes, state.background
        self._noise_baseline, self._temperature = state.noise_baseline, state.temperature
        self._prefix, self._prefix_class, self._online = state.prefixes, state.prefix_class, state.online
        self._prepare_scoring()

    def get_arrays(self) -> dict[str, np.ndarray]:
        return self.state.to_arrays()

    def set_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        state = HmmState.from_arrays(arrays, len(self.class_names))
        if state.online is not None:  # the load-time probe classifies whole movements only: check these here
            cfg = self.config.online
            if cfg is None:
                raise ValueError('online models without online settings')
            expected = online.CausalFeatures(int(self.n_dims or 2), **cfg.features()).n_features
            if state.online.models.means.shape[2] != expected:
                raise ValueError(f'online models of {state.online.models.means.shape[2]} features, their settings '
                                 f'make {expected}')
        self._set_state(state)

    def n_learned_parameters(self) -> int:
        """Thesis equation 18: N^2 + d^2 N + d N, with d the observation dimension."""
        n, d = self.config.n_states, self.n_features
        return n * n + d * d * n + d * n


class _FastGaussianHMM(GaussianHMM):
    """hmmlearn's Gaussian HMM with vectorised emission densities and a covariance eigenvalue floor in every M-step.

    The floor keeps EM alive on degenerate data (a constant trajectory, a state
    that sees a single frame) instead of failing on a singular matrix.
    """

    def _do_mstep(self, stats: dict) -> None:
        super()._do_mstep(stats)
        if 'c' in self.params:
            floored, _ = _floor_covariances(np.asarray(self.covars_, dtype=float), float(self.min_covar))
            if self.covariance_type == 'full':
                self.covars_ = floored
            else:
                self.covars_ = np.diagonal(floored, axis1=1, axis2=2).copy()

    def _compute_log_likelihood(self, X: np.ndarray) -> np.ndarray:
        return _gaussian_logpdf(np.asarray(X, dtype=float), self.means_, self.covars_).T


def _left_right(k: int, stay: float) -> np.ndarray:
    """Bakis transitions: stay, go to the next state, or (rarely) skip one."""
    trans = np.zeros((k, k))
    for i in range(k):
        trans[i, i] = stay
        nxt = [j for j in (i + 1, i + 2) if j < k]
        if not nxt:
            trans[i, i] = 1.0
            continue
        weights = np.array([0.9, 0.1][:len(nxt)])
        trans[i, nxt] = (1.0 - stay) * weights / weights.sum()
    return trans


def _floor_covariances(covars: np.ndarray, floor: float) -> tuple[np.ndarray, int]:
    """Symmetrise and raise every eigenvalue to ``floor``; count the matrices that needed it."""
    covars = 0.5 * (covars + np.swapaxes(covars, -1, -2))
    covars = np.nan_to_num(covars, nan=0.0, posinf=1.0 / floor, neginf=0.0)
    vals, vecs = np.linalg.eigh(covars)
    low = vals < floor
    n_reg = int(np.sum(np.any(low, axis=-1)))
    vals = np.maximum(vals, floor)
    fixed = np.einsum('...ij,...j,...kj->...ik', vecs, vals, vecs)
    return 0.5 * (fixed + np.swapaxes(fixed, -1, -2)), n_reg


@dataclass(frozen=True)
class _ModelStack:
    """C stacked HMMs (start (C, K), transitions (C, K, K), means (C, K, D), covariances (C, K, D, D)) with what
    every scoring pass would otherwise derive again, laid out state-major (K, C) so that a pass over all models
    works on contiguous (K, C) rows per frame: the means, the variances when all covariances are diagonal, and
    the transition diagonals that are used (a left-right model has three) as per-model coefficients."""

    start: np.ndarray
    trans: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    #: (K * C, D) means, state-major (row k * C + c is state k of model c).
    state_means: np.ndarray
    #: (K * C, D) variances, state-major, when every covariance is diagonal; else None.
    state_variances: np.ndarray | None
    #: Offsets j - i of the transitions i -> j that are non-zero in some model, ascending.
    offsets: tuple[int, ...]
    #: (len(offsets), K, C): ``band[n, j, c] = trans[c, j - offsets[n], j]`` (0 outside the matrix).
    band: np.ndarray

    @classmethod
    def of(cls, start: np.ndarray, trans: np.ndarray, means: np.ndarray, covs: np.ndarray) -> _ModelStack:
        c, k, d = means.shape
        state_covs = covs.transpose(1, 0, 2, 3).reshape(k * c, d, d)
        diagonal = not np.any(state_covs.reshape(k * c, -1)[:, np.flatnonzero(~np.eye(d, dtype=bool))])
        variances = np.diagonal(state_covs, axis1=1, axis2=2).copy() if diagonal else None
        used = np.any(trans != 0, axis=0)
        offsets = tuple(sorted({int(j - i) for i, j in zip(*np.nonzero(used), strict=True)})) or (0,)
        band = np.zeros((len(offsets), k, c))
        for n, m in enumerate(offsets):
            j = np.arange(max(m, 0), min(k + m, k))
            band[n, j] = trans[:, j - m, j].T
        return cls(start, trans, means, covs, np.ascontiguousarray(means.transpose(1, 0, 2)).reshape(k * c, d),
                   variances, offsets, band)

    def log_emissions(self, f: np.ndarray, added_variance: np.ndarray | None = None) -> np.ndarray:
        """Log densities (T, K, C) of frames f (T, D) under every state, each covariance plus the diagonal
        ``added_variance`` (D,) if given (noise compensation)."""
        c, k, d = self.means.shape
        if self.state_variances is not None:
            var = self.state_variances if added_variance is None else self.state_variances + added_variance
            return (_frame_terms(f) @ _diag_weights(self.state_means, var)).reshape(len(f), k, c)
        covs = self.covs.transpose(1, 0, 2, 3).reshape(k * c, d, d)
        if added_variance is not None:
            covs = covs + np.diag(added_variance)
        return _gaussian_logpdf(f, self.state_means, covs).T.reshape(len(f), k, c)


def _frame_terms(f: np.ndarray) -> np.ndarray:
    """[f^2, f, 1] per frame (T, 2D + 1): diagonal Gaussian log densities are these times :func:`_diag_weights`."""
    return np.concatenate([f * f, f, np.ones((len(f), 1))], axis=1)


def _diag_weights(means: np.ndarray, var: np.ndarray) -> np.ndarray:
    """(2D + 1, m) weights of m diagonal Gaussians (means, variances (m, D)) such that
    ``_frame_terms(f) @ weights`` are their log densities: -(f - mu)^2 / 2 var expanded, plus the normaliser."""
    inv = 1.0 / var
    const = -0.5 * (var.shape[1] * _LOG_2PI + np.sum(np.log(var), axis=1) + np.sum(means * means * inv, axis=1))
    return np.concatenate([-0.5 * inv, means * inv, const[:, None]], axis=1).T


def _full_terms(f: np.ndarray) -> np.ndarray:
    """[vec(f f'), f, 1] per frame (T, D^2 + D + 1): full-covariance Gaussian log densities are these times
    :func:`_full_weights`."""
    return np.concatenate([(f[:, :, None] * f[:, None, :]).reshape(len(f), -1), f, np.ones((len(f), 1))], axis=1)


def _full_weights(means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """(D^2 + D + 1, m) weights of m Gaussians (means (m, D), covs (m, D, D)) such that
    ``_full_terms(f) @ weights`` are their log densities: -(f - mu)' P (f - mu) / 2 expanded, plus the normaliser."""
    chol = np.linalg.cholesky(covs)
    eye = np.broadcast_to(np.eye(covs.shape[-1]), covs.shape)
    chol_inv = np.linalg.solve(chol, eye)
    prec = np.matmul(np.swapaxes(chol_inv, 1, 2), chol_inv)  # (m, D, D)
    pm = np.einsum('mij,mj->mi', prec, means)
    logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
    const = -0.5 * (means.shape[1] * _LOG_2PI + logdet + np.einsum('mi,mi->m', pm, means))
    return np.concatenate([-0.5 * prec.reshape(len(prec), -1), pm, const[:, None]], axis=1).T


def _gaussian_logpdf(f: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """Log densities (m, T) of frames f (T, D) under m Gaussians (means (m, D), covs (m, D, D)).

    Expanded as f'Pf - 2 mu'Pf + mu'P mu so that all m Gaussians take one matrix product.
    Diagonal covariances (the default model's, also after noise compensation adds a
    diagonal) skip the m Cholesky factorisations: they were most of a recognition's time.
    """
    d = covs.shape[-1]
    if not np.any(covs.reshape(len(covs), -1)[:, np.flatnonzero(~np.eye(d, dtype=bool))]):
        return (_frame_terms(f) @ _diag_weights(means, np.diagonal(covs, axis1=1, axis2=2))).T
    return (_full_terms(f) @ _full_weights(means, covs)).T


def _forward_scaled(stack: _ModelStack, log_b: np.ndarray, bg: np.ndarray | None, eps: float,
                    end_states: int = 0) -> np.ndarray:
    """Log-likelihood per model of ``stack`` (log emissions (T, K, C), background (T,)).

    Emissions are scaled per frame and model by their largest value and the scaled forward pass runs over
    all models at once along the used transition diagonals (:func:`_forward_banded`), or, for wide
    (ergodic) transitions, per model in hmmlearn's compiled code. Scaling is exact only while no state's
    forward mass underflows relative to the best, which the outlier background (bounded emission ratios)
    makes safe; models whose normalisers still fall below 1 / _SCALE_LIMIT are redone in the log domain.
    """
    shift = log_b.max(axis=1)  # (T, C)
    if bg is not None:
        np.maximum(shift, bg[:, None], out=shift)
    b = log_b - shift[:, None, :]
    np.maximum(b, _EXP_FLOOR, out=b)
    np.exp(b, out=b)
    if bg is not None:
        b *= 1.0 - eps
        b += (eps * np.exp(bg[:, None] - shift))[:, None, :]
    n_models = b.shape[2]
    if len(stack.offsets) > _BANDED_MAX_DIAGONALS and end_states <= 0 and _hmmc is not None:
        out = np.empty(n_models)
        low = np.zeros(n_models, dtype=bool)
        for c in range(n_models):
            try:
                out[c], _, scaling = _hmmc.forward_scaling(stack.start[c], stack.trans[c],
                                                           np.ascontiguousarray(b[:, :, c]))
            except ValueError:  # underflow
                low[c] = True
                continue
            low[c] = np.max(scaling) > _SCALE_LIMIT
    else:
        out, min_norm, alpha = _forward_banded(stack, b)
        if end_states > 0:
            out += np.log(alpha[-end_states:].sum(axis=0) + np.finfo(float).tiny)
        low = ~(min_norm >= 1.0 / _SCALE_LIMIT)  # NaN after a zero normaliser is low too
    out += shift.sum(axis=0)
    redo = np.flatnonzero(low)
    if len(redo):
        out[redo] = _forward_log(stack.start[redo], stack.trans[redo],
                                 _with_background(log_b[:, :, redo].transpose(2, 0, 1), bg, eps), end_states)
    return out


def _forward_banded(stack: _ModelStack, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled forward pass of all C models at once (scaled emissions b (T, K, C), each <= 1), state j at frame t
    taking ``alpha[t-1, j - m] * trans[j - m, j]`` for each used diagonal offset m: a left-right model costs three
    products per frame instead of K x K, and the C models one NumPy call per diagonal instead of one call each
    (the Python loop over frames, not arithmetic, is what this costs).

    The forward variables are rescaled to sum to ``_RESCALE_TO`` (2^500) every ``_RESCALE_EVERY`` frames instead
    of to 1 every frame (the rescaling was a third of the loop), and a model is reported low (to be redone in the
    log domain) when the product of the normalisers between two rescalings falls below 1/_SCALE_LIMIT. Nothing
    is lost against rescaling every frame: the mass never grows (emissions <= 1, transition rows sum to 1), so
    between rescalings it stays above 2^500 / 1e100 = 3e50, and every state whose share of it a per-frame
    rescaling keeps as a normal number (>= 2.2e-308) stays one; each per-frame normaliser is at least that
    product, so every model a per-frame pass would redo is redone.

    Returns the summed log normalisers (C,), the smallest product of normalisers between rescalings (C,) and the
    last alpha (K, C) normalised to 1. Each model is its own column, so a model whose normaliser is 0 (NaN from
    there) spoils only itself.
    """
    t_len, k, c = b.shape
    lo, hi = max(max(stack.offsets), 0), max(-min(stack.offsets), 0)
    # two alpha buffers, read from one and written to the other, with zero rows where j - m leaves the states
    buffers = [np.zeros((lo + k + hi, c)) for _ in range(2)]
    steps = []  # per parity of t: the alpha written, and the (shifted alpha read, coefficient) of each diagonal
    for written, read in ((buffers[0], buffers[1]), (buffers[1], buffers[0])):
        sources = [(read[lo - m:lo - m + k], coef) for m, coef in zip(stack.offsets, stack.band, strict=True)]
        steps.append((written[lo:lo + k], sources[0], sources[1:]))
    n_rescales = -(-t_len // _RESCALE_EVERY)
    products = np.empty((n_rescales, c))
    term = np.empty((k, c))
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        for t in range(t_len):
            new, (first, first_coef), rest = steps[t % 2]
            if t:
                np.multiply(first, first_coef, out=new)
                for source, coef in rest:
                    np.multiply(source, coef, out=term)
                    new += term
                new *= b[t]
            else:
                np.multiply(stack.start.T * _RESCALE_TO, b[0], out=new)
            if (t + 1) % _RESCALE_EVERY == 0 or t == t_len - 1:
                product = products[t // _RESCALE_EVERY]
                np.add.reduce(new, axis=0, out=product)
                product *= 1.0 / _RESCALE_TO
                np.divide(new, product, out=new)
        return np.log(products).sum(axis=0), products.min(axis=0), new / _RESCALE_TO


def _with_background(log_b: np.ndarray, bg: np.ndarray | None, eps: float) -> np.ndarray:
    """Log emissions of the mixture (1 - eps) state density + eps background density."""
    if bg is None:
        return log_b
    return np.logaddexp(np.log1p(-eps) + log_b, np.log(eps) + bg[None, :, None])


def _forward_log(start: np.ndarray, trans: np.ndarray, log_b: np.ndarray, end_states: int = 0) -> np.ndarray:
    """Exact log-domain forward pass of C models at once (log emissions (C, T, K)).

    Impossible starts and transitions get log-probability -1e30 instead of -inf,
    so that no maximum is ever -inf and the recursion needs no special cases.
    """
    with np.errstate(divide='ignore'):
        log_alpha = np.maximum(np.log(start), _LOG_ZERO) + log_b[:, 0]
        log_trans = np.maximum(np.log(trans), _LOG_ZERO)
    for t in range(1, log_b.shape[1]):
        a = log_alpha[:, :, None] + log_trans
        top = a.max(axis=1)
        log_alpha = np.log(np.exp(a - top[:, None, :]).sum(axis=1)) + top + log_b[:, t]
    tail = log_alpha[:, -end_states:] if end_states > 0 else log_alpha
    top = tail.max(axis=1)
    return np.log(np.exp(tail - top[:, None]).sum(axis=1)) + top
