"""Other people's gesture logs as movements outside the vocabulary: the shapes the open set is judged on.

Why: the open-set threshold is chosen on shapes made here (:mod:`movement_synthesis.novel_shapes`, LASA classes
held out); it must be judged on shapes that real people drew, which this module reads. Nothing is bundled or fetched
here: the user points it at a copy of the logs (kept outside the repository, e.g. under ``~/.cache``).

Format: the **$1 unistroke gesture logs** (Wobbrock, Wilson and Li, UIST 2007: 10 people and a pilot, 16
gestures, slow / medium / fast, 10 each; a stylus on a Pocket PC), one XML file per gesture::

    <Gesture Name="star01" Subject="2" Speed="medium" Number="1" NumPts="103" ...>
      <Point X="75" Y="224" T="10564430" /> ...

X and Y are screen pixels (y down), T milliseconds. The same XML is written by the $N multistroke logs'
tools for single strokes, so any directory of such files (or a .zip of one) loads.

Each gesture becomes a :class:`~movement_common.trajectory.Sample` as a mid-air writer would give it:

- y flipped (up), the path scaled so its largest extent is ``size_m`` (a sensor sees a hand in metres; the
  recognizers are scale-free, the gate's extent test is not) and centred;
- the person's own timing (T), repeated stamps dropped, then sampled at ``rate_hz`` (a Kinect's 30 Hz) by
  linear interpolation, as :mod:`movement_synthesis.synth` samples a demonstration;
- label ``_novel:<gesture>`` (the gesture name without its number), source ``dollar1:<subject>/<speed>/<name>``.

``NEAR_VOCABULARY`` names the gestures that are nearly a LASA shape and may fairly pass (the issue's rule:
"a shape that is nearly a vocabulary shape, like a check mark and Khamesh, may pass"): they are counted
apart, never dropped.
"""

from __future__ import annotations

import re
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from movement_common.inputs import FileTooLarge, read_bytes_bounded
from movement_common.trajectory import Sample

from .errors import CommandError

#: $1 gestures nearly a LASA shape, and which: caret and v are LASA's Angle (upside down for v), a check mark
#: close to Khamesh, the left square bracket LASA's Sharpc.
NEAR_VOCABULARY = {'caret': 'Angle', 'v': 'Angle', 'check': 'Khamesh', 'left_sq_bracket': 'Sharpc'}
#: Largest file read (the logs' files are a few kB): a bigger one is refused, never parsed.
MAX_FILE_BYTES = 1 << 20
SPEEDS = ('slow', 'medium', 'fast')
_NUMBERED = re.compile(r'^(.*?)[-_~]?(\d+)$')


class GestureLogError(CommandError, ValueError):
    """A gesture file that cannot be read, with its name and why (the command line prints it as one line)."""


def gesture_family(name: str) -> str:
    """The gesture of a numbered example's name (``star01`` -> ``star``, ``left_sq_bracket10`` -> ...)."""
    m = _NUMBERED.match(name.strip())
    return (m.group(1) if m and m.group(1) else name.strip()).lower()


def parse_gesture(data: bytes, where: str) -> tuple[dict[str, str], np.ndarray]:
    """The ``<Gesture>`` element's attributes and its points (n, 3: X, Y, T) from one XML file's bytes."""
    if len(data) > MAX_FILE_BYTES:
        raise GestureLogError(f'{where}: {len(data)} bytes, more than a gesture log holds ({MAX_FILE_BYTES})')
    if b'<!DOCTYPE' in data or b'<!ENTITY' in data:
        raise GestureLogError(f'{where}: has a DTD or entities; gesture logs have none')
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise GestureLogError(f'{where}: not XML ({exc})') from None
    if root.tag != 'Gesture':
        raise GestureLogError(f'{where}: root element <{root.tag}>, expected <Gesture>')
    rows = []
    for k, p in enumerate(root.iter('Point')):
        try:
            rows.append((float(p.attrib['X']), float(p.attrib['Y']), float(p.attrib['T'])))
        except (KeyError, ValueError):
            raise GestureLogError(f'{where}: point {k + 1} lacks a numeric X, Y or T') from None
    pts = np.array(rows, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(pts)):
        raise GestureLogError(f'{where}: a non-finite coordinate or time')
    return dict(root.attrib), pts


