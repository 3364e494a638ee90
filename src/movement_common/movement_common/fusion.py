"""House-level fusion: from every recognizer's final answer on every camera and body to one letter per movement.

Why: in a house several cameras see one person, two recognizers (DMP, HMM) answer for each movement,
and most arm movements are not letters. A robot must get each real letter once, from whoever wrote it,
and nothing for a wave or a reach. This module decides that, ROS-free (the ``house_fusion`` node of
``movement_ros`` is a thin wrapper around :class:`HouseFusion`).

- **View**: one movement of one body on one camera, ``(camera, body_id, movement_id)``; it collects the
  final answer of each recognizer (:class:`Evidence`) and, when known, the detector's geometry of the
  movement (:class:`Shape`).
- **Group**: views of *different* cameras whose movement intervals overlap (intersection over union at
  least ``min_iou``; with ``merge_same_label_only`` also the same best class) are one real movement.
  Two views of one camera are never grouped (two bodies of one camera are two people, even if one
  camera gives both the same id as another camera's body).
- **Decision** (:meth:`LetterGate.judge`): the group's class scores are the mean over its views of the mean
  over recognizers; the label is their argmax. It is a letter only if every test of :class:`GateConfig`
  passes in the group's best view: fused confidence, each recognizer's own score for the label, DMP-HMM
  agreement, no recognizer saying ``unknown`` (open set: a shape none of its classes explains; ``open_set``),
  and when the shape is known duration, extent and planarity of the hand's path. Thresholds
  were chosen on the ``tune`` everyday bag, never on the evaluation bags (see ``docs/house.md``).
- A group is decided once all its views have every expected recognizer's answer (or ``view_timeout_s``
  passed, e.g. a recognizer crashed) and no new view joined for ``hold_s`` (another camera may still be
  recognizing it). Times given to :meth:`HouseFusion.poll` are the caller's monotonic clock (wall time in the
  node), so a camera that falls silent never blocks the others.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .recognizer import UNKNOWN


@dataclass(frozen=True)
class Evidence:
    """One recognizer's final answer for one movement of one body on one camera."""

    recognizer: str
    camera: str
    body_id: str
    movement_id: int
    label: str
    confidence: float
    scores: dict[str, float]
    start_s: float
    end_s: float

    @property
    def view(self) -> tuple[str, str, int]:
        return self.camera, self.body_id, self.movement_id


@dataclass(frozen=True)
class Shape:
    """The detector's geometry of one movement (person frame: x right, y up, z towards the back; metres)."""

    duration_s: float
    #: In-plane extent: width (x) and height (y) of the hand's path.
    width_m: float
    height_m: float
    #: Range of the hand's depth over the path, and its median distance in front of the shoulders.
    depth_range_m: float
    forward_m: float

    @property
    def extent_m(self) -> float:
        return max(self.width_m, self.height_m)

    @property
    def planarity(self) -> float:
        """Depth range over in-plane extent: ~0 for a letter written in a plane, ~1 or more for a reach."""
        return self.depth_range_m / max(self.extent_m, 1e-6)


