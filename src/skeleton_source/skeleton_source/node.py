"""skeleton_source node: replays skeleton bags as ``ros2 bag play --clock`` would.

Publishes every frame on ``skeleton`` (movement_interfaces/Skeleton; Azure Kinect
MarkerArray bags are converted) at its bag time scaled by ``rate``, and ``/clock``
(rosgraph_msgs/Clock) with the bag time before each frame, so nodes with
``use_sim_time`` see the recording's time. Optional MarkerArray on
``markers_topic`` for RViz/Foxglove, throttled to ``markers_rate_hz`` of wall time.
Logs progress every ``progress_period_s``. ``condition`` (``original``,
``broken-pen``, ``snr:DB``, ``broken-pen+snr:DB``) corrupts the frames of each
tagged movement before they are published (:mod:`skeleton_source.condition`,
seeded by ``seed``). ``~/stats`` (std_msgs/String, JSON, latched) is the replay's
record for ``movrec replay-eval`` (frames published in all and per bag, pacing origin, how late
frames went out: p50/p99/max ms, so an evaluation can count dropped frames, map wall time to bag
time and tell a real-time replay from one that fell behind; the last line of the replay logs it as
``stats {...}`` for ``movrec scale-bench``); operations read
``/diagnostics`` (frames published, rate, time held). With ``max_lag_frames`` > 0 the replay
holds back while it is more than that many frames ahead of what the motion detector
reports as received (``lag_topic``, std_msgs/UInt64), and shifts its pacing by the time held: on a
saturated machine a fast replay slows down instead of overflowing the detector's
queue (reliable keep-last 600) and losing frames. A hold lasts at most ``lag_timeout_s``; a detector whose count
then still does not move holds nothing more until it counts again. Time held is in ``~/stats``. After the last
frame it waits, the same way, until the detector has counted every frame (a graph stopped at the source's end
would lose the detector's queue, and with it the last movement). At the end it
exits (``on_end: exit``, the process ends with status 0) or stays up publishing nothing (``idle``).

With ``live`` it plays as a live driver would: each frame stamped with the wall time at which it is due (its
capture time, so a late replay does not bunch the stamps; only the header's stamp bytes are rewritten), sent best
effort (sensor-data QoS), no /clock: the graph runs on wall time, as on a robot.

Before the first frame it waits (at most ``wait_timeout_s``) for ``wait_for_subscribers`` skeleton
subscribers and for every latched ``std_msgs/Bool`` topic in ``wait_for_ready`` to be true (the
recognizers' ``~/ready``: model loaded, inputs connected), so under ``ros2 launch`` too the first
letter is not lost.

The node itself runs on wall time (it is the clock source); it spins in the main
thread between frames, so its parameter services stay responsive.
"""

from __future__ import annotations

import json
import sys
import time
from functools import partial

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, String, UInt64
from visualization_msgs.msg import MarkerArray

from movement_common.bags import SKELETON_TYPE, BagError, SkeletonBagReader, find_tag_file, serialize_skeleton
from movement_common.tags import read_tags
from movement_interfaces.msg import Skeleton
from movement_ros import qos
from movement_ros.diagnostics import NodeDiagnostics
from movement_ros.faults import FaultLog
from movement_ros.params import Param, ParameterRangeError, declare_all
from movement_ros.runner import run_node, spin

from .condition import StreamCondition
from .lag_governor import LagGovernor
from .markers import skeleton_markers
from .replay import Lateness, Pacer, check_bags, restamp_cdr, schedule

#: The end of replay waits for the detector's count at most this long after it last moved (it reports every 0.5 s).
END_QUIET_S = 3.0
#: With ``live``: wall seconds between the subscribers' match and the first frame.
LIVE_SETTLE_S = 1.0

