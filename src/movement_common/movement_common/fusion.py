"""House-level fusion: from every recognizer's final answer on every camera and body to one letter per movement.

Why: in a house several cameras see one person, two recognizers (DMP, HMM) answer for each movement, people
in different rooms write at the same time, and most arm movements are not letters. A robot must get each
real letter once, from whoever wrote it and in which room, as soon as it is known, and nothing for a wave or
a reach. This module decides that, ROS-free (the ``house_fusion`` node of ``movement_ros`` is a thin wrapper
around :class:`HouseFusion`).

- **View**: one movement of one body on one camera, ``(camera, body_id, movement_id)``, at its latest
  revision (a higher revision of the detector's segment, or of a recognizer's answer, replaces the view's
  evidence; the replaced answers, and those of an earlier revision arriving after the newer segment, stay the
  view's answers until the latest revision's come: revisions may come faster than answers); it collects the
  final answer of each recognizer (:class:`Evidence`), the detector's geometry of the movement (:class:`Shape`)
  and where the body stood in the house frame (:class:`SegmentInfo`'s body position through the
  :class:`~movement_common.house.HouseModel`).
- **Group**: one real movement. A view joins a group only if its camera *shares a view* with a camera of
  the group (the house file says which do), the bodies stand within the house's merge distance, and the
  movements overlap in time (IoU at least ``min_iou``): never by time alone. Without a house file, or for a
  camera the file does not place, every camera is its own room and nothing is merged. Two views of one
  camera are never grouped (two bodies of one camera are two people).
- **Decision** (:meth:`LetterGate.judge`): the group's class scores are the mean over its views of the mean
  over recognizers; the label is their argmax. It is a letter only if every test of :class:`GateConfig`
  passes in the group's best view: fused confidence, each recognizer's own score for the label, DMP-HMM
  agreement, no recognizer saying ``unknown`` (open set: a shape none of its classes explains; ``open_set``),
  and when the shape is known duration, extent and planarity of the hand's path. Thresholds
  were chosen on the ``tune`` everyday bag, never on the evaluation bags (see ``docs/house.md``).
- **When** (:class:`HouseFusion`): on events, not after a fixed hold; see the class docstring. Times given
  to its methods are the caller's monotonic clock (wall time in the node), so a camera or recognizer that
  falls silent never blocks the others.
"""

from __future__ import annotations

import uuid
from collections import OrderedDict, deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .house import HouseModel
from .intervals import overlap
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
    #: The detector's revision of the movement this answer is for (a higher one replaces the view's evidence).
    revision: int = 0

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
    #: Views of different cameras are one movement when their intervals' IoU reaches this, or when the shorter
    #: lies within the longer for at least ``min_cover`` of its own duration (one camera cut the movement in two:
    #: each piece lies inside the other camera's movement, with IoUs of 0.3-0.45) ...
    min_iou: float = 0.5
    min_cover: float = 0.8
    #: ... and, when true, their own best classes are the same. Off by default: on one person seen by two
    #: cameras (120 letters) it reported one letter twice (the cameras disagreed). Two people are told apart
    #: by their positions in the house (the house file's merge distance), not by their letters.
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
        if not 0.0 < self.min_iou <= 1.0 or not 0.0 < self.min_cover <= 1.0:
            raise ValueError('min_iou and min_cover must lie in (0, 1]')


OPEN_SET_MODES = ('any', 'all', 'off')

#: Letting everything through: the recognizers' own labels, no rejection (for comparisons).
OPEN_GATE = GateConfig(min_confidence=0.0, min_each=0.0, require_agreement=False, min_duration_s=0.0,
                       max_duration_s=1e9, min_extent_m=0.0, max_extent_m=1e9, max_planarity=1e9, open_set='off')


#: LetterEvent kinds (the message's constants).
LETTER, CORRECTION, RETRACTION, MOVEMENT_ENDED = 0, 1, 2, 3
KIND_NAMES = {LETTER: 'letter', CORRECTION: 'correction', RETRACTION: 'retraction', MOVEMENT_ENDED: 'ended'}
#: A recognizer that missed this many answers in a row (nothing heard from it in between, partials included) is
#: dead: no view waits for it until it is heard again. One miss is not enough: a recognizer may skip a movement
#: it finds too short.
DEAD_AFTER_MISSED = 2
#: An ACTIVE body is sampled every frame; one not heard of for this long has no movement open any more.
OPEN_STALE_S = 1.0
#: Bodies whose last position fusion keeps.
MAX_BODIES_REMEMBERED = 4096
#: The reason of a judgement (kind -1) of a movement no recognizer answered within the waits (an answer that still
#: comes within ``keep_s`` is judged then).
NO_ANSWER = 'no recognizer answered'


