"""One body at one instant (:class:`SkeletonFrame`) and its ``movement_interfaces/msg/Skeleton`` message."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..layouts import Layout
from .typestore import SKELETON_TYPE, typestore

NOT_TRACKED, INFERRED, TRACKED = 0, 1, 2
# --- frames ---------------------------------------------------------------------------------------------

@dataclass
class SkeletonFrame:
    """One body at one instant, as a bag holds it.

    ``positions`` (J, 3) are metres in the layout's own camera frame ``frame_id``;
    ``confidence`` (J,) holds NOT_TRACKED (0), INFERRED (1) or TRACKED (2) per joint.
    """

    stamp_ns: int
    body_id: int
    layout: Layout
    positions: np.ndarray
    confidence: np.ndarray
    frame_id: str = ''
    topic: str = ''
    #: 0-based index of the message on its topic (bag time order).
    index: int = -1
    #: Bag (receive) timestamp of the message.
    log_time_ns: int = 0
    msgtype: str = SKELETON_TYPE
    #: The serialised message the frame came from (a MarkerArray may hold several bodies) and its connection.
    raw: bytes | None = field(default=None, repr=False)
    connection: Any = field(default=None, repr=False)

    @property
    def stamp_s(self) -> float:
        return self.stamp_ns * 1e-9

    def common(self) -> np.ndarray:
        """Positions in the common Kinect skeleton-space axes (x person's right, y up, z sensor to person)."""
        return self.layout.to_common(self.positions)

    def joint(self, name: str, common: bool = True) -> np.ndarray:
        """Position of one joint (common axes unless ``common=False``)."""
        p = self.positions[self.layout.index(name)]
        return self.layout.to_common(p) if common else p.copy()

    def right_hand(self) -> tuple[np.ndarray, int]:
        """The right hand in common axes and its confidence: what the recognizers follow."""
        k = self.layout.index(self.layout.right_hand)
        return self.layout.to_common(self.positions[k]), int(self.confidence[k])


def format_ns(ns: int) -> str:
    """Nanoseconds as exact decimal seconds (floats would blur the last digits of epoch times)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return f'{sec}.{nsec:09d}'


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def skeleton_message(frame: SkeletonFrame) -> Any:
    """A rosbags ``movement_interfaces/msg/Skeleton`` for ``frame``."""
    store = typestore()
    types = store.types
    time_cls, header_cls = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    point_cls, skel_cls = types['geometry_msgs/msg/Point'], types[SKELETON_TYPE]
    sec, nsec = divmod(int(frame.stamp_ns), 1_000_000_000)
    pos = np.asarray(frame.positions, dtype=float)
    return skel_cls(
        header=header_cls(stamp=time_cls(sec=sec, nanosec=nsec), frame_id=frame.frame_id or frame.layout.frame_id),
        body_id=int(frame.body_id), layout=frame.layout.name, joint_names=list(frame.layout.joints),
        positions=[point_cls(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pos],
        confidence=np.asarray(frame.confidence, dtype=np.uint8))


def serialize_skeleton(frame: SkeletonFrame) -> bytes:
    """CDR bytes of the ``Skeleton`` message of ``frame`` (rclpy publishers accept them as is)."""
    return bytes(typestore().serialize_cdr(skeleton_message(frame), SKELETON_TYPE))
