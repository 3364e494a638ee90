"""Percentiles of measured values (latencies, errors) as every report and log line gives them: one rule for all.

numpy's default (linear interpolation between the two nearest ranks), over the values that are measurements at
all (None and non-finite ones are left out: a movement that was never recognized has no latency), None when none
is left, rounded to ``digits`` when given (reports round; logs format).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np


def _measured(values: Iterable[float | None]) -> np.ndarray:
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    return arr[np.isfinite(arr)]


def percentile(values: Iterable[float | None], q: float, digits: int | None = None) -> float | None:
    """The ``q``-th percentile (0-100) of ``values``; None when there is no finite value."""
    arr = _measured(values)
    if not arr.size:
        return None
    value = float(np.percentile(arr, q))
    return value if digits is None else round(value, digits)


def percentiles(values: Iterable[float | None], qs: Sequence[float] = (50, 99),
                digits: int | None = None) -> dict[str, float | None]:
    """``{'p50': ..., 'p99': ...}`` for each of ``qs`` (keys ``p{q}``), as :func:`percentile`."""
    arr = _measured(values)
    return {f'p{q:g}': percentile(arr, q, digits) for q in qs}
