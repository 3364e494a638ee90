"""Model selection on the training data: hyperparameters chosen by cross-validation inside the training set.

The ``default`` configurations were chosen on LASA: smooth two-dimensional letters of about a second. A
person's own vocabulary (one coordinate or six, three examples per class or fifty, half a second or ten)
may want other capacities and other preprocessing. :func:`select_config` tries a small grid of
alternatives of a recognizer's ``default`` configuration and keeps the one that classifies held-out
training examples best. It never sees anything but the training samples it is given.

- When every sample says which group it belongs to (``meta['group']``: the person who performed it, or the
  recording, from a tag export's ``sources.csv``), folds hold out whole groups (:func:`group_folds`, as
  scikit-learn's ``GroupKFold``): a model is then judged on people it was not taught by, as a house's
  recognizers meet new people. Examples of one person are alike, so folds that mix people reward what fits
  the taught people (on MSR Action3D such CV said 86-90 % where new people got 66-68 %).
- Otherwise folds are stratified: each class's examples are dealt, in a seeded random order, to ``k`` folds, with
  ``k`` = the smallest class's size when that is at most ``max_folds`` (leave-one-out for those classes),
  else ``max_folds``. Every fold's training part then holds every class.
- The grid is a list of stages (the recognizer's :meth:`~movement_common.recognizer.Recognizer.selection_grid`),
  each a few alternatives of one group of settings; stages are searched one after the other (coordinate
  ascent), each starting from the best so far, so the cost is the sum of the stages' sizes, not their
  product. An alternative replaces the current choice only when it is better beyond noise on the same
  held-out examples (:func:`clearly_better`): at least two more right and one standard error of the
  paired difference, or as many right with a clearly lower held-out negative log-likelihood after
  temperature scaling (wider margins); otherwise the earlier choice, and so the LASA-proven default, stays.
  With three examples per class a one-example difference is noise, and following it cost test accuracy.
- After the search the recognizer's ``auto_prefer`` overrides (training copies as other people would write
  them: a user's test people are not the training people) are tried. With folds by group the held-out
  examples are other people's, and the variations are judged on them like any other alternative (on MSR
  Action3D the probes below kept the HMM's variations, which cost 4 points on the held-out people).
  Otherwise held-out training examples come from
  the training people, so they cannot show what the variations are for: this one decision is judged on each
  held-out example together with :data:`WRITER_PROBES` copies of it as other people would write it (turned,
  re-proportioned, re-timed: :func:`writer_probes`, drawn apart from the training copies), scored by the
  same fold's model, each example weighing as much as its probes together (the training people may be the
  users too). Like any other alternative, the variations are kept only when clearly better so. The test
  split is never seen; what the probes assume is how much people differ (``writer_degrees``).
- Cross-validation fits skip what does not change the decision (early-recognition models, score
  calibration: the recognizer's ``cv_overrides``), and samples are preprocessed once per distinct
  preprocessing.

A training set whose smallest class has a single example cannot be cross-validated: the default
configuration is used and the report says so (``skipped``).
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from .augmentation import writer_variations
from .calibration import fit_temperature
from .trajectory import Sample, preprocess_sample

#: Preprocessing alternatives both recognizers' selection tries first (:func:`~.trajectory.normalize_positions`):
#: the thesis's, a floor on the magnification of small channels, one scale for all channels, that without
#: translation (the absolute level, e.g. gravity in accelerometer data, kept), and the coordinates as they are
#: (a body frame in metres, where the place of the hand and how far it moves tell actions apart: UTKinect, folds by
#: person, DMP 67.7 -> 77.1 %, DTW 61.5 -> 76.0 %).
PREPROCESSING_CHOICES = [{'translate': 'start', 'scale': 'range'}, {'translate': 'start', 'scale': 'floor'},
                         {'translate': 'start', 'scale': 'joint'}, {'translate': 'none', 'scale': 'joint'},
                         {'translate': 'none', 'scale': 'none'}]
#: Resampling alternatives of the DMP's and the HMM's selection (:func:`~.trajectory.resample_arc`): equal times
#: (thesis), or equal path lengths, which leaves out each person's own speed profile (MSR Action3D, folds by
#: person: DMP 68.6 -> 75.3 % held out).
RESAMPLING_CHOICES = [{'resample': 'time'}, {'resample': 'arc'}]
#: At most this many folds (5: every candidate costs five fits whatever the size of the training set).
MAX_FOLDS = 5


class SelectionError(ValueError):
    """A training set that cannot train a recognizer at all (one class, no samples)."""


def check_training_set(samples: Sequence[Sample]) -> dict[str, int]:
    """Examples per class; raise :class:`SelectionError` when there are fewer than two classes."""
    counts: dict[str, int] = {}
    for s in samples:
        counts[s.label] = counts.get(s.label, 0) + 1
    if not counts:
        raise SelectionError('no training samples')
    if len(counts) < 2:
        only = next(iter(counts))
        raise SelectionError(f'only one class ({only!r}, {counts[only]} examples): a recognizer needs at least two '
                             'classes to tell apart (add a class, e.g. recordings of other movements)')
    return counts


def stratified_folds(labels: Sequence[str], max_folds: int = MAX_FOLDS, seed: int = 0) -> tuple[np.ndarray, int]:
    """Fold index per example and the number of folds (0 when the smallest class has one example)."""
    labels = list(labels)
    counts: dict[str, int] = {}
    for label in labels:
        counts[label] = counts.get(label, 0) + 1
    k = min(int(max_folds), min(counts.values()))
    folds = np.zeros(len(labels), dtype=int)
    if k < 2:
        return folds, 0
    rng = np.random.default_rng(seed)
    for label in sorted(counts):
        idx = np.flatnonzero(np.array(labels) == label)
        folds[idx[rng.permutation(len(idx))]] = np.arange(len(idx)) % k
    return folds, k


def group_folds(labels: Sequence[str], groups: Sequence[str], max_folds: int = MAX_FOLDS,
                ) -> tuple[np.ndarray, int, str]:
    """Fold index per example, the number of folds and '' (or, when whole groups cannot be held out, zeros, 0
    and why): every group in one fold, ``k`` = min(``max_folds``, groups), the largest groups first, each to
    the fold with the fewest examples so far (scikit-learn's ``GroupKFold``; deterministic). Every fold's
    training part must hold every class: a class that only one group performed cannot be judged on new
    people."""
    labels, groups = list(labels), list(groups)
    names = sorted(set(groups))
    k = min(int(max_folds), len(names))
    folds = np.zeros(len(labels), dtype=int)
    if k < 2:
        return folds, 0, f'{len(names)} group(s): at least 2 are needed to hold one out'
    by_group = {g: [i for i, gi in enumerate(groups) if gi == g] for g in names}
    sizes = np.zeros(k, dtype=int)
    for g in sorted(names, key=lambda g: (-len(by_group[g]), g)):
        f = int(np.argmin(sizes))
        folds[by_group[g]] = f
        sizes[f] += len(by_group[g])
    classes = set(labels)
    for f in range(k):
        missing = classes - {label for label, fi in zip(labels, folds) if fi != f}
        if missing:
            return np.zeros(len(labels), dtype=int), 0, (f'class(es) {", ".join(sorted(missing)[:3])} performed by '
                                                         'one group only: not every fold can learn every class')
    return folds, k, ''


def cross_validate(make: Callable[[], object], xs: Sequence[np.ndarray], labels: Sequence[str],
                   folds: np.ndarray, k: int, probes: Sequence[tuple[int, np.ndarray]] = ()) -> np.ndarray:
    """Held-out class logits (n + len(probes), classes in sorted order): for each fold, fit ``make()`` on the
    others and score it (log of the class scores) on the fold's examples and on the ``probes`` (origin example
    index, preprocessed trajectory) whose origin is in the fold (rows after the n examples', in order)."""
    labels = np.asarray(labels)
    logits = np.zeros((len(labels) + len(probes), len(set(labels.tolist()))))
    queries = [*xs, *(x for _, x in probes)]
    query_folds = np.concatenate([folds, folds[[i for i, _ in probes]]]).astype(int) if len(probes) else folds
    for f in range(k):
        train = np.flatnonzero(folds != f)
        with warnings.catch_warnings():  # a candidate that fits badly is judged by its held-out accuracy
            warnings.simplefilter('ignore')
            rec = make().fit([xs[i] for i in train], labels[train].tolist())
        for i in np.flatnonzero(query_folds == f):
            logits[i] = np.log(np.maximum(rec.class_scores(queries[i]), 1e-300))
    return logits


#: Copies of each held-out example, as other people would write it, that judge the writer variations.
WRITER_PROBES = 2
#: Their seed, apart from the training copies' (the recognizers' ``seed``), so no probe is a training copy.
WRITER_PROBE_SEED = 7919


def weigh_writers(result: tuple[np.ndarray, np.ndarray], n: int,
                  copies: int = WRITER_PROBES) -> tuple[np.ndarray, np.ndarray]:
    """Per-example results (the ``n`` held-out examples, then their writer probes) with each example repeated
    ``copies`` times: it weighs as much as its probes together, so a loss on the training people's own
    letters is not outvoted by small gains on the probes."""
    return tuple(np.concatenate([np.tile(a[:n], copies), a[n:]]) for a in result)


def writer_probes(xs: Sequence[np.ndarray], copies: int, degrees: float, translate: str, scale: str,
                  seed: int = WRITER_PROBE_SEED) -> list[tuple[int, np.ndarray]]:
    """``copies`` versions of each preprocessed example as another person would write it
    (:func:`~movement_common.augmentation.writer_variations`), each with the index of its origin."""
    rng = np.random.default_rng(seed)
    return [(i, y) for i, x in enumerate(xs)
            for y in writer_variations(x, copies, rng, degrees, translate=translate, scale=scale)]


def held_out_nll(logits: np.ndarray, true: np.ndarray) -> np.ndarray:
    """Negative log-likelihood of each example's true class after temperature scaling (:func:`fit_temperature`):
    a scale-free measure of the margins, which tells apart candidates that classify equally many right."""
    t = fit_temperature(logits, true)
    z = logits / t
    z = z - z.max(axis=1, keepdims=True)
    log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
    return -log_p[np.arange(len(true)), true]


#: A candidate replaces the current choice only when it is better by more than noise, judged on the same
#: held-out examples (paired): it gets at least this many more right, and the gain is at least
#: :data:`SIGNIFICANCE` times its standard error (the square root of the examples on which the two differ) ...
MIN_GAIN = 2
SIGNIFICANCE = 1.0
#: ... or, as many right, a held-out NLL below this fraction of the current one's, by :data:`SIGNIFICANCE`
#: standard errors of the paired per-example difference (clearly wider margins).
NLL_IMPROVEMENT = 0.9


def clearly_better(new: tuple[np.ndarray, np.ndarray], current: tuple[np.ndarray, np.ndarray]) -> bool:
    """Whether held-out results ``new`` (right per example, NLL per example) beat ``current`` beyond noise."""
    (right_new, nll_new), (right_cur, nll_cur) = new, current
    gain = int(np.sum(right_new & ~right_cur)) - int(np.sum(right_cur & ~right_new))
    differ = int(np.sum(right_new != right_cur))
    if gain >= MIN_GAIN and gain >= SIGNIFICANCE * np.sqrt(differ):
        return True
    if gain < 0:
        return False
    diff = nll_cur - nll_new
    se = float(np.std(diff, ddof=1) / np.sqrt(len(diff))) if len(diff) > 1 else np.inf
    return bool(nll_new.mean() < NLL_IMPROVEMENT * nll_cur.mean() and diff.mean() >= SIGNIFICANCE * se)


def _key(overrides: dict) -> str:
    return json.dumps(overrides, sort_keys=True)


def select_config(cls, samples: Sequence[Sample], base: str = 'default', seed: int = 0,
                  max_folds: int | None = None, log: Callable[[str], None] | None = None,
                  fixed: dict | None = None) -> tuple[dict, dict]:
    """Overrides of ``cls``'s ``base`` configuration chosen by cross-validation on ``samples``.

    ``fixed`` overrides apply to every candidate and are not searched.
    Returns the overrides and a JSON-able report: folds, every candidate tried with its held-out
    accuracy and time, the choice and the total time. ``log`` gets one line per candidate.
    """
    started, cpu_started = time.perf_counter(), time.process_time()
    counts = check_training_set(samples)
    labels = [s.label for s in samples]
    n_folds = max_folds or getattr(cls, 'cv_max_folds', MAX_FOLDS)
    groups = [str(s.meta.get('group') or '') for s in samples]
    k, scheme, unused = 0, None, ''
    if all(groups):
        folds, k, unused = group_folds(labels, groups, n_folds)
        if k:
            scheme = 'leave-one-group-out' if k == len(set(groups)) else 'group k-fold'
    elif any(groups):
        unused = f'{groups.count("")} of {len(groups)} examples without a group'
    if not k:
        folds, k = stratified_folds(labels, n_folds, seed)
        if k:
            scheme = 'leave-one-out' if k == min(counts.values()) else 'stratified k-fold'
    report: dict = {'base': base, 'folds': k, 'n_train': len(samples), 'n_classes': len(counts),
                    'scheme': scheme, 'candidates': [], 'choice': {}}
    if scheme in ('leave-one-group-out', 'group k-fold'):
        report['groups'] = len(set(groups))
    if unused:
        report['groups_unused'] = unused
        if log:
            log(f'groups not used for the folds ({unused}): examples of the same people are held out and taught')
    if k == 0:
        report['skipped'] = 'a class has a single example: no held-out example to choose by; default used'
        report['seconds'] = round(time.perf_counter() - started, 3)
        if log:
            log(f'selection skipped: {report["skipped"]}')
        return {}, report
    prepared: dict[str, list[np.ndarray]] = {}
    scores: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    names = sorted(counts)
    true = np.array([names.index(label) for label in labels])

    def held_out(overrides: dict, stage: str, with_writers: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Right and NLL per held-out example (and per writer probe of each, after them, ``with_writers``)."""
        key = _key(overrides) + ('+writers' if with_writers else '')
        if key in scores:
            return scores[key]
        t0 = time.perf_counter()
        fixed_overrides = {**overrides, **(fixed or {})}
        probe = cls(base, **fixed_overrides)
        pkey = _key(probe.preprocessing)
        if pkey not in prepared:
            prepared[pkey] = [preprocess_sample(s, **probe.preprocessing) for s in samples]
        probes: list[tuple[int, np.ndarray]] = []
        if with_writers:
            pp = probe.preprocessing
            probes = writer_probes(prepared[pkey], WRITER_PROBES, float(probe.config.get('writer_degrees', 30.0)),
                                   pp['translate'], pp['scale'])
        lean = {**fixed_overrides, **cls.cv_overrides}
        logits = cls.cross_validated_logits(base, lean, prepared[pkey], labels, folds, k, probes=probes)
        truth = np.concatenate([true, true[[i for i, _ in probes]]]).astype(int) if probes else true
        right = logits.argmax(axis=1) == truth
        nlls = held_out_nll(logits, truth)
        scores[key] = (right, nlls)
        n = len(samples)
        correct, nll = int(right[:n].sum()), float(nlls[:n].mean())
        seconds = time.perf_counter() - t0
        entry = {'stage': stage, 'overrides': overrides, 'cv_correct': correct, 'cv_accuracy': correct / n,
                 'cv_nll': round(nll, 4), 'seconds': round(seconds, 3)}
        line = f'({correct}/{n}, NLL {nll:.3f}'
        if probes:
            entry['writer_probes'] = len(probes)
            entry['writer_probes_correct'] = int(right[n:].sum())
            line += f'; as other writers {int(right[n:].sum())}/{len(probes)}'
        report['candidates'].append(entry)
        if log:
            log(f'  {stage:<14} {_describe(overrides):<60} CV {100 * correct / n:5.1f} % {line}, {seconds:.1f} s)')
        return right, nlls

    defaults = cls.make_config(base)

    def clean(overrides: dict) -> dict:  # settings equal to the base configuration's are no change
        return {key: v for key, v in overrides.items() if defaults.get(key) != v}

    current: dict = {}
    best = held_out(current, 'start')
    for stage, alternatives in cls.selection_grid():
        for alt in alternatives:
            candidate = clean({**current, **alt})
            if _key(candidate) in scores:
                continue
            got = held_out(candidate, stage)
            if clearly_better(got, best):
                best, current = got, candidate
    prefer = clean({**current, **getattr(cls, 'auto_prefer', {})})
    by_people = scheme in ('leave-one-group-out', 'group k-fold')
    if prefer != current and by_people:  # the held-out examples are other people's: judged on them alone
        got = held_out(prefer, 'writers')
        if clearly_better(got, best):
            best, current = got, prefer
    elif prefer != current:  # judged with each held-out example also as other people would write it
        without = held_out(current, 'as writers', with_writers=True)
        got = held_out(prefer, 'writers', with_writers=True)
        n = len(samples)
        if clearly_better(weigh_writers(got, n), weigh_writers(without, n)):
            current = prefer
            best = tuple(a[:len(samples)] for a in got)
    report['choice'] = current
    report['cv_accuracy'] = float(best[0].mean())
    report['cv_nll'] = round(float(best[1].mean()), 4)
    report['seconds'] = round(time.perf_counter() - started, 3)
    report['cpu_seconds'] = round(time.process_time() - cpu_started, 3)  # what it costs on an idle machine
    if log:
        by = f' of {report["groups"]} groups' if 'groups' in report else ''
        log(f'  chosen: {_describe(current)} (CV {100 * best[0].mean():.1f} %, '
            f'{report["scheme"]} over {k} folds{by}, {report["seconds"]:.1f} s, CPU {report["cpu_seconds"]:.1f} s)')
    return current, report


def _describe(overrides: dict) -> str:
    return ', '.join(f'{k}={v}' for k, v in sorted(overrides.items())) or 'default'