PARAMS = (
    Param('bags', Parameter.Type.STRING_ARRAY, 'bag directories to replay, one after the other (or together)'),
    Param('together', False, 'play every bag at once on one sensor clock, merged by time (one bag per camera, '
          'as ros2 bag play a b); default: one after the other'),
    Param('output_topics', Parameter.Type.STRING_ARRAY, 'one Skeleton topic per bag (e.g. living_room/skeleton) '
          'for several cameras; empty = every bag on skeleton'),
    Param('rate', 1.0, 'replay speed factor (1 = real time; 10 or more for evaluation)', (0.01, 100.0)),
    Param('loop', False, 'start again at the end (bag time jumps back, as ros2 bag play --loop)'),
    Param('start_offset', 0.0, 'seconds of each bag to skip at its start', (0.0, 1e6)),
    Param('duration', 0.0, 'seconds of each bag to play after start_offset; 0 = to the end', (0.0, 1e6)),
    Param('condition', 'original', 'test condition applied to each tagged movement: original, broken-pen, '
          'snr:DB or broken-pen+snr:DB'),
    Param('seed', 0, 'seed of the condition (per tag: seed, tag index)', (0, 2**31 - 1)),
    Param('max_lag_frames', 0, 'hold the replay while this many frames ahead of the detector\'s received count; '
          '0 = never (as ros2 bag play)', (0, 100000)),
    Param('lag_topic', 'motion_detector/frames_received', 'frames the detector received (std_msgs/UInt64, latched)'),
    Param('lag_timeout_s', 30.0, 'longest hold before the replay goes on regardless (and warns)', (0.1, 3600.0)),
    Param('topics', Parameter.Type.STRING_ARRAY, 'skeleton topics to play; empty = every skeleton topic'),
    Param('body_ids', Parameter.Type.INTEGER_ARRAY, 'bodies to play; empty = all'),
    Param('publish_clock', True, 'publish /clock from the bag time'),
    Param('live', False, 'play as a live driver would: every frame stamped with the wall time at which it is due '
          '(its capture time; the bag\'s frame spacing, so a late replay does not bunch the stamps), published '
          'best effort (sensor-data QoS), no /clock; the graph then runs on wall time (use_sim_time false)'),
    Param('markers_topic', '', 'MarkerArray topic for RViz/Foxglove; empty = no markers'),
    Param('markers_rate_hz', 15.0, 'at most this many marker messages per second of wall time', (0.1, 120.0)),
    Param('on_end', 'exit', 'at the end of the bags: exit (status 0) or idle', choices=('exit', 'idle')),
    Param('end_delay_s', 1.0, 'wall seconds to wait after the last frame before exiting', (0.0, 60.0)),
    Param('wait_for_subscribers', 0, 'wait until this many skeleton subscribers have matched on every output '
          'topic', (0, 100)),
    Param('wait_for_ready', Parameter.Type.STRING_ARRAY, 'latched std_msgs/Bool topics that must be true before '
          'the replay starts (e.g. dmp_recognizer/ready)'),
    Param('wait_timeout_s', 15.0, 'longest wait for the subscribers and the ready topics', (0.0, 600.0)),
    Param('progress_period_s', 10.0, 'wall seconds between progress lines', (0.5, 3600.0)),
)


