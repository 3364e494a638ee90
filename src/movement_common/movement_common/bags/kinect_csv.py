"""Kinect skeleton CSV exports (the Kinect v1/v2 SDK's joints per frame) as skeleton frames; ``movrec import-csv``
writes them to a bag.

Column layout (one row per frame, comma-separated, ``#`` lines are comments)::

    timestamp, <joint 0>_x, <joint 0>_y, <joint 0>_z, <joint 0>_state, <joint 1>_x, ...

- ``timestamp``: sensor time of the frame, strictly increasing, in ``--time-unit``: ``s``, ``ms``, ``us``,
  ``ns``, or ``auto`` (default): the unit whose frame spacing is between 0.1 ms and 10 s and nearest the
  Kinect's 1/30 s, with every stamp between 1970 and 2262 (what a ROS time holds); when no unit fits,
  the import is refused with the spacing and range it found. Stamps are converted exactly (decimal,
  not float), so nanosecond stamps keep their last digit;
- one ``x, y, z, state`` group per joint in SDK order: 20 joints = Kinect v1, 25 = Kinect v2
  (so 81 or 101 columns); x, y, z in metres in the SDK's skeleton/camera space;
  ``state`` 0 = not tracked, 1 = inferred, 2 = tracked (the SDKs' tracking-state enums);
- an optional header row (``timestamp,HipCenter_x,HipCenter_y,HipCenter_z,HipCenter_state,...``);
  when present its joint names must be the layout's.
"""

from __future__ import annotations

import csv
import decimal
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..datasets import is_number, parse_numeric_row
from ..inputs import LineTooLong, NotARegularFile, bounded_lines, open_regular
from ..layouts import KINECT_V1, KINECT_V2, LAYOUTS, Layout
from .frames import SkeletonFrame
from .metadata import BagError

TIME_UNITS = {'s': 1_000_000_000, 'ms': 1_000_000, 'us': 1_000, 'ns': 1}
#: A ROS time (int64 nanoseconds since the epoch) holds 1970 .. 2262.
MAX_STAMP_NS = 2 ** 63 - 1
#: Frame spacings ``--time-unit auto`` accepts (seconds), and the one it expects (a Kinect's 30 Hz).
PLAUSIBLE_SPACING_S = (1e-4, 10.0)
EXPECTED_SPACING_S = 1 / 30


