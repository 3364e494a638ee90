"""Made-up kinect_v1 skeletons for the graph tests' feeders: a standing body and a hand that writes a circle.

Camera coordinates of kinect_v1 are the common axes (x the sensor's left, y up, z towards the person).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point

from movement_common.layouts import KINECT_V1
from movement_interfaces.msg import Skeleton
from movement_ros.conversions import s_to_stamp
from movement_synthesis.testing import standing_skeleton

LAY = KINECT_V1
REST = np.array([0.25, -0.1, 1.9])


def body(hand: np.ndarray, x0: float = 0.0) -> np.ndarray:
    """A standing skeleton 2 m away (shifted ``x0`` sideways) with the right hand at ``hand`` (+ the shift)."""
    return standing_skeleton(hand, x0, LAY)


def skeleton(t: float, pos: np.ndarray, conf=None, layout='kinect_v1', names=None, body_id: int = 1,
             frame_id: str = 'kinect_v1_skeleton_frame') -> Skeleton:
    m = Skeleton()
    m.header.stamp = s_to_stamp(t)
    m.header.frame_id = frame_id
    m.body_id = body_id
    m.layout = layout
    m.joint_names = list(LAY.joints) if names is None else names
    m.positions = [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in pos]
    m.confidence = [2] * len(pos) if conf is None else conf
    return m


def writing_hands(rest: np.ndarray = REST) -> list[np.ndarray]:
    """Hand positions, one per 1/30 s: rest, rise into the writing plane, a circle, lower, rest (~7 s)."""
    plane = np.array([0.2, 0.4, 1.6])
    out = [rest.copy() for _ in range(60)]
    out += [rest + (plane - rest) * (k + 1) / 20 for k in range(20)]
    for k in range(60):
        a = np.pi * (1 - np.cos(np.pi * k / 59))
        out.append(plane + 0.15 * np.array([np.sin(a), 1 - np.cos(a), 0.0]))
    out += [plane + (rest - plane) * (k + 1) / 20 for k in range(20)]
    out += [rest.copy() for _ in range(60)]
    return out
