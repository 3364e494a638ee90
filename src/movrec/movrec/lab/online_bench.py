"""What one update of a movement in progress costs (``movrec bench --online MODEL...``), ROS-free.

Each canonical LASA test letter is played at a 30 Hz sensor's rate (the graph's hand stream) into a
:class:`movement_common.online.OnlineMovement`; every point is added (the recognizer's incremental state
advances) and read out (the partial Recognition), as a node does at most ``partial_rate_hz`` times a
second. Printed per model: the cost of adding a point, of a read-out, of both (one update), and of the
former partial (the prefix preprocessed on its own and rescored, ``recognize(partial=True)``) at the same
instants, p50 / p99 in ms; the early curve of the online path; and the time of a final recognition, which
a partial must never delay by more than one update.
"""

from __future__ import annotations

import time

import numpy as np

from movement_common import stats
from movement_common.datasets import load_lasa_split
from movement_common.metrics import early_curve
from movement_common.online import OnlineMovement
from movement_common.trajectory import resample_uniform

from ..registry import load_recognizer

#: Hand points per second of the graph's stream (Kinect).
SENSOR_HZ = 30.0


def _pcts(values: list[float]) -> dict[str, float]:
    a = 1e3 * np.asarray(values)
    return {**stats.percentiles(a, (50, 99)), 'max': float(a.max())}


def final_cpu_ms(rec, samples: list, repeats: int = 3) -> dict:
    """CPU ms per final recognition (``recognize`` of each whole raw letter, preprocessing included): the median
    of ``repeats`` passes over ``samples`` and every pass's figure."""
    passes = []
    for _ in range(repeats):
        started = time.process_time()
        for s in samples:
            rec.recognize(s.t, s.x)
        passes.append(1e3 * (time.process_time() - started) / len(samples))
    return {'median': float(np.median(passes)), 'passes': passes}


def bench_model(path: str, letters: int = 120, rescore_every: int = 8, repeats: int = 3) -> dict:
    """Per-update figures of one model file on the first ``letters`` canonical test letters."""
    rec = load_recognizer(path)
    samples = load_lasa_split('test')[:letters]
    final_cpu = final_cpu_ms(rec, samples, repeats)
    add, readout, update, rescore, final = [], [], [], [], []
    for s in samples:
        n = max(int((s.t[-1] - s.t[0]) * SENSOR_HZ), 10)
        t = np.linspace(0.0, float(s.t[-1] - s.t[0]), n)
        x = resample_uniform(s.t - s.t[0], s.x, n)
        session = OnlineMovement(rec, min_points=8, min_duration_s=0.25)
        for i in range(n):
            t0 = time.perf_counter()
            session.add(t[i], x[i])
            t1 = time.perf_counter()
            got = session.partial()
            t2 = time.perf_counter()
            if got is None:
                continue
            add.append(t1 - t0)
            readout.append(t2 - t1)
            update.append(t2 - t0)
            if i % rescore_every == 0:  # the former path, at a subset of the same instants (it is slow)
                t3 = time.perf_counter()
                rec.recognize(t[:i + 1], x[:i + 1], partial=True)
                rescore.append(time.perf_counter() - t3)
        t4 = time.perf_counter()
        session.final(t, x)
        final.append(time.perf_counter() - t4)
    curve = early_curve(rec, samples)
    return {'model': str(path), 'kind': rec.kind, 'letters': len(samples), 'updates': len(update),
            'add_ms': _pcts(add), 'readout_ms': _pcts(readout), 'update_ms': _pcts(update),
            'rescored_partial_ms': _pcts(rescore), 'final_ms': _pcts(final), 'final_cpu_ms': final_cpu,
            'incremental': type(session.stream).__name__ != 'BufferedStream', 'early_curve': curve}


def format_row(row: dict) -> str:
    u, r, f = row['update_ms'], row['rescored_partial_ms'], row['final_ms']
    curve = ' '.join(f'{k}:{100 * v:.1f}' for k, v in row['early_curve'].items())
    return (f'{row["kind"]:4} {"incremental" if row["incremental"] else "buffered":11} '
            f'update (add + read-out) p50 {u["p50"]:.3f} p99 {u["p99"]:.3f} max {u["max"]:.2f} ms | '
            f'add p50 {row["add_ms"]["p50"]:.3f} read-out p50 {row["readout_ms"]["p50"]:.3f} ms | '
            f'prefix rescored p50 {r["p50"]:.2f} p99 {r["p99"]:.2f} ms ({r["p50"] / max(u["p50"], 1e-9):.0f}x) | '
            f'final p50 {f["p50"]:.2f} ms, CPU {row["final_cpu_ms"]["median"]:.3f} ms '
            f'(median of {len(row["final_cpu_ms"]["passes"])} passes) | {row["updates"]} updates\n'
            f'     early curve (fraction: %) {curve}')
