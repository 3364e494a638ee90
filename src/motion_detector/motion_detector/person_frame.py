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

import math

import numpy as np

#: Torso vectors shorter than this (metres) are no torso: the frame is not updated.
MIN_TORSO_M = 0.05
#: The smoothed origin never lags the shoulders' midpoint by more than this (metres): torso jitter and sway
#: are smaller, a walking body is not. Unbounded, a person who walked in kept a frame lagging a metre behind
#: for seconds; the hand seemed to move in it, the noise floor rose and the first letter was lost.
MAX_LAG_M = 0.04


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

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_person`: person-frame points back to camera (common-axes) coordinates."""
        p = np.asarray(points, float)
        if self.rotation is None:
            return p.copy()
        return p @ self.rotation + self.origin

    def to_person(self, points: np.ndarray) -> np.ndarray:
        """Camera points (..., 3) in the person frame; the identity until a torso has been seen."""
        p = np.asarray(points, float)
        if self.rotation is None:
            return p.copy()
        return (p - self.origin) @ self.rotation.T
