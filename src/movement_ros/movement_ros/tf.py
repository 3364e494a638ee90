"""Transforms on ``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage) without tf2_ros, which is not on PyPI.

What tf2_ros's broadcasters do, in a few lines: ``/tf`` and ``/tf_static`` are absolute (one tree per ROS graph,
as every tf2 listener expects, whatever the node's namespace), QoS as tf2's (:data:`qos.TF`,
:data:`qos.TF_STATIC`); the static transforms go out as one latched message holding all of them, so a late
listener gets every one. On Jazzy ``tf2_msgs`` is the system package; here ``ros2_ws/setup.sh`` generates it
(``ros2_ws/interfaces``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from movement_common.house import StaticTransform

from . import qos


def transform(parent: str, child: str, stamp, translation: Sequence[float],
              rotation_xyzw: Sequence[float]) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp = stamp
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in translation)
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in rotation_xyzw)
    return t


class TfBroadcaster:
    """``/tf`` for moving frames (the bodies)."""

    def __init__(self, node):
        self.pub = node.create_publisher(TFMessage, '/tf', qos.TF)

    def send(self, transforms: list[TransformStamped]) -> None:
        if transforms:
            self.pub.publish(TFMessage(transforms=transforms))


class StaticTfBroadcaster:
    """``/tf_static`` for fixed frames (the house's cameras): one latched message with all of them."""

    def __init__(self, node):
        self.node = node
        self.pub = node.create_publisher(TFMessage, '/tf_static', qos.TF_STATIC)

    def send(self, transforms: Iterable[StaticTransform]) -> int:
        stamp = self.node.get_clock().now().to_msg()
        msgs = [transform(t.parent, t.child, stamp, t.translation, t.rotation_xyzw) for t in transforms]
        if msgs:
            self.pub.publish(TFMessage(transforms=msgs))
        return len(msgs)
