"""Development sets beyond LASA: labelled directories that stress what a user's own movements may be.

Each set is written in the labelled-directory format (``<label>/<name>.csv``, header ``t,<coordinates>``)
with its train/test split fixed in ``split.json`` when the set is made, before any recognizer sees it,
and a ``README.md`` that says what it is. Everything is seeded: the same seed writes the same files.

- ``lasa-transformed``: every LASA demonstration rotated (+-30 deg), scaled (x0.3-3), moved, re-timed by
  a random smooth warp, 0.5 to 10 s long, sampled irregularly at 20-200 Hz, with a little noise;
  3 train / 4 test per shape, a random split (not the canonical one).
- ``lasa-writers``: the test people write differently from the training people: 3 demonstrations per shape
  (a random split) train as recorded, re-sampled at 50-150 Hz; every one of the other 4 is written by
  another "person": rotated by 15-35 deg either way, scaled x0.5-2 (each axis a further x0.8-1.25),
  moved, 0.4-2.5 times as fast, re-timed by a strong smooth warp, sampled at 20-200 Hz, with a little
  noise. What a model trained on some people meets in another's home.
- ``lasa-1d``: one coordinate of LASA (the vertical one): 1-D data, 3 train / 4 test per shape.
- ``oscillations``: 2-D movements with 1 to 6 oscillations per coordinate (the class), amplitude and
  phase jitter, random timing, 0.5 to 10 s, 25-150 Hz, starting anywhere; 8 train / 8 test per class.
- ``imu6d``: 6-D accelerometer (m/s^2, with gravity) and gyroscope (rad/s) channels of hand-held device
  gestures: four motions held in two orientations, so that gravity (the absolute level) and a quiet
  gyroscope tell some classes apart; 1 to 4 s at 50-100 Hz; 6 train / 6 test per class.
- ``many-classes``: 50 classes of random smooth 3-D curves (random Fourier series), each example a
  perturbed, re-timed, noisy copy of its class's curve; 3 train / 3 test per class.
- ``bag-export``: LASA letters written in the air by the synthetic Kinect skeleton (``movrec make-bag``),
  found by the motion detector and exported by the tag editor's Export (right hand, x/y/z in the person
  frame: depth is almost flat); 3 train / 4 test per shape.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np

from movement_common.augmentation import smooth_warp
from movement_common.datasets import load_lasa, write_labelled_dir, write_split
from movement_common.trajectory import Sample

from ..commands.recordings import make_bag
from ..tagging.editor.session import EditorSession

G = 9.81


def _times(duration: float, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Irregular sample times over [0, duration]: intervals of 1/rate with +-30 % jitter."""
    n = max(8, round(duration * rate))
    dt = rng.uniform(0.7, 1.3, n - 1) / rate
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return t * (duration / t[-1])


def _warped_phase(t: np.ndarray, rng: np.random.Generator, strength: float = 0.08) -> np.ndarray:
    """A monotone random re-timing u(t) of [0, 1] (writing speed varies within a movement)."""
    warp = smooth_warp(512, rng, strength)
    return np.interp(t / t[-1], np.linspace(0.0, 1.0, 512), warp)


def _split(labels: list[str], n_train: int, rng: np.random.Generator) -> np.ndarray:
    """Per class, ``n_train`` random examples train (True), the rest test."""
    labels_arr = np.array(labels)
    train = np.zeros(len(labels), dtype=bool)
    for label in sorted(set(labels)):
        idx = np.flatnonzero(labels_arr == label)
        train[rng.permutation(idx)[:n_train]] = True
    return train


def lasa_transformed(rng: np.random.Generator) -> tuple[list[Sample], list[str], int]:
    out = []
    for s in load_lasa():
        u0 = (s.t - s.t[0]) / (s.t[-1] - s.t[0])
        duration = float(np.exp(rng.uniform(np.log(0.5), np.log(10.0))))
        t = _times(duration, rng.uniform(20, 200), rng)
        u = _warped_phase(t, rng)
        x = np.column_stack([np.interp(u, u0, s.x[:, k]) for k in range(2)])
        angle = np.deg2rad(rng.uniform(-30, 30))
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        x = (x @ rot.T) * rng.uniform(0.3, 3.0) + rng.uniform(-500, 500, 2)
        x += rng.normal(0.0, 0.003 * np.ptp(x, axis=0).max(), x.shape)
        out.append(Sample(s.label, t, x))
    return out, ['x', 'y'], 3


