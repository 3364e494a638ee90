"""Movement tags in the spirit of the thesis's Autotag export (chapter II): one label per movement, start and end.

A :class:`Tag` marks one movement: its label and the start and end of the
movement. **Time base:** seconds of sensor time, the clock of the skeleton
messages' ``header.stamp`` (ROS time, seconds since the Unix epoch), which is
also the bag's message timestamp in the bags this project writes. So a tag
can be compared with a frame by ``tag.start_s <= stamp_ns * 1e-9 <= tag.end_s``
without knowing where the bag starts. Times are written with six decimals (µs);
read back as floats they are exact to about 0.25 µs (float64 near 1.4e9 s), so
compare with a tolerance such as :data:`TIME_TOLERANCE_S`.

Two file formats, same content:

XML (Autotag-like export)::

    <?xml version="1.0" encoding="utf-8"?>
    <tags version="1" time_base="sensor_time_s">
      <tag label="GShape" start="1372636803.466667" end="1372636809.100000" source="lasa:GShape:4"/>
    </tags>

CSV::

    label,start,end,source
    GShape,1372636803.466667,1372636809.100000,lasa:GShape:4

``source`` is optional (where the movement came from, for traceability).

A tag may also carry a **suggestion**: a label a recognizer proposed (``suggested``) with its
confidence in [0, 1] (``confidence``), as ``movrec autotag --model`` writes them. A suggestion is
never the tag's label: the label stays what a person (or the generator) gave, ``movement`` for a
movement nobody has named yet, until a person accepts the suggestion in the tag editor. In XML
they are the attributes ``suggested`` and ``confidence``; in CSV the columns
``suggested,confidence`` after ``source``, written only when some tag has a suggestion.
Files are written through :mod:`movement_common.outputs` (checked path,
temporary file, rename). Every parse error raises :class:`TagError` naming
the file and line.

Labels are checked the same way in both formats, on reading and on writing
(:func:`check_label`): non-empty, at most :data:`MAX_LABEL` characters, no
control or line-separator characters (CR, LF, U+0085, U+2028, U+2029, ...),
no leading or trailing white space. In the CSV, a text cell that a spreadsheet
would run as a formula (starting with ``=``, ``+``, ``-``, ``@``, tab or CR) is
written with a leading ``'`` and read back without it.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import math
import os
import unicodedata
import xml.parsers.expat
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .inputs import MAX_SPAN_S, LineTooLong, bounded_lines, read_text_as
from .outputs import csv_cell_value, csv_safe_cell, open_lock, write_text, write_together

#: Tolerance of tag-time comparisons (float64 resolution of epoch seconds is ~0.25 µs).
TIME_TOLERANCE_S = 1e-6
TIME_BASE = 'sensor_time_s'
CSV_HEADER = ('label', 'start', 'end', 'source')
CSV_SUGGESTION = ('suggested', 'confidence')
#: Longest label (characters): a letter's or a gesture's name, not a paragraph.
MAX_LABEL = 64
MAX_SOURCE = 1024
#: Longest line of a CSV tag file (label, source, suggestion and numbers: a few kB at most).
MAX_TAG_LINE = 64 << 10
#: Largest tag file read (a tag per second for a year is ~2 GB; a day of tags is ~5 MB).
MAX_TAG_FILE_BYTES = 64 << 20
#: Unicode categories refused in labels and sources: controls, format characters, line and paragraph
#: separators, unassigned and private-use code points, lone surrogates.
_BAD_CATEGORIES = {'Cc', 'Cf', 'Zl', 'Zp', 'Cs', 'Co', 'Cn'}


#: Ground-truth label prefix of a movement that is not a letter: ``_other:wave`` (house scenes, real
#: recordings' annotated actions).
OTHER_PREFIX = '_other:'


def is_letter_label(label: str) -> bool:
    """False for the ground truth of a non-letter movement (label ``_other:<kind>``)."""
    return not label.startswith(OTHER_PREFIX)


class TagError(ValueError):
    """An unusable tag file or tag; the message names the file and line."""


@dataclass(frozen=True)
class Tag:
    """One movement: ``label`` from ``start_s`` to ``end_s`` (sensor-time seconds, see the module docstring)."""

    label: str
    start_s: float
    end_s: float
    source: str = ''
    #: A recognizer's suggested label ('' = none) and its confidence: never the label itself.
    suggested: str = ''
    confidence: float = 0.0
    #: Line of the tag file it was read from (0 when not read from a file); not part of equality.
    line: int = field(default=0, compare=False, repr=False)

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def contains(self, t_s: float, tolerance: float = TIME_TOLERANCE_S) -> bool:
        """Whether sensor time ``t_s`` lies within the tag (inclusive, with a tolerance)."""
        return self.start_s - tolerance <= t_s <= self.end_s + tolerance


def label_problem(label: object, what: str = 'label', limit: int = MAX_LABEL) -> str | None:
    """Why ``label`` is not a usable label (or source text), or None: the one rule of XML, CSV and the editor."""
    if not isinstance(label, str):
        return f'{what} must be text'
    if not label:
        return f'empty {what}' if what == 'label' else None
    if what == 'label' and not label.strip():
        return 'empty label'
    if len(label) > limit:
        return f'{what} longer than {limit} characters'
    bad = next((c for c in label if unicodedata.category(c) in _BAD_CATEGORIES), None)
    if bad is not None:
        return f'{what} {label[:40]!r} contains the control or separator character U+{ord(bad):04X}'
    if label != label.strip():
        return f'{what} {label[:40]!r} has leading or trailing white space'
    return None


def check_label(label: object, where: str = 'label') -> str:
    """Return ``label`` or raise :class:`TagError` saying what is wrong with it."""
    problem = label_problem(label)
    if problem:
        raise TagError(f'{where}: {problem}')
    return label  # type: ignore[return-value]


def check_tag(tag: Tag, where: str) -> Tag:
    """Return ``tag`` or raise :class:`TagError` prefixed with ``where`` (file:line)."""
    problem = (label_problem(tag.label) or label_problem(tag.source, 'source', MAX_SOURCE)
               or (label_problem(tag.suggested, 'suggestion') if tag.suggested else None))
    if problem:
        raise TagError(f'{where}: {problem}')
    if not (math.isfinite(tag.start_s) and math.isfinite(tag.end_s)):
        raise TagError(f'{where}: start and end must be finite numbers')
    if tag.end_s < tag.start_s:
        raise TagError(f'{where}: end {tag.end_s:.9f} is before start {tag.start_s:.9f}')
    if tag.end_s - tag.start_s > MAX_SPAN_S:
        raise TagError(f'{where}: the tag lasts {tag.end_s - tag.start_s:.0f} s, more than any recording '
                       f'({MAX_SPAN_S:.0f} s)')
    if tag.suggested and not (math.isfinite(tag.confidence) and 0.0 <= tag.confidence <= 1.0):
        raise TagError(f'{where}: suggestion confidence {tag.confidence} is not in [0, 1]')
    return tag


def _fmt(t: float) -> str:
    return f'{t:.6f}'


def tags_to_xml(tags: Iterable[Tag]) -> str:
    lines = ['<?xml version="1.0" encoding="utf-8"?>', f'<tags version="1" time_base="{TIME_BASE}">']
    for tag in tags:
        src = f' source={quoteattr(tag.source)}' if tag.source else ''
        if tag.suggested:
            src += f' suggested={quoteattr(tag.suggested)} confidence="{tag.confidence:.4f}"'
        lines.append(f'  <tag label={quoteattr(tag.label)} start="{_fmt(tag.start_s)}" '
                     f'end="{_fmt(tag.end_s)}"{src}/>')
    lines.append('</tags>')
    return '\n'.join(lines) + '\n'


def tags_to_csv(tags: Iterable[Tag]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    tags = list(tags)
    suggest = any(tag.suggested for tag in tags)
    writer.writerow(CSV_HEADER + (CSV_SUGGESTION if suggest else ()))
    for tag in tags:
        extra = [tag.suggested, f'{tag.confidence:.4f}' if tag.suggested else ''] if suggest else []
        writer.writerow([csv_safe_cell(tag.label), _fmt(tag.start_s), _fmt(tag.end_s), csv_safe_cell(tag.source),
                         *(csv_safe_cell(c) for c in extra)])
    return buf.getvalue()


def tags_text(path: str | os.PathLike, tags: Sequence[Tag]) -> str:
    """The text of a tag file of ``tags`` (format from the suffix, ``.xml`` or ``.csv``), every tag checked first."""
    path = Path(path)
    for k, tag in enumerate(tags, start=1):
        check_tag(tag, f'tag {k}')
    if path.suffix.lower() == '.xml':
        return tags_to_xml(tags)
    if path.suffix.lower() == '.csv':
        return tags_to_csv(tags)
    raise TagError(f'{path}: unknown tag file type (use .xml or .csv)')


def write_tags(path: str | os.PathLike, tags: Sequence[Tag]) -> Path:
    """Write tags atomically; the format follows the suffix (``.xml`` or ``.csv``)."""
    write_text(path, tags_text(path, tags), what='tag file')
    return Path(path)


def write_tag_files(paths: Sequence[str | os.PathLike], tags: Sequence[Tag]) -> list[Path]:
    """The same tags into several tag files (``tags.xml`` and its twin ``tags.csv``) as one change: if any of them
    cannot be written (a full disk), none is replaced, so the twins never disagree."""
    texts = [(p, tags_text(p, tags).encode('utf-8')) for p in paths]
    return write_together(texts, 'tag file')


def _number(text: str | None, what: str, where: str) -> float:
    if text is None or not text.strip():
        raise TagError(f'{where}: missing {what}')
    try:
        value = float(text)
    except ValueError:
        raise TagError(f'{where}: {what} {text.strip()!r} is not a number') from None
    if not math.isfinite(value):
        raise TagError(f'{where}: {what} {text.strip()!r} is not finite')
    return value


def parse_tags_xml(text: str, name: str = '<string>') -> list[Tag]:
    """Parse the XML format (expat, no DTDs or entities); errors name ``name`` and the line."""
    tags: list[Tag] = []
    depth = 0
    saw_root = False
    parser = xml.parsers.expat.ParserCreate()

    def where() -> str:
        return f'{name}:{parser.CurrentLineNumber}'

    def start(tag: str, attrs: dict[str, str]) -> None:
        nonlocal depth, saw_root
        depth += 1
        if depth == 1:
            if tag != 'tags':
                raise TagError(f'{where()}: root element is <{tag}>, expected <tags>')
            base = attrs.get('time_base', TIME_BASE)
            if base != TIME_BASE:
                raise TagError(f'{where()}: time_base {base!r} is not supported (expected {TIME_BASE!r})')
            saw_root = True
        elif depth == 2:
            if tag != 'tag':
                raise TagError(f'{where()}: unexpected element <{tag}> in <tags>, expected <tag>')
            label = attrs.get('label', '')
            suggested = attrs.get('suggested', '')
            conf = _number(attrs.get('confidence'), 'confidence', where()) if suggested else 0.0
            t = Tag(label, _number(attrs.get('start'), 'start', where()), _number(attrs.get('end'), 'end', where()),
                    attrs.get('source', ''), suggested, conf)
            tags.append(replace(check_tag(t, where()), line=parser.CurrentLineNumber))
        else:
            raise TagError(f'{where()}: unexpected element <{tag}> inside <tag>')

    def end(_tag: str) -> None:
        nonlocal depth
        depth -= 1

    def no_doctype(*_args: object) -> None:
        raise TagError(f'{where()}: DOCTYPE declarations are not allowed in tag files')

    def text_data(data: str) -> None:
        if data.strip() and depth >= 1:
            raise TagError(f'{where()}: unexpected text {data.strip()[:30]!r}')

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = no_doctype
    parser.CharacterDataHandler = text_data
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as exc:
        raise TagError(f'{name}:{exc.lineno}: not well-formed XML: {xml.parsers.expat.ErrorString(exc.code)}') from None
    if not saw_root:
        raise TagError(f'{name}:1: no <tags> element')
    return tags


def parse_tags_csv(text: str, name: str = '<string>') -> list[Tag]:
    """Parse the CSV format (header ``label,start,end[,source[,suggested,confidence]]``); errors name ``name``
    and the line."""
    reader = csv.reader(bounded_lines(io.StringIO(text, newline=''), MAX_TAG_LINE))
    tags: list[Tag] = []
    header: list[str] | None = None
    full = list(CSV_HEADER + CSV_SUGGESTION)
    try:
        for row in reader:
            lineno = reader.line_num
            if header is None:
                header = [c.strip().lower() for c in row]
                if header[:3] != full[:3] or header != full[:len(header)] or len(header) == 5:
                    raise TagError(f'{name}:1: expected a header "label,start,end,source" (then '
                                   f'"suggested,confidence"), got {",".join(row)[:200]!r}')
                continue
            if not row or all(not c.strip() for c in row):
                continue
            where = f'{name}:{lineno}'
            if not 3 <= len(row) <= len(header):
                raise TagError(f'{where}: {len(row)} columns, header has {len(header)}')
            suggested = csv_cell_value(row[4]) if len(row) > 4 else ''
            conf = _number(row[5] if len(row) > 5 else None, 'confidence', where) if suggested else 0.0
            t = Tag(csv_cell_value(row[0]), _number(row[1], 'start', where), _number(row[2], 'end', where),
                    csv_cell_value(row[3]) if len(row) > 3 else '', suggested, conf)
            tags.append(replace(check_tag(t, where), line=lineno))
    except csv.Error as exc:
        raise TagError(f'{name}:{reader.line_num}: not readable as CSV ({exc})') from None
    except LineTooLong as exc:
        raise TagError(f'{name}: {exc}') from None
    if header is None:
        raise TagError(f'{name}:1: empty file, expected a header "label,start,end,source"')
    return tags


def read_tags(path: str | os.PathLike) -> list[Tag]:
    """Read a tag file (``.xml`` or ``.csv``); raise :class:`TagError` naming the file and line."""
    path = Path(path)
    text = read_text_as(path, MAX_TAG_FILE_BYTES, TagError, 'a tag file', missing='tag file not found')
    suffix = path.suffix.lower()
    if suffix == '.xml':
        return parse_tags_xml(text, str(path))
    if suffix == '.csv':
        return parse_tags_csv(text, str(path))
    raise TagError(f'{path}: unknown tag file type (use .xml or .csv)')


def check_tags_within(tags: Sequence[Tag], start_s: float, end_s: float, name: str,
                      tolerance: float = TIME_TOLERANCE_S) -> None:
    """Raise :class:`TagError` for the first tag outside ``[start_s, end_s]`` (e.g. a bag's time range)."""
    for k, tag in enumerate(tags, start=1):
        if tag.start_s < start_s - tolerance or tag.end_s > end_s + tolerance:
            where = f'{name}:{tag.line}' if tag.line else name
            raise TagError(f'{where}: tag {k} ({tag.label!r}, {tag.start_s:.3f}-{tag.end_s:.3f} s) lies outside '
                           f'the bag\'s time range {start_s:.3f}-{end_s:.3f} s')


def tag_paths(tags: Path) -> tuple[Path, Path]:
    """The XML and CSV files a save writes: the named file and its sibling of the other format."""
    return tags.with_suffix('.xml'), tags.with_suffix('.csv')


def tag_lock_path(tags: Path) -> Path:
    """The lock file of a tag file pair (``.tags.xml.lock``), named after the XML file whichever twin is given:
    writers of x.xml and of x.csv exclude each other."""
    xml = tag_paths(Path(tags))[0]
    return xml.with_name(f'.{xml.name}.lock')


@contextlib.contextmanager
def tag_file_lock(tags: Path) -> Iterator[None]:
    """Exclusive inter-process lock around writing a tag file pair: the tag editor's saves and Autotag's merges
    never interleave. The lock file is opened by :func:`~movement_common.outputs.open_lock` (never through a
    link, never a FIFO); :class:`OSError` or :class:`~movement_common.outputs.OutputError` if it cannot be."""
    lock_path = tag_lock_path(tags)
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open_lock(lock_path) as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
