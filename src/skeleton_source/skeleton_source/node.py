"""skeleton_source node: replays skeleton bags as ``ros2 bag play --clock`` would.

Publishes every frame on ``skeleton`` (movement_interfaces/Skeleton; Azure Kinect
MarkerArray bags are converted) at its bag time scaled by ``rate``, and ``/clock``
(rosgraph_msgs/Clock) with the bag time before each frame, so nodes with
``use_sim_time`` see the recording's time. Optional MarkerArray on
``markers_topic`` for RViz/Foxglove, throttled to ``markers_rate_hz`` of wall time.
Logs progress every ``progress_period_s``. At the end it exits (``on_end: exit``,
the process ends with status 0) or stays up publishing nothing (``idle``).

The node itself runs on wall time (it is the clock source); it spins in the main
thread between frames, so its parameter services stay responsive.
"""

from __future__ import annotations

import sys
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from movement_common.bags import SKELETON_TYPE, serialize_skeleton
from movement_interfaces.msg import Skeleton
from movement_ros import qos
from movement_ros.params import Param, declare_all
from movement_ros.runner import run_node

from .markers import skeleton_markers
from .replay import Pacer, check_bags, schedule

PARAMS = (
    Param('bags', Parameter.Type.STRING_ARRAY, 'bag directories to replay, one after the other'),
    Param('rate', 1.0, 'replay speed factor (1 = real time; 10 or more for evaluation)', (0.01, 100.0)),
    Param('loop', False, 'start again at the end (bag time jumps back, as ros2 bag play --loop)'),
    Param('start_offset', 0.0, 'seconds of each bag to skip at its start', (0.0, 1e6)),
    Param('topics', Parameter.Type.STRING_ARRAY, 'skeleton topics to play; empty = every skeleton topic'),
    Param('body_ids', Parameter.Type.INTEGER_ARRAY, 'bodies to play; empty = all'),
    Param('publish_clock', True, 'publish /clock from the bag time'),
    Param('markers_topic', '', 'MarkerArray topic for RViz/Foxglove; empty = no markers'),
    Param('markers_rate_hz', 15.0, 'at most this many marker messages per second of wall time', (0.1, 120.0)),
    Param('on_end', 'exit', 'at the end of the bags: exit (status 0) or idle', choices=('exit', 'idle')),
    Param('end_delay_s', 1.0, 'wall seconds to wait after the last frame before exiting', (0.0, 60.0)),
    Param('wait_for_subscribers', 0, 'wait until this many skeleton subscribers have matched', (0, 100)),
    Param('wait_timeout_s', 15.0, 'longest wait for them', (0.0, 600.0)),
    Param('progress_period_s', 10.0, 'wall seconds between progress lines', (0.5, 3600.0)),
)


class SkeletonSourceNode(Node):
    def __init__(self) -> None:
        super().__init__('skeleton_source')
        self.p = declare_all(self, PARAMS)
        self.durations = check_bags(self.p['bags'])
        self.pub = self.create_publisher(Skeleton, 'skeleton', qos.SKELETON)
        self.clock_pub = self.create_publisher(Clock, '/clock', qos.CLOCK) if self.p['publish_clock'] else None
        self.marker_pub = (self.create_publisher(MarkerArray, self.p['markers_topic'], qos.MARKERS)
                           if self.p['markers_topic'] else None)
        self.frames = schedule(self.p['bags'], self.p['start_offset'], self.p['loop'], self.p['topics'],
                               self.p['body_ids'])
        self.pacer = Pacer(self.p['rate'])
        self.n = 0
        self.get_logger().info(
            f'replaying {len(self.p["bags"])} bag(s) ({sum(self.durations):.1f} s) at rate {self.p["rate"]}'
            f'{", looping" if self.p["loop"] else ""}')

    def play(self, executor: SingleThreadedExecutor) -> None:
        """Publish every frame when due, spinning in between."""
        self._wait_for_subscribers(executor)
        total = sum(self.durations)
        next_progress = time.monotonic() + self.p['progress_period_s']
        next_marker = 0.0
        started = time.monotonic()
        last = None
        for item in self.frames:
            frame = item.frame
            due = self.pacer.due(item.bag_time_s, time.monotonic())
            while True:
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                executor.spin_once(timeout_sec=min(wait, 0.05))
            if self.clock_pub is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(int(frame.log_time_ns), 1_000_000_000)
                self.clock_pub.publish(c)
            # A Skeleton goes out as its recorded bytes (like ros2 bag play); a MarkerArray body is converted.
            self.pub.publish(frame.raw if frame.msgtype == SKELETON_TYPE and frame.raw else serialize_skeleton(frame))
            self.n += 1
            now = time.monotonic()
            if self.marker_pub is not None and now >= next_marker:
                next_marker = now + 1.0 / self.p['markers_rate_hz']
                stamp = Clock().clock
                stamp.sec, stamp.nanosec = divmod(int(frame.stamp_ns), 1_000_000_000)
                self.marker_pub.publish(skeleton_markers(frame.positions, frame.layout,
                                                         frame.frame_id or frame.layout.frame_id, stamp,
                                                         body_id=frame.body_id))
            if now >= next_progress:
                next_progress = now + self.p['progress_period_s']
                self.get_logger().info(f'bag {item.bag_index + 1}/{len(self.p["bags"])}, loop {item.loop}: '
                                       f'{item.offset_s:.1f} of {total:.1f} s, {self.n} frames, '
                                       f'{self.n / max(1e-9, now - started):.0f} frames/s')
            last = item
        self.get_logger().info(f'end of replay: {self.n} frames in {time.monotonic() - started:.1f} s'
                               + (f' (bag time {last.offset_s:.1f} s)' if last else ''))

    def _wait_for_subscribers(self, executor: SingleThreadedExecutor) -> None:
        want = self.p['wait_for_subscribers']
        deadline = time.monotonic() + self.p['wait_timeout_s']
        while want and self.pub.get_subscription_count() < want and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if want and self.pub.get_subscription_count() < want:
            self.get_logger().warning(f'starting with {self.pub.get_subscription_count()} of {want} subscribers')


def main(argv: list[str] | None = None) -> int:
    return run_node(SkeletonSourceNode, 'skeleton_source', argv, run=_run)


def _run(node: SkeletonSourceNode, executor: SingleThreadedExecutor) -> None:
    node.play(executor)
    if node.p['on_end'] == 'exit':
        end = time.monotonic() + node.p['end_delay_s']
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        return
    node.get_logger().info('idle (on_end: idle); Ctrl-C to stop')
    executor.spin()


if __name__ == '__main__':
    sys.exit(main())
