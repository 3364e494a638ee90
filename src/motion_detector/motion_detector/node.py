"""motion_detector node: Autotag motion detection on the right hand; hands on its person-frame trajectory.

Subscribes ``skeleton`` (movement_interfaces/Skeleton). Publishes, per frame with
a tracked hand, ``right_hand`` (geometry_msgs/PointStamped); ``motion/active``
(std_msgs/Bool, with every hand point: whether a movement is in progress); and at each movement's
end ``motion/segment`` (nav_msgs/Path, one stamped pose per frame, gaps bridged; the
header stamp is the sensor time of the frame at which the end was decided).
Coordinates are in the person frame (:mod:`motion_detector.person_frame`) unless
``output_frame`` is ``common`` (camera position, common axes) or ``camera``
(the layout's raw camera coordinates). Detected movements are written as an
Autotag-style tag file to ``tag_file`` after each movement, and to the path sent
on ``~/write_tags`` (std_msgs/String) on request.

``~/stats`` (std_msgs/String, JSON, latched) counts the skeleton messages received,
every ``STATS_EVERY`` messages, every half second of wall time while it changes and
at the end, so an evaluation can compare them with the frames the source published
(dropped frames), and a replay can hold back when the detector falls behind.

Bad input never stops the node: each kind is logged once, then counted.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Bool, String

from movement_common.layouts import LAYOUTS
from movement_interfaces.msg import Skeleton
from movement_ros import qos
from movement_ros.conversions import arrays_to_path, s_to_stamp, stamp_to_s
from movement_ros.faults import FaultLog
from movement_ros.params import Param, declare_all
from movement_ros.runner import run_node

from .detection import DetectorConfig, MotionSegmenter
from .person_frame import PersonFrame
from .skeleton_input import read_frame

_D = DetectorConfig()
#: ``~/stats`` goes out every this many skeleton messages (1 s of a 30 Hz camera, 0.1 s at rate 10).
STATS_EVERY = 30
PARAMS = (
    Param('layout', 'auto', 'skeleton layout; auto = from the message (layout field, else joint count)',
          choices=('auto', *LAYOUTS)),
    Param('joint', '', 'joint to follow; empty = the layout\'s right hand'),
    Param('body_id', -1, 'body to follow; -1 = the first body seen', (-1, 2**31 - 1)),
    Param('output_frame', 'person', 'person (shoulders/spine frame), common (camera, common axes) or camera (raw)',
          choices=('person', 'common', 'camera')),
    Param('frame_tau_s', 1.0, 'smoothing time constant of the person frame', (0.0, 60.0)),
    Param('clock_jump_s', 1.0, 'a stamp this far back is a clock jump (looping bag): start afresh', (0.01, 3600.0)),
    Param('window_s', _D.window_s, 'sliding-average window of the frame-to-frame velocity', (0.02, 5.0)),
    Param('threshold', _D.threshold, 'fixed threshold on the filtered hand speed, m/s', (0.001, 10.0)),
    Param('auto_threshold', _D.auto_threshold, 'threshold from the noise floor instead of the fixed one'),
    Param('noise_factor', _D.noise_factor, 'automatic threshold = noise_factor x noise floor', (1.0, 100.0)),
    Param('min_threshold', _D.min_threshold, 'the automatic threshold never goes below this, m/s', (0.0, 10.0)),
    Param('noise_window_s', _D.noise_window_s, 'history of the noise floor estimate', (1.0, 600.0)),
    Param('hysteresis', _D.hysteresis, 'a movement ends below hysteresis x threshold', (0.05, 1.0)),
    Param('min_duration_s', _D.min_duration_s, 'shorter movements are dropped', (0.0, 60.0)),
    Param('merge_gap_s', _D.merge_gap_s, 'pauses shorter than this do not end a movement', (0.0, 10.0)),
    Param('max_duration_s', _D.max_duration_s, 'longer movements are cut here', (0.1, 600.0)),
    Param('pad_s', _D.pad_s, 'context added before and after each movement', (0.0, 2.0)),
    Param('max_bridge_s', _D.max_bridge_s, 'longest untracked gap bridged inside a movement', (0.0, 5.0)),
    Param('max_missing_fraction', _D.max_missing_fraction, 'movements with more untracked frames are dropped',
          (0.0, 1.0)),
    Param('pen_depth_m', _D.pen_depth_m, 'virtual pen: hand this far in front of the shoulders writes; 0 = off',
          (0.0, 2.0)),
    Param('pen_window_s', _D.pen_window_s, 'averaging time of the pen depth', (0.0, 2.0)),
    Param('plane_only', _D.plane_only, 'measure displacement in the writing plane (person x, y) only'),
    Param('max_depth_ratio', _D.max_depth_ratio, 'depth speed above this x in-plane speed is reaching; 0 = off',
          (0.0, 100.0)),
    Param('refine_s', _D.refine_s, 'boundaries snap to the slowest instant this close; 0 = off', (0.0, 2.0)),
    Param('refine_window_s', _D.refine_window_s, 'speed averaging window of the boundary refinement', (0.02, 2.0)),
    Param('lag_fraction', _D.lag_fraction, 'boundaries move back by this fraction of window_s', (0.0, 1.0)),
    Param('tag_file', '', 'if set, the detected movements are (re)written there as an Autotag XML/CSV tag file'),
)


class MotionDetectorNode(Node):
    def __init__(self) -> None:
        super().__init__('motion_detector')
        self.p = declare_all(self, PARAMS)
        cfg = DetectorConfig(**{k: self.p[k] for k in DetectorConfig.names()})
        self.segmenter = MotionSegmenter(cfg)
        self.frame = PersonFrame(self.p['frame_tau_s'])
        self.faults = FaultLog(self.get_logger().warning)
        self.hand_pub = self.create_publisher(PointStamped, 'right_hand', qos.HAND)
        self.active_pub = self.create_publisher(Bool, 'motion/active', qos.ACTIVE)
        self.segment_pub = self.create_publisher(PathMsg, 'motion/segment', qos.SEGMENT)
        self.create_subscription(Skeleton, 'skeleton', self.on_skeleton, qos.SKELETON)
        self.create_subscription(String, '~/write_tags', self.on_write_tags, 10)
        self.create_timer(10.0, self.faults.summary, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.stats_pub = self.create_publisher(String, '~/stats', qos.STATE)
        self.create_timer(0.5, self.publish_stats, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.n_received = 0
        self._stats_sent = -1
        self.active_pub.publish(Bool(data=False))
        self.body_id: int | None = None if self.p['body_id'] < 0 else int(self.p['body_id'])
        self.last_t: float | None = None
        self.now_t = 0.0
        self.camera_frame = ''
        self.layout = None
        self.detected: list[tuple[float, float]] = []
        self.n_frames = 0
        self.n_dropped = 0
        self.get_logger().info(
            f'following {self.p["joint"] or "the right hand"} ({self.p["layout"]} layout), output frame '
            f'{self.p["output_frame"]}, threshold {"auto" if cfg.auto_threshold else cfg.threshold}; ready')

    # -- input -------------------------------------------------------------------------------------
    def on_skeleton(self, msg: Skeleton) -> None:
        self.n_received += 1
        if self.n_received % STATS_EVERY == 0:
            self.publish_stats()
        if self.body_id is None:
            self.body_id = int(msg.body_id)
        elif msg.body_id != self.body_id:
            self.faults.report('other body', f'body {msg.body_id} ignored, following body {self.body_id}')
            return
        t = stamp_to_s(msg.header.stamp)
        if self.last_t is not None:
            if t == self.last_t:
                self.faults.report('duplicate stamp', f'{t:.3f} s twice')
                return
            if t < self.last_t - self.p['clock_jump_s']:
                self.faults.report('clock jump', f'{self.last_t:.3f} s -> {t:.3f} s; detection restarts')
                self._restart()
            elif t < self.last_t:
                self.faults.report('stamp out of order', f'{t:.3f} s after {self.last_t:.3f} s')
                return
        self.last_t = t
        self.n_frames += 1
        positions = np.array([(p.x, p.y, p.z) for p in msg.positions], dtype=float).reshape(-1, 3)
        conf = np.frombuffer(bytes(msg.confidence), dtype=np.uint8) if len(msg.confidence) else np.zeros(0, np.uint8)
        frame = read_frame(positions, conf, list(msg.joint_names), msg.layout, self.p['layout'], self.p['joint'])
        for kind, detail in frame.faults:
            self.faults.report(kind, detail)
        if frame.layout is not None:
            self.layout = frame.layout
            self.camera_frame = msg.header.frame_id or frame.layout.frame_id
        if frame.torso is not None:
            self.frame.update(t, *frame.torso)
        # The detector works in the person frame (writing plane, virtual pen depth) whatever the output frame.
        hand = None if frame.hand is None else self.frame.to_person(frame.hand[None, :])[0]
        self.now_t = t
        for event in self.segmenter.push(t, hand):
            self.on_event(event)
        if hand is not None:
            p = self.to_output(hand[None, :])[0]
            out = PointStamped()
            out.header.stamp = msg.header.stamp
            out.header.frame_id = self.output_frame_id
            out.point.x, out.point.y, out.point.z = float(p[0]), float(p[1]), float(p[2])
            self.hand_pub.publish(out)
            # The state goes with every hand point (see movement_ros.qos.ACTIVE): in step with the hand.
            self.active_pub.publish(Bool(data=self.segmenter.in_movement))

    def publish_stats(self) -> None:
        """Skeleton messages received (every one, before any check), published when it changed."""
        if self.n_received == self._stats_sent:
            return
        self._stats_sent = self.n_received
        self.stats_pub.publish(String(data=json.dumps({'received': self.n_received, 'frames': self.n_frames,
                                                        'movements': len(self.detected)})))

    def _restart(self) -> None:
        if self.segmenter.in_movement:
            self.get_logger().warning('movement in progress abandoned at a clock jump')
            self.active_pub.publish(Bool(data=False))
        self.segmenter.reset()
        self.frame.reset()

    # -- output ------------------------------------------------------------------------------------
    @property
    def output_frame_id(self) -> str:
        return {'person': 'person', 'common': f'{self.camera_frame}_common'}.get(self.p['output_frame'],
                                                                                   self.camera_frame)

    def to_output(self, points: np.ndarray) -> np.ndarray:
        """Person-frame points in the chosen output frame."""
        if self.p['output_frame'] == 'person':
            return points
        common = self.frame.to_camera(points)
        if self.p['output_frame'] == 'camera' and self.layout is not None:
            return self.layout.from_common(common)
        return common

    def on_event(self, event) -> None:
        if event.kind == 'start':
            self.frame.frozen = True  # one movement, one frame
            return
        if event.kind == 'end':
            seg = event.segment
            path = arrays_to_path(seg.t, self.to_output(seg.x), self.output_frame_id)
            # The header carries the sensor time at which the end was decided (the poses carry the movement's
            # own times), so the detector's decision delay can be measured whatever the replay rate.
            path.header.stamp = s_to_stamp(max(self.now_t, float(seg.t[-1])))
            self.segment_pub.publish(path)
            self.detected.append((seg.start, seg.end))
            note = f', {seg.n_bridged} untracked frames bridged' if seg.n_bridged else ''
            note += ', cut at max_duration_s' if seg.cut else ''
            self.get_logger().info(f'movement {seg.start:.2f}-{seg.end:.2f} s ({len(seg.t)} frames{note})')
            if self.p['tag_file']:
                self.write_tags(self.p['tag_file'])
        elif event.kind == 'drop':
            self.n_dropped += 1
            a, b = event.span
            if 'shorter' in event.reason:
                self.get_logger().debug(f'movement {a:.2f}-{b:.2f} s ignored: {event.reason}')
            else:
                self.get_logger().warning(f'movement {a:.2f}-{b:.2f} s dropped: {event.reason}')
        self.frame.frozen = False

    def on_write_tags(self, msg: String) -> None:
        self.write_tags(msg.data or self.p['tag_file'])

    def write_tags(self, path: str) -> None:
        """Autotag-style export of the movements detected so far (label ``movement``, to be named by a person)."""
        from movement_common.tags import Tag, TagError, write_tags

        if not path:
            self.get_logger().warning('write_tags: no path given and no tag_file parameter')
            return
        try:
            write_tags(Path(path), [Tag('movement', a, b, source='motion_detector') for a, b in self.detected])
        except (TagError, OSError) as exc:
            self.faults.report('tag file not written', str(exc))

    def close(self) -> None:
        self.publish_stats()
        self.get_logger().info(f'{self.n_received} skeleton messages received, {self.n_frames} frames, '
                               f'{len(self.detected)} movements, '
                               f'{self.n_dropped} dropped or ignored')
        self.faults.summary(final=True)




def main(argv: list[str] | None = None) -> int:
    return run_node(MotionDetectorNode, 'motion_detector', argv)


if __name__ == '__main__':
    sys.exit(main())
