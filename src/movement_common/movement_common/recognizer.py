"""What every recognizer offers: fit on labelled trajectories, score a new one, save and load.

Recognizers work on preprocessed trajectories (:func:`movement_common.trajectory.preprocess`);
:meth:`Recognizer.recognize` takes raw times and positions and preprocesses them first.
Scores are one number per class in [0, 1] that sum to 1, so that results of
different methods can be compared and a confidence threshold can reject
uncertain answers ("unknown"). Scores cannot see a movement that is no known class at all (a softmax
over the known classes always has a best one): for that each recognizer also gives an absolute fit
measure, its novelty, calibrated at training (:mod:`movement_common.open_set`); a final recognition beyond
the threshold is ``unknown`` too, with its scores kept.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from . import open_set
from .hyperparameters import ConfigError, restore
from .model_io import ModelFile, ModelFileError, load_model, save_model
from .online import BufferedStream
from .selection import cross_validate, select_config
from .tags import label_problem
from .trajectory import DURATION, N_POINTS, Sample, TrajectoryError, preprocess, preprocess_sample

UNKNOWN = 'unknown'


@dataclass
class Recognition:
    """The outcome for one movement."""

    label: str
    """The recognized class, or :data:`UNKNOWN` when the confidence is below the reject threshold or the
    movement is novel (no class explains it: ``novelty`` beyond the model's open-set threshold)."""
    best_label: str
    """The highest-scoring class, even when rejected."""
    confidence: float
    scores: np.ndarray
    """One score per class, aligned with the recognizer's ``class_names``; sums to 1."""
    class_names: Sequence[str]
    processing_time_s: float = 0.0
    novelty: float = math.nan
    """How badly the best class explains the movement (:mod:`movement_common.open_set`; 0 for a typical known
    letter); NaN when not measured (partial recognitions, models without open-set calibration)."""

    @property
    def rejected(self) -> bool:
        return self.label == UNKNOWN

    def score_dict(self) -> dict[str, float]:
        return {name: float(s) for name, s in zip(self.class_names, self.scores)}


def softmax(logits: np.ndarray) -> np.ndarray:
    """Numerically safe softmax: exact zeros are avoided only where the maths gives them."""
    z = np.asarray(logits, dtype=float)
    z = z - np.max(z)
    e = np.exp(z)
    return e / e.sum()


class Recognizer(ABC):
    """Base class: subclasses implement :meth:`fit`, :meth:`class_scores` and the array state.

    A subclass that lists ``auto`` in ``config_names`` offers model selection: an ``auto`` recognizer
    starts as ``default`` and :meth:`fit_samples` chooses its hyperparameters among
    :meth:`selection_grid` by cross-validation on the training samples
    (:func:`movement_common.selection.select_config`); the choice and every candidate's held-out
    accuracy are in ``summary['selection']`` and so in the model file.
    """

    kind: ClassVar[str]
    #: The settings (:meth:`make_config`): a typed configuration or a plain dict, read as a mapping either way.
    config: Mapping[str, Any]
    config_names: ClassVar[tuple[str, ...]] = ('thesis', 'default')
    #: Settings for the fits inside cross-validation that leave the decision unchanged but save time.
    cv_overrides: ClassVar[dict] = {}
    #: Overrides ``auto`` tries after its search (writer variations), kept when clearly better on held-out
    #: examples and on copies of them as other people would write them
    #: (:func:`movement_common.selection.select_config`).
    auto_prefer: ClassVar[dict] = {}
    #: At most this many cross-validation folds (fewer when the smallest class is smaller: leave-one-out).
    cv_max_folds: ClassVar[int] = 5
    #: Open-set threshold in units of the held-out training letters' q90 novelty (:mod:`.open_set`), chosen per
    #: recognizer on the development set (``movrec experiment open-set``, docs/open_set.md).
    open_set_kappa: ClassVar[float] = open_set.KAPPA

    def __init__(self, config_name: str = 'default', reject_below: float = 0.0, **overrides):
        self.config_name = config_name
        self._overrides = dict(overrides)
        self.config = self.make_config(self._base_config_name, **overrides)
        self.reject_below = float(reject_below)
        #: Open-set calibration learned by :meth:`fit` (None: never ``unknown`` for novelty); ``use_open_set``
        #: turns the test off at run time.
        self.open_set: open_set.OpenSetCalibration | None = None
        self.use_open_set = True
        self.class_names: list[str] = []
        self.n_dims: int | None = None
        self.summary: dict = {}

    # -- to implement -------------------------------------------------------------------------
    @classmethod
    @abstractmethod
    def make_config(cls, name: str, **overrides) -> Mapping[str, Any]:
        """The named configuration with ``overrides`` applied: a typed, validated
        :class:`~movement_common.hyperparameters.Hyperparameters` (the HMM's), or a plain JSON-able dict. Either is
        read as a mapping of its JSON form (what the model file stores)."""

    @abstractmethod
    def _fit(self, trajectories: list[np.ndarray], labels: list[str]) -> dict:
        """Learn from preprocessed trajectories; return a training summary (JSON-able)."""

    @abstractmethod
    def class_scores(self, x: np.ndarray) -> np.ndarray:
        """Scores in [0, 1] summing to 1, one per class, for one preprocessed trajectory."""

    def scores_and_novelty(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """Class scores and novelty (:meth:`open_set.OpenSetCalibration.novelty` of the raw class logits) of one
        whole preprocessed movement, from one pass. The fallback measures no novelty (NaN)."""
        return self.class_scores(x), math.nan

    def _novelty(self, logits: np.ndarray) -> float:
        """Novelty of raw class logits under this model's calibration; NaN without one."""
        return self.open_set.novelty(logits) if self.open_set is not None else math.nan

    def partial_class_scores(self, x: np.ndarray) -> np.ndarray:
        """Scores for the beginning of a movement still in progress (early recognition).

        ``x`` is the part seen so far, preprocessed on its own. Recognizers that know
        how beginnings of their classes look override this; the fallback treats the
        beginning as a whole movement.
        """
        return self.class_scores(x)

    @abstractmethod
    def get_arrays(self) -> dict[str, np.ndarray]:
        """The learned parameters as named numeric arrays (saved in the model file)."""

    @abstractmethod
    def set_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore learned parameters written by :meth:`get_arrays`."""

    @abstractmethod
    def n_learned_parameters(self) -> int:
        """Learned-parameter complexity per class as the thesis counts it (equations 18 and 19)."""

    @classmethod
    def selection_grid(cls) -> list[tuple[str, list[dict]]]:
        """Stages of alternatives (overrides of ``default``) that ``auto`` chooses among; see
        :mod:`movement_common.selection`. The first alternative of a stage is usually the default's."""
        return []

    @classmethod
    def cross_validated_logits(cls, base: str, overrides: dict, xs: Sequence[np.ndarray], labels: Sequence[str],
                               folds: np.ndarray, k: int, probes: Sequence[tuple[int, np.ndarray]] = ()) -> np.ndarray:
        """Class logits (n + len(probes), classes in sorted order) of each preprocessed example in ``xs``, then of
        each probe (origin index, trajectory), from a model fitted on the folds other than the example's (the
        origin's). Subclasses may do the same faster (the DMP recognizer: one distance matrix)."""
        return cross_validate(lambda: cls(base, **overrides), xs, labels, folds, k, probes)

    @property
    def _base_config_name(self) -> str:
        return 'default' if self.config_name == 'auto' else self.config_name

    # -- shared behaviour ---------------------------------------------------------------------
    @property
    def preprocessing(self) -> dict:
        """Keyword arguments of :func:`~movement_common.trajectory.preprocess` for this configuration."""
        return {'n_points': int(self.config.get('n_points', N_POINTS)),
                'duration': float(self.config.get('duration', DURATION)),
                'smooth_s': float(self.config.get('smooth_s', 0.0)),
                'translate': str(self.config.get('translate', 'start')),
                'scale': str(self.config.get('scale', 'range')),
                'resample': str(self.config.get('resample', 'time'))}

    def fit(self, trajectories: Sequence[np.ndarray], labels: Sequence[str]) -> Recognizer:
        """Fit on preprocessed trajectories (each (n_points, d)) with one label each."""
        trajectories = [np.asarray(x, dtype=float) for x in trajectories]
        labels = [str(label) for label in labels]
        if len(trajectories) != len(labels) or not trajectories:
            raise ValueError('need as many labels as trajectories, and at least one of each')
        problem = next((p for p in map(label_problem, set(labels)) if p), None)
        if problem:  # the tag files' rule, the same everywhere: a class name becomes a label in tag files
            raise ValueError(f'class name: {problem}')
        dims = {x.shape[1] for x in trajectories}
        if len(dims) != 1:
            raise ValueError(f'trajectories have different dimensions: {sorted(dims)}')
        classes = sorted(set(labels))
        if len(classes) < 2:
            raise ValueError(f'the training set has {len(classes)} class ({", ".join(map(repr, classes))}); a '
                             'recognizer needs at least 2 (every class a folder of its own)')
        self.n_dims = dims.pop()
        self.class_names = classes
        started = time.perf_counter()
        self._held_out = None
        summary = self._fit(trajectories, labels)
        self.summary = {
            'n_train': len(trajectories), 'n_classes': len(self.class_names), 'n_dims': self.n_dims,
            'train_time_s': round(time.perf_counter() - started, 4), **summary}
        # Subclasses leave their held-out calibration logits in _held_out: (logits (n, classes), true classes).
        # The thesis configurations reproduce the thesis, which rejects nothing for novelty.
        closures = [open_set.closure(x) for x in trajectories]
        self.open_set = (open_set.calibrate(*self._held_out, kappa=self.open_set_kappa, closures=closures)
                         if self._held_out is not None and self._base_config_name != 'thesis' else None)
        if self.open_set is not None:
            self.summary['open_set'] = self.open_set.summary()
        return self

    def fit_samples(self, samples: Sequence[Sample], log=None) -> Recognizer:
        """Fit on raw samples: the preprocessed letters, then (:meth:`_fit_online`) what needs their own timing.

        ``auto`` first selects the configuration on them; ``log`` (a function of one line of text) hears the
        selection's candidates and choice.
        """
        selection = None
        if self.config_name == 'auto':
            chosen, selection = select_config(type(self), samples, seed=int(self.config.get('seed', 0)), log=log,
                                              fixed=self._overrides)
            self.config = self.make_config('default', **{**self._overrides, **chosen})
        p = self.preprocessing
        self.fit([preprocess_sample(s, **p) for s in samples], [s.label for s in samples])
        if selection is not None:
            self.summary['selection'] = selection
        started = time.perf_counter()
        online = self._fit_online(list(samples))
        if online:
            self.summary['online'] = {**online, 'train_time_s': round(time.perf_counter() - started, 4)}
        return self
    def _fit_online(self, samples: list[Sample]) -> dict:
        """Learn incremental early-recognition state from the raw samples (real times); a summary, or {} for none."""
        return {}

    def online_stream(self):
        """State for one movement in progress (:class:`movement_common.online.PartialStream`).

        The fallback buffers the points and recognizes the prefix (``partial=True``) at each read-out;
        recognizers with incremental early recognition override it.
        """
        return BufferedStream(self)

    def _check_input(self, x: np.ndarray) -> np.ndarray:
        if not self.class_names:
            raise RuntimeError('recognizer is not fitted')
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.n_dims:
            raise TrajectoryError(f'expected a trajectory of shape (n, {self.n_dims}), got {x.shape}')
        if not np.all(np.isfinite(x)):
            raise TrajectoryError('non-finite coordinate')
        return x

    def classify(self, x: np.ndarray, partial: bool = False) -> Recognition:
        """Recognize one preprocessed trajectory (``partial``: only the beginning of a movement)."""
        started = time.perf_counter()
        x = self._check_input(x)
        # A beginning is not tested for novelty: the start of a letter need not look like any whole one.
        scores, novelty = (self.partial_class_scores(x), math.nan) if partial else self.scores_and_novelty(x)
        if not partial and self.open_set is not None and self.open_set.is_closed(x):
            novelty = math.inf   # closed where no training letter is (open_set.OpenSetCalibration.min_closure)
        return self.decide(scores, time.perf_counter() - started, novelty)

    def decide(self, scores: np.ndarray, processing_time_s: float = 0.0, novelty: float = math.nan) -> Recognition:
        """The Recognition for class ``scores``: best class, or unknown below ``reject_below`` or when
        ``novelty`` is beyond the open-set threshold (the scores are kept either way)."""
        best = int(np.argmax(scores))
        confidence = float(scores[best])
        best_label = self.class_names[best]
        novel = self.use_open_set and self.open_set is not None and self.open_set.is_novel(novelty)
        label = best_label if confidence >= self.reject_below and not novel else UNKNOWN
        return Recognition(label, best_label, confidence, scores, self.class_names, processing_time_s, novelty)

    def recognize(self, t: np.ndarray, x: np.ndarray, partial: bool = False) -> Recognition:
        """Recognize one raw trajectory: preprocess (thesis 4.1.1), then classify.

        ``partial``: the trajectory is the beginning of a movement still in progress.
        """
        started = time.perf_counter()
        _, xp = preprocess(t, x, **self.preprocessing)
        result = self.classify(xp, partial=partial)
        result.processing_time_s = time.perf_counter() - started
        return result

    # -- model files --------------------------------------------------------------------------
    def to_model_file(self) -> ModelFile:
        if not self.class_names:
            raise RuntimeError('cannot save an unfitted recognizer')
        config = {**self.config, 'config_name': self.config_name, 'reject_below': self.reject_below,
                  'n_dims': self.n_dims}
        arrays = self.get_arrays()
        if self.open_set is not None:
            arrays = {**arrays, open_set.ARRAY: self.open_set.to_array()}
        return ModelFile(self.kind, config, self.class_names, arrays, self.summary)

    def save(self, path) -> None:
        save_model(path, self.to_model_file())

    @classmethod
    def from_model_file(cls, model: ModelFile, source: str = 'model') -> Recognizer:
        if model.kind != cls.kind:
            raise ModelFileError(f'{source}: holds a {model.kind!r} model, expected {cls.kind!r}')
        config = dict(model.config)
        name = config.pop('config_name', 'default')
        reject_below = config.pop('reject_below', 0.0)
        n_dims = config.pop('n_dims', None)
        try:
            rec = cls(name, reject_below=reject_below)
            rec.config = restore(rec.config, config)
            rec.class_names = list(model.class_names)
            rec.n_dims = int(n_dims) if n_dims is not None else None
            rec.summary = model.summary
            rec.set_arrays(model.arrays)
            # Absent in model files made before open-set rejection: such a model never says unknown for novelty.
            if open_set.ARRAY in model.arrays:
                rec.open_set = open_set.OpenSetCalibration.from_array(model.arrays[open_set.ARRAY])
        except ConfigError as exc:
            raise ModelFileError(f'{source}: bad {cls.kind} configuration in the model file ({exc})') from None
        except (KeyError, ValueError, TypeError, IndexError) as exc:
            raise ModelFileError(f'{source}: inconsistent {cls.kind} model ({exc})') from None
        if not rec.class_names or rec.n_dims is None:
            raise ModelFileError(f'{source}: model has no classes')
        rec._probe(source)
        return rec

    def _probe(self, source: str) -> None:
        """Classify one plain trajectory (whole and its beginning): a model whose arrays do not fit its class
        names or dimensions, or whose scores are not probabilities, is refused at load instead of failing
        (or answering nonsense) on the first movement."""
        p = self.preprocessing
        n_dims = int(self.n_dims or 0)
        if not 1 <= n_dims <= 64 or not 2 <= p['n_points'] <= 100_000:
            raise ModelFileError(f'{source}: inconsistent {self.kind} model ({n_dims} dimensions, '
                                 f'{p["n_points"]} points)')
        ramp = np.linspace(0.0, 1.0, p['n_points'])
        x = np.column_stack([np.sin((k + 1) * ramp) for k in range(n_dims)])
        try:
            results = [self.classify(x), self.classify(x, partial=True)]
        except Exception as exc:  # anything a foreign array shape provokes: the file is at fault, not the caller
            raise ModelFileError(f'{source}: inconsistent {self.kind} model ({type(exc).__name__}: {exc})') from None
        for r in results:
            scores = np.asarray(r.scores, dtype=float)
            if scores.shape != (len(self.class_names),):
                raise ModelFileError(f'{source}: inconsistent {self.kind} model ({scores.size} scores for '
                                     f'{len(self.class_names)} class names)')
            if not (np.isfinite(scores).all() and abs(scores.sum() - 1.0) < 1e-6):
                raise ModelFileError(f'{source}: broken {self.kind} model (its scores are not probabilities)')

    @classmethod
    def load(cls, path) -> Recognizer:
        return cls.from_model_file(load_model(path, kind=cls.kind), source=str(path))


#: The recognizer node's defaults for a usable segment (its parameters min_points, min_duration_s, min_extent_m).
SEGMENT_MIN_POINTS, SEGMENT_MIN_DURATION_S, SEGMENT_MIN_EXTENT_M = 8, 0.25, 0.005


class SegmentRejected(TrajectoryError):
    """A segment too short or without extent to be a movement (:func:`check_segment`); ``kind`` says which, as
    the recognizer node's fault counts name it."""

    @property
    def kind(self) -> str:
        return str(self)


def check_segment(t: np.ndarray, x: np.ndarray, min_points: int = SEGMENT_MIN_POINTS,
                  min_duration_s: float = SEGMENT_MIN_DURATION_S,
                  min_extent_m: float = SEGMENT_MIN_EXTENT_M) -> tuple[np.ndarray, np.ndarray]:
    """Clean one trajectory (sort, drop duplicate stamps and non-finite rows) or raise :class:`SegmentRejected`."""
    keep = np.all(np.isfinite(x), axis=1) & np.isfinite(t)
    t, x = t[keep], x[keep]
    if len(t) and np.any(np.diff(t) <= 0):
        order = np.argsort(t, kind='stable')
        t, x = t[order], x[order]
        first = np.concatenate([[True], np.diff(t) > 0])
        t, x = t[first], x[first]
    if len(t) < min_points or (t[-1] - t[0]) < min_duration_s:
        raise SegmentRejected('short segment')
    if float(np.max(np.ptp(x, axis=0))) < min_extent_m:
        raise SegmentRejected('zero-extent segment')
    return t, x


#: Coordinates of the trajectory the graph hands a recognizer: the right hand in the person frame
#: (``MovementSegment.positions``); a model uses the first ``n_dims`` of them.
SEGMENT_DIMS = 3


def require_segment_model(rec: Recognizer, path: Path | str) -> Recognizer:
    """``rec`` unless it needs more coordinates than a movement segment carries (a model taught on a both-hands or
    every-joint export): such a model can only be evaluated offline, and in the graph or as autotag's suggestion
    it would fail on every movement, so it is refused once, with what to do."""
    if rec.n_dims is not None and rec.n_dims > SEGMENT_DIMS:
        raise ModelFileError(f'{path}: a model of {rec.n_dims} coordinates (taught on a --both-hands or --all-joints '
                             f'export); movement segments carry the right hand ({SEGMENT_DIMS}): teach it on the '
                             'right-hand export (movrec autotag --export DIR) to use it here')
    return rec


def load_model_for(kind: str, cls: type[Recognizer], path: Path) -> Recognizer:
    """Load ``path`` and insist that it holds a ``kind`` model of a movement segment's coordinates (a clear
    ModelFileError otherwise): the recognizer nodes' and ``movrec house-eval``'s loader."""
    model = load_model(path)
    if model.kind != kind:
        raise ModelFileError(f'{path}: holds a {model.kind!r} model, this node recognizes with {kind!r}')
    return require_segment_model(cls.from_model_file(model, source=str(path)), path)
