"""hri_bridge node: the detectors' bodies as ROS4HRI (REP-155) bodies, for HRI stacks that speak it.

Reads the bodies' frames that every motion detector puts on ``/tf`` (``[<camera>_]body_<id>_skeleton_frame`` in
its camera's skeleton frame, ``tf_rate_hz``) and publishes, under REP-155's absolute ``/humans/`` names:

- ``/humans/bodies/tracked`` (hri_msgs/IdsList): the ids of the bodies seen now, ``tracked_rate_hz`` times a
  second and at once when a body comes or goes;
- per body ``/humans/bodies/<id>/position`` (geometry_msgs/PointStamped): the origin of the body's frame (the
  middle of its shoulders) in its camera's skeleton frame;
- the body's REP-155 frame ``body_<id>`` on ``/tf``: REP-103 axes (x forward out of the chest, y left, z up) at
  the detector's body frame.

Ids are short random strings, one per appearance and never handed out twice (:mod:`movement_common.hri_ids`),
also after a detector restart (which reuses its own ``<sensor>_<n>`` ids: its silence ends them first). A body
is gone when its frame was not updated for ``body_timeout_s`` (wall time). Optional in the launch file
(``enable_hri_bridge:=true``).
"""

from __future__ import annotations

import re
import time

from geometry_msgs.msg import PointStamped
from hri_msgs.msg import IdsList
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from tf2_msgs.msg import TFMessage

from movement_common.house import matrix_quaternion
from movement_common.hri_ids import BodyIds, Tracked
from movement_common.layouts import PERSON_TO_REP103

from . import qos
from .diagnostics import NodeDiagnostics, event_input
from .faults import FaultLog
from .params import Param, declare_all
from .runner import run_node
from .tf import TfBroadcaster, transform

PARAMS = (
    Param('body_timeout_s', 1.0, 'a body whose frame was not updated for this long (wall time) is gone; keep it '
          'above 1 / the detectors\' tf_rate_hz', (0.05, 60.0)),
    Param('tracked_rate_hz', 10.0, '/humans/bodies/tracked per second (and at once on a change)', (0.1, 100.0)),
)
#: A detector body frame: optional camera prefix, the detector's body id.
BODY_FRAME = re.compile(r'^(?:(?P<camera>.+)_)?body_(?P<body>.+)_skeleton_frame$')
#: body_<id> (REP-103 axes) in the detector's person frame (x right, y up, z out of the back).
REP155_ROTATION = matrix_quaternion(PERSON_TO_REP103.T)


class HriBridgeNode(Node):
    def __init__(self) -> None:
        super().__init__('hri_bridge')
        self.p = declare_all(self, PARAMS)
        self.ids = BodyIds(self.p['body_timeout_s'])
        self.faults = FaultLog(self.get_logger().warning)
        self.tracked_pub = self.create_publisher(IdsList, '/humans/bodies/tracked', qos.RECOGNITION)
        self.position_pubs: dict[str, object] = {}
        self.tf = TfBroadcaster(self)
        self.create_subscription(TFMessage, '/tf', self.on_tf, qos.TF)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / self.p['tracked_rate_hz'], self.tick, clock=steady)
        self.create_timer(10.0, self.faults.summary, clock=steady)
        self.diagnostics = NodeDiagnostics(self, self.faults, [event_input('/tf')], extra=self.diagnostic_values)
        self.get_logger().info('ROS4HRI bodies from the detectors\' /tf body frames on /humans/bodies; ready')

    def on_tf(self, msg: TFMessage) -> None:
        self.diagnostics.input('/tf')
        now = time.monotonic()
        changed = False
        out = []
        for t in msg.transforms:
            m = BODY_FRAME.match(t.child_frame_id)
            if m is None or not t.header.frame_id:
                continue  # not a detector's body frame (e.g. our own body_<id>, which has no _skeleton_frame)
            body = self.ids.seen(t.header.frame_id, m.group('body'), now)
            if body.hri_id not in self.position_pubs:
                self.position_pubs[body.hri_id] = self.create_publisher(
                    PointStamped, f'/humans/bodies/{body.hri_id}/position', qos.MARKERS)
                self.get_logger().info(f'body {body.hri_id}: {m.group("body")} of {t.header.frame_id}')
                changed = True
            point = PointStamped()
            point.header = t.header
            v = t.transform.translation
            point.point.x, point.point.y, point.point.z = v.x, v.y, v.z
            self.position_pubs[body.hri_id].publish(point)
            out.append(transform(t.child_frame_id, f'body_{body.hri_id}', t.header.stamp, (0.0, 0.0, 0.0),
                                 REP155_ROTATION))
        self.tf.send(out)
        if changed:
            self.publish_tracked()

    def _gone(self, body: Tracked, why: str) -> None:
        pub = self.position_pubs.pop(body.hri_id, None)
        if pub is not None:
            self.destroy_publisher(pub)
        self.get_logger().info(f'body {body.hri_id} gone ({why})')

    def tick(self) -> None:
        gone = self.ids.expire(time.monotonic())
        for body in gone:
            self._gone(body, f'not seen for {self.p["body_timeout_s"]:.1f} s')
        self.publish_tracked()

    def publish_tracked(self) -> None:
        msg = IdsList(ids=self.ids.ids)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.tracked_pub.publish(msg)

    def diagnostic_values(self) -> dict[str, object]:
        return {'bodies tracked': len(self.ids.tracked), 'ids issued': len(self.ids.issued)}


def main(argv: list[str] | None = None) -> int:
    return run_node(HriBridgeNode, 'hri_bridge', argv)


if __name__ == '__main__':
    raise SystemExit(main())