@dataclass(frozen=True)
class SegmentInfo:
    """What fusion needs of the detector's MovementSegment: the view, its revision and times, its shape and
    where the body stood (the camera's skeleton frame, see ``MovementSegment.body_position``)."""

    camera: str
    body_id: str
    movement_id: int
    start_s: float
    end_s: float
    revision: int = 0
    shape: Shape | None = None
    body_position: tuple[float, float, float] | None = None

    @property
    def view(self) -> tuple[str, str, int]:
        return self.camera, self.body_id, self.movement_id


@dataclass
class View:
    """One movement of one body on one camera: its latest revision's evidence, shape and house position."""

    camera: str
    body_id: str
    movement_id: int
    evidence: dict[str, Evidence] = field(default_factory=dict)
    shape: Shape | None = None
    first_seen: float = 0.0
    revision: int = 0
    #: The detector's times of the latest revision (None: known from the evidence only).
    span: tuple[float, float] | None = None
    #: Where the body stood, house frame (None: no segment, or a camera the house file does not place).
    position: np.ndarray | None = None
    has_segment: bool = False
    #: The answers of the newest earlier revision that has any (all of one revision): the view's answers until its
    #: latest revision's come (see :attr:`answers`).
    superseded: dict[str, Evidence] = field(default_factory=dict)

    @property
    def key(self) -> tuple[str, str, int]:
        return self.camera, self.body_id, self.movement_id

    @property
    def answers(self) -> dict[str, Evidence]:
        """The answers the view is judged on: its latest revision's once one has come, else the superseded ones.

        An answer about the movement as it was one revision ago (the hand went on, often 0.1 s later) is about
        most of the same shape: better than none while the newer answers are on their way, or when they never come
        (a recognizer that rejects or misses the longer segment). Never mixed with the newer revision's answers:
        a recognizer's answer on the shorter shape would vote against, or for, another's on the longer one."""
        return self.evidence or self.superseded

    @property
    def start_s(self) -> float:
        if self.span is not None:
            return self.span[0]
        return min(e.start_s for e in self.answers.values())

    @property
    def end_s(self) -> float:
        if self.span is not None:
            return self.span[1]
        return max(e.end_s for e in self.answers.values())

    def mean_scores(self, classes: Sequence[str]) -> np.ndarray:
        return np.mean([[e.scores.get(c, 0.0) for c in classes] for e in self.answers.values()], axis=0)


@dataclass
class Decision:
    """What the house makes of one real movement: a letter (``accepted``) or not, and why; as an event
    (``kind``, ``event_id``) once :class:`HouseFusion` sends it."""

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
    kind: int = LETTER
    event_id: str = ''
    room: str = ''
    #: The writer's position in the house frame (mean over the views that have one), or None.
    position: tuple[float, float, float] | None = None
    revision: int = 0
    #: Caller's clock when the event was made, and when the last evidence it used arrived (fusion's own delay).
    decided_at: float = 0.0
    last_input_at: float = 0.0


def iou(a0: float, a1: float, b0: float, b1: float) -> float:
    inter = overlap(a0, a1, b0, b1)
    union = max(a1, b1) - min(a0, b0)
    return inter / union if union > 0 else 0.0


def cover(a0: float, a1: float, b0: float, b1: float) -> float:
    """How much of the shorter interval lies within the longer one (0-1): 1 for a piece inside a movement."""
    shorter = min(a1 - a0, b1 - b0)
    return overlap(a0, a1, b0, b1) / shorter if shorter > 0 else 0.0


