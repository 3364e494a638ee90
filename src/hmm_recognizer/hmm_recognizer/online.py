"""Incremental early recognition for the HMM: features that never change once computed, a forward pass per point.

The partial recognition of :meth:`HmmRecognizer.partial_class_scores` preprocesses the part of a movement
seen so far on its own (150 points over its duration, range 1) and rescores it against every class's
whole-letter and beginning models: each new hand point changes every feature, so each read-out costs a
full forward pass over 180 models (about 30 ms). This module observes a movement instead through features
that are *causal*: a frame's feature depends only on what was seen up to a short, fixed lag after it, and
never changes afterwards, so the scaled forward variables of every class model can be advanced frame by
frame (O(classes x states^2) per frame, microseconds) and a partial is a read-out of them.

The features (:class:`CausalFeatures`), for any number of coordinates:

- the hand resampled in time at a fixed rate (``rate_hz``): writing speed is the person's own, as in the
  training demonstrations;
- the velocity of the resampled points (mean of the next ``lag`` points minus mean of the previous
  ``lag``: a smoothing derivative, so a frame is final ``lag`` frames after it);
- as direction: ``v / sqrt(|v|^2 + s0^2)`` where ``s0`` is ``speed_floor`` times the running RMS speed
  of the frames so far. Scale-free and translation-free: no range of the whole movement is needed (that
  is what makes the thesis preprocessing impossible to update incrementally), and slow parts (where the
  direction is mostly jitter) are pulled towards 0 instead of pointing anywhere;
- the speed relative to that running RMS (``log`` of it), which tells a loop from a line of the same
  directions;
- the position relative to the first point, divided by the largest distance from it seen so far (at that
  frame), times ``position``: where the stroke is within what has been written, in [-1, 1].

Every one is frozen when computed, so a letter's first frames are the same whether it is seen half or whole
(test_online.py checks this), and training runs the same code over whole letters.

The class models are ordinary left-right HMMs of the recognizer's configuration trained on these
features of the training letters computed exactly the same way (the streaming code run over each whole
letter), so training and recognition see the same thing. The final recognition is untouched: it stays the
whole-movement :meth:`Recognizer.recognize`.
"""

from __future__ import annotations

import numpy as np

from movement_common.recognizer import softmax

#: Defaults of the causal features, chosen on random 3/4 splits of LASA (seeds 100-104, never the canonical
#: test demonstrations): at half a letter ``lag`` 2 / 3 / 4 gave 82.8 / 83.3 / 80.6 %, no ``log_speed``
#: -8 points, ``speed_floor`` 0.1 / 0.3 / 0.6 within a point; 20 states instead of 12 +1 to +4; the
#: ``position`` features (0.5) on top of the jittered training copies: clean 85.7 -> 88.3 %, test letters with
#: 2 % jitter 82.3 -> 85.4 % (seeds 100-104); weight 1.0 was better clean, worse jittered.
FEATURE_DEFAULTS = {'rate_hz': 20.0, 'lag': 3, 'speed_floor': 0.3, 'log_speed': True, 'position': 0.5}


#: A class needs an example of at least this many feature frames for its online model (see :func:`rate_for`).
MIN_FRAMES = 5


def rate_for(samples: list, options: dict) -> float | None:
    """The feature rate that gives the longest example of every class ``MIN_FRAMES`` frames: ``rate_hz`` when
    it does, else a higher one up to the data's own sampling rate (median), else None (too short for any)."""
    longest: dict[str, float] = {}
    steps = []
    for s in samples:
        t = np.asarray(s.t, dtype=float)
        span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
        longest[s.label] = max(longest.get(s.label, 0.0), span)
        if span > 0:
            steps.append(span / (len(t) - 1))
    lag = int(options['lag'])
    rate = float(options['rate_hz'])
    shortest = min(longest.values())
    if shortest * rate + 1 - lag >= MIN_FRAMES:
        return rate
    if shortest <= 0 or not steps:
        return None
    needed = (MIN_FRAMES + lag - 1) / shortest
    data_rate = 1.0 / float(np.median(steps))
    return float(np.ceil(needed)) if needed <= data_rate * (1 + 1e-9) else None


