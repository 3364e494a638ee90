"""Fuzzed tag files (XML and CSV) and tag writes with any label.

Property: a :class:`TagError` naming the file, or tags that pass the one label rule and have finite,
ordered times; writing either refuses (leaving no file) or reads back the same tags from both formats.
"""

import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from hypothesis import given
from hypothesis import strategies as st

from movement_common.outputs import OutputError
from movement_common.tags import Tag, TagError, label_problem, parse_tags_csv, parse_tags_xml, read_tags, write_tags

WORK = Path(tempfile.mkdtemp(prefix='movrec-fuzz-tags.'))

LABELS = st.one_of(st.text(max_size=20), st.sampled_from(['=1+1', '+x', '-x', '@x', "'=x", ' a', 'a\r', 'a\u2028',
                                                          'a\u0085', 'GShape', 'a/b', '\t=x', '<&>"\'']))
TIMES = st.one_of(st.floats(), st.sampled_from(['1', '1e308', '-0', 'nan', '', ' 2 ', '1e400', 'x', '0x1']))


def _valid(tags) -> None:
    for tag in tags:
        assert label_problem(tag.label) is None
        assert tag.start_s <= tag.end_s and abs(tag.start_s) < float('inf') and abs(tag.end_s) < float('inf')


@st.composite
def xml_docs(draw) -> str:
    if draw(st.integers(0, 7)) == 0:
        return draw(st.text(max_size=200))
    parts = [draw(st.sampled_from(['<?xml version="1.0" encoding="utf-8"?>', '', '<!DOCTYPE x [<!ENTITY a "b">]>']))]
    parts.append(draw(st.sampled_from(['<tags version="1" time_base="sensor_time_s">', '<tags>', '<tag>',
                                       '<tags time_base="ros">', '<x:tags xmlns:x="u">'])))
    for _ in range(draw(st.integers(0, 4))):
        attrs = {'label': draw(LABELS), 'start': str(draw(TIMES)), 'end': str(draw(TIMES))}
        if draw(st.booleans()):
            attrs['source'] = draw(st.text(max_size=10))
        keys = draw(st.lists(st.sampled_from(sorted(attrs)), unique=True))
        inner = draw(st.sampled_from(['/>', '></tag>', '><tag/></tag>', '>text</tag>', '>&a;</tag>']))
        parts.append('<tag ' + ' '.join(f'{k}={quoteattr(attrs[k])}' for k in keys) + inner)
    parts.append(draw(st.sampled_from(['</tags>', '', '</tags></tags>', '</x:tags>'])))
    return '\n'.join(parts)


@given(xml_docs())
def test_xml_tag_files(text):
    try:
        tags = parse_tags_xml(text, 'fuzz.xml')
    except TagError as exc:
        assert str(exc).startswith('fuzz.xml')
    else:
        _valid(tags)


@st.composite
def csv_docs(draw) -> str:
    if draw(st.integers(0, 7)) == 0:
        return draw(st.text(max_size=200))
    header = draw(st.sampled_from(['label,start,end,source', 'label,start,end', 'Label, Start, End', 'a,b,c', '']))
    rows = []
    for _ in range(draw(st.integers(0, 5))):
        cells = [draw(LABELS), str(draw(TIMES)), str(draw(TIMES)), draw(st.text(max_size=6))][:draw(st.integers(0, 5))]
        rows.append(','.join(('"' + c.replace('"', '""') + '"') if draw(st.booleans()) else c for c in cells))
    end = draw(st.sampled_from(['\n', '\r\n', '\r']))
    return header + end + end.join(rows) + end


@given(csv_docs())
def test_csv_tag_files(text):
    try:
        tags = parse_tags_csv(text, 'fuzz.csv')
    except TagError as exc:
        assert str(exc).startswith('fuzz.csv')
    else:
        _valid(tags)


@given(st.lists(st.tuples(LABELS, st.floats(-1e9, 2e9, allow_nan=False), st.floats(0, 100), st.text(max_size=8)),
                max_size=4))
def test_writes_round_trip_or_refuse(rows):
    tags = [Tag(label, start, start + length, source) for label, start, length, source in rows]
    for name in ('tags.xml', 'tags.csv'):
        path = WORK / name
        path.unlink(missing_ok=True)
        try:
            write_tags(path, tags)
        except (TagError, OutputError):
            assert not path.exists()
            assert any(label_problem(t.label) or label_problem(t.source, 'source', 1024) for t in tags)
            continue
        back = read_tags(path)
        assert [(t.label, t.source) for t in back] == [(t.label, t.source) for t in tags]
        assert all(abs(a.start_s - b.start_s) <= 1e-6 * max(1.0, abs(b.start_s)) for a, b in zip(back, tags))
    assert [p.name for p in WORK.iterdir() if p.name.startswith('.')] == []


@given(st.binary(max_size=300), st.sampled_from(['t.xml', 't.csv', 't.XML', 't.txt']))
def test_tag_files_of_any_bytes(data, name):
    path = WORK / name
    path.write_bytes(data)
    try:
        tags = read_tags(path)
    except TagError as exc:
        assert str(path) in str(exc)
    else:
        _valid(tags)
