"""Tag operations of the tag editor: combine, split boundaries, overlap rules, re-timing, labels, undo/redo."""

import pytest

from movement_common.tags import Tag
from movrec.tagging.editor.model import MIN_TAG_S, MergeConflict, StaleRevision, TagEditError, TagModel, merge_tags

T0 = 1_372_636_800.0


def model(*spans, labels=None):
    labels = labels or ['movement'] * len(spans)
    return TagModel([Tag(lab, T0 + a, T0 + b) for lab, (a, b) in zip(labels, spans)], T0, T0 + 100)


def spans(m):
    return [(round(t.start_s - T0, 6), round(t.end_s - T0, 6)) for t in m.tags]


def test_tags_are_kept_sorted_and_delete_removes_the_chosen_ones():
    m = model((20, 25), (1, 5), (10, 12))
    assert spans(m) == [(1, 5), (10, 12), (20, 25)]
    m.delete([0, 2])
    assert spans(m) == [(10, 12)]
    with pytest.raises(TagEditError, match='no tag 3'):
        m.delete([3])
    with pytest.raises(TagEditError, match='at least 1'):
        m.delete([])


def test_merge_spans_first_start_to_last_end_and_prefers_a_real_label():
    m = model((1, 5), (6, 8), (10, 12), labels=['movement', 'GShape', 'movement'])
    m.merge([0, 1])
    assert spans(m) == [(1, 8), (10, 12)]
    assert m.tags[0].label == 'GShape' and m.tags[0].source == 'merged'
    with pytest.raises(TagEditError, match='at least 2'):
        m.merge([0])


def test_merge_refuses_an_unselected_tag_in_between():
    m = model((1, 5), (6, 8), (10, 12))
    with pytest.raises(TagEditError, match=r'tag 1 .* lies between'):
        m.merge([0, 2])
    assert spans(m) == [(1, 5), (6, 8), (10, 12)] and m.rev == 0
    m.merge([0, 1, 2])
    assert spans(m) == [(1, 12)]


def test_split_boundaries():
    m = model((1, 5))
    m.split(0, T0 + 3)
    assert spans(m) == [(1, 3), (3, 5)]
    for at in (1 + MIN_TAG_S / 2, 3 - MIN_TAG_S / 2, 0.5, 6):  # too near an edge, or outside the tag
        with pytest.raises(TagEditError, match='at least'):
            m.split(0, T0 + at)
    m.split(0, T0 + 1 + MIN_TAG_S)  # exactly the minimum on one side is allowed
    assert spans(m)[0] == (1, 1 + MIN_TAG_S)


def test_create_respects_overlap_rules_and_bounds():
    m = model((10, 20))
    with pytest.raises(TagEditError, match='overlaps tag 0'):
        m.create(T0 + 15, T0 + 25, 'a')
    with pytest.raises(TagEditError, match='overlaps tag 0'):
        m.create(T0 + 5, T0 + 30, 'a')  # containing it
    m.create(T0 + 20, T0 + 22, 'touching')  # touching is fine
    m.create(T0 + 9, T0 + 5, 'reversed')  # start and end given in either order
    assert spans(m) == [(5, 9), (10, 20), (20, 22)]
    with pytest.raises(TagEditError, match='outside the recording'):
        m.create(T0 + 95, T0 + 101, 'a')
    with pytest.raises(TagEditError, match='at least'):
        m.create(T0 + 50, T0 + 50.01, 'a')
    with pytest.raises(TagEditError, match='empty label'):
        m.create(T0 + 50, T0 + 51, '  ')
    with pytest.raises(TagEditError, match='number'):
        m.create('50', T0 + 51, 'a')


def test_retime_cannot_cross_a_neighbour_or_invert():
    m = model((1, 5), (6, 8))
    m.retime(0, end=T0 + 6)
    assert spans(m) == [(1, 6), (6, 8)]
    with pytest.raises(TagEditError, match='overlaps tag 1'):
        m.retime(0, end=T0 + 7)
    with pytest.raises(TagEditError, match='before the start'):
        m.retime(1, start=T0 + 9)
    m.retime(1, start=T0 + 7, end=T0 + 9)
    assert spans(m) == [(1, 6), (7, 9)]


def test_rename_checks_labels():
    m = model((1, 5), (6, 8))
    m.rename([0, 1], '  GShape ')
    assert [t.label for t in m.tags] == ['GShape', 'GShape']
    for bad in ('', 'a\nb', 'x' * 65, 3):
        with pytest.raises(TagEditError):
            m.rename([0], bad)


def test_undo_and_redo_walk_the_history_and_a_change_clears_redo():
    m = model((1, 5), (6, 8))
    m.delete([0])
    m.rename([0], 'A')
    m.undo()
    assert [t.label for t in m.tags] == ['movement'] and spans(m) == [(6, 8)]
    m.undo()
    assert spans(m) == [(1, 5), (6, 8)]
    with pytest.raises(TagEditError, match='nothing to undo'):
        m.undo()
    m.redo()
    assert spans(m) == [(6, 8)]
    m.create(T0 + 1, T0 + 2, 'B')
    assert not m.can_redo
    with pytest.raises(TagEditError, match='nothing to redo'):
        m.redo()


