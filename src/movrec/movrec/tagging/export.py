"""Export of labelled tags as trajectories, in the labelled-directory format ``movrec train --data`` reads.

One implementation for the tag editor's **Export** and ``movrec autotag --export``: per
labelled tag (any label but ``movement``, the detector's "not named yet"), the right-hand
trajectory in the person frame as the motion detector hands it on (untracked frames inside
a tag interpolated, untracked ends dropped), or on request every joint in common axes.
The directory is written beside itself and swapped in, marked as an export, so an
existing directory that is not one is never replaced.

Beside the trajectories, ``sources.csv`` (:func:`movement_common.datasets.write_sources`) says where each
came from (bag, topic, body, tag start) and its group: the person who performed it when the recording says
(the bag's ``movrec.person``, which the importers of public sets write), else the recording itself.
``movrec train --config auto`` then chooses its settings on whole groups held out (people it was not
taught by), as the recognizers will meet them; edit the file's ``group`` column to group otherwise.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from movement_common.tags import Tag
from movement_common.trajectory import Sample

#: The bag metadata key (``custom_data``) that names the person a recording is of.
PERSON_KEY = 'movrec.person'
#: The label of detected movements nobody has named: not exported.
DETECTED_LABEL = 'movement'
EXPORT_MARKER = '.movrec-tag-export'


class ExportError(ValueError):
    """Nothing to export, or the target directory must not be replaced."""


class ExportRefused(ExportError):
    """The target directory exists and is not a tag export: not replaced."""


def recording_group(bag: str | os.PathLike) -> str:
    """The group of a recording's trajectories: its bag's ``movrec.person`` when the metadata names one, else
    the recording (the bag's folder name)."""
    from movement_common.bags import BagError
    from movement_common.bags.metadata import read_metadata

    try:
        custom = read_metadata(bag).get('custom_data') or {}
    except (BagError, OSError):
        custom = {}
    person = str(custom.get(PERSON_KEY, '')).strip() if isinstance(custom, dict) else ''
    return person or Path(bag).name


def tag_samples(tags: Sequence[Tag], t: np.ndarray, points: np.ndarray, source: str, t0: float = 0.0,
                group: str = '') -> tuple[list[Sample], list[str]]:
    """One sample per labelled tag from per-frame ``points`` (N, D), NaN rows untracked; and what was skipped.
    ``group`` (who performed them, :func:`recording_group`) goes into each sample's ``meta``."""
    samples, skipped = [], []
    tracked = np.all(np.isfinite(points), axis=1)
    for tag in tags:
        if tag.label == DETECTED_LABEL:
            continue
        ok = (t >= tag.start_s - 1e-6) & (t <= tag.end_s + 1e-6) & tracked
        if ok.sum() < 2:
            skipped.append(f'{tag.label} at {tag.start_s - t0:.2f} s: fewer than 2 tracked frames')
            continue
        idx = np.flatnonzero(ok)
        ts = t[idx[0]:idx[-1] + 1]
        valid = ok[idx[0]:idx[-1] + 1]
        span = points[idx[0]:idx[-1] + 1]
        x = np.column_stack([np.interp(ts, ts[valid], span[valid, k]) for k in range(points.shape[1])])
        samples.append(Sample(tag.label, ts - ts[0], x, source=f'{source}:{tag.start_s:.6f}',
                              meta={'group': group} if group else {}))
    return samples, skipped


def write_export(samples: Sequence[Sample], out: str | os.PathLike, note: str,
                 columns: Sequence[str] | None = ('x', 'y', 'z')) -> list[Path]:
    """Write ``samples`` into ``out`` (atomically replacing an earlier export there), with ``sources.csv``
    (each file's group and source); return the trajectory files.

    ``columns=None``: each sample's ``meta['columns']`` (e.g. every joint's x, y, z)."""
    from movement_common.datasets import write_labelled_dir, write_sources

    if not samples:
        raise ExportError('no labelled tag to export (name the tags first; "movement" is not a label)')
    out = Path(out)
    if out.exists() and not (out / EXPORT_MARKER).is_file():
        raise ExportRefused(f'{out} exists and is not a tag export; not replacing it')
    from movement_common.outputs import NotReplacing, OutputError, discard_staging, replace_dir, staging_dir, write_text

    try:
        staging = staging_dir(out)
        try:
            files = write_labelled_dir(samples, staging, columns=None if columns is None else list(columns))
            write_sources(staging, files, samples)
            write_text(staging / EXPORT_MARKER, note if note.endswith('\n') else note + '\n')
            replace_dir(staging, out, lambda d: (d / EXPORT_MARKER).is_file(), 'tag export')
        finally:
            discard_staging(staging)
    except NotReplacing as exc:  # became something else since the check above
        raise ExportRefused(str(exc)) from None
    except (OutputError, OSError) as exc:
        raise ExportError(str(exc)) from None
    return [out / f.relative_to(staging) for f in files]
