"""The tag editor's tag operations, ROS-free and HTTP-free: delete, combine, split, create, re-time, rename, undo.

Rules, the same for every operation (Autotag tags one movement per stretch of time):

- tags stay sorted by start; a tag is addressed by its index in that order
  together with the model's revision ``rev``, so an operation sent for an older
  state is refused (:class:`StaleRevision`) instead of hitting the wrong tag;
- a tag lasts at least :data:`MIN_TAG_S` and lies within the recording;
- a created or re-timed tag must not overlap another tag (touching is allowed);
  tags that already overlapped in a loaded file are kept as they are;
- combining tags makes one tag from the first start to the last end; an
  unselected tag inside that span is refused (select it too);
- splitting at time ``t`` leaves two tags of at least :data:`MIN_TAG_S` each;
- labels follow the tag files' rule (:func:`movement_common.tags.label_problem`), trimmed first;
- a suggestion (a recognizer's label, ``movrec autotag --model``) becomes a tag's label only when
  the user accepts it, and only on a tag still labelled ``movement``: a person's label is never
  replaced by a suggestion;
- every change is undoable (and redoable until the next change).

Times are absolute sensor-time seconds, as in :mod:`movement_common.tags`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import replace

from movement_common.tags import TIME_TOLERANCE_S, Tag, label_problem

MIN_TAG_S = 0.1
#: Label of tags made from detected movements, still to be named by a person.
DETECTED_LABEL = 'movement'
HISTORY_LIMIT = 500
#: A recognizer's answer below its confidence threshold: no label to accept.
UNKNOWN = 'unknown'


class TagEditError(ValueError):
    """An operation that breaks a rule; the message says which."""


class StaleRevision(TagEditError):
    """The operation was made for an older state of the tags (another tab or a concurrent request)."""


class MergeConflict(TagEditError):
    """Two editors changed the same tags (or made tags that overlap): no merge can keep both."""


def check_label(label: object) -> str:
    """The label typed in the page, trimmed, checked by the tag files' own rule (:func:`tags.label_problem`)."""
    text = label.strip() if isinstance(label, str) else label
    problem = label_problem(text)
    if problem:
        raise TagEditError(problem)
    return text  # type: ignore[return-value]


