"""motion_detector node: Autotag motion detection on the right hand of every tracked body, each on its own.

Inputs (``input``): ``skeleton`` (movement_interfaces/Skeleton, the project's topic, from
``skeleton_source`` or a driver wrapper) and/or ``markers_topic`` (the Azure Kinect ROS driver's
``body_tracking_data``, visualization_msgs/MarkerArray, marker id = body * 100 + joint), converted by
the same code as the bag reader (:func:`movement_common.bags.frames_from_markers`). Input QoS:
``input_qos`` (``sensor``: best effort, matches any driver; ``replay``: reliable, for a bag replay).

One segmentation state per camera frame and sensor body id (:mod:`motion_detector.bodies`): person
frame, threshold, movement in progress. Outputs, per body:

- ``motion/samples`` (MotionSample), every frame of a movement with a tracked hand, the first idle frame after
  it, and while the body is idle one frame per ``idle_sample_period_s``: camera, REP-155-style body id,
  movement number, IDLE/ACTIVE and the hand, stamped with the frame's sensor time;
- ``motion/segments`` (MovementSegment) at each movement's end, as soon as the hand is still (about 0.15-0.3 s
  after it stopped): the hand's path (gaps bridged); the header stamp is the sensor time at which the end was
  decided. A movement that goes on within ``merge_gap_s`` is published again, extended, with ``revision`` + 1.
  A movement in progress when its stream stops is closed and published as at the end of a recording: frames
  stopped for longer than ``max_bridge_s`` (steady time: a replay that ended, a camera gone quiet), the body
  forgotten, a clock jump (a looping bag), the node shutting down.

Coordinates are in the body's person frame ``body_<id>_skeleton_frame``
(:mod:`motion_detector.person_frame`, :func:`movement_common.layouts.body_frame_id`) unless
``output_frame`` is ``camera``. ``~/write_tags`` (std_srvs/Trigger) writes the movements detected so far
as an Autotag-style tag file to ``tag_file`` (also rewritten after each movement when set).
``~/frames_received`` (std_msgs/UInt64, latched) counts the input frames for the replay's flow control (the
first count, 0, once an input subscription has matched a publisher: a held replay then goes on);
``/diagnostics`` carries input rates, lag, bodies and bad-input counts. Thresholds, durations, the pen,
``body_timeout_s`` and ``tag_file`` can be changed at run time (``ros2 param set``).

Bad input never stops the node: each kind is logged once, then counted.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import UInt64
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from movement_common.bags import frames_from_markers
from movement_common.house import matrix_quaternion
from movement_common.layouts import LAYOUTS, body_frame_id, camera_frame_id
from movement_interfaces.msg import MotionSample, MovementSegment, Skeleton
from movement_ros import qos
from movement_ros.connections import InputWatch
from movement_ros.conversions import arrays_to_segment, s_to_stamp, stamp_to_s
from movement_ros.diagnostics import NodeDiagnostics, sensor_input
from movement_ros.faults import FaultLog
from movement_ros.params import Param, declare_all, on_set_parameters
from movement_ros.runner import run_node
from movement_ros.tf import TfBroadcaster, transform

from .actions import make_segmenter
from .bodies import CLOCK_JUMP, BodyState, BodyTracks
from .completion import LetterCompletion
from .detection import GRAPH_PROFILE, IDLE, PROFILES, SIGNALS, DetectorConfig, MotionSegmenter, profile_settings
from .skeleton_input import read_frame

_D = DetectorConfig()
PROFILE_PARAM = Param('profile', GRAPH_PROFILE, 'detection profile giving the detector parameters\' defaults: '
                      'letters (the right hand writing in the air: the recognition graph) or actions (any movement '
                      'of the hands, arms, head or legs relative to the torso: Autotag); parameters set explicitly '
                      'win', choices=tuple(PROFILES))
#: Completion models loaded in this process, by resolved path and modification time: the detectors of a group
#: (13 cameras) share one (read-only while judging; each movement has its own stream), not 13 copies.
_COMPLETION_MODELS: dict[tuple[str, int], object] = {}
#: How often (steady time) the node looks for bodies whose frames stopped in a movement (:meth:`close_silent`).
SILENCE_TICK_S = 0.1
#: ``~/frames_received`` goes out every this many input frames (1 s of a 30 Hz camera, 0.1 s at rate 10).
COUNT_EVERY = 30
PARAMS = (
    PROFILE_PARAM,  # first: it gives the detector parameters' defaults
    Param('layout', 'auto', 'skeleton layout; auto = from the message (layout field, else joint count)',
          choices=('auto', *LAYOUTS)),
    Param('joint', '', 'joint to follow; empty = the layout\'s right hand'),
    Param('body_id', -1, 'only this sensor body id; -1 = every body, each on its own', (-1, 2**31 - 1)),
    Param('input', 'skeleton', 'skeleton (movement_interfaces/Skeleton on skeleton), markers (Azure Kinect driver '
          'MarkerArray on markers_topic) or both', choices=('skeleton', 'markers', 'both')),
    Param('markers_topic', 'body_tracking_data', 'Azure Kinect ROS driver body topic (MarkerArray)'),
    Param('input_qos', 'sensor', 'sensor (best effort, newest 5: live drivers) or replay (reliable 600: a bag '
          'replay that must not lose frames)', choices=('sensor', 'replay')),
    Param('camera', '', 'name of the camera in the house (MotionSample.camera, frame names); empty = a lone camera'),
    Param('idle_sample_period_s', 1.0, 'while a body is idle its MotionSample goes out once per this many seconds '
          '(and always at the end of a movement); 0 = every frame', (0.0, 3600.0), read_only=False),
    Param('stale_after_s', 5.0, '/diagnostics says STALE when no sensor input came for this long (wall time): '
          'the camera or its driver stopped, or nobody is in view', (0.5, 3600.0)),
    Param('body_timeout_s', 1.0, 'a body not seen for this long (node clock) is forgotten; if it comes back it '
          'starts clean', (0.05, 600.0), read_only=False),
    Param('max_bodies', 16, 'most bodies followed at once (the longest unseen is dropped first)', (1, 1000)),
    Param('output_frame', 'person', 'person (body_<id>_skeleton_frame) or camera (the camera\'s own coordinates)',
          choices=('person', 'camera')),
    Param('frame_tau_s', 1.0, 'smoothing time constant of the person frame', (0.0, 60.0)),
    Param('tf_rate_hz', 10.0, 'each body\'s frame (body_<id>_skeleton_frame in its camera\'s skeleton frame) on '
          '/tf this often per second of sensor time; 0: not published', (0.0, 100.0)),
    Param('clock_jump_s', 1.0, 'a stamp this far back is a clock jump (looping bag): start afresh', (0.01, 3600.0)),
    Param('window_s', _D.window_s, 'sliding-average window of the frame-to-frame velocity', (0.02, 5.0)),
    Param('threshold', _D.threshold, 'fixed threshold on the filtered hand speed, m/s', (0.001, 10.0), read_only=False),
    Param('auto_threshold', _D.auto_threshold, 'threshold from the noise floor instead of the fixed one',
          read_only=False),
    Param('noise_factor', _D.noise_factor, 'automatic threshold = noise_factor x noise floor', (1.0, 100.0),
          read_only=False),
    Param('min_threshold', _D.min_threshold, 'the automatic threshold never goes below this, m/s', (0.0, 10.0),
          read_only=False),
    Param('noise_window_s', _D.noise_window_s, 'history of the noise floor estimate', (1.0, 600.0)),
    Param('hysteresis', _D.hysteresis, 'a movement ends below hysteresis x threshold', (0.05, 1.0), read_only=False),
    Param('min_duration_s', _D.min_duration_s, 'shorter movements are dropped', (0.0, 60.0), read_only=False),
    Param('merge_gap_s', _D.merge_gap_s, 'a movement that goes on after a pause shorter than this is the same '
          'movement, re-published extended (revision + 1)', (0.0, 10.0), read_only=False),
    Param('end_hold_s', _D.end_hold_s, 'a movement\'s end is published once the hand has been still this long '
          '(and the refined end is final)', (0.0, 10.0), read_only=False),
    Param('lift_onset_m', _D.lift_onset_m, 'when the pen lifts, the end is set back to the last instant the hand '
          'was this close to the movement\'s own writing depth (where the lowering began); 0 = off', (0.0, 1.0),
          read_only=False),
    Param('complete_at', _D.complete_at, 'a movement the running recognition (completion_model) holds this likely a '
          'whole letter has its end decided early: after complete_hold_s of stillness, or where the hand was '
          'slowest once it moved complete_leave_m on; 0 = never', (0.0, 1.0), read_only=False),
    Param('complete_hold_s', _D.complete_hold_s, 'stillness that ends a movement held complete', (0.0, 10.0),
          read_only=False),
    Param('complete_leave_m', _D.complete_leave_m, 'a movement held complete ends where the hand was slowest once '
          'it is this far from there', (0.0, 1.0), read_only=False),
    Param('completion_model', 'default', 'the recognizer model whose running recognition judges whether a movement '
          'is a whole letter (motion_detector/completion.py): default = the graph\'s default HMM model, a path = '
          'an HMM model file, empty = none (the end waits end_hold_s or the pen\'s lift)'),
    Param('max_duration_s', _D.max_duration_s, 'longer movements are cut here', (0.1, 600.0), read_only=False),
    Param('pad_s', _D.pad_s, 'context added before and after each movement', (0.0, 2.0)),
    Param('max_bridge_s', _D.max_bridge_s, 'longest untracked gap bridged inside a movement', (0.0, 5.0)),
    Param('max_missing_fraction', _D.max_missing_fraction, 'movements with more untracked frames are dropped',
          (0.0, 1.0), read_only=False),
    Param('pen_depth_m', _D.pen_depth_m, 'virtual pen: hand this far in front of the shoulders writes; 0 = off',
          (0.0, 2.0), read_only=False),
    Param('pen_window_s', _D.pen_window_s, 'averaging time of the pen depth', (0.0, 2.0)),
    Param('plane_only', _D.plane_only, 'measure displacement in the writing plane (person x, y) only'),
    Param('max_depth_ratio', _D.max_depth_ratio, 'depth speed above this x in-plane speed is reaching; 0 = off',
          (0.0, 100.0), read_only=False),
    Param('max_threshold', _D.max_threshold, 'the automatic threshold never goes above this, m/s; 0 = no bound',
          (0.0, 10.0), read_only=False),
    Param('signal', _D.signal, 'hand (the joint followed: letters) or body (hands, elbows, head, knees relative '
          'to the torso: actions)', choices=SIGNALS),
    Param('split_penalty', _D.split_penalty, 'body signal: a movement is split where the kind of movement changes '
          '(walking, rising, activity) when that lowers the squared error of their speeds by more than this, '
          '(m/s)^2 s; 0 = off', (0.0, 100.0), read_only=False),
    Param('near_pause_ratio', _D.near_pause_ratio, 'body signal: a movement is cut where its activity stays below '
          'this x its own 90th percentile for near_pause_s (a near pause between actions); 0 = off', (0.0, 1.0),
          read_only=False),
    Param('near_pause_s', _D.near_pause_s, 'how long the activity must stay low for a near pause, s', (0.0, 60.0),
          read_only=False),
    Param('near_pause_active_s', _D.near_pause_active_s, 'a near pause cuts only where each side holds at least this '
          'much activity above the pause\'s level, s', (0.0, 60.0), read_only=False),
    Param('near_pause_rest', _D.near_pause_rest, 'a near pause needs the forearms near rest (their raise at most '
          'this: 0 hanging, 1 level, 2 up); a return to rest between arm actions cuts after near_pause_rest_s; '
          '0 = off', (0.0, 2.0), read_only=False),
    Param('near_pause_rest_s', _D.near_pause_rest_s, 'how long a return to rest between arm actions must last for '
          'a near pause, s', (0.0, 60.0), read_only=False),
    Param('refine_s', _D.refine_s, 'boundaries snap to the slowest instant this close; 0 = off', (0.0, 2.0)),
    Param('refine_window_s', _D.refine_window_s, 'speed averaging window of the boundary refinement', (0.02, 2.0)),
    Param('lag_fraction', _D.lag_fraction, 'boundaries move back by this fraction of window_s', (0.0, 1.0)),
    Param('tag_file', '', 'if set, the detected movements are (re)written there as an Autotag XML/CSV tag file',
          read_only=False),
)



class MotionDetectorNode(Node):
    def __init__(self, name: str = 'motion_detector', camera: str | None = None,
                 defaults: dict | None = None) -> None:
        """``camera`` (:mod:`motion_detector.group`): this node is that camera's detector in a group; its inputs
        are read under the camera's name (``<camera>/skeleton``) and its ``camera`` parameter is the name.
        ``defaults``: parameter values used where the node's own overrides say nothing (the group's common
        ``motion_detector`` section, ``use_sim_time`` included)."""
        overrides = None if camera is None else [Parameter('camera', value=camera)]
        super().__init__(name, parameter_overrides=overrides)
        if defaults and defaults.get('use_sim_time') and not self.get_parameter('use_sim_time').value:
            self.set_parameters([Parameter('use_sim_time', value=True)])
        prefix = '' if camera is None else f'{camera}/'
        self.p = declare_all(self, PARAMS[:1], defaults)
        self.p.update(declare_all(self, PARAMS[1:], {**profile_settings(self.p['profile']), **(defaults or {})}))
        self.cfg = DetectorConfig(**{k: self.p[k] for k in DetectorConfig.names()})
        self._completion_missing = False
        """The completion model file did not exist yet (a first start: the HMM recognizer is training it)."""
        self.completion_model = self.load_completion_model(self.p['completion_model'])
        self.bodies = BodyTracks(self.new_segmenter, self.p['frame_tau_s'], self.p['body_timeout_s'],
                                 self.p['max_bodies'])
        self.faults = FaultLog(self.get_logger().warning)
        self.sample_pub = self.create_publisher(MotionSample, 'motion/samples', qos.SAMPLES)
        self.segment_pub = self.create_publisher(MovementSegment, 'motion/segments', qos.SEGMENT)
        self.count_pub = self.create_publisher(UInt64, '~/frames_received', qos.LATCHED)
        self.tf = TfBroadcaster(self) if self.p['tf_rate_hz'] > 0 else None
        self._tf_sent: dict[str, float] = {}
        sensor_qos = qos.input_profile(self.p['input_qos'])
        inputs, subscriptions = [], []
        if self.p['input'] in ('skeleton', 'both'):
            self.skeleton_input = f'{prefix}skeleton'
            subscriptions.append(self.create_subscription(Skeleton, self.skeleton_input, self.on_skeleton, sensor_qos))
            inputs.append(self.skeleton_input)
        if self.p['input'] in ('markers', 'both'):
            markers = self.p['markers_topic']
            markers = markers if markers.startswith(('/', '~')) else prefix + markers
            subscriptions.append(self.create_subscription(MarkerArray, markers, self.on_markers, sensor_qos))
            inputs.append(markers)
            self.markers_input = markers
        self.create_service(Trigger, '~/write_tags', self.on_write_tags)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(10.0, self.faults.summary, clock=steady)
        self.create_timer(0.5, self.publish_count, clock=steady)
        self.create_timer(0.2, self.expire, clock=steady)
        self._silence_tick = time.monotonic()
        self.create_timer(SILENCE_TICK_S, self.close_silent, clock=steady)
        streams = [sensor_input(i, self.p['stale_after_s']) for i in inputs]
        self.diagnostics = NodeDiagnostics(self, self.faults, streams, hardware_id=self.p['camera'],
                                           extra=self.diagnostic_values)
        on_set_parameters(self, PARAMS, self.apply_parameters)
        self.n_received = 0
        self._count_sent = -1
        self._counting = False
        self.n_frames = 0
        self.n_movements = 0
        self.n_revisions = 0
        self.n_dropped = 0
        self.detected: list[tuple[str, float, float]] = []
        # The first count goes out once an input has a publisher: a replay held for a restarted detector goes on
        # when this one can receive, not while its subscription is still unmatched (those frames would be lost).
        self.input_watch = InputWatch(self, subscriptions[:1], on_connected=self._start_counting)
        self.get_logger().info(
            f'profile {self.p["profile"]}: following '
            f'{"the body" if self.cfg.signal == "body" else self.p["joint"] or "the right hand"} of every body '
            f'({self.p["layout"]} layout) on '
            f'{", ".join(inputs)} ({self.p["input_qos"]} QoS), output frame {self.p["output_frame"]}, threshold '
            f'{"auto" if self.cfg.auto_threshold else self.cfg.threshold}; ready')

    def load_completion_model(self, where: str):
        """The HMM whose running recognition judges a movement's completion, or None (logged): none asked for, no
        model file yet (a first start: looked for again whenever a body appears), or one that cannot judge."""
        if not where or self.cfg.signal != 'hand' or self.cfg.complete_at <= 0:
            return None
        from movement_common.model_io import ModelFileError
        from movement_common.recognizer import load_model_for

        path = self.completion_path(where)
        if not path.is_file():
            if not self._completion_missing:
                self.get_logger().warning(f'no completion judge yet ({path} does not exist; looked for again when a '
                                          'body appears): a movement\'s end waits end_hold_s or the pen\'s lift')
            self._completion_missing = True
            return None
        self._completion_missing = False
        try:
            key = (str(path.resolve()), path.stat().st_mtime_ns)
            model = _COMPLETION_MODELS.get(key)
            if model is None:
                from hmm_recognizer.recognizer import HmmRecognizer  # here: hmmlearn's import takes seconds

                model = load_model_for('hmm', HmmRecognizer, path)
                _COMPLETION_MODELS[key] = model
        except (ModelFileError, OSError, ImportError, ValueError) as exc:
            self.get_logger().warning(f'no completion judge ({exc}): a movement\'s end waits end_hold_s or the '
                                      'pen\'s lift')
            return None
        if not LetterCompletion.supported(model):
            self.get_logger().warning(f'{path}: this HMM has no online models, so no completion judge')
            return None
        self.get_logger().info(f'completion judge: {path}')
        return model

    @staticmethod
    def completion_path(where: str) -> Path:
        from movement_ros.model_paths import default_model_path

        return default_model_path('hmm') if where == 'default' else Path(where)

    def new_segmenter(self):
        """A body's segmenter; the letters' gets its own completion judge."""
        segmenter = make_segmenter(self.cfg)
        if self._completion_missing and self.completion_path(self.p['completion_model']).is_file():
            self.completion_model = self.load_completion_model(self.p['completion_model'])
        if self.completion_model is not None and type(segmenter) is MotionSegmenter:
            segmenter.completion = LetterCompletion(self.completion_model)
        return segmenter

    # -- parameters at run time --------------------------------------------------------------------
    def apply_parameters(self, changes: dict) -> str | None:
        """New thresholds and durations for every body at once (validated as a whole), or why not."""
        detector = {k: v for k, v in changes.items() if k in DetectorConfig.names()}
        if detector:
            try:
                cfg = replace(self.cfg, **detector)
            except ValueError as exc:
                return str(exc)
            self.cfg = cfg
            for state in self.bodies:
                state.segmenter.cfg = cfg
        if 'body_timeout_s' in changes:
            self.bodies.timeout_s = float(changes['body_timeout_s'])
        return None

    # -- input -------------------------------------------------------------------------------------
    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_skeleton(self, msg: Skeleton) -> None:
        self._received()
        self.diagnostics.input(self.skeleton_input, stamp_to_s(msg.header.stamp), msg.header.frame_id)
        positions = np.array([(p.x, p.y, p.z) for p in msg.positions], dtype=float).reshape(-1, 3)
        conf = np.frombuffer(bytes(msg.confidence), dtype=np.uint8) if len(msg.confidence) else np.zeros(0, np.uint8)
        self.process(msg.header.frame_id, int(msg.body_id), msg.header.stamp, positions, conf,
                     list(msg.joint_names), msg.layout)

    def on_markers(self, msg: MarkerArray) -> None:
        self._received()
        frames, problems = frames_from_markers(msg, check=False)  # non-finite joints: judged per frame below
        for kind, detail in problems:
            self.faults.report(kind, detail)
        for frame in frames:
            self.diagnostics.input(self.markers_input, frame.stamp_s, frame.frame_id)
            stamp = s_to_stamp(0.0)
            stamp.sec, stamp.nanosec = divmod(int(frame.stamp_ns), 1_000_000_000)
            self.process(frame.frame_id, frame.body_id, stamp, frame.positions, frame.confidence,
                         list(frame.layout.joints), frame.layout.name)

    def _received(self) -> None:
        self.n_received += 1
        if self.n_received % COUNT_EVERY == 0:
            self.publish_count()

    def process(self, frame_id: str, sensor_id: int, stamp, positions: np.ndarray, conf: np.ndarray,
                joint_names: list[str], msg_layout: str) -> None:
        """One body in one frame: its own state, its own events, its own sample."""
        if self.p['body_id'] >= 0 and sensor_id != self.p['body_id']:
            self.faults.report('other body', f'body {sensor_id} ignored (parameter body_id {self.p["body_id"]})')
            return
        now = self.now_s()
        state, evicted = self.bodies.get(frame_id, sensor_id, now)
        for old in evicted:
            self.faults.report('too many bodies', f'body {old.body_id} dropped to follow {state.body_id} '
                                                  f'(max_bodies {self.p["max_bodies"]})')
            self.forget(old, 'dropped (too many bodies)')
        if state.n_frames == 0:
            self.get_logger().info(f'body {state.body_id} appeared (sensor id {sensor_id}'
                                   f'{", frame " + frame_id if frame_id else ""})')
        t = stamp_to_s(stamp)
        last_t = state.last_t
        problem = state.check_stamp(t, self.p['clock_jump_s'],
                                    lambda events: self.publish_closed(state, events, 'at a clock jump'))
        if problem is not None:
            detail = f'body {state.body_id}: {last_t if last_t is not None else t:.3f} s -> {t:.3f} s'
            self.faults.report(problem, detail)
            if problem != CLOCK_JUMP:
                return
        state.heard_at = time.monotonic()
        self.n_frames += 1
        frame = read_frame(positions, conf, joint_names, msg_layout, self.p['layout'], self.p['joint'])
        for kind, detail in frame.faults:
            self.faults.report(kind, detail)
        if frame.layout is not None and not state.frame_name:
            state.frame_name = frame_id or camera_frame_id(self.p['camera'], frame.layout)
        for event in state.step(t, frame):
            self.on_event(state, event, t)
        if state.hand is not None and state.sample_due(t, self.p['idle_sample_period_s']):
            self.publish_sample(state, stamp, state.hand)
        self.publish_tf(state, stamp, t)

    def publish_tf(self, state: BodyState, stamp, t: float) -> None:
        """The body's person frame in its camera's skeleton frame, at most ``tf_rate_hz`` per second of sensor
        time (and again after a clock jump back)."""
        if self.tf is None or state.layout is None or not state.frame.ready:
            return
        last = self._tf_sent.get(state.body_id)
        if last is not None and 0.0 <= t - last < 1.0 / self.p['tf_rate_hz']:
            return
        pose = state.frame.pose_in_camera(state.layout.axis_signs)
        if pose is None:
            return
        self._tf_sent[state.body_id] = t
        translation, rotation = pose
        self.tf.send([transform(state.frame_name or state.camera_frame, body_frame_id(state.body_id, self.p['camera']),
                                stamp, translation, matrix_quaternion(rotation))])

    def expire(self) -> None:
        for state in self.bodies.expire(self.now_s()):
            self.forget(state, f'not seen for {self.bodies.timeout_s:.1f} s')

    def close_silent(self) -> None:
        """A body whose frames stopped for longer than ``max_bridge_s`` (steady time: the end of a replay, whose
        simulated clock stops with it; a camera or driver gone quiet) has its movement in progress closed and
        published, as a gap in the stream closes it. A tick that comes late (the process was not scheduled, and
        frames may be waiting in the queue) judges nothing."""
        now = time.monotonic()
        late = now - self._silence_tick > 2 * SILENCE_TICK_S + 0.25
        self._silence_tick = now
        if late:
            return
        for state in self.bodies:
            if state.segmenter.state != IDLE and now - state.heard_at > self.cfg.max_bridge_s:
                self.publish_closed(state, state.finish(),
                                    f'its frames stopped {now - state.heard_at:.1f} s ago')

    def publish_closed(self, state: BodyState, events: list, why: str) -> None:
        """Publish the events of a movement closed because its stream stopped (:meth:`BodyState.finish`)."""
        t = state.last_t or 0.0
        for event in events:
            if event.kind == 'end':
                self.get_logger().info(f'body {state.body_id}: movement in progress closed ({why})')
            self.on_event(state, event, t)
        if events:
            self.publish_sample(state, s_to_stamp(t), None, force_idle=True)

    def forget(self, state: BodyState, why: str) -> None:
        self._tf_sent.pop(state.body_id, None)
        self.publish_closed(state, state.finish(), f'body {why}')
        self.get_logger().info(f'body {state.body_id} gone ({why}; {state.n_frames} frames, '
                               f'{len(state.detected)} movements)')

    # -- output ------------------------------------------------------------------------------------
    def output_frame_id(self, state: BodyState) -> str:
        if self.p['output_frame'] == 'person':
            return body_frame_id(state.body_id, self.p['camera'])
        return state.frame_name or state.camera_frame

    def to_output(self, state: BodyState, points: np.ndarray) -> np.ndarray:
        """Person-frame points in the chosen output frame."""
        if self.p['output_frame'] == 'person':
            return points
        common = state.frame.to_camera(points)
        return state.layout.from_common(common) if state.layout is not None else common

    def publish_sample(self, state: BodyState, stamp, hand: np.ndarray | None, force_idle: bool = False) -> None:
        msg = MotionSample()
        msg.header.stamp = stamp
        msg.header.frame_id = self.output_frame_id(state)
        msg.camera, msg.body_id, msg.movement_id = self.p['camera'], state.body_id, state.movement_id
        msg.state = MotionSample.ACTIVE if state.in_movement and not force_idle else MotionSample.IDLE
        state.sampled(stamp_to_s(stamp), msg.state == MotionSample.ACTIVE)
        if hand is not None:
            p = self.to_output(state, hand[None, :])[0]
            msg.position.x, msg.position.y, msg.position.z = float(p[0]), float(p[1]), float(p[2])
        else:
            msg.position.x = msg.position.y = msg.position.z = float('nan')
        self.sample_pub.publish(msg)

    def on_event(self, state: BodyState, event, now_t: float) -> None:
        if event.kind == 'end':
            seg = event.segment
            # The header carries the sensor time at which the end was decided, so the detector's decision delay
            # can be measured whatever the replay rate.
            msg = arrays_to_segment(seg.t, self.to_output(state, seg.x), self.output_frame_id(state),
                                    self.p['camera'], state.body_id, state.movement_id,
                                    decided_s=max(now_t, float(seg.t[-1])), revision=event.revision)
            self.fill_body_position(msg, state)
            self.segment_pub.publish(msg)
            if event.revision > 0:
                self.n_revisions += 1
                self.detected[-1] = (state.body_id, seg.start, seg.end)  # the same movement, extended
            else:
                self.n_movements += 1
                self.detected.append((state.body_id, seg.start, seg.end))
            note = f', {seg.n_bridged} untracked frames bridged' if seg.n_bridged else ''
            note += ', cut at max_duration_s' if seg.cut else ''
            note += f', revision {event.revision}: it went on' if event.revision else ''
            self.get_logger().info(f'movement {seg.start:.2f}-{seg.end:.2f} s of body {state.body_id} '
                                   f'(#{state.movement_id}, {len(seg.t)} frames{note})')
            if self.p['tag_file']:
                self.write_tags(self.p['tag_file'])
        elif event.kind == 'drop':
            self.n_dropped += 1
            a, b = event.span
            if 'shorter' in event.reason:
                self.get_logger().debug(f'movement {a:.2f}-{b:.2f} s of body {state.body_id} ignored: {event.reason}')
            else:
                self.get_logger().warning(f'movement {a:.2f}-{b:.2f} s of body {state.body_id} dropped: '
                                          f'{event.reason}')

    def fill_body_position(self, msg: MovementSegment, state: BodyState) -> None:
        """The torso's mean over the movement in the camera's skeleton frame (the layout's own axes), whatever
        ``output_frame``: the house file places that frame in the house."""
        p = state.body_position()
        if state.layout is not None:
            p = state.layout.from_common(p)
        msg.body_position.x, msg.body_position.y, msg.body_position.z = (float(v) for v in p)

    def _start_counting(self) -> None:
        self._counting = True
        self.publish_count()

    def publish_count(self) -> None:
        """Input messages received (every one, before any check), published when it changed (from the first
        frame, or once the input is connected)."""
        if not (self._counting or self.n_received) or self.n_received == self._count_sent:
            return
        self._count_sent = self.n_received
        self.count_pub.publish(UInt64(data=self.n_received))

    def diagnostic_values(self) -> dict[str, object]:
        return {'bodies': len(self.bodies), 'bodies seen': self.bodies.n_appearances, 'frames': self.n_frames,
                'movements': self.n_movements, 'revisions': self.n_revisions, 'dropped movements': self.n_dropped,
                'threshold (m/s)': 'auto' if self.cfg.auto_threshold else self.cfg.threshold}

    def on_write_tags(self, request, response):
        """``~/write_tags``: the movements so far into ``tag_file`` (``ros2 param set`` it first if empty)."""
        response.success, response.message = self.write_tags(self.p['tag_file'])
        return response

    def write_tags(self, path: str) -> tuple[bool, str]:
        """Autotag-style export of the movements detected so far (label ``movement``, to be named by a person;
        ``source`` says whose: the body id)."""
        from movement_common.tags import Tag, TagError, write_tags

        if not path:
            return False, 'no tag_file parameter set'
        tags = [Tag('movement', a, b, source=f'motion_detector:{body}') for body, a, b in self.detected]
        try:
            written = write_tags(Path(path), tags)
        except (TagError, OSError) as exc:
            self.faults.report('tag file not written', str(exc))
            return False, f'{path}: {exc}'
        return True, f'{len(tags)} movements written to {written}'

    def close(self) -> None:
        """Shutting down: every movement in progress is closed and published (the last action of a clip), then
        the summary."""
        for state in self.bodies:
            self.publish_closed(state, state.finish(), 'the node is shutting down')
        self.publish_count()
        self.get_logger().info(f'{self.n_received} input messages, {self.n_frames} body frames, '
                               f'{self.bodies.n_appearances} bodies, {self.n_movements} movements, '
                               f'{self.n_dropped} dropped or ignored')
        self.faults.summary(final=True)


def main(argv: list[str] | None = None) -> int:
    return run_node(MotionDetectorNode, 'motion_detector', argv)


if __name__ == '__main__':
    sys.exit(main())