def to_sample(attrib: dict[str, str], pts: np.ndarray, where: str, *, size_m: float = 0.3,
              rate_hz: float | None = 30.0) -> Sample:
    """One gesture as a mid-air movement (see the module docstring): metres, y up, seconds from 0."""
    t = (pts[:, 2] - pts[0, 2]) * 1e-3 if len(pts) else np.zeros(0)
    keep = np.concatenate([[True], np.diff(t) > 0]) if len(t) else np.zeros(0, bool)
    # A stamp that goes back is a logging glitch: keep only strictly increasing times.
    keep &= t >= np.maximum.accumulate(t)
    t, xy = t[keep], pts[keep, :2] * [1.0, -1.0]
    if len(t) < 3:
        raise GestureLogError(f'{where}: {len(t)} distinct times, at least 3 needed')
    extent = float(np.ptp(xy, axis=0).max())
    if not extent > 0:
        raise GestureLogError(f'{where}: the stroke does not move')
    xy = (xy - (xy.min(axis=0) + xy.max(axis=0)) / 2) * (size_m / extent)
    if rate_hz:
        tq = np.arange(0, int(np.floor(t[-1] * rate_hz + 1e-9)) + 1) / rate_hz
        if len(tq) < 3:
            raise GestureLogError(f'{where}: lasts {t[-1]:.3f} s, fewer than 3 frames at {rate_hz:g} Hz')
        xy = np.column_stack([np.interp(tq, t, xy[:, k]) for k in range(2)])
        t = tq
    name = attrib.get('Name', Path(where).stem)
    family = gesture_family(name)
    subject = attrib.get('Subject', '?')
    speed = attrib.get('Speed', '?')
    return Sample(f'_novel:{family}', t, xy, source=f'dollar1:s{subject}/{speed}/{name}',
                  meta={'subject': subject, 'speed': speed, 'family': family, 'file': where})


def _files(path: Path) -> Iterator[tuple[str, bytes]]:
    """(name, bytes) of every .xml file under a directory or inside a .zip, in sorted order."""
    if path.is_file() and zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as zf:
            for info in sorted(zf.infolist(), key=lambda i: i.filename):
                if info.filename.lower().endswith('.xml') and not info.is_dir() and _wanted(info.filename):
                    if info.file_size > MAX_FILE_BYTES:
                        raise GestureLogError(f'{path}:{info.filename}: {info.file_size} bytes, too large')
                    yield f'{path}:{info.filename}', zf.read(info)
        return
    if not path.is_dir():
        raise GestureLogError(f'{path}: neither a directory nor a .zip of gesture logs')
    for f in sorted(path.rglob('*.xml')):
        if f.is_file() and _wanted(str(f.relative_to(path))):
            try:  # the project's one bounded opener: a file that grows while read, or is swapped, stays bounded
                data = read_bytes_bounded(f, MAX_FILE_BYTES)
            except FileTooLarge as exc:
                raise GestureLogError(f'{f}: {exc.size} bytes, too large') from None
            except OSError as exc:
                raise GestureLogError(f'{f}: cannot read it ({exc})') from None
            yield str(f), data


def _wanted(rel: str) -> bool:
    """Skip editor copies (Jupyter checkpoints, macOS resource forks) that some copies of the logs carry."""
    parts = Path(rel).parts
    return not any(p.startswith('.') or p == '__MACOSX' for p in parts)


def load_gesture_logs(path: str | Path, *, speeds: Iterable[str] | None = None,
                      exclude_subjects: Sequence[str] = ('1',), size_m: float = 0.3,
                      rate_hz: float | None = 30.0) -> list[Sample]:
    """Every gesture under ``path`` (a directory or .zip of $1-style XML logs) as a movement, or a
    :class:`GestureLogError` naming the first bad file. ``exclude_subjects``: the $1 logs' subject 1 is its
    pilot (kept out by default); ``speeds``: only these (default all)."""
    path = Path(path).expanduser()
    if not path.exists():
        raise GestureLogError(f'{path}: no such file or directory')
    wanted_speeds = set(speeds) if speeds is not None else None
    out = []
    for where, data in _files(path):
        attrib, pts = parse_gesture(data, where)
        if attrib.get('Subject') in set(exclude_subjects):
            continue
        if wanted_speeds is not None and attrib.get('Speed') not in wanted_speeds:
            continue
        out.append(to_sample(attrib, pts, where, size_m=size_m, rate_hz=rate_hz))
    if not out:
        raise GestureLogError(f'{path}: no gesture logs (<Gesture> XML files) found')
    return out


def is_near_vocabulary(sample: Sample) -> bool:
    return sample.label.split(':', 1)[-1] in NEAR_VOCABULARY