def _time(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TagEditError(f'{what} must be a number')
    v = float(value)
    if v != v or v in (float('inf'), float('-inf')):
        raise TagEditError(f'{what} must be finite')
    return v


class TagModel:
    """The tags being edited, with undo/redo; every method either changes the tags or raises :class:`TagEditError`."""

    def __init__(self, tags: Iterable[Tag], start_s: float, end_s: float) -> None:
        self.start_s, self.end_s = float(start_s), float(end_s)
        self.tags: tuple[Tag, ...] = self._sorted(replace(t, line=0) for t in tags)
        self.rev = 0
        self._undo: list[tuple[Tag, ...]] = []
        self._redo: list[tuple[Tag, ...]] = []

    # -- helpers ------------------------------------------------------------------------------------
    @staticmethod
    def _sorted(tags: Iterable[Tag]) -> tuple[Tag, ...]:
        return tuple(sorted(tags, key=lambda t: (t.start_s, t.end_s)))

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def _commit(self, tags: Iterable[Tag]) -> None:
        self._undo.append(self.tags)
        del self._undo[:-HISTORY_LIMIT]
        self._redo.clear()
        self.tags = self._sorted(tags)
        self.rev += 1

    def _indices(self, indices: object, at_least: int = 1) -> list[int]:
        if not isinstance(indices, (list, tuple)) or not all(isinstance(i, int) and not isinstance(i, bool)
                                                             for i in indices):
            raise TagEditError('indices must be a list of tag numbers')
        out = sorted(set(indices))
        if len(out) < at_least:
            raise TagEditError(f'select at least {at_least} tag{"s" if at_least > 1 else ""}')
        for i in out:
            if not 0 <= i < len(self.tags):
                raise TagEditError(f'no tag {i} (there are {len(self.tags)})')
        return out

    def _one(self, index: object) -> int:
        """One tag number (or a list of exactly one): split and re-time act on a single tag."""
        idx = self._indices([index] if isinstance(index, int) else index)
        if len(idx) != 1:
            raise TagEditError(f'select exactly one tag ({len(idx)} selected)')
        return idx[0]

    def _check_span(self, start: float, end: float) -> None:
        tol = TIME_TOLERANCE_S
        if end - start < MIN_TAG_S - tol:
            raise TagEditError(f'a tag lasts at least {MIN_TAG_S:g} s ({end - start:.3f} s asked)')
        if start < self.start_s - tol or end > self.end_s + tol:
            raise TagEditError(f'{start - self.start_s:.3f}-{end - self.start_s:.3f} s lies outside the recording '
                               f'(0-{self.end_s - self.start_s:.3f} s)')

    def _check_free(self, start: float, end: float, ignore: Sequence[int] = ()) -> None:
        for i, t in enumerate(self.tags):
            if i in ignore:
                continue
            if start < t.end_s - TIME_TOLERANCE_S and t.start_s < end - TIME_TOLERANCE_S:
                raise TagEditError(f'overlaps tag {i} ({t.label!r}, {t.start_s - self.start_s:.2f}-'
                                   f'{t.end_s - self.start_s:.2f} s)')

    # -- operations ---------------------------------------------------------------------------------
    def delete(self, indices: object) -> None:
        gone = set(self._indices(indices))
        self._commit(t for i, t in enumerate(self.tags) if i not in gone)

    def merge(self, indices: object) -> None:
        idx = self._indices(indices, at_least=2)
        chosen = [self.tags[i] for i in idx]
        start, end = min(t.start_s for t in chosen), max(t.end_s for t in chosen)
        for i, t in enumerate(self.tags):
            if i not in idx and start < t.end_s - TIME_TOLERANCE_S and t.start_s < end - TIME_TOLERANCE_S:
                raise TagEditError(f'tag {i} ({t.label!r}) lies between the selected tags; select it too')
        labels = [t.label for t in chosen]
        named = [lab for lab in labels if lab != DETECTED_LABEL]
        label = named[0] if named else labels[0]
        merged = Tag(label, start, end, source='merged')
        self._commit([t for i, t in enumerate(self.tags) if i not in idx] + [merged])

    def split(self, index: object, at: object) -> None:
        i = self._one(index)
        t = self.tags[i]
        at_s = _time(at, 'split time')
        if at_s - t.start_s < MIN_TAG_S - TIME_TOLERANCE_S or t.end_s - at_s < MIN_TAG_S - TIME_TOLERANCE_S:
            raise TagEditError(f'split at {at_s - self.start_s:.3f} s must leave at least {MIN_TAG_S:g} s on '
                               'each side of the tag')
        rest = [x for k, x in enumerate(self.tags) if k != i]
        self._commit([*rest, replace(t, end_s=at_s), replace(t, start_s=at_s)])

    def create(self, start: object, end: object, label: object = DETECTED_LABEL, source: str = 'tag_editor') -> int:
        a, b = _time(start, 'start'), _time(end, 'end')
        if b < a:
            a, b = b, a
        self._check_span(a, b)
        self._check_free(a, b)
        new = Tag(check_label(label), a, b, source=source)
        self._commit([*self.tags, new])
        return self.tags.index(new)

    def retime(self, index: object, start: object = None, end: object = None) -> None:
        i = self._one(index)
        t = self.tags[i]
        a = t.start_s if start is None else _time(start, 'start')
        b = t.end_s if end is None else _time(end, 'end')
        if b < a:
            raise TagEditError('the end would come before the start')
        self._check_span(a, b)
        self._check_free(a, b, ignore=[i])
        self._commit([x for k, x in enumerate(self.tags) if k != i] + [replace(t, start_s=a, end_s=b)])

    def rename(self, indices: object, label: object) -> None:
        idx = set(self._indices(indices))
        text = check_label(label)
        self._commit(replace(t, label=text) if i in idx else t for i, t in enumerate(self.tags))

    def accept(self, indices: object = None, min_confidence: object = None) -> int:
        """Suggested labels become labels: of the tags at ``indices``, or of every tag whose suggestion has at
        least ``min_confidence``; only tags still labelled ``movement`` (a person's label stays). Returns how many."""
        if indices is None:
            c = _time(min_confidence, 'confidence')
            if not 0.0 <= c <= 1.0:
                raise TagEditError('confidence must be in [0, 1]')
            chosen = {i for i, t in enumerate(self.tags) if t.suggested and t.confidence >= c}
        else:
            chosen = set(self._indices(indices))
        take = {i for i in chosen if self.tags[i].label == DETECTED_LABEL and self.tags[i].suggested
                and self.tags[i].suggested != UNKNOWN}
        if not take:
            raise TagEditError('no selected tag has a suggestion to accept (a named tag keeps its label)')
        self._commit(replace(t, label=check_label(t.suggested)) if i in take else t for i, t in enumerate(self.tags))
        return len(take)

    def replace_all(self, tags: Iterable[Tag]) -> None:
        """Put a whole new set in place (e.g. the detected movements), as one undoable step."""
        self._commit(tags)

    def undo(self) -> None:
        if not self._undo:
            raise TagEditError('nothing to undo')
        self._redo.append(self.tags)
        self.tags = self._undo.pop()
        self.rev += 1

    def redo(self) -> None:
        if not self._redo:
            raise TagEditError('nothing to redo')
        self._undo.append(self.tags)
        self.tags = self._redo.pop()
        self.rev += 1

    def apply(self, op: dict) -> None:
        """One operation as the page sends it: ``{"op": NAME, "rev": N, ...}`` (see the server's API)."""
        if not isinstance(op, dict):
            raise TagEditError('an operation is a JSON object')
        if 'rev' in op and op['rev'] != self.rev:
            raise StaleRevision(f'the tags changed meanwhile (revision {self.rev}, the page had {op["rev"]}); '
                                'reload to see them')
        name = op.get('op')
        if name == 'delete':
            self.delete(op.get('indices'))
        elif name == 'merge':
            self.merge(op.get('indices'))
        elif name == 'split':
            self.split(op.get('index'), op.get('at'))
        elif name == 'create':
            self.create(op.get('start'), op.get('end'), op.get('label', DETECTED_LABEL))
        elif name == 'retime':
            self.retime(op.get('index'), op.get('start'), op.get('end'))
        elif name == 'rename':
            self.rename(op.get('indices'), op.get('label'))
        elif name == 'accept':
            self.accept(op.get('indices'))
        elif name == 'accept_above':
            self.accept(min_confidence=op.get('confidence'))
        elif name == 'undo':
            self.undo()
        elif name == 'redo':
            self.redo()
        else:
            raise TagEditError(f'unknown operation {name!r}')


def _key(tag: Tag) -> tuple[str, str, str, str]:
    """A tag as its file writes it (times to the microsecond), so a tag read back equals the tag written."""
    return tag.label, f'{tag.start_s:.6f}', f'{tag.end_s:.6f}', tag.source


def _overlap(a: Tag, b: Tag) -> bool:
    return a.start_s < b.end_s - TIME_TOLERANCE_S and b.start_s < a.end_s - TIME_TOLERANCE_S


def _describe(tags: Iterable[Tag], t0: float) -> str:
    return ', '.join(f'{t.label!r} {t.start_s - t0:.2f}-{t.end_s - t0:.2f} s' for t in tags)


def merge_tags(base: Sequence[Tag], ours: Sequence[Tag], theirs: Sequence[Tag], t0: float = 0.0) -> list[Tag]:
    """Three-way merge of two editors' tags: our changes since ``base`` applied on top of ``theirs``.

    A change is a tag removed or added (a rename or re-time removes the old tag and adds the new one).
    The merge keeps both sides' changes when they do not touch; it raises :class:`MergeConflict` when a tag we
    changed or deleted was also changed or deleted by the other editor, or when tags added on the two sides
    overlap. So nothing is ever lost silently: either both sets of edits survive or the caller is told.
    ``t0`` only makes the message's times relative (bag seconds).
    """
    tag_of = {_key(t): t for t in (*base, *theirs, *ours)}
    base_c, ours_c, theirs_c = Counter(map(_key, base)), Counter(map(_key, ours)), Counter(map(_key, theirs))
    removed, added = base_c - ours_c, ours_c - base_c
    their_added = theirs_c - base_c
    gone = removed - theirs_c  # tags we changed or deleted that the other editor changed or deleted too
    if gone:
        raise MergeConflict('the other editor also changed or deleted ' + _describe((tag_of[k] for k in gone), t0))
    shared = added & their_added  # the same new tag on both sides (e.g. both took the detections): keep one
    ours_new = [tag_of[k] for k in (added - shared).elements()]
    theirs_new = [tag_of[k] for k in (their_added - shared).elements()]
    clashes = [(a, b) for a in ours_new for b in theirs_new if _overlap(a, b)]
    if clashes:
        a, b = clashes[0]
        raise MergeConflict(f'your tag {_describe([a], t0)} overlaps {_describe([b], t0)} of the other editor'
                            + (f' (and {len(clashes) - 1} more)' if len(clashes) > 1 else ''))
    result = theirs_c - removed + (added - shared)
    return sorted((tag_of[k] for k in result.elements()), key=lambda t: (t.start_s, t.end_s))