def test_apply_refuses_a_stale_revision_and_unknown_operations():
    m = model((1, 5))
    m.apply({'op': 'rename', 'rev': 0, 'indices': [0], 'label': 'A'})
    assert m.rev == 1
    with pytest.raises(StaleRevision):
        m.apply({'op': 'delete', 'rev': 0, 'indices': [0]})
    with pytest.raises(TagEditError, match='unknown operation'):
        m.apply({'op': 'format_disk'})
    assert len(m.tags) == 1


def test_overlapping_tags_of_a_loaded_file_are_kept():
    m = model((1, 5), (4, 8))
    assert spans(m) == [(1, 5), (4, 8)]
    m.rename([1], 'B')  # operations that do not move them still work
    with pytest.raises(TagEditError, match='overlaps'):
        m.retime(1, end=T0 + 9)


# --- merging two editors' saves (issue 13 item 5) ---------------------------------------------------------

def _tags(*items):
    return [Tag(lab, T0 + a, T0 + b) for lab, a, b in items]


BASE = _tags(('m', 1, 2), ('m', 3, 4), ('m', 5, 6))


def test_edits_of_different_tags_merge_and_keep_both():
    ours = _tags(('m', 1, 2), ('ours', 3, 4), ('m', 5, 6))            # renamed tag 1
    theirs = _tags(('theirs', 1, 2), ('m', 3, 4), ('m', 5, 6))        # renamed tag 0
    assert [t.label for t in merge_tags(BASE, ours, theirs)] == ['theirs', 'ours', 'm']
    # deletes, creations and re-times of different tags too
    ours = _tags(('m', 1, 2), ('m', 3, 4.5), ('m', 5, 6), ('new', 8, 9))
    theirs = _tags(('m', 3, 4), ('m', 5, 6))
    assert [(t.label, t.start_s - T0, t.end_s - T0) for t in merge_tags(BASE, ours, theirs)] == [
        ('m', 3, 4.5), ('m', 5, 6), ('new', 8, 9)]
    # the same new tag on both sides is kept once; nothing changed on our side gives theirs
    assert merge_tags([], BASE, BASE) == BASE
    assert merge_tags(BASE, BASE, theirs) == theirs


RENAMED_1 = _tags(('m', 1, 2), ('ours', 3, 4), ('m', 5, 6))


@pytest.mark.parametrize('ours,theirs,why', [
    (RENAMED_1, _tags(('m', 1, 2), ('theirs', 3, 4), ('m', 5, 6)), 'also changed'),
    (_tags(('m', 1, 2), ('m', 5, 6)), _tags(('m', 1, 2), ('theirs', 3, 4), ('m', 5, 6)), 'also changed'),
    (RENAMED_1, _tags(('m', 1, 2), ('m', 5, 6)), 'deleted'),
    ([*BASE, *_tags(('a', 7, 9))], [*BASE, *_tags(('b', 8, 10))], 'overlaps'),
])
def test_edits_that_touch_the_same_tags_are_a_conflict(ours, theirs, why):
    with pytest.raises(MergeConflict, match=why):
        merge_tags(BASE, ours, theirs, T0)


def test_a_file_written_again_compares_equal_to_the_microsecond():
    ours = _tags(('m', 1, 2), ('ours', 3, 4), ('m', 5, 6))
    theirs = [Tag(t.label, float(f'{t.start_s:.6f}'), float(f'{t.end_s:.6f}')) for t in BASE]
    assert [t.label for t in merge_tags(BASE, ours, theirs)] == ['m', 'ours', 'm']


def test_split_and_retime_of_several_tags_are_refused_cleanly():
    # found by the long fuzz run: {"op": "split", "index": [0, 1]} was a 500 (ValueError)
    m = model((1, 5), (10, 12))
    for op in ({'op': 'split', 'index': [0, 1], 'at': T0 + 2}, {'op': 'retime', 'index': [0, 1], 'end': T0 + 6}):
        with pytest.raises(TagEditError, match='exactly one tag'):
            m.apply(op)
    assert m.rev == 0


def test_suggestions_are_accepted_only_on_tags_nobody_named():
    from movement_common.tags import Tag as T
    from movrec.tagging.editor.model import TagEditError as E
    from movrec.tagging.editor.model import TagModel as M

    tags = [T('movement', 1, 2, 'autotag', 'GShape', 0.95), T('Angle', 3, 4, 'person', 'Sine', 0.99),
            T('movement', 5, 6, 'autotag', 'Sine', 0.6), T('movement', 7, 8, 'autotag', 'unknown', 0.99),
            T('movement', 9, 10, 'autotag')]
    m = M(tags, 0, 20)
    assert m.accept(min_confidence=0.9) == 1
    assert [t.label for t in m.tags] == ['GShape', 'Angle', 'movement', 'movement', 'movement']
    with pytest.raises(E):
        m.accept([1, 3, 4])  # a person's label, an unknown, no suggestion: nothing to accept
    m.apply({'op': 'accept', 'indices': [2, 1], 'rev': m.rev})
    assert [t.label for t in m.tags] == ['GShape', 'Angle', 'Sine', 'movement', 'movement']
    m.undo()
    assert m.tags[2].label == 'movement' and m.tags[2].suggested == 'Sine'
    with pytest.raises(E):
        m.apply({'op': 'accept_above', 'confidence': 1.5})
