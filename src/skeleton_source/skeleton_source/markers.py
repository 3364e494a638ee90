"""The person as RViz/Foxglove markers: joints as a sphere list, bones as a line list, the hand highlighted."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from movement_common.layouts import Layout


def skeleton_markers(positions: np.ndarray, layout: Layout, frame_id: str, stamp, ns: str = 'skeleton',
                     body_id: int = 0) -> MarkerArray:
    """Markers for one body in its camera frame (positions as the layout gives them)."""
    pts = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in positions]
    finite = [bool(np.all(np.isfinite(p))) for p in positions]
    joints = Marker(type=Marker.SPHERE_LIST, action=Marker.ADD, ns=ns, id=body_id * 10)
    joints.scale.x = joints.scale.y = joints.scale.z = 0.05
    joints.color = ColorRGBA(r=0.2, g=0.6, b=1.0, a=1.0)
    joints.points = [p for p, ok in zip(pts, finite, strict=True) if ok]
    lines = Marker(type=Marker.LINE_LIST, action=Marker.ADD, ns=ns, id=body_id * 10 + 1)
    lines.scale.x = 0.02
    lines.color = ColorRGBA(r=0.8, g=0.8, b=0.8, a=1.0)
    lines.points = [q for a, b in layout.bones() if finite[a] and finite[b] for q in (pts[a], pts[b])]
    hand = Marker(type=Marker.SPHERE, action=Marker.ADD, ns=ns, id=body_id * 10 + 2)
    k = layout.index(layout.right_hand)
    hand.pose.position = pts[k] if finite[k] else Point()
    hand.pose.orientation.w = 1.0
    hand.scale.x = hand.scale.y = hand.scale.z = 0.09
    hand.color = ColorRGBA(r=1.0, g=0.3, b=0.1, a=1.0)
    out = MarkerArray()
    for m in (joints, lines, hand):
        m.header.frame_id = frame_id
        m.header.stamp = stamp
        m.pose.orientation.w = 1.0 if m is not hand else m.pose.orientation.w
        out.markers.append(m)
    return out
