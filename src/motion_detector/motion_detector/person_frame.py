"""The person's own frame, built from the shoulders and the spine, so a letter reads the same anywhere.

Axes, in the common camera convention of :mod:`movement_common.layouts`
(x to a facing person's right, y up, z from the sensor towards the person):

- x: across the shoulders, from the left shoulder to the right one;
- y: up the spine (spine base to spine top), made orthogonal to x;
- z: x cross y, the facing axis: it points out of the person's back, so for a
  person squarely facing the sensor the person frame has the camera's axes.

The origin is the midpoint of the shoulders. Expressed in this frame a hand
trajectory no longer depends on where the person stands, how far from the
camera, or how they are turned (yaw) or leaning. Torso joints are noisy, so the
axes and origin are smoothed exponentially with time constant ``tau_s`` (the origin never lags by more than
:data:`MAX_LAG_M`, so a walking person's frame follows them); the node
freezes the frame while a movement is in progress so that one movement is
expressed in one frame.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

#: Torso vectors shorter than this (metres) are no torso: the frame is not updated.
MIN_TORSO_M = 0.05
#: The smoothed origin never lags the shoulders' midpoint by more than this (metres): torso jitter and sway
#: are smaller, a walking body is not. Unbounded, a person who walked in kept a frame lagging a metre behind
#: for seconds; the hand seemed to move in it, the noise floor rose and the first letter was lost.
MAX_LAG_M = 0.04
#: :func:`smooth_origin_bounded`'s array runs double from ``block`` up to this while the bound does not act.
MAX_RUN = 8192


def person_axes(left_shoulder: np.ndarray, right_shoulder: np.ndarray, spine_base: np.ndarray,
                spine_top: np.ndarray) -> np.ndarray | None:
    """Rotation (3, 3) whose rows are the person axes x, y, z in camera coordinates; None if degenerate."""
    across = np.asarray(right_shoulder, float) - np.asarray(left_shoulder, float)
    up = np.asarray(spine_top, float) - np.asarray(spine_base, float)
    if not (np.all(np.isfinite(across)) and np.all(np.isfinite(up))):
        return None
    na, nu = np.linalg.norm(across), np.linalg.norm(up)
    if na < MIN_TORSO_M or nu < MIN_TORSO_M:
        return None
    x = across / na
    y = up - np.dot(up, x) * x
    ny = np.linalg.norm(y)
    if ny < MIN_TORSO_M * 0.5:  # shoulders along the spine: no frame
        return None
    y /= ny
    return np.vstack([x, y, np.cross(x, y)])


def person_axes_many(left_shoulder: np.ndarray, right_shoulder: np.ndarray, spine_base: np.ndarray,
                     spine_top: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`person_axes` for (N, 3) arrays: rotations (N, 3, 3) and whether each is usable (N,)."""
    across = np.asarray(right_shoulder, float) - np.asarray(left_shoulder, float)
    up = np.asarray(spine_top, float) - np.asarray(spine_base, float)
    finite = np.all(np.isfinite(across), axis=1) & np.all(np.isfinite(up), axis=1)
    with np.errstate(invalid='ignore', divide='ignore'):
        na, nu = _norms(across), _norms(up)
        ok = finite & (na >= MIN_TORSO_M) & (nu >= MIN_TORSO_M)
        x = across / na[:, None]
        y = up - np.sum(up * x, axis=1)[:, None] * x
        ny = _norms(y)
        ok &= ny >= MIN_TORSO_M * 0.5
        y = y / ny[:, None]
    out = np.empty((across.shape[0], 3, 3))
    out[:, 0], out[:, 1] = x, y
    # x cross y, written out: np.cross's own products and differences, without its per-call axis juggling.
    out[:, 2, 0] = x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1]
    out[:, 2, 1] = x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2]
    out[:, 2, 2] = x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]
    return out, ok


def _norms(v: np.ndarray) -> np.ndarray:
    """Row norms of (N, 3) ``v``: what ``np.linalg.norm(v, axis=1)`` computes (the same sum), minus its overhead."""
    return np.sqrt(np.add.reduce(v * v, axis=1))