class SkeletonSourceNode(Node):
    def __init__(self) -> None:
        super().__init__('skeleton_source')
        self.p = declare_all(self, PARAMS)
        self.durations = check_bags(self.p['bags'])
        outputs = list(self.p['output_topics'])
        if outputs and len(outputs) != len(self.p['bags']):
            raise ParameterRangeError(f'parameter output_topics: {len(outputs)} topics for {len(self.p["bags"])} '
                                      'bags (one per bag, or none)')
        if self.p['together'] and self.p['max_lag_frames'] > 0 and len(set(outputs)) > 1:
            raise ParameterRangeError('parameter max_lag_frames: the replay can wait for one detector only; '
                                      'with several cameras (output_topics) set it to 0')
        out_qos = qos.SENSOR if self.p['live'] else qos.SKELETON
        self.pub = self.create_publisher(Skeleton, outputs[0] if outputs else 'skeleton', out_qos)
        #: Publisher per bag (the same one for every bag unless output_topics names one topic per camera).
        by_topic = {outputs[0] if outputs else 'skeleton': self.pub}
        for topic in outputs:
            by_topic.setdefault(topic, self.create_publisher(Skeleton, topic, out_qos))
        self.bag_pubs = [by_topic[t] for t in outputs] if outputs else [self.pub] * len(self.p['bags'])
        self.clock_pub = (self.create_publisher(Clock, '/clock', qos.CLOCK)
                          if self.p['publish_clock'] and not self.p['live'] else None)
        self.marker_pub = (self.create_publisher(MarkerArray, self.p['markers_topic'], qos.MARKERS)
                           if self.p['markers_topic'] else None)
        self.frames = schedule(self.p['bags'], self.p['start_offset'], self.p['loop'], self.p['topics'],
                               self.p['body_ids'], duration_s=self.p['duration'], together=self.p['together'])
        self.conditions = self._conditions()
        self.stats_pub = self.create_publisher(String, '~/stats', qos.STATE)
        self.pacer = Pacer(self.p['rate'])
        self.n = 0
        #: Frames published per bag (per camera when playing ``together``), and how late they went out.
        self.n_by_bag = [0] * len(self.p['bags'])
        self.late = Lateness()
        self.n_withheld = 0
        self.origin: tuple[float, float] | None = None  # (wall time.time(), bag time) of the first frame
        #: Back-pressure against the detector's count (the rules are in :mod:`skeleton_source.lag_governor`).
        self.governor = LagGovernor(self.p['max_lag_frames'], self.p['lag_timeout_s'], end_quiet_s=END_QUIET_S)
        if self.governor.enabled:
            self.create_subscription(UInt64, self.p['lag_topic'], self.on_lag_count, qos.LATCHED)
        self.ready = {topic: False for topic in self.p['wait_for_ready']}
        for topic in self.ready:
            self.create_subscription(Bool, topic, partial(self.on_ready, topic), qos.LATCHED)
        self.faults = FaultLog(self.get_logger().warning)
        self.diagnostics = NodeDiagnostics(self, self.faults, (), extra=self.diagnostic_values)
        self.get_logger().info(
            f'replaying {len(self.p["bags"])} bag(s) ({sum(self.durations):.1f} s) at rate {self.p["rate"]}'
            f'{", looping" if self.p["loop"] else ""}, condition {self.p["condition"]} (seed {self.p["seed"]})')

    def _conditions(self) -> list[StreamCondition]:
        """One planned condition per bag; a corrupting condition needs the bag's tags (where the letters are)."""
        out = []
        for bag in self.p['bags']:
            try:
                cond = StreamCondition(self.p['condition'], [], self.p['seed'])
            except ValueError as exc:  # an unknown condition stops the node with one [FATAL] line
                raise ParameterRangeError(f'parameter condition: {exc}') from None
            if not cond.is_original:
                tag_file = find_tag_file(bag)
                if tag_file is None:
                    raise BagError(f'{bag}: condition {self.p["condition"]!r} needs the bag\'s tags.xml/tags.csv')
                cond = StreamCondition(cond.condition, read_tags(tag_file), self.p['seed'])
                with SkeletonBagReader(bag, check=False) as reader:
                    cond.plan(reader.frames())
            out.append(cond)
        return out

    @property
    def received(self) -> int | None:
        """The detector's count of frames received, in this replay's numbering (None until it reports)."""
        return self.governor.received

    @property
    def held_s(self) -> float:
        """Wall seconds held for the detector in all."""
        return self.governor.held_s

    @property
    def n_holds(self) -> int:
        return self.governor.n_holds

    @property
    def end_wait_s(self) -> float:
        """Wall seconds the end waited for the detector to count the last frames."""
        return self.governor.end_wait_s

    def on_lag_count(self, msg: UInt64) -> None:
        if self.governor.report(int(msg.data), self.n):
            self.get_logger().warning(f'{self.p["lag_topic"]}: the detector restarted; lag counted afresh')

    def on_ready(self, topic: str, msg: Bool) -> None:
        self.ready[topic] = bool(msg.data)

    def diagnostic_values(self) -> dict[str, object]:
        return {'frames published': self.n, 'withheld by the condition': self.n_withheld, 'rate': self.p['rate'],
                'held for the detector (s)': f'{self.held_s:.1f}', 'holds': self.n_holds,
                'detector behind (frames)': '-' if self.received is None else self.n - self.received}

    def _hold(self, executor: SingleThreadedExecutor) -> None:
        """Wait while the detector is more than max_lag_frames behind (only once it has reported at all)."""
        verdict = self.governor.hold(self.n)
        if not verdict.hold:
            return
        while verdict.hold:
            executor.spin_once(timeout_sec=min(0.01, verdict.for_s))
            verdict = self.governor.hold(self.n)
        if verdict.timed_out:
            self.get_logger().warning(f'detector still {verdict.behind} frames behind after '
                                      f'{self.p["lag_timeout_s"]:.0f} s; going on without holding until it '
                                      'counts again')
        self.pacer.delay(verdict.held_s)
        if self.origin is not None:
            self.origin = (self.origin[0] + verdict.held_s, self.origin[1])

    def _wait_for_detector(self, executor: SingleThreadedExecutor) -> None:
        """At the end (with ``max_lag_frames``): wait until the detector has counted every frame, so a graph
        stopped at the source's end does not lose what is still in the detector's queue (its last movement)."""
        verdict = self.governor.end(self.n)
        while verdict.hold:
            executor.spin_once(timeout_sec=min(0.05, verdict.for_s))
            verdict = self.governor.end(self.n)
        if verdict.timed_out:
            self.get_logger().warning(f'end of replay: the detector counted {verdict.behind} frames '
                                      f'fewer than were sent (lost), after {verdict.held_s:.1f} s')

    def replay_record(self) -> dict:
        """What a benchmark needs to know whether the replay was real time: frames sent per bag, how late, and the
        pacing origin (wall time ``time.time()`` of bag time ``bag0``)."""
        wall0, bag0 = self.origin if self.origin else (None, None)
        return {'published_by_bag': list(self.n_by_bag), 'wall0': wall0, 'bag0': bag0, 'rate': self.p['rate'],
                'live': self.p['live'],
                'held_s': round(self.held_s, 3), **self.late.summary()}

    def publish_stats(self, done: bool = False) -> None:
        """Frames published so far and the pacing origin (latched: a late recorder still gets the last one)."""
        wall0, bag0 = self.origin if self.origin else (None, None)
        self.stats_pub.publish(String(data=json.dumps({
            'published': self.n, 'withheld_by_condition': self.n_withheld, 'condition': self.p['condition'],
            'seed': self.p['seed'], 'rate': self.p['rate'], 'wall0': wall0, 'bag0': bag0,
            'held_s': round(self.held_s, 3), 'holds': self.n_holds, 'done': done,
            'published_by_bag': list(self.n_by_bag), 'output_topics': list(self.p['output_topics']),
            **self.late.summary()})))

    def play(self, executor: SingleThreadedExecutor) -> None:
        """Publish every frame when due, spinning in between."""
        self._wait_for_subscribers(executor)
        total = max(self.durations) if self.p["together"] else sum(self.durations)
        next_progress = time.monotonic() + self.p['progress_period_s']
        next_marker = 0.0
        started = time.monotonic()
        mono_to_wall = time.time() - time.monotonic()
        last = None
        for item in self.frames:
            frame = self.conditions[item.bag_index].apply(item.frame)
            due = self.pacer.due(item.bag_time_s, time.monotonic())
            if self.origin is None:
                self.origin = (time.time() + (due - time.monotonic()), item.bag_time_s)
                self.publish_stats()
            if frame is None:  # withheld by the condition (broken pen): the stream jumps
                self.n_withheld += 1
                continue
            while True:
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                executor.spin_once(timeout_sec=min(wait, 0.05))
            self._hold(executor)
            if self.clock_pub is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(int(frame.log_time_ns), 1_000_000_000)
                self.clock_pub.publish(c)
            # A Skeleton goes out as its recorded bytes (like ros2 bag play); a MarkerArray body is converted.
            # A corrupted frame has no raw bytes any more and is serialised afresh.
            data = frame.raw if frame.msgtype == SKELETON_TYPE and frame.raw else serialize_skeleton(frame)
            if self.p['live']:   # the wall time the frame was due: its capture time
                data = restamp_cdr(data, round(1e9 * (due + mono_to_wall)))
            self.bag_pubs[item.bag_index].publish(data)
            self.n += 1
            self.n_by_bag[item.bag_index] += 1
            now = time.monotonic()
            self.late.add(now - due)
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
                self.publish_stats()
            last = item
        self._wait_for_detector(executor)
        self.publish_stats(done=True)
        late = self.late.summary()
        self.get_logger().info(f'replay sent {self.n} frames ({", ".join(map(str, self.n_by_bag))} per bag), late '
                               f'p50/p99/max {late["late_ms_p50"]}/{late["late_ms_p99"]}/{late["late_ms_max"]} ms; '
                               f'stats {json.dumps(self.replay_record())}')
        self.get_logger().info(f'end of replay: {self.n} frames in {time.monotonic() - started:.1f} s'
                               + (f' (bag time {last.offset_s:.1f} s)' if last else '')
                               + (f', {self.n_withheld} withheld by the condition' if self.n_withheld else '')
                               + (f', held {self.held_s:.1f} s for the detector ({self.n_holds} times)'
                                  if self.n_holds else '')
                               + (f', {self.end_wait_s:.1f} s for it to catch up' if self.end_wait_s >= 0.05 else ''))

    def _wait_for_subscribers(self, executor: SingleThreadedExecutor) -> None:
        want = self.p['wait_for_subscribers']
        deadline = time.monotonic() + self.p['wait_timeout_s']

        pubs = list(dict.fromkeys([self.pub, *self.bag_pubs]))   # every output topic (one per camera)

        def fewest() -> int:
            return min(p.get_subscription_count() for p in pubs)

        while (fewest() < want or not all(self.ready.values())) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if want and fewest() < want:
            self.get_logger().warning(f'starting with {fewest()} of {want} subscribers on a skeleton topic')
        elif want and self.p['live']:
            # Best effort drops what a subscriber receives before it has discovered the publisher in turn (a
            # match seen here is one side of it; a live run counted 3 frames fewer than sent per camera). A driver
            # starts long before the graph; give discovery a moment.
            settle = time.monotonic() + LIVE_SETTLE_S
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.05)
        late = [topic for topic, ok in self.ready.items() if not ok]
        if late:
            self.get_logger().warning(f'starting although not ready after {self.p["wait_timeout_s"]:.0f} s: '
                                      f'{", ".join(late)}')
        elif self.ready:
            self.get_logger().info(f'ready: {", ".join(self.ready)}')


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
    spin(executor)


if __name__ == '__main__':
    sys.exit(main())