def whole_views(views: Sequence[View]) -> list[View]:
    """The views a group's answer is judged on: those of cameras that saw the movement in one piece. A camera
    whose detector cut the movement in two has several views in the group (joined through another camera's
    view, see :meth:`HouseFusion._mergeable`); each piece is part of the stroke, so its recognizers' answers are
    about a partial shape, not the letter: they are left out while a camera saw it whole (all kept otherwise)."""
    per_camera: dict[str, int] = {}
    for v in views:
        per_camera[v.camera] = per_camera.get(v.camera, 0) + 1
    whole = [v for v in views if per_camera[v.camera] == 1]
    return whole or list(views)


class LetterGate:
    """Fuses the views of one movement and says whether it is a letter (see the module docstring)."""

    def __init__(self, config: GateConfig | None = None):
        self.cfg = config or GateConfig()

    def judge(self, views: Sequence[View]) -> Decision:
        if not views or not any(v.answers for v in views):
            raise ValueError('nothing to judge')
        views = [v for v in views if v.answers]
        judged = whole_views(views)
        classes = sorted({c for v in judged for e in v.answers.values() for c in e.scores})
        per_view = np.array([v.mean_scores(classes) for v in judged])
        # Each view counts by how much of the movement it saw: a piece of a stroke (its camera's detector cut it,
        # before the other piece is in) is not as good evidence of the letter as a view of the whole stroke.
        # Views of equal length (the usual case) count equally.
        span = max(v.end_s for v in judged) - min(v.start_s for v in judged)
        weights = np.array([min(1.0, max(0.05, (v.end_s - v.start_s) / span)) if span > 0 else 1.0 for v in judged])
        fused = weights @ per_view / weights.sum()
        k = int(np.argmax(fused))
        label, conf = classes[k], float(fused[k])
        best = judged[int(np.argmax(per_view[:, k]))]
        reason = self._reason(best, label, conf)
        return Decision(label, conf, not reason, reason or 'letter', best.camera, best.body_id,
                        min(v.start_s for v in views), max(v.end_s for v in views),
                        [e for v in views for e in v.answers.values()], [v.key for v in views])

    def _reason(self, view: View, label: str, conf: float) -> str:
        """Why the best view is no letter; '' when it is one."""
        cfg = self.cfg
        if conf < cfg.min_confidence:
            return f'confidence {conf:.2f} < {cfg.min_confidence:.2f}'
        unknown = [e.recognizer for e in view.answers.values() if e.label == UNKNOWN]
        if unknown and (cfg.open_set == 'any' or (cfg.open_set == 'all' and len(unknown) == len(view.answers))):
            return f'no known shape ({", ".join(sorted(unknown))}: unknown)'
        for e in view.answers.values():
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
    classes = sorted({c for e in view.answers.values() for c in e.scores})
    return classes[int(np.argmax(view.mean_scores(classes)))]


@dataclass
class _Group:
    event_id: str
    views: list[View]
    created: float
    #: When every view had its answers (or stopped waiting for them); the wait for other cameras counts from it.
    ready_since: float | None = None
    decided: bool = False
    decided_at: float = 0.0
    #: The last LETTER/CORRECTION sent (None: none, or retracted since).
    sent: Decision | None = None
    ended_sent: bool = False
    last_input_at: float = 0.0

    @property
    def cameras(self) -> set[str]:
        return {v.camera for v in self.views}


@dataclass
class _Liveness:
    """What fusion knows of one recognizer: how late its finals come after the segment, how many answers it
    missed since it was last heard (from two on nobody waits for it), whether its topic has a publisher."""

    lags: deque = field(default_factory=lambda: deque(maxlen=64))
    #: Answers missed since it was last heard; from ``DEAD_AFTER_MISSED`` on it is not waited for.
    missed: int = 0
    #: False when the node sees no publisher of the recognizer's topic (never started, or gone).
    present: bool = True