def shape_of(t: np.ndarray, x: np.ndarray) -> Shape:
    """:class:`Shape` of a person-frame hand path (times s, positions (n, 3)); robust to a few outliers."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if x.ndim != 2 or x.shape[1] < 3 or len(x) < 2:
        raise ValueError('a shape needs at least two 3-D positions')
    lo, hi = np.percentile(x, 2, axis=0), np.percentile(x, 98, axis=0)
    return Shape(float(t[-1] - t[0]), float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] - lo[2]),
                 float(-np.median(x[:, 2])))


@dataclass(frozen=True)
class GateConfig:
    """When a fused answer counts as a letter. Defaults chosen on the ``tune`` everyday bag (docs/house.md)."""

    #: Fused (mean over views and recognizers) confidence of the label.
    min_confidence: float = 0.5
    #: Each recognizer's own score for the fused label, in the best view.
    min_each: float = 0.2
    #: Every recognizer of the best view must have the fused label as its own top class.
    require_agreement: bool = True
    #: Movement duration (s) and in-plane extent (m) of a letter, when the shape is known.
    min_duration_s: float = 0.8
    max_duration_s: float = 10.0
    min_extent_m: float = 0.12
    max_extent_m: float = 0.9
    #: Depth range over in-plane extent above this: the hand moved towards something, it did not write.
    max_planarity: float = 0.6
    #: Views of different cameras are one movement when their intervals' IoU reaches this ...
    min_iou: float = 0.5
    #: ... and, when true, their own best classes are the same, so two people seen by two cameras writing
    #: different letters at the same time stay two letters. Off by default: on one person seen by two
    #: cameras (120 letters) it reported one letter twice (the cameras disagreed), and merging by time
    #: alone reported every letter once. (Telling two people apart needs their positions in the house.)
    merge_same_label_only: bool = False
    #: Open set: no letter when ``any`` recognizer of the best view labels the movement ``unknown`` (its
    #: calibrated fit measure says no class explains it; its scores are still fused), or only when ``all`` do;
    #: ``off`` ignores the labels. ``any``: on the development shapes each recognizer misses different ones.
    open_set: str = 'any'

    def __post_init__(self) -> None:
        if self.open_set not in OPEN_SET_MODES:
            raise ValueError(f'open_set must be one of {", ".join(OPEN_SET_MODES)}, not {self.open_set!r}')
        if not 0.0 <= self.min_confidence <= 1.0 or not 0.0 <= self.min_each <= 1.0:
            raise ValueError('min_confidence and min_each must lie in [0, 1]')
        if not 0.0 < self.min_iou <= 1.0:
            raise ValueError('min_iou must lie in (0, 1]')


OPEN_SET_MODES = ('any', 'all', 'off')

#: Letting everything through: the recognizers' own labels, no rejection (for comparisons).
OPEN_GATE = GateConfig(min_confidence=0.0, min_each=0.0, require_agreement=False, min_duration_s=0.0,
                       max_duration_s=1e9, min_extent_m=0.0, max_extent_m=1e9, max_planarity=1e9, open_set='off')


@dataclass
class View:
    camera: str
    body_id: str
    movement_id: int
    evidence: dict[str, Evidence] = field(default_factory=dict)
    shape: Shape | None = None
    first_seen: float = 0.0

    @property
    def key(self) -> tuple[str, str, int]:
        return self.camera, self.body_id, self.movement_id

    @property
    def start_s(self) -> float:
        return min(e.start_s for e in self.evidence.values())

    @property
    def end_s(self) -> float:
        return max(e.end_s for e in self.evidence.values())

    def mean_scores(self, classes: Sequence[str]) -> np.ndarray:
        return np.mean([[e.scores.get(c, 0.0) for c in classes] for e in self.evidence.values()], axis=0)


@dataclass
class Decision:
    """What the house makes of one real movement: a letter (``accepted``) or not, and why."""

    label: str
    confidence: float
    accepted: bool
    reason: str
    camera: str
    body_id: str
    start_s: float
    end_s: float
    evidence: list[Evidence]
    views: list[tuple[str, str, int]]


def iou(a0: float, a1: float, b0: float, b1: float) -> float:
    inter = max(0.0, min(a1, b1) - max(a0, b0))
    union = max(a1, b1) - min(a0, b0)
    return inter / union if union > 0 else 0.0


class LetterGate:
    """Fuses the views of one movement and says whether it is a letter (see the module docstring)."""

    def __init__(self, config: GateConfig | None = None):
        self.cfg = config or GateConfig()

    def judge(self, views: Sequence[View]) -> Decision:
        if not views or not any(v.evidence for v in views):
            raise ValueError('nothing to judge')
        views = [v for v in views if v.evidence]
        classes = sorted({c for v in views for e in v.evidence.values() for c in e.scores})
        per_view = np.array([v.mean_scores(classes) for v in views])
        fused = per_view.mean(axis=0)
        k = int(np.argmax(fused))
        label, conf = classes[k], float(fused[k])
        best = views[int(np.argmax(per_view[:, k]))]
        reason = self._reason(best, label, conf)
        return Decision(label, conf, not reason, reason or 'letter', best.camera, best.body_id,
                        min(v.start_s for v in views), max(v.end_s for v in views),
                        [e for v in views for e in v.evidence.values()], [v.key for v in views])

    def _reason(self, view: View, label: str, conf: float) -> str:
        """Why the best view is no letter; '' when it is one."""
        cfg = self.cfg
        if conf < cfg.min_confidence:
            return f'confidence {conf:.2f} < {cfg.min_confidence:.2f}'
        unknown = [e.recognizer for e in view.evidence.values() if e.label == UNKNOWN]
        if unknown and (cfg.open_set == 'any' or (cfg.open_set == 'all' and len(unknown) == len(view.evidence))):
            return f'no known shape ({", ".join(sorted(unknown))}: unknown)'
        for e in view.evidence.values():
            if cfg.require_agreement and e.label != label and max(e.scores, key=e.scores.get) != label:
                return f'{e.recognizer} says {e.label}'
            if e.scores.get(label, 0.0) < cfg.min_each:
                return f'{e.recognizer} score {e.scores.get(label, 0.0):.2f} < {cfg.min_each:.2f}'
        s = view.shape
        if s is not None:
            if not cfg.min_duration_s <= s.duration_s <= cfg.max_duration_s:
                return f'duration {s.duration_s:.1f} s'
            if not cfg.min_extent_m <= s.extent_m <= cfg.max_extent_m:
                return f'extent {s.extent_m:.2f} m'
            if s.planarity > cfg.max_planarity:
                return f'not in a plane (depth {s.depth_range_m:.2f} m for {s.extent_m:.2f} m)'
        return ''


def _top(view: View) -> str:
    """A view's own best class (mean over its recognizers)."""
    classes = sorted({c for e in view.evidence.values() for c in e.scores})
    return classes[int(np.argmax(view.mean_scores(classes)))]


