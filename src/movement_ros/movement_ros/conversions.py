"""Messages to and from NumPy arrays (kept apart from the nodes so tests can use them)."""

from __future__ import annotations

import numpy as np


def stamp_to_s(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def s_to_stamp(t: float, msg_type=None):
    """A builtin_interfaces/Time for ``t`` seconds (non-negative)."""
    from builtin_interfaces.msg import Time

    ns = max(0, round(float(t) * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def s_to_duration(t: float):
    from builtin_interfaces.msg import Duration

    ns = max(0, round(float(t) * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def segment_to_arrays(msg) -> tuple[np.ndarray, np.ndarray]:
    """movement_interfaces/MovementSegment to absolute sensor times (n,) and positions (n, 3)."""
    t0 = stamp_to_s(msg.start)
    t = t0 + np.asarray(msg.times, dtype=float)
    x = np.array([(p.x, p.y, p.z) for p in msg.positions], dtype=float).reshape(-1, 3)
    return t, x


def arrays_to_segment(t: np.ndarray, x: np.ndarray, frame_id: str, camera: str = '', body_id: str = '',
                      movement_id: int = 0, decided_s: float | None = None, revision: int = 0):
    """Absolute times and positions (n, 3) of one movement to a MovementSegment (times relative to ``start``;
    the header stamp is ``decided_s``, the sensor time at which the end was decided, else the last sample)."""
    from geometry_msgs.msg import Point

    from movement_interfaces.msg import MovementSegment

    msg = MovementSegment()
    msg.header.frame_id = frame_id
    msg.camera, msg.body_id, msg.movement_id = camera, body_id, int(movement_id)
    msg.revision = int(revision)
    t = np.asarray(t, dtype=float)
    if len(t):
        msg.start, msg.end = s_to_stamp(t[0]), s_to_stamp(t[-1])
        # Relative to the stamp as sent (nanosecond-rounded), so start + times gives the sample times back.
        t0 = stamp_to_s(msg.start)
        msg.times = [float(v - t0) for v in t]
    msg.header.stamp = s_to_stamp(decided_s if decided_s is not None else (t[-1] if len(t) else 0.0))
    msg.positions = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in np.asarray(x, dtype=float)]
    return msg