def lasa_writers(rng: np.random.Generator) -> tuple[list[Sample], list[str], np.ndarray]:
    samples = load_lasa()
    train = _split([s.label for s in samples], 3, rng)
    out = []
    for s, is_train in zip(samples, train, strict=True):
        span = float(s.t[-1] - s.t[0])
        u0 = (s.t - s.t[0]) / span
        if is_train:
            t = _times(span, rng.uniform(50, 150), rng)
            x = np.column_stack([np.interp(t / t[-1], u0, s.x[:, k]) for k in range(2)])
        else:
            t = _times(span / rng.uniform(0.4, 2.5), rng.uniform(20, 200), rng)
            u = _warped_phase(t, rng, 0.15)
            x = np.column_stack([np.interp(u, u0, s.x[:, k]) for k in range(2)])
            angle = np.deg2rad(rng.uniform(15, 35) * rng.choice([-1, 1]))
            rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
            x = (x @ rot.T) * rng.uniform(0.5, 2.0) * rng.uniform(0.8, 1.25, 2) + rng.uniform(-300, 300, 2)
        x += rng.normal(0.0, 0.003 * np.ptp(x, axis=0).max(), x.shape)
        out.append(Sample(s.label, t, x))
    return out, ['x', 'y'], train


def lasa_1d(rng: np.random.Generator) -> tuple[list[Sample], list[str], int]:
    return [Sample(s.label, s.t - s.t[0], s.x[:, 1:2]) for s in load_lasa()], ['y'], 3


def oscillations(rng: np.random.Generator) -> tuple[list[Sample], list[str], int]:
    classes = [(1, 2), (1, 3), (2, 1), (2, 3), (3, 1), (3, 4), (4, 2), (4, 5), (5, 3), (5, 6), (6, 1), (6, 4),
               (2, 2), (4, 4), (6, 6)]
    out = []
    for fx, fy in classes:
        phase_y = 0.5 * np.pi * ((fx + fy) % 3)
        for _ in range(16):
            duration = float(np.exp(rng.uniform(np.log(0.5), np.log(10.0))))
            t = _times(duration, rng.uniform(25, 150), rng)
            u = _warped_phase(t, rng, 0.05)
            env = np.sin(np.pi * u) ** 0.5
            x = rng.uniform(0.8, 1.2) * env * np.sin(2 * np.pi * fx * u + rng.normal(0, 0.2))
            y = rng.uniform(0.8, 1.2) * env * np.sin(2 * np.pi * fy * u + phase_y + rng.normal(0, 0.2))
            xy = np.column_stack([x, y]) * rng.uniform(0.05, 0.5) + rng.uniform(-1, 1, 2)
            xy += rng.normal(0.0, 0.02 * np.ptp(xy, axis=0).max(), xy.shape)
            out.append(Sample(f'osc_{fx}{fy}', t, xy))
    return out, ['x', 'y'], 8


def imu6d(rng: np.random.Generator) -> tuple[list[Sample], list[str], int]:
    """Accelerometer = gravity in the device frame + the motion's acceleration; gyroscope = angular rate."""
    orientations = {'flat': np.array([0.0, 0.0, G]), 'upright': np.array([G, 0.0, 0.0])}
    out = []
    for oname, gravity in orientations.items():
        for motion in ('shake_x', 'shake_y', 'twist', 'circle'):
            for _ in range(12):
                duration = rng.uniform(1.0, 4.0)
                t = _times(duration, rng.uniform(50, 100), rng)
                u = _warped_phase(t, rng, 0.05)
                cycles = rng.uniform(2.5, 3.5)
                amp = rng.uniform(0.7, 1.3)
                w = 2 * np.pi * cycles * u
                acc = np.zeros((len(t), 3))
                gyro = np.zeros((len(t), 3))
                if motion == 'shake_x':
                    acc[:, 0] = 4.0 * amp * np.sin(w)
                elif motion == 'shake_y':
                    acc[:, 1] = 4.0 * amp * np.sin(w)
                elif motion == 'twist':
                    gyro[:, 2] = 3.0 * amp * np.sin(w)
                else:
                    acc[:, 0] = 3.0 * amp * np.cos(w)
                    acc[:, 1] = 3.0 * amp * np.sin(w)
                tilt = rng.normal(0.0, np.deg2rad(8), 2)
                g = gravity + G * np.array([tilt[0], tilt[1], 0.0]) * (1 if oname == 'flat' else 0) \
                    + G * np.array([0.0, tilt[0], tilt[1]]) * (1 if oname == 'upright' else 0)
                acc += g + rng.normal(0.0, 0.08, acc.shape)
                gyro += rng.normal(0.0, 0.03, gyro.shape)
                out.append(Sample(f'{motion}_{oname}', t, np.hstack([acc, gyro])))
    return out, ['ax', 'ay', 'az', 'gx', 'gy', 'gz'], 6