class HouseFusion:
    """Streaming fusion on events: :meth:`add_segment`, :meth:`add`, :meth:`add_activity` as inputs come, and
    :meth:`poll` for the events they decide (call it after every input, and on a short timer for the timeouts).

    A group (one real movement) is decided as soon as every view has the final of every recognizer that is
    alive for that view's latest revision, and no camera sharing a view with the group's cameras has a
    movement still open (ACTIVE, no segment yet) of a body near the group's position or of unknown position;
    that wait is bounded by ``open_wait_s`` from the moment the answers were in. A missing recognizer is
    waited for at most its learnt answer time (``lag_factor`` x the slowest of its recent finals after the
    segment, at least ``min_answer_wait_s``), never more than ``answer_timeout_s`` (0.1 s); one that missed
    its last two answers, or whose topic has no publisher, is not waited for at all until it is heard again.
    A view whose latest revision has no answer yet is judged on its superseded revision's answers once those
    waits are over (:attr:`View.answers`); a group with no answer at all is decided as such (logged, forgotten
    after ``keep_s``), never left pending.
    Views that arrive after the decision (a later revision, another camera, a late recognizer) are judged
    again with the group: a letter that changes is a CORRECTION, one that is no longer a letter a RETRACTION,
    both with the first event's ``event_id``; an unchanged decision sends nothing. A decided group is kept for
    ``keep_s`` (caller's clock) for that.
    """

    def __init__(self, recognizers: Iterable[str] = ('dmp', 'hmm'), config: GateConfig | None = None,
                 house: HouseModel | None = None, answer_timeout_s: float = 0.1, min_answer_wait_s: float = 0.03,
                 lag_factor: float = 3.0, open_wait_s: float = 0.3, keep_s: float = 30.0, id_prefix: str = '',
                 expect_segments: bool = False):
        self.recognizers = tuple(recognizers)
        self.gate = LetterGate(config)
        self.house = house or HouseModel.empty()
        self.answer_timeout_s, self.min_answer_wait_s = float(answer_timeout_s), float(min_answer_wait_s)
        self.lag_factor, self.open_wait_s, self.keep_s = float(lag_factor), float(open_wait_s), float(keep_s)
        self._prefix = id_prefix or uuid.uuid4().hex[:8]
        #: The detectors' segments are subscribed: a view whose answers came first waits for its segment (where the
        #: body stood, so it can join another camera's view) as it would for a recognizer, at most answer_timeout_s.
        self.expect_segments = bool(expect_segments)
        self._n_events = 0
        self._views: dict[tuple[str, str, int], View] = {}
        self._group_of: dict[tuple[str, str, int], _Group] = {}
        self._groups: list[_Group] = []
        self._live = {r: _Liveness() for r in self.recognizers}
        #: Open movements seen in the detectors' samples: (camera, body) -> (movement_id, caller time last seen).
        self._open: dict[tuple[str, str], tuple[int, float]] = {}
        #: Last house position of each body (from its segments): where an open movement's body probably is.
        #: Bounded (body ids are per appearance, so a house running for weeks sees many).
        self._where: OrderedDict[tuple[str, str], np.ndarray] = OrderedDict()
        #: Views of groups already forgotten (bounded): an answer for one of them is late, not a new movement.
        self._decided: deque[tuple[str, str, int]] = deque(maxlen=10000)
        self._outbox: list[Decision] = []
        self.n_late = 0
        self.n_duplicate = 0
        #: Answers for an earlier revision than their view's latest, kept as its answers until the latest's come.
        self.n_superseded = 0
        #: Movements decided with no answer at all (every recognizer rejected or missed the segment).
        self.n_unanswered = 0
        #: Per recognizer, views decided without its answer (it was dead or slow).
        self.n_missed = {r: 0 for r in self.recognizers}

    # -- liveness -----------------------------------------------------------------------------------
    def heard(self, recognizer: str) -> None:
        """Any message of a recognizer (a partial too): it is alive."""
        live = self._live.get(recognizer)
        if live is not None:
            live.missed, live.present = 0, True

    def set_present(self, recognizer: str, present: bool) -> None:
        """Whether the recognizer's topic has a publisher (the node checks the graph): absent ones are not
        waited for."""
        live = self._live.get(recognizer)
        if live is not None:
            live.present = present

    def answer_wait_s(self, recognizer: str) -> float:
        """How long a view waits for this recognizer's final after its segment (or first answer)."""
        live = self._live[recognizer]
        if not live.present or live.missed >= DEAD_AFTER_MISSED:
            return 0.0
        if not live.lags:
            return self.answer_timeout_s
        return min(self.answer_timeout_s, max(self.min_answer_wait_s, self.lag_factor * max(live.lags)))

    # -- input --------------------------------------------------------------------------------------
    def add_activity(self, camera: str, body_id: str, movement_id: int, active: bool, now: float) -> None:
        """A detector's MotionSample state: an ACTIVE body has a movement open that may still join a group.
        An open movement not confirmed for ``OPEN_STALE_S`` (its detector died, or the samples stopped) no longer
        holds anybody back."""
        key = (camera, body_id)
        if active:
            self._open[key] = (int(movement_id), now)
        else:
            self._open.pop(key, None)

    def add_segment(self, seg: SegmentInfo, now: float) -> str:
        """The detector closed (or re-closed, a higher revision) a movement; '' or what was wrong with it."""
        key = seg.view
        if self._open.get(key[:2], (None,))[0] == key[2]:
            del self._open[key[:2]]
        view, new = self._view_for(key, seg.revision, now)
        if view is None:
            return f'late segment for movement {key} (already decided)'
        if not new and (seg.revision < view.revision or (seg.revision == view.revision and view.has_segment)):
            self.n_late += 1
            return f'segment revision {seg.revision} of movement {key} after revision {view.revision}: ignored'
        if seg.revision > view.revision:
            self._new_revision(view, seg.revision, now)
        view.has_segment, view.span, view.shape = True, (seg.start_s, seg.end_s), seg.shape
        if seg.body_position is not None:
            view.position = self.house.to_house(seg.camera, seg.body_position)
            if view.position is not None:
                self._where[key[:2]] = view.position
                self._where.move_to_end(key[:2])
                while len(self._where) > MAX_BODIES_REMEMBERED:
                    self._where.popitem(last=False)
        self._regroup(view, now)
        group = self._place(view, now)
        if not group.ended_sent:
            group.ended_sent = True
            self._outbox.append(self._event(group, MOVEMENT_ENDED, None, now))
        return ''

    def add(self, ev: Evidence, now: float) -> str:
        """Take one final answer; returns '' or what was wrong with it (duplicate, late: superseded or decided)."""
        key = ev.view
        self.heard(ev.recognizer)
        view, _ = self._view_for(key, ev.revision, now)
        if view is None:
            return f'late answer of {ev.recognizer} for movement {key} (already decided)'
        if ev.revision < view.revision:
            return self._add_superseded(view, ev, now)
        if ev.revision > view.revision:
            self._new_revision(view, ev.revision, now)
        if ev.recognizer in view.evidence:
            self.n_duplicate += 1
            return f'second answer of {ev.recognizer} for movement {key} ignored'
        view.evidence[ev.recognizer] = ev
        live = self._live.get(ev.recognizer)
        if live is not None:
            live.lags.append(max(0.0, now - view.first_seen))
        self._place(view, now)
        return ''

    def _add_superseded(self, view: View, ev: Evidence, now: float) -> str:
        """An answer for an earlier revision than the view's latest: the detector re-closed the movement before the
        answer came (at rate 10 a revision follows the first segment by 10 ms of wall time). It is kept as the
        view's answers until the latest revision's come (:attr:`View.answers`), so a movement whose answers are
        overtaken by its revisions is never left without any; an answer older than those kept, or one already
        kept, is late."""
        kept = next(iter(view.superseded.values()), None)
        if kept is not None and (ev.revision < kept.revision
                                 or (ev.revision == kept.revision and ev.recognizer in view.superseded)):
            self.n_late += 1
            return (f'answer of {ev.recognizer} for revision {ev.revision} of movement {ev.view} '
                    f'(now {view.revision})')
        if kept is None or ev.revision > kept.revision:
            view.superseded = {}
        view.superseded[ev.recognizer] = ev
        self.n_superseded += 1
        if not view.evidence:   # what the view is judged on until its latest revision's answers come
            group = self._group_of.get(view.key)
            if group is None or group.decided:
                self._place(view, now)          # judged (again) with it
            else:
                group.last_input_at = now       # used when the group is decided; its waits do not start again
        return ''

    def _view_for(self, key: tuple[str, str, int], revision: int, now: float) -> tuple[View | None, bool]:
        """The view of ``key`` and whether it is new; None (counted late) for a movement already forgotten."""
        view = self._views.get(key)
        if view is not None:
            return view, False
        if key in self._decided:
            self.n_late += 1
            return None, False
        view = self._views[key] = View(*key, first_seen=now, revision=revision)
        return view, True

    def _new_revision(self, view: View, revision: int, now: float) -> None:
        """A later closing of a movement replaces its evidence (kept as superseded until the new revision's answers
        come); its group is judged again."""
        if view.evidence:
            view.superseded = view.evidence
        view.revision, view.evidence, view.first_seen = revision, {}, now
        view.has_segment = False
        group = self._group_of.get(view.key)
        if group is not None:
            group.ready_since = None
            group.decided = False

    def _place(self, view: View, now: float) -> _Group:
        group = self._group_of.get(view.key)
        if group is None:
            candidates = self._mergeable_groups(view)
            group = candidates[0] if candidates else None
            if group is None:
                self._n_events += 1
                group = _Group(f'{self._prefix}-{self._n_events}', [], now)
                self._groups.append(group)
            group.views.append(view)
            self._group_of[view.key] = group
            for other in candidates[1:]:
                if self._joinable(other, group):
                    self._absorb(group, other, now)
        group.last_input_at = now
        if group.decided or group.ready_since is not None:
            # New evidence for a group that was ready (or decided): judge again once it is complete.
            group.ready_since = None if not group.decided else group.ready_since
            group.decided = False
        return group

    def _regroup(self, view: View, now: float) -> None:
        """A view that answers made a group of its own before its segment said where the body stood may belong
        to another camera's group: moved there. If its own group already sent a letter (the segment came later
        than the answer wait), that letter is retracted: it was the other group's movement seen twice."""
        group = self._group_of.get(view.key)
        if group is None or len(group.views) != 1 or view.position is None:
            return
        target = self._best_group(view)
        if target is None:
            return
        self._groups.remove(group)
        del self._group_of[view.key]
        if group.sent is not None:
            gone = replace(group.sent, accepted=False, reason=f'the same movement as event {target.event_id}')
            self._outbox.append(self._event(group, RETRACTION, gone, now))
        elif group.ended_sent and not target.ended_sent:
            target.event_id, target.ended_sent = group.event_id, True

    def _mergeable(self, view: View, group: _Group) -> float | None:
        """Distance (m) from the view's body to the nearest body of the group on a camera sharing its view, if
        they can be one person: different cameras that share a view, bodies within the house's merge distance,
        movements overlapping in time (IoU at least ``min_iou``, or one lying within the other for ``min_cover``
        of its duration). None otherwise; never by time alone.

        A view of a camera the group already has joins only as another piece of the same body's movement (that
        camera's detector cut it in two, and another camera's view of the group spans the pieces): same body, a
        different movement that does not overlap the group's one in time. Two bodies of one camera are two
        people, never merged."""
        cfg = self.gate.cfg
        if view.position is None or (not view.answers and view.span is None):
            return None
        for v in group.views:
            if v.camera == view.camera and (v.body_id != view.body_id or v.movement_id == view.movement_id
                                            or overlap(v.start_s, v.end_s, view.start_s, view.end_s) > 0):
                return None
        best = None
        for v in group.views:
            if v.position is None or v.camera == view.camera or not self.house.shares_view(v.camera, view.camera):
                continue
            d = float(np.linalg.norm(v.position - view.position))
            times = (v.start_s, v.end_s, view.start_s, view.end_s)
            if d > self.house.merge_distance_m or (iou(*times) < cfg.min_iou and cover(*times) < cfg.min_cover):
                continue
            if cfg.merge_same_label_only and v.answers and view.answers and _top(v) != _top(view):
                continue
            best = d if best is None else min(best, d)
        return best

    def _mergeable_groups(self, view: View) -> list[_Group]:
        """The groups the view may join, nearest first."""
        scored = [(d, k, g) for k, g in enumerate(self._groups) if (d := self._mergeable(view, g)) is not None]
        return [g for _, _, g in sorted(scored, key=lambda x: x[:2])]

    def _best_group(self, view: View) -> _Group | None:
        groups = self._mergeable_groups(view)
        return groups[0] if groups else None

    @staticmethod
    def _joinable(other: _Group, group: _Group) -> bool:
        """Whether two groups that one view bridges (its movement spans both) are one movement: each camera they
        share has the same body in both, in movements that do not overlap (that camera cut the stroke in two)."""
        for w in other.views:
            for v in group.views:
                if v.camera == w.camera and (v.body_id != w.body_id or v.movement_id == w.movement_id
                                             or overlap(v.start_s, v.end_s, w.start_s, w.end_s) > 0):
                    return False
        return True

    def _absorb(self, group: _Group, other: _Group, now: float) -> None:
        """``other`` is the same movement as ``group`` (a camera cut it in two and a view of another camera spans
        the pieces): its views move into ``group``, which is judged again. The robot keeps the event it already
        has: the group takes ``other``'s event id if only ``other`` sent a letter (a change is then a CORRECTION);
        if both did, ``other``'s letter is retracted."""
        if other.sent is not None and group.sent is None:
            group.event_id, group.sent, group.ended_sent = other.event_id, other.sent, True
        elif other.sent is not None:
            gone = replace(other.sent, accepted=False, reason=f'the same movement as event {group.event_id}')
            self._outbox.append(self._event(other, RETRACTION, gone, now))
        elif other.ended_sent and not group.ended_sent:
            group.event_id, group.ended_sent = other.event_id, True
        for w in other.views:
            group.views.append(w)
            self._group_of[w.key] = group
        self._groups.remove(other)
        group.created = min(group.created, other.created)
        group.ready_since, group.decided = None, False

    # -- output -------------------------------------------------------------------------------------
    def _answers_in(self, group: _Group, now: float) -> bool:
        for v in group.views:
            if self.expect_segments and not v.has_segment and now - v.first_seen < self.answer_timeout_s:
                return False
            for r in self.recognizers:
                if r not in v.evidence and now - v.first_seen < self.answer_wait_s(r):
                    return False
        return True

    def _open_nearby(self, group: _Group, now: float) -> bool:
        """Whether a camera sharing a view with the group has an open movement of a body that may be its writer:
        another camera's body near the group, or (once two cameras are in the group) the next movement of one
        of its own bodies, which may be the rest of a movement that camera cut in two."""
        positions = [v.position for v in group.views if v.position is not None]
        if not positions:
            return False
        cams = group.cameras
        own = {(v.camera, v.body_id) for v in group.views} if len(cams) > 1 else set()
        for (camera, body), (mid, seen) in self._open.items():
            if now - seen > OPEN_STALE_S:
                continue
            if (camera, body) in own:
                if all(v.key != (camera, body, mid) for v in group.views):
                    return True
                continue
            if camera in cams or not any(self.house.shares_view(camera, c) for c in cams):
                continue
            where = self._where.get((camera, body))
            if where is None or min(float(np.linalg.norm(where - p)) for p in positions) <= self.house.merge_distance_m:
                return True
        return False

    def _event(self, group: _Group, kind: int, d: Decision | None, now: float) -> Decision:
        if d is None:
            v = group.views[0]
            d = Decision('', 0.0, False, 'movement ended', v.camera, v.body_id, v.start_s, v.end_s, [], [v.key])
        best = next((v for v in group.views if (v.camera, v.body_id) == (d.camera, d.body_id)), group.views[0])
        positions = [v.position for v in group.views if v.position is not None]
        pos = tuple(float(c) for c in np.mean(positions, axis=0)) if positions else None
        # The highest revision fused: of the answers judged (superseded ones until the newest revision's come).
        revision = max((e.revision for e in d.evidence), default=max(v.revision for v in group.views))
        return replace(d, kind=kind, event_id=group.event_id, room=self.house.room_of(best.camera), position=pos,
                       revision=revision, decided_at=now,
                       last_input_at=group.last_input_at)

    def _decide(self, group: _Group, now: float) -> None:
        group.decided, group.decided_at = True, now
        if not any(v.answers for v in group.views):
            # No recognizer answered (each rejected the segment, or none is alive): nothing to judge. Decided all the
            # same, so the movement is forgotten after keep_s (an answer that still comes is judged then). Nobody is
            # counted as having missed it: recognizers skip movements they find too short or too long.
            self.n_unanswered += 1
            v = group.views[0]
            self._outbox.append(self._event(group, -1, Decision(
                '', 0.0, False, NO_ANSWER, v.camera, v.body_id, min(w.start_s for w in group.views),
                max(w.end_s for w in group.views), [], [w.key for w in group.views]), now))
            return
        for v in group.views:
            for r in self.recognizers:
                if r not in v.evidence:
                    self.n_missed[r] += 1
                    self._live[r].missed += 1
        d = self.gate.judge(group.views)
        old = group.sent
        if d.accepted and old is None:
            kind = LETTER
        elif d.accepted and old.label != d.label:
            kind = CORRECTION
        elif not d.accepted and old is not None:
            kind = RETRACTION
            d = replace(d, label=old.label)
        else:
            group.sent = d if d.accepted else None
            self._outbox.append(self._event(group, -1, d, now))   # judged, nothing to send (kind -1)
            return
        group.sent = d if kind != RETRACTION else None
        self._outbox.append(self._event(group, kind, d, now))

    def poll(self, now: float, flush: bool = False) -> list[Decision]:
        """Events decided since the last call, in order: MOVEMENT_ENDED, LETTER, CORRECTION, RETRACTION, and
        (kind -1) judgements that send nothing (a rejected movement, an unchanged decision), for logging.
        ``flush``: decide everything pending now (offline, or at shutdown)."""
        for group in self._groups:
            if group.decided:
                continue
            if not (flush or self._answers_in(group, now)):
                continue
            if group.ready_since is None:
                group.ready_since = now
            if flush or not self._open_nearby(group, now) or now - group.ready_since >= self.open_wait_s:
                self._decide(group, now)
        keep = []
        for group in self._groups:
            if group.decided and (flush or now - max(group.decided_at, group.last_input_at) >= self.keep_s):
                for v in group.views:
                    self._decided.append(v.key)
                    self._views.pop(v.key, None)
                    self._group_of.pop(v.key, None)
            else:
                keep.append(group)
        self._groups = keep
        out, self._outbox = self._outbox, []
        return out

    @property
    def pending(self) -> int:
        """Groups not decided yet."""
        return sum(not g.decided for g in self._groups)