def read_kinect_csv(path: Path, layout_name: str = 'auto', time_unit: str = 'auto', body_id: int = 1,
                    frame_id: str = '') -> list[SkeletonFrame]:
    """Parse a Kinect skeleton CSV export (see the module docstring); errors name the file and line."""
    try:  # the one opener: a FIFO or a /dev/zero link given as the export is refused, never read
        fh = open_regular(path, 'r', encoding='utf-8-sig', newline='')
    except FileNotFoundError:
        raise BagError(f'{path}: no such file') from None
    except NotARegularFile:
        raise BagError(f'{path}: not a regular file') from None
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None
    rows: list[tuple[str, str, np.ndarray]] = []  # (where, stamp text, joints x 4)
    layout: Layout | None = None if layout_name == 'auto' else LAYOUTS[layout_name]
    header_checked = False
    reader = csv.reader(bounded_lines(fh))  # a 60 MB line is refused before it is split into cells
    try:
        with fh:
            for row in reader:
                lineno = reader.line_num
                cells = [c.strip() for c in row]
                if not cells or all(not c for c in cells) or cells[0].startswith('#'):
                    continue
                where = f'{path}:{lineno}'
                if layout is None or not header_checked:
                    n = len(cells) - 1
                    if n % 4 or not any(lay.n_joints == n // 4 for lay in (KINECT_V1, KINECT_V2)):
                        raise BagError(f'{where}: {len(cells)} columns; expected timestamp then x,y,z,state per '
                                       f'joint: {1 + 4 * KINECT_V1.n_joints} (Kinect v1) or '
                                       f'{1 + 4 * KINECT_V2.n_joints} (Kinect v2)')
                    found = KINECT_V1 if n // 4 == KINECT_V1.n_joints else KINECT_V2
                    if layout is not None and layout is not found:
                        raise BagError(f'{where}: {n // 4} joints, but --layout {layout.name} has {layout.n_joints}')
                    layout = found
                if not header_checked:
                    header_checked = True
                    if not is_number(cells[0]):
                        _check_header(cells, layout, where)
                        continue
                if len(cells) != 1 + 4 * layout.n_joints:
                    raise BagError(f'{where}: {len(cells)} columns, {layout.name} needs {1 + 4 * layout.n_joints}')
                try:
                    values = parse_numeric_row(cells)
                except ValueError as exc:
                    raise BagError(f'{where}: {exc}') from None
                groups = np.asarray(values[1:]).reshape(layout.n_joints, 4)
                states = groups[:, 3]
                if not np.all(np.isin(states, (0, 1, 2))):
                    k = int(np.flatnonzero(~np.isin(states, (0, 1, 2)))[0])
                    raise BagError(f'{where}: state {states[k]:g} of joint {layout.joints[k]} is not 0, 1 or 2')
                rows.append((where, cells[0], groups))
    except LineTooLong as exc:
        raise BagError(f'{path}: {exc}; not a Kinect skeleton export') from None
    except (UnicodeDecodeError, csv.Error, OSError) as exc:
        raise BagError(f'{path}:{reader.line_num}: cannot read: {exc}') from None
    if not rows:
        raise BagError(f'{path}: no data rows')
    unit = guess_time_unit([float(r[1]) for r in rows], str(path)) if time_unit == 'auto' else time_unit
    frames: list[SkeletonFrame] = []
    prev_ns: int | None = None
    for where, text, groups in rows:
        stamp_ns = stamp_to_ns(text, unit, where)
        if prev_ns is not None and stamp_ns <= prev_ns:
            raise BagError(f'{where}: timestamp {text} does not increase')
        prev_ns = stamp_ns
        frames.append(SkeletonFrame(stamp_ns=stamp_ns, body_id=body_id, layout=layout, positions=groups[:, :3].copy(),
                                    confidence=groups[:, 3].astype(np.uint8), frame_id=frame_id or layout.frame_id))
    return frames


def stamp_to_ns(text: str, unit: str, where: str) -> int:
    """A timestamp cell in ``unit`` as exact integer nanoseconds, or :class:`BagError` if no ROS time holds it."""
    try:
        ns = decimal.Decimal(text) * TIME_UNITS[unit]
    except decimal.InvalidOperation:
        raise BagError(f'{where}: timestamp {text!r} is not a number') from None
    if not ns.is_finite() or not 0 <= ns <= MAX_STAMP_NS:
        raise BagError(f'{where}: timestamp {text} {unit} is outside what a ROS time holds (0 to '
                       f'{MAX_STAMP_NS / 1e9:.3g} s, 1970-2262){"; negative" if ns < 0 else ""}'
                       f'{"" if unit == "ns" else "; wrong --time-unit?"}')
    return int(ns.to_integral_value(rounding=decimal.ROUND_HALF_EVEN))


def guess_time_unit(stamps: Sequence[float], name: str) -> str:
    """The unit (s, ms, us, ns) of a CSV's timestamps from their magnitude and frame spacing, or a
    :class:`BagError` with what was found when no unit gives a plausible recording."""
    t = np.asarray(stamps, dtype=float)
    steps = np.diff(t)
    steps = steps[steps > 0]  # stamps that do not increase are reported by line after the conversion
    spacing = float(np.median(steps)) if len(steps) else math.nan
    lo, hi = float(t.min()), float(t.max())
    best, best_dist = None, math.inf
    for unit, factor in TIME_UNITS.items():
        scale = factor * 1e-9
        if lo < 0 or hi * factor > MAX_STAMP_NS:
            continue
        if len(steps):
            step_s = spacing * scale
            if not PLAUSIBLE_SPACING_S[0] <= step_s <= PLAUSIBLE_SPACING_S[1]:
                continue
            dist = abs(math.log(step_s / EXPECTED_SPACING_S))
        else:
            dist = 0.0 if unit == 's' else 1.0
        if dist < best_dist:
            best, best_dist = unit, dist
    if best is None:
        raise BagError(f'{name}: cannot tell the unit of the timestamps (from {lo:g} to {hi:g}, median spacing '
                       f'{spacing:g}): in no unit of s, ms, us, ns are frames {PLAUSIBLE_SPACING_S[0] * 1e3:g} ms to '
                       f'{PLAUSIBLE_SPACING_S[1]:g} s apart with every stamp in 1970-2262 (non-negative); '
                       'check the column or give --time-unit')
    return best


def _check_header(cells: list[str], layout: Layout, where: str) -> None:
    expected = ['timestamp'] + [f'{j}_{c}' for j in layout.joints for c in ('x', 'y', 'z', 'state')]
    for k, (got, want) in enumerate(zip(cells, expected, strict=True)):
        if got.lower() != want.lower() and not (k == 0 and got.lower() in ('t', 'time', 'timestamp')):
            raise BagError(f'{where}: header column {k + 1} is {got!r}, expected {want!r} ({layout.name} order)')
