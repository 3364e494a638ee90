"""The thesis's test-data modifications (section 4.1.1): broken pen and white noise.

Both act on a preprocessed trajectory (positions of shape (n, d)) and take a
``numpy.random.Generator`` so that every experiment is reproducible from a seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .trajectory import resample_index


@dataclass(frozen=True)
class Condition:
    """A test condition: ``original``, ``broken-pen``, ``snr:DB`` or ``broken-pen+snr:DB``."""

    broken_pen: bool = False
    snr_db: float | None = None

    @property
    def name(self) -> str:
        parts = []
        if self.broken_pen:
            parts.append('broken-pen')
        if self.snr_db is not None:
            parts.append(f'snr:{self.snr_db:g}')
        return '+'.join(parts) or 'original'

    def apply(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if self.broken_pen:
            x = broken_pen(x, rng)[0]
        if self.snr_db is not None:
            x = add_white_noise(x, self.snr_db, rng)
        return x


def parse_condition(text: str) -> Condition:
    """Parse a condition name; raise ``ValueError`` with the accepted forms otherwise."""
    broken, snr = False, None
    for part in text.strip().lower().split('+'):
        part = part.strip()
        if part in ('original', 'clean', ''):
            continue
        if part in ('broken-pen', 'broken_pen', 'brokenpen'):
            broken = True
        elif part.startswith('snr:'):
            try:
                snr = float(part[4:])
            except ValueError:
                raise ValueError(f'bad SNR in condition {text!r}: {part[4:]!r} is not a number') from None
            if not np.isfinite(snr):
                raise ValueError(f'bad SNR in condition {text!r}')
        else:
            raise ValueError(
                f'unknown condition {text!r}; use original, broken-pen, snr:DB or broken-pen+snr:DB')
    return Condition(broken, snr)


def broken_pen(
    x: np.ndarray,
    rng: np.random.Generator,
    fraction: float = 0.05,
    portions: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Delete ``portions`` randomly placed, non-overlapping runs of ``fraction`` of the points each.

    The deleted runs are not interpolated: the remaining points are joined, so
    the sequence jumps, and the result is stretched back to the original
    length by linear interpolation over the index, as the thesis does.
    Returns the corrupted positions and the boolean mask of deleted points.
    """
    n = x.shape[0]
    run = max(1, round(fraction * n))
    if portions * run >= n:
        raise ValueError(f'cannot delete {portions} x {run} points from {n}')
    # Place the runs in the n - portions*run free slots: sorted offsets with gaps keep them disjoint.
    free = n - portions * run
    offsets = np.sort(rng.choice(free + 1, size=portions, replace=True))
    deleted = np.zeros(n, dtype=bool)
    for k, off in enumerate(offsets):
        start = int(off) + k * run
        deleted[start:start + run] = True
    return resample_index(x[~deleted], n), deleted


def signal_power(x: np.ndarray) -> np.ndarray:
    """Measured power of each dimension: the mean of its squared values."""
    return np.mean(np.square(x), axis=0)


def add_white_noise(x: np.ndarray, snr_db: float, rng: np.random.Generator) -> np.ndarray:
    """Add Gaussian white noise so that each dimension has the given SNR in dB.

    The signal power is measured per dimension (mean square, as Matlab's
    ``awgn(x, snr, 'measured')``), and the noise variance is power / 10^(snr/10).
    """
    power = signal_power(x)
    sigma = np.sqrt(power / (10.0 ** (snr_db / 10.0)))
    return x + rng.standard_normal(x.shape) * sigma