class HouseFusion:
    """Streaming fusion: :meth:`add` evidence (and shapes) as they come, :meth:`poll` for decisions."""

    def __init__(self, recognizers: Iterable[str] = ('dmp', 'hmm'), config: GateConfig | None = None,
                 hold_s: float = 0.5, view_timeout_s: float = 5.0):
        self.recognizers = tuple(recognizers)
        self.gate = LetterGate(config)
        self.hold_s, self.view_timeout_s = float(hold_s), float(view_timeout_s)
        self._views: dict[tuple[str, str, int], View] = {}
        self._shapes: dict[tuple[str, str, int], Shape] = {}
        self._groups: list[list[View]] = []
        self._touched: list[float] = []
        #: Views already decided (bounded): a late answer for one of them is counted, not a new movement.
        self._decided: deque[tuple[str, str, int]] = deque(maxlen=10000)
        self.n_late = 0
        self.n_duplicate = 0

    # -- input --------------------------------------------------------------------------------------
    def add_shape(self, camera: str, body_id: str, movement_id: int, shape: Shape) -> None:
        key = (camera, body_id, movement_id)
        self._shapes[key] = shape
        if key in self._views:
            self._views[key].shape = shape

    def add(self, ev: Evidence, now: float) -> str:
        """Take one final answer; returns '' or what was wrong with it (duplicate, late: already decided)."""
        key = ev.view
        view = self._views.get(key)
        if view is None:
            if key in self._decided:
                self.n_late += 1
                return f'late answer of {ev.recognizer} for movement {key} (already decided)'
            view = View(*key, shape=self._shapes.get(key), first_seen=now)
            self._views[key] = view
        if ev.recognizer in view.evidence:
            self.n_duplicate += 1
            return f'second answer of {ev.recognizer} for movement {key} ignored'
        view.evidence[ev.recognizer] = ev
        self._place(view, now)
        return ''

    def _place(self, view: View, now: float) -> None:
        for gi, group in enumerate(self._groups):
            if view in group:
                self._touched[gi] = now
                return
        cfg = self.gate.cfg
        for gi, group in enumerate(self._groups):
            if any(v.camera == view.camera for v in group):
                continue
            if cfg.merge_same_label_only and _top(group[0]) != _top(view):
                continue
            if any(iou(v.start_s, v.end_s, view.start_s, view.end_s) >= cfg.min_iou for v in group):
                group.append(view)
                self._touched[gi] = now
                return
        self._groups.append([view])
        self._touched.append(now)

    # -- output -------------------------------------------------------------------------------------
    def _complete(self, view: View, now: float) -> bool:
        return all(r in view.evidence for r in self.recognizers) or now - view.first_seen >= self.view_timeout_s

    def poll(self, now: float, flush: bool = False) -> list[Decision]:
        """Decisions of the groups that are complete and quiet for ``hold_s`` (all of them when ``flush``)."""
        out: list[Decision] = []
        keep_g, keep_t = [], []
        for group, touched in zip(self._groups, self._touched, strict=True):
            if flush or (now - touched >= self.hold_s and all(self._complete(v, now) for v in group)):
                out.append(self.gate.judge(group))
                for v in group:
                    self._decided.append(v.key)
                    self._views.pop(v.key, None)
                    self._shapes.pop(v.key, None)
            else:
                keep_g.append(group)
                keep_t.append(touched)
        self._groups, self._touched = keep_g, keep_t
        return sorted(out, key=lambda d: d.end_s)

    @property
    def pending(self) -> int:
        return len(self._groups)


def fuse_offline(evidence: Iterable[Evidence], shapes: dict[tuple[str, str, int], Shape] | None = None,
                 recognizers: Iterable[str] = ('dmp', 'hmm'), config: GateConfig | None = None) -> list[Decision]:
    """Every decision for a whole recording's evidence at once (offline evaluation, tests)."""
    fusion = HouseFusion(recognizers, config)
    for key, shape in (shapes or {}).items():
        fusion.add_shape(*key, shape)
    for ev in sorted(evidence, key=lambda e: (e.end_s, e.camera, e.body_id, e.recognizer)):
        fusion.add(ev, 0.0)
    return fusion.poll(0.0, flush=True)
