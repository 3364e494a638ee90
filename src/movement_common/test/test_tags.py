"""Autotag-style tag files: round trips, atomic writes and errors that name the file and line."""

from __future__ import annotations

import fcntl

import pytest

from movement_common.tags import (
    OTHER_PREFIX,
    Tag,
    TagError,
    check_tags_within,
    is_letter_label,
    parse_tags_csv,
    parse_tags_xml,
    read_tags,
    tag_file_lock,
    tag_lock_path,
    write_tags,
)

TAGS = [Tag('GShape', 1372636803.466667, 1372636809.1, 'lasa:GShape:4'),
        Tag('a & <b> "c"', 1372636810.0, 1372636812.25)]


@pytest.mark.parametrize('suffix', ['.xml', '.csv'])
def test_round_trip(tmp_path, suffix):
    path = write_tags(tmp_path / f'tags{suffix}', TAGS)
    back = read_tags(path)
    assert [t.label for t in back] == [t.label for t in TAGS]
    assert [t.source for t in back] == [t.source for t in TAGS]
    for a, b in zip(back, TAGS, strict=True):
        assert abs(a.start_s - b.start_s) < 1e-6 and abs(a.end_s - b.end_s) < 1e-6
    assert [t.line for t in back] == ([3, 4] if suffix == '.xml' else [2, 3])
    assert sorted(p.name for p in tmp_path.iterdir()) == [f'tags{suffix}']  # no temporary file left


def test_xml_shape_is_autotag_like(tmp_path):
    text = (write_tags(tmp_path / 't.xml', TAGS[:1])).read_text()
    assert '<tags version="1" time_base="sensor_time_s">' in text
    assert '<tag label="GShape" start="1372636803.466667" end="1372636809.100000" source="lasa:GShape:4"/>' in text


@pytest.mark.parametrize(('text', 'message'), [
    ('<tags>\n  <tag label="A" start="1" end="2">\n</tags>\n', r'f\.xml:3: not well-formed XML'),
    ('<tags>\n<tag label="A" start="1"/>\n</tags>', r'f\.xml:2: missing end'),
    ('<tags>\n<tag label="A" start="x" end="2"/>\n</tags>', r"f\.xml:2: start 'x' is not a number"),
    ('<tags>\n\n<tag label="A" start="3" end="2"/>\n</tags>', r'f\.xml:3: end 2\.000000000 is before start'),
    ('<tags>\n<tag label="" start="1" end="2"/>\n</tags>', r'f\.xml:2: empty label'),
    ('<tags>\n<tag label="A" start="nan" end="2"/>\n</tags>', r"f\.xml:2: start 'nan' is not finite"),
    ('<movements/>', r'f\.xml:1: root element is <movements>'),
    ('<!DOCTYPE tags [<!ENTITY x "y">]>\n<tags/>', r'f\.xml:1: DOCTYPE declarations are not allowed'),
    ('', r'f\.xml:1: not well-formed XML'),
])
def test_xml_errors_name_file_and_line(text, message):
    with pytest.raises(TagError, match=message):
        parse_tags_xml(text, 'f.xml')


@pytest.mark.parametrize(('text', 'message'), [
    ('name,from,to\n', r'f\.csv:1: expected a header "label,start,end,source"'),
    ('', r'f\.csv:1: empty file'),
    ('label,start,end\nA,1,2\nB,x,3\n', r"f\.csv:3: start 'x' is not a number"),
    ('label,start,end,source\nA,1\n', r'f\.csv:2: 2 columns, header has 4'),
    ('label,start,end\nA,5,4\n', r'f\.csv:2: end .* is before start'),
])
def test_csv_errors_name_file_and_line(text, message):
    with pytest.raises(TagError, match=message):
        parse_tags_csv(text, 'f.csv')


def test_read_errors(tmp_path):
    with pytest.raises(TagError, match=r'nope\.xml: tag file not found'):
        read_tags(tmp_path / 'nope.xml')
    (tmp_path / 't.txt').write_text('x')
    with pytest.raises(TagError, match=r't\.txt: unknown tag file type'):
        read_tags(tmp_path / 't.txt')


def test_tags_outside_a_time_range_name_the_line(tmp_path):
    path = write_tags(tmp_path / 'tags.xml', TAGS)
    tags = read_tags(path)
    check_tags_within(tags, 1372636803.0, 1372636813.0, str(path))
    with pytest.raises(TagError, match=r"tags\.xml:4: tag 2 \('a & <b> \"c\"', .*\) lies outside the bag's time range"):
        check_tags_within(tags, 1372636803.0, 1372636811.0, str(path))


def test_contains_uses_a_tolerance():
    tag = Tag('A', 10.0, 12.0)
    assert tag.contains(10.0) and tag.contains(12.0 + 5e-7) and not tag.contains(12.01)
    assert tag.duration_s == pytest.approx(2.0)


def test_suggestions_round_trip_apart_from_the_label(tmp_path):
    from movement_common.tags import Tag as T

    tags = [T('movement', 1.0, 2.0, 'autotag:/skeleton:1', 'GShape', 0.9871),
            T('Angle', 3.0, 4.0, 'tag_editor', 'Sine', 0.5), T('wave', 5.0, 6.0, 'person')]
    for name in ('t.xml', 't.csv'):
        write_tags(tmp_path / name, tags)
        back = read_tags(tmp_path / name)
        assert [(t.label, t.suggested, t.confidence) for t in back] == [
            ('movement', 'GShape', 0.9871), ('Angle', 'Sine', 0.5), ('wave', '', 0.0)]
    assert (tmp_path / 't.csv').read_text().splitlines()[0] == 'label,start,end,source,suggested,confidence'
    write_tags(tmp_path / 'plain.csv', tags[2:])  # without suggestions: the four columns of before
    assert (tmp_path / 'plain.csv').read_text().splitlines()[0] == 'label,start,end,source'
    with pytest.raises(TagError, match='confidence'):
        write_tags(tmp_path / 'bad.xml', [T('movement', 1.0, 2.0, '', 'A', 1.5)])
    (tmp_path / 'five.csv').write_text('label,start,end,source,suggested\nA,1,2,,B\n')
    with pytest.raises(TagError, match='header'):
        read_tags(tmp_path / 'five.csv')


def test_is_letter_label_tells_non_letter_ground_truth_apart():
    assert is_letter_label('Angle') and is_letter_label('other')
    assert not is_letter_label(f'{OTHER_PREFIX}wave') and not is_letter_label('_other:novel_star')


def test_one_lock_for_a_tag_file_pair_whichever_twin_is_named(tmp_path):
    assert tag_lock_path(tmp_path / 'tags.csv') == tag_lock_path(tmp_path / 'tags.xml') == tmp_path / '.tags.xml.lock'
    with tag_file_lock(tmp_path / 'sub' / 'tags.csv'):
        with open(tmp_path / 'sub' / '.tags.xml.lock', 'rb') as other, pytest.raises(BlockingIOError):
            fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)  # what the other writer meets meanwhile
    with open(tmp_path / 'sub' / '.tags.xml.lock', 'rb') as other:
        fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released afterwards