class CausalFeatures:
    """Streaming features of one movement: feed raw points with :meth:`add`, read new frames from :attr:`frames`."""

    def __init__(self, dims: int, rate_hz: float = FEATURE_DEFAULTS['rate_hz'], lag: int = FEATURE_DEFAULTS['lag'],
                 speed_floor: float = FEATURE_DEFAULTS['speed_floor'], log_speed: bool = FEATURE_DEFAULTS['log_speed'],
                 position: float = FEATURE_DEFAULTS['position']):
        if rate_hz <= 0 or lag < 1:
            raise ValueError('rate_hz must be positive and lag at least 1')
        self.dims = int(dims)
        self.step = 1.0 / float(rate_hz)
        self.lag = int(lag)
        self.speed_floor = float(speed_floor)
        self.log_speed = bool(log_speed)
        self.position = float(position)
        self._extent = 0.0
        self._grid: list[np.ndarray] = []
        self._next_t: float | None = None
        self._last: tuple[float, np.ndarray] | None = None
        self._sum_sq = 0.0
        self.frames: list[np.ndarray] = []

    @property
    def n_features(self) -> int:
        return self.dims * (2 if self.position > 0 else 1) + (1 if self.log_speed else 0)

    def add(self, t: float, p: np.ndarray) -> int:
        """Take one raw point (times strictly increasing); return how many new feature frames it completed."""
        p = np.asarray(p, dtype=float).reshape(self.dims)
        if self._last is None:
            self._last = (float(t), p)
            self._grid.append(p)
            self._next_t = float(t) + self.step
            return self._emit()
        t0, p0 = self._last
        if t <= t0:
            raise ValueError(f'time {t} is not after {t0}')
        while self._next_t <= t:
            w = (self._next_t - t0) / (t - t0)
            self._grid.append(p0 + w * (p - p0))
            self._next_t += self.step
        self._last = (float(t), p)
        return self._emit()

    def _emit(self) -> int:
        """Frames whose ``lag`` following grid points exist now."""
        new = 0
        lag = self.lag
        while len(self.frames) + lag < len(self._grid):
            k = len(self.frames)
            ahead = np.mean(self._grid[k + 1:k + lag + 1], axis=0)
            behind = np.mean([self._grid[max(j, 0)] for j in range(k - lag, k)], axis=0)
            v = (ahead - behind) / ((lag + 1) * self.step)
            speed_sq = float(v @ v)
            self._sum_sq += speed_sq
            rms = np.sqrt(self._sum_sq / (k + 1))
            floor = self.speed_floor * rms + 1e-12
            scale = np.sqrt(speed_sq + floor * floor)
            f = v / scale
            if self.log_speed:
                f = np.append(f, np.log(scale / (rms + 1e-12)))
            if self.position > 0:
                rel = self._grid[k] - self._grid[0]
                self._extent = max(self._extent, float(np.max(np.abs(rel))))
                f = np.append(f, self.position * rel / (self._extent + 1e-12))
            self.frames.append(f)
            new += 1
        return new


def causal_features(t: np.ndarray, x: np.ndarray, **options) -> np.ndarray:
    """The streaming features of a whole trajectory (n, d): exactly what :class:`CausalFeatures` yields."""
    x = np.asarray(x, dtype=float)
    stream = CausalFeatures(x.shape[1], **options)
    for ti, xi in zip(np.asarray(t, dtype=float), x, strict=True):
        stream.add(ti, xi)
    if not stream.frames:
        return np.zeros((0, stream.n_features))
    return np.asarray(stream.frames)