def final_letters(events: Iterable[Decision]) -> list[Decision]:
    """What a robot ends up with: per event id the last LETTER or CORRECTION, unless a RETRACTION came after it."""
    last: dict[str, Decision | None] = {}
    for e in events:
        if e.kind in (LETTER, CORRECTION):
            last[e.event_id] = e
        elif e.kind == RETRACTION:
            last[e.event_id] = None
    return sorted((d for d in last.values() if d is not None), key=lambda d: d.end_s)


def fuse_offline(evidence: Iterable[Evidence], shapes: dict[tuple[str, str, int], Shape] | None = None,
                 recognizers: Iterable[str] = ('dmp', 'hmm'), config: GateConfig | None = None,
                 house: HouseModel | None = None, segments: Iterable[SegmentInfo] = (),
                 answer_lag_s: float = 0.005) -> list[Decision]:
    """A whole recording through :class:`HouseFusion` as the node would see it, in sensor time: each movement
    open (ACTIVE) from its start, its segment at its end, each recognizer's answer ``answer_lag_s`` later.
    Returns every event (:func:`final_letters` for what a robot is left with; rejections as kind -1)."""
    segs = {s.view: s for s in segments}
    fusion = HouseFusion(recognizers, config, house, id_prefix='offline', expect_segments=bool(segs))
    evidence = list(evidence)
    for key, shape in (shapes or {}).items():
        if key not in segs:
            ends = [e for e in evidence if e.view == key]
            if ends:
                segs[key] = SegmentInfo(*key, min(e.start_s for e in ends), max(e.end_s for e in ends), shape=shape)
    inputs: list[tuple[float, int, object]] = []
    for s in segs.values():
        # ACTIVE samples from the start to the end (a few a second are enough for the fusion's staleness rule)
        inputs += [(t, 0, s) for t in np.arange(s.start_s, s.end_s, OPEN_STALE_S / 4)]
        inputs.append((s.end_s, 1, s))
    order = {r: k for k, r in enumerate(fusion.recognizers)}
    for e in evidence:
        inputs.append((e.end_s + answer_lag_s * (1 + order.get(e.recognizer, 0)), 2, e))
    out: list[Decision] = []
    for now, what, item in sorted(inputs, key=lambda x: (x[0], x[1])):
        out += fusion.poll(now)
        if what == 0:
            fusion.add_activity(item.camera, item.body_id, item.movement_id, True, now)
        elif what == 1:
            fusion.add_segment(item, now)
        else:
            fusion.add(item, now)
        out += fusion.poll(now)
    return out + fusion.poll(inputs[-1][0] + 1e3 if inputs else 0.0, flush=True)