def _ema_run(keep: np.ndarray, ax: np.ndarray, y0: np.ndarray, block: int = 64) -> np.ndarray:
    """``y_k = keep_k y_{k-1} + ax_k`` from ``y0`` (``0 < keep <= 1``): a cumulative product and sum per block,
    and a short loop carrying each block's end into the next."""
    n, d = ax.shape
    nb = -(-n // block)
    pad = nb * block - n
    kp = np.concatenate([keep, np.ones(pad)]).reshape(nb, block)
    xp = np.concatenate([ax, np.zeros((pad, d))]).reshape(nb, block, d)
    prod = np.cumprod(kp, axis=1)
    local = np.cumsum(xp / prod[:, :, None], axis=1) * prod[:, :, None]  # each block from a zero state
    start = np.empty((nb, d))
    prev = np.asarray(y0, float)
    for b in range(nb):
        start[b] = prev
        prev = local[b, -1] + prod[b, -1] * prev
    return (local + prod[:, :, None] * start[:, None, :]).reshape(nb * block, d)[:n]


def smooth_exponentially(a: np.ndarray, x: np.ndarray, y0: np.ndarray | None) -> np.ndarray:
    """``y_k = (1 - a_k) y_{k-1} + a_k x_k`` for every row, where ``a_k >= 1`` (or no ``y0``) restarts at ``x_k``.

    What :meth:`PersonFrame.update` does frame by frame, without a Python loop per frame; equal
    to the loop to rounding.
    """
    a = np.asarray(a, float)
    x = np.asarray(x, float)
    y = np.empty_like(x)
    restart = a >= 1.0
    if y0 is None and a.size:
        restart[0] = True
    starts = np.flatnonzero(restart)
    bounds = [0, *starts.tolist(), a.size]
    for lo, hi in itertools.pairwise(bounds):
        if hi <= lo:
            continue
        if restart[lo]:
            y[lo] = x[lo]
            first, prev = lo + 1, x[lo]
        else:
            first, prev = lo, y0
        if hi > first:
            y[first:hi] = _ema_run(1.0 - a[first:hi], a[first:hi, None] * x[first:hi], prev)
    return y


def smooth_origin_bounded(a: np.ndarray, x: np.ndarray, y0: np.ndarray | None, max_lag: float = MAX_LAG_M,
                          block: int = 256, walk: int = 32) -> np.ndarray:
    """:func:`smooth_exponentially` of (N, 3) origins, then each one kept within ``max_lag`` of its frame's raw
    origin, as :meth:`PersonFrame.update` does (the frame follows a walking body).

    The bound is not linear, but between the frames where it acts the smoother is: each block is smoothed as
    arrays up to the first frame the bound would move, that frame and the next ``walk`` (a walk lasts) go frame
    by frame, and the arrays take over again (a run of ``block`` frames, doubling up to :data:`MAX_RUN` while
    the bound does not act). Equal to the loop to rounding; a person who stands costs what
    the linear smoother costs, one who walks a few microseconds a frame.
    """
    a = np.asarray(a, float)
    x = np.asarray(x, float)
    n = a.size
    y = np.empty_like(x)
    prev = None if y0 is None else np.asarray(y0, float)
    pos, size = 0, block
    while pos < n:
        hi = min(n, pos + size)
        run = smooth_exponentially(a[pos:hi], x[pos:hi], prev)
        over = np.linalg.norm(x[pos:hi] - run, axis=1) > max_lag
        if not over.any():
            y[pos:hi] = run
            prev, pos = run[-1], hi
            size = min(2 * size, MAX_RUN)  # a person standing: longer runs, fewer calls (each has a fixed cost)
            continue
        size = block
        first = pos + int(np.argmax(over))
        y[pos:first] = run[:first - pos]
        if first > pos:
            prev = run[first - pos - 1]
        for k in range(first, min(n, first + walk)):
            o = x[k] if prev is None or a[k] >= 1.0 else (1.0 - a[k]) * prev + a[k] * x[k]
            lag = x[k] - o
            dist = float(np.linalg.norm(lag))
            if dist > max_lag:
                o = x[k] - lag * (max_lag / dist)
            y[k] = prev = o
        pos = min(n, first + walk)
    return y


class PersonFrame:
    """Smoothed person frame; :meth:`to_person` maps camera points into it."""

    def __init__(self, tau_s: float = 1.0):
        self.tau_s = float(tau_s)
        self.reset()

    def reset(self) -> None:
        self._across: np.ndarray | None = None
        self._up: np.ndarray | None = None
        self._origin: np.ndarray | None = None
        self._t: float | None = None
        self.rotation: np.ndarray | None = None
        self.origin: np.ndarray | None = None
        self.frozen = False
        self._last_many: tuple | None = None

    @property
    def ready(self) -> bool:
        return self.rotation is not None

    def update(self, t: float, left_shoulder, right_shoulder, spine_base, spine_top) -> bool:
        """Blend one frame's torso into the estimate (unless frozen); False when the torso was unusable."""
        r = person_axes(left_shoulder, right_shoulder, spine_base, spine_top)
        if r is None:
            return False
        if self.frozen:
            return True
        across = np.asarray(right_shoulder, float) - np.asarray(left_shoulder, float)
        up = np.asarray(spine_top, float) - np.asarray(spine_base, float)
        origin = 0.5 * (np.asarray(right_shoulder, float) + np.asarray(left_shoulder, float))
        if self._t is None or t <= self._t or self.tau_s <= 0:
            a = 1.0
        else:
            a = 1.0 - math.exp(-(t - self._t) / self.tau_s)
        if self._across is None:
            a = 1.0
        self._across = across if a >= 1.0 else (1 - a) * self._across + a * across
        self._up = up if a >= 1.0 else (1 - a) * self._up + a * up
        self._origin = origin if a >= 1.0 else (1 - a) * self._origin + a * origin
        lag = origin - self._origin
        dist = float(np.linalg.norm(lag))
        if dist > MAX_LAG_M:  # the body moves (walks): follow it, keeping only a jitter-sized lag
            self._origin = origin - lag * (MAX_LAG_M / dist)
        self._t = t
        rot = person_axes(np.zeros(3), self._across, np.zeros(3), self._up)
        if rot is not None:
            self.rotation, self.origin = rot, self._origin.copy()
        return True

    def get_state(self) -> tuple:
        """Everything :meth:`update` changes, to go back to it with :meth:`set_state`."""
        def copy(v: np.ndarray | None) -> np.ndarray | None:
            return None if v is None else v.copy()

        return (copy(self._across), copy(self._up), copy(self._origin), self._t, copy(self.rotation),
                copy(self.origin), self.frozen)

    def set_state(self, state: tuple) -> None:
        self._across, self._up, self._origin, self._t, self.rotation, self.origin, self.frozen = state

    def _state(self) -> tuple:
        """:meth:`get_state` without copies: :meth:`update` and :meth:`update_many` replace these arrays, they never
        write into them."""
        return self._across, self._up, self._origin, self._t, self.rotation, self.origin, self.frozen

    def keep_first(self, m: int) -> None:
        """The frame as if the last :meth:`update_many` had been given only its first ``m`` frames.

        Offline detection (:mod:`motion_detector.batch`) takes a block of idle frames into the frame at once and
        learns afterwards that a movement starts at its frame ``m``, from where the frame is frozen: its state
        is that after frame ``m - 1``. Computing the ``m`` frames again gave the same values (each smoothed value
        depends only on the frames before it, and the block's runs start where they start), at the cost of a
        second :meth:`update_many` per movement start; here they are read off the block's."""
        if self._last_many is None:
            raise ValueError('keep_first needs an update_many before it')
        before, used, t_used, smooth, rot, good = self._last_many
        self.set_state(before)
        u = int(np.searchsorted(used, m))  # the block's frames that updated the estimate, among its first m
        if u:
            self._across, self._up, self._origin = (smooth[u - 1, 0:3].copy(), smooth[u - 1, 3:6].copy(),
                                                    smooth[u - 1, 6:9].copy())
            self._t = float(t_used[u - 1])
        g = int(np.searchsorted(good, u))  # of those, the ones that gave a frame
        if g:
            self.rotation, self.origin = rot[good[g - 1]].copy(), smooth[good[g - 1], 6:9].copy()

    def update_many(self, t: np.ndarray, torso: np.ndarray, usable: np.ndarray,
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`update` for every frame of (N,) times and (N, 4, 3) torsos (left shoulder, right shoulder,
        spine base, spine top) where ``usable``; return each frame's rotation (N, 3, 3) and origin (N, 3)
        after its update, and whether a frame exists yet (N,) (else :meth:`to_person` is the identity)."""
        t = np.asarray(t, float)
        n = t.size
        torso = np.asarray(torso, float).reshape(n, 4, 3)
        _, raw_ok = person_axes_many(torso[:, 0], torso[:, 1], torso[:, 2], torso[:, 3])
        use = np.asarray(usable, bool) & raw_ok & (not self.frozen)
        ui = np.flatnonzero(use)
        tu = t[ui]
        prev_t = np.concatenate([[np.nan if self._t is None else self._t], tu[:-1]])
        with np.errstate(invalid='ignore', over='ignore', divide='ignore'):
            a = 1.0 - np.exp(-(tu - prev_t) / self.tau_s) if self.tau_s > 0 else np.ones(ui.size)
        a = np.where(np.isnan(prev_t) | (tu <= prev_t) | (self.tau_s <= 0), 1.0, a)
        sel = torso[ui]
        raw = np.hstack([sel[:, 1] - sel[:, 0], sel[:, 3] - sel[:, 2], 0.5 * (sel[:, 1] + sel[:, 0])])
        y0 = None if self._across is None else np.concatenate([self._across, self._up, self._origin])
        smooth = np.empty_like(raw)
        smooth[:, 0:6] = smooth_exponentially(a, raw[:, 0:6], None if y0 is None else y0[0:6])
        smooth[:, 6:9] = smooth_origin_bounded(a, raw[:, 6:9], None if y0 is None else y0[6:9])
        zeros = np.zeros((ui.size, 3))
        rot, rot_ok = person_axes_many(zeros, smooth[:, 0:3], zeros, smooth[:, 3:6])
        good = np.flatnonzero(rot_ok)
        last = np.searchsorted(ui[good], np.arange(n), side='right') - 1
        rots = np.empty((n, 3, 3))
        origins = np.empty((n, 3))
        have = last >= 0
        rots[have], origins[have] = rot[good[last[have]]], smooth[good[last[have]], 6:9]
        if self.rotation is not None:
            rots[~have], origins[~have] = self.rotation, self.origin
            have[:] = True
        self._last_many = (self._state(), ui, tu, smooth, rot, good)  # for keep_first
        if ui.size:
            self._across, self._up, self._origin = (smooth[-1, 0:3].copy(), smooth[-1, 3:6].copy(),
                                                    smooth[-1, 6:9].copy())
            self._t = float(tu[-1])
        if good.size:
            self.rotation, self.origin = rot[good[-1]].copy(), smooth[good[-1], 6:9].copy()
        return rots, origins, have

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_person`: person-frame points back to camera (common-axes) coordinates."""
        p = np.asarray(points, float)
        if self.rotation is None:
            return p.copy()
        return p @ self.rotation + self.origin

    def pose_in_camera(self, axis_signs=(1.0, 1.0, 1.0)) -> tuple[np.ndarray, np.ndarray] | None:
        """(translation (3,), rotation (3, 3)) of the person frame in the camera frame whose axes are the common
        ones times ``axis_signs`` (a layout's own axes): what ``/tf`` carries for ``body_<id>_skeleton_frame``, so
        that ``rotation @ p + translation`` is :meth:`to_camera` of a person point ``p`` in those axes. None
        until a torso has been seen."""
        if self.rotation is None:
            return None
        signs = np.diag(np.asarray(axis_signs, float))
        return signs @ self.origin, signs @ self.rotation.T

    def to_person(self, points: np.ndarray) -> np.ndarray:
        """Camera points (..., 3) in the person frame; the identity until a torso has been seen."""
        p = np.asarray(points, float)
        if self.rotation is None:
            return p.copy()
        return (p - self.origin) @ self.rotation.T


def to_person_many(points: np.ndarray, rotations: np.ndarray, origins: np.ndarray, have: np.ndarray) -> np.ndarray:
    """:meth:`PersonFrame.to_person` per frame: (N, 3) camera points with each frame's rotation and origin."""
    p = np.asarray(points, float)
    out = p.copy()
    out[have] = np.einsum('nij,nj->ni', rotations[have], p[have] - origins[have])
    return out


def torso_point(spine_base: np.ndarray, spine_top: np.ndarray) -> np.ndarray:
    """The body's position: midway between spine base (pelvis) and spine top, in the joints' frame."""
    return 0.5 * (np.asarray(spine_base, float) + np.asarray(spine_top, float))