def sensor_copy(t: np.ndarray, x: np.ndarray, jitter: float, rng: np.random.Generator,
                rate_hz: float = 30.0) -> tuple[np.ndarray, np.ndarray]:
    """A training letter as a depth camera gives it: resampled at ``rate_hz``, white jitter of ``jitter`` times
    the letter's largest extent on every coordinate (a Kinect hand jitters by about 9 mm on a 0.35-0.5 m letter).

    Trained on such copies too, the online models expect the direction noise of slow strokes: on random 3/4
    splits of LASA (seeds 100-102) test letters with 2 % jitter were right at half a letter 70.0 -> 81.1 %,
    clean ones 84.4 -> 86.1 %.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    span = float(t[-1] - t[0])
    n = max(int(span * rate_hz) + 1, 2)
    tq = np.linspace(0.0, span, n)
    xq = np.column_stack([np.interp(tq, t - t[0], x[:, k]) for k in range(x.shape[1])])
    size = float(np.max(np.ptp(x, axis=0))) if len(x) else 0.0
    return tq, xq + rng.standard_normal(xq.shape) * jitter * size


class ForwardState:
    """Scaled forward variables of C left-right or ergodic Gaussian HMMs, advanced one frame at a time.

    ``models`` = (start (C, K), trans (C, K, K), means (C, K, D), diagonal variances (C, K, D)); every
    emission is mixed with ``eps`` of a broad background density (as the whole-letter models are), which
    bounds the emission ratios and keeps the scaled recursion exact.
    """

    def __init__(self, models: tuple[np.ndarray, ...], bg: tuple[np.ndarray, np.ndarray], eps: float):
        self.start, self.trans, self.means, var = models
        self.inv_var = 1.0 / var
        self.log_norm = -0.5 * (var.shape[-1] * np.log(2 * np.pi) + np.log(var).sum(axis=-1))  # (C, K)
        self.bg_mean, bg_var = bg
        self.bg_inv = 1.0 / bg_var
        self.bg_norm = float(-0.5 * (len(bg_var) * np.log(2 * np.pi) + np.log(bg_var).sum()))
        self.eps = float(eps)
        self.alpha: np.ndarray | None = None
        self.loglik = np.zeros(len(self.start))
        self.n = 0

    def advance(self, f: np.ndarray) -> None:
        d = f[None, None, :] - self.means
        log_b = self.log_norm - 0.5 * np.einsum('ckd,ckd->ck', d * d, self.inv_var)
        shift = log_b.max(axis=1)
        b = np.exp(log_b - shift[:, None])
        if self.eps > 0:
            db = f - self.bg_mean
            log_bg = self.bg_norm - 0.5 * float(db @ (db * self.bg_inv))
            shift_bg = np.maximum(shift, log_bg)
            b = (1.0 - self.eps) * b * np.exp(shift - shift_bg)[:, None] + self.eps * np.exp(log_bg - shift_bg)[:, None]
            shift = shift_bg
        if self.alpha is None:
            a = self.start * b
        else:
            a = np.einsum('ck,ckj->cj', self.alpha, self.trans) * b
        norm = a.sum(axis=1) + 1e-300
        self.alpha = a / norm[:, None]
        self.loglik += np.log(norm) + shift
        self.n += 1

    def frame_loglik(self) -> np.ndarray:
        return self.loglik / max(self.n, 1)


class HmmStream:
    """A movement in progress for the HMM: causal features and the forward variables of every class model."""

    def __init__(self, dims: int, options: dict, models: tuple[np.ndarray, ...], bg: tuple[np.ndarray, np.ndarray],
                 eps: float, temperature: float):
        self.features = CausalFeatures(dims, **options)
        self.forward = ForwardState(models, bg, eps)
        self.temperature = float(temperature)

    def add(self, t: float, p: np.ndarray) -> None:
        done = len(self.features.frames)
        if self.features.add(t, p):
            for f in self.features.frames[done:]:
                self.forward.advance(f)

    def scores(self) -> np.ndarray | None:
        if not self.forward.n:
            return None
        return softmax(self.forward.frame_loglik() / self.temperature)

    def completion(self, tail_states: int = 1) -> float | None:
        """Probability that the movement seen so far is a whole letter: the forward posterior of the best class's
        last ``tail_states`` states (left-right models end there only once the letter's last stroke is written;
        ``motion_detector.completion`` decides a movement's end early on it). None while nothing is known."""
        scores = self.scores()
        if scores is None or self.forward.alpha is None:
            return None
        best = int(np.argmax(scores))
        return float(self.forward.alpha[best, -tail_states:].sum())