def many_classes(rng: np.random.Generator) -> tuple[list[Sample], list[str], int]:
    out = []
    harmonics = np.arange(1, 4)
    for c in range(50):
        coef = rng.normal(0.0, 1.0, (2, 3, len(harmonics))) / harmonics  # (sin/cos, dim, harmonic)
        for _ in range(6):
            pert = coef + rng.normal(0.0, 0.12, coef.shape) / harmonics
            duration = float(np.exp(rng.uniform(np.log(0.5), np.log(6.0))))
            t = _times(duration, rng.uniform(30, 120), rng)
            u = _warped_phase(t, rng, 0.06)
            arg = np.pi * u[:, None] * harmonics[None, :]
            x = np.sin(arg) @ pert[0].T + (np.cos(arg) - 1.0) @ pert[1].T
            x = x * rng.uniform(0.5, 2.0) + rng.uniform(-2, 2, 3)
            x += rng.normal(0.0, 0.01 * np.ptp(x, axis=0).max(), x.shape)
            out.append(Sample(f'c{c:02d}', t, x))
    return out, ['x', 'y', 'z'], 3


def bag_export(rng: np.random.Generator, work: Path) -> tuple[list[Sample], list[str], int]:
    """LASA letters through a synthesised bag, the motion detector and the tag editor's Export."""
    from movement_common.datasets import load_labelled_dir
    from movement_common.layouts import LAYOUTS

    shapes = sorted({s.label for s in load_lasa(demos=[1])})[::2]  # 15 of the 30 shapes, all 7 demos each
    samples = load_lasa(shapes=shapes)
    order = rng.permutation(len(samples))
    bag = work / 'bag'
    make_bag([samples[i] for i in order], bag, layout=LAYOUTS['kinect_v2'], seed=int(rng.integers(1 << 30)),
             force=True, source='LASA Handwriting Dataset (15 shapes, all demos)')
    session = EditorSession(bag, export_dir=work / 'export')
    if session.error:
        raise RuntimeError(session.error)
    session.wait_detection(timeout=600)
    session.export()
    exported = load_labelled_dir(work / 'export')
    return [Sample(s.label, s.t, s.x) for s in exported], ['x', 'y', 'z'], 3


SETS: dict[str, Callable] = {
    'lasa-transformed': lasa_transformed,
    'lasa-1d': lasa_1d,
    'oscillations': oscillations,
    'imu6d': imu6d,
    'many-classes': many_classes,
    'bag-export': bag_export,
    'lasa-writers': lasa_writers,  # last: a set's seed is its place in this table
}


def make_set(name: str, out: Path, seed: int = 0) -> Path:
    """Write set ``name`` to ``out`` (replaced), with ``split.json`` and ``README.md``; return ``out``."""
    rng = np.random.default_rng([seed, list(SETS).index(name)])
    out = Path(out)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    if name == 'bag-export':
        work = out.with_name(f'.{out.name}.work')
        shutil.rmtree(work, ignore_errors=True)
        work.mkdir(parents=True)
        try:
            samples, columns, n_train = bag_export(rng, work)
        finally:
            shutil.rmtree(work, ignore_errors=True)
    else:
        samples, columns, n_train = SETS[name](rng)
    files = write_labelled_dir(samples, out, columns=columns)
    if isinstance(n_train, np.ndarray):  # the set chose its split (its test part is made differently)
        train, n_train = n_train, int(n_train.sum()) // len({s.label for s in samples})
    else:
        train = _split([s.label for s in samples], n_train, rng)
    write_split(out, [f for f, k in zip(files, train) if k], [f for f, k in zip(files, train) if not k])
    doc = _doc(name)
    lengths = [s.t[-1] - s.t[0] for s in samples]
    (out / 'README.md').write_text(
        f'# development set `{name}`\n\n{doc}\n\n- {len(samples)} trajectories, {len({s.label for s in samples})} '
        f'classes, {len(columns)} coordinate(s) ({", ".join(columns)}), {n_train} per class train (split.json, '
        f'fixed when the set was written), durations {min(lengths):.2f}-{max(lengths):.2f} s\n'
        f'- made by `movrec experiment beyond-lasa` (movrec/lab/devsets.py), seed {seed}\n')
    return out


def _doc(name: str) -> str:
    for line in (__doc__ or '').split('\n- ')[1:]:
        if line.startswith(f'``{name}``: '):
            return ' '.join(line[len(name) + 6:].split())
    return ''
