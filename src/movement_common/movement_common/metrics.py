"""Evaluation of a recognizer on labelled data under a test condition, and the usual metrics."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .corruption import Condition
from .online import OnlineMovement
from .recognizer import UNKNOWN, Recognizer
from .trajectory import Sample, TrajectoryError, preprocess_sample, resample_smooth


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion (sensible at 0 %, 100 % and small n)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # Rounding puts the bound of 6/6 at 0.9999999999999999 < p: the interval always contains the estimate.
    return (min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half)))


def confusion_matrix(true: Sequence[str], pred: Sequence[str], labels: Sequence[str]) -> np.ndarray:
    """Rows: true class, columns: predicted class; a last column counts ``unknown`` or foreign predictions."""
    index = {name: i for i, name in enumerate(labels)}
    m = np.zeros((len(labels), len(labels) + 1), dtype=int)
    for t, p in zip(true, pred):
        if t in index:
            m[index[t], index.get(p, len(labels))] += 1
    return m


def per_class_metrics(confusion: np.ndarray, labels: Sequence[str]) -> dict[str, dict]:
    out = {}
    for i, name in enumerate(labels):
        tp = int(confusion[i, i])
        support = int(confusion[i].sum())
        predicted = int(confusion[:, i].sum())
        precision = tp / predicted if predicted else 0.0
        recall = tp / support if support else 0.0
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        out[name] = {'precision': precision, 'recall': recall, 'f1': f1, 'support': support}
    return out


@dataclass
class Evaluation:
    condition: str
    true: list[str]
    pred: list[str]
    scores: list[np.ndarray]
    class_names: list[str]
    sources: list[str]
    seconds_per_letter: float
    extra: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.true)

    @property
    def correct(self) -> int:
        return sum(t == p for t, p in zip(self.true, self.pred))

    @property
    def accuracy(self) -> float:
        return self.correct / self.n if self.n else 0.0

    def to_dict(self, with_records: bool = True) -> dict:
        labels = sorted(set(self.class_names) | set(self.true))
        conf = confusion_matrix(self.true, self.pred, labels)
        lo, hi = wilson_interval(self.correct, self.n)
        out = {
            'condition': self.condition,
            'accuracy': self.accuracy,
            'accuracy_ci95': [lo, hi],
            'n': self.n,
            'correct': self.correct,
            'rejected': sum(p == UNKNOWN for p in self.pred),
            'ms_per_letter': 1000.0 * self.seconds_per_letter,
            'labels': labels,
            'confusion': conf.tolist(),
            'confusion_columns': [*labels, UNKNOWN],
            'per_class': per_class_metrics(conf, labels),
            **self.extra,
        }
        if with_records:
            out['records'] = [
                {'source': src, 'true': t, 'predicted': p,
                 'scores': {c: round(float(s), 6) for c, s in zip(self.class_names, sc)}}
                for src, t, p, sc in zip(self.sources, self.true, self.pred, self.scores)]
        return out


def prepare(samples: Sequence[Sample], condition: Condition, seed: int,
            n_points: int | None = None, smooth_s: float = 0.0, **preprocessing) -> list[np.ndarray]:
    """Preprocess each sample (thesis 4.1.1; ``preprocessing``: more options of
    :func:`~movement_common.trajectory.preprocess`) and then apply the condition, seeded per sample order."""
    rng = np.random.default_rng(seed)
    kwargs = dict(preprocessing) if n_points is None else {**preprocessing, 'n_points': n_points}
    return [condition.apply(preprocess_sample(s, smooth_s=smooth_s, **kwargs), rng) for s in samples]


def evaluate(recognizer: Recognizer, samples: Sequence[Sample], condition: Condition | None = None,
             seed: int = 0, prepared: Sequence[np.ndarray] | None = None) -> Evaluation:
    """Classify every sample under ``condition`` and collect predictions, scores and time per letter."""
    condition = condition or Condition()
    if not samples:
        raise ValueError('no trajectories to evaluate')
    check_dims(recognizer, samples)
    if prepared is None:
        prepared = prepare(samples, condition, seed, **recognizer.preprocessing)
    started = time.perf_counter()
    results = [recognizer.classify(x) for x in prepared]
    elapsed = time.perf_counter() - started
    return Evaluation(
        condition=condition.name,
        true=[s.label for s in samples],
        pred=[r.label for r in results],
        scores=[r.scores for r in results],
        class_names=list(recognizer.class_names),
        sources=[s.source for s in samples],
        seconds_per_letter=elapsed / max(1, len(samples)),
    )


def check_dims(recognizer: Recognizer, samples: Sequence[Sample]) -> None:
    """Raise :class:`TrajectoryError` naming the first file whose dimensions the model does not take."""
    for s in samples:
        if s.x.ndim != 2 or s.x.shape[1] != recognizer.n_dims:
            got = s.x.shape[1] if s.x.ndim == 2 else s.x.ndim
            raise TrajectoryError(f'{s.source or s.label}: {got}-D trajectory, the model was trained on '
                                  f'{recognizer.n_dims}-D ones')


#: Fractions of a movement at which the early-recognition curve is measured.
EARLY_FRACTIONS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def early_curve(recognizer: Recognizer, samples: Sequence[Sample], condition: Condition | None = None,
                seed: int = 0, fractions: Sequence[float] = EARLY_FRACTIONS) -> dict[str, float]:
    """Early-recognition accuracy as a running graph sees it: each letter, resampled and smoothed as the
    preprocessing does but in its own units (a running recognizer knows neither the letter's range nor its
    duration) and with the condition applied, is played point by point at its own timing into an
    :class:`~movement_common.online.OnlineMovement`; the partial read-out after the first ``fraction`` of its
    time must be right (none yet counts as wrong).

    Keys are the fractions as text (``'0.5'``), as in the replay report's curve from the graph.
    """
    check_dims(recognizer, samples)

    p = recognizer.preprocessing
    condition = condition or Condition()
    rng = np.random.default_rng(seed)
    marks = sorted(float(f) for f in fractions)
    correct = dict.fromkeys(marks, 0)
    for s in samples:
        x = resample_smooth(s.t, s.x, p['n_points'], p['smooth_s'])
        x = condition.apply(x - x[0], rng)
        span = float(s.t[-1] - s.t[0])
        t = span * np.linspace(0.0, 1.0, len(x))
        session = OnlineMovement(recognizer)
        i = 0
        for f in marks:
            while i < len(t) and t[i] <= f * span + 1e-9:
                session.add(t[i], x[i])
                i += 1
            rec = session.partial()
            correct[f] += rec is not None and rec.label == s.label
    return {f'{f:g}': correct[f] / max(1, len(samples)) for f in marks}


def format_confusion(evaluation: Evaluation, max_classes: int = 40) -> str:
    """A compact text confusion matrix (rows true, columns predicted, ``?`` = unknown)."""
    labels = sorted(set(evaluation.class_names) | set(evaluation.true))[:max_classes]
    conf = confusion_matrix(evaluation.true, evaluation.pred, labels)
    width = max(3, len(str(conf.max())) + 1)
    short = [name[:12] for name in labels]
    name_w = max(len(s) for s in short) + 1
    head = ' ' * name_w + ''.join(f'{i:>{width}}' for i in range(len(labels))) + f'{"?":>{width}}'
    lines = [head]
    for i, name in enumerate(short):
        cells = ''.join(f'{(v if v else "."):>{width}}' for v in conf[i])
        lines.append(f'{name:<{name_w}}' + cells + f'   {i}')
    return '\n'.join(lines)
