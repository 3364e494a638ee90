"""The one recognizer node of the graph, shared by the DMP and HMM packages (and usable with any model kind).

It subscribes to ``motion/segments`` (MovementSegment: the whole right-hand trajectory of one body's
movement, person frame) and publishes a final ``movement_interfaces/Recognition`` on ``~/recognition``
for every usable movement and every revision of it (a movement that went on after its end was published
comes again, extended, with ``revision`` + 1, and gets its own final with that revision), saying whose it
was (camera, body id, movement number); the primary
recognizer (parameter ``primary_recognizer``) also publishes the label on ``recognized_letter``
(relative, volatile: a late joiner gets no old letters). From ``motion/samples`` (MotionSample) it keeps
one buffer per camera, body and movement (:class:`movement_common.movement_book.MovementBook`, which also
tells a restarted detector's reused body ids): while a body's movement is ACTIVE it
recognizes the trajectory seen so far at ``partial_rate_hz`` of movement time and publishes those results
with ``partial: true``; a partial starts where the letter does (``partial_trim_s``,
:func:`movement_common.online.letter_start`), not with the end of the arm's approach. The rate counts sensor
time, not wall time, so a replay at rate 10 gives the same partials as a live run. Two people writing at once
get their own buffers and their own recognitions. Each movement in progress is a
:class:`movement_common.online.OnlineMovement`: each hand point advances the recognizer's incremental state
(the HMM's forward variables), a partial is a read-out of it, so a final never waits behind a slow partial.

The model uses the first ``n_dims`` coordinates of the trajectory: x (across the
shoulders) and y (up the spine) of the person frame for the 2-D letter models.
``~/ready`` (std_msgs/Bool, latched) turns true once the model is loaded and the inputs are connected, so
a replay can wait for it (``skeleton_source``'s ``wait_for_ready``). ``reject_below`` and the partial and
segment limits can be changed at run time; ``/diagnostics`` carries rates, lag and counts.

Run as ``python -m movement_ros.recognizer_node KIND MODULE:CLASS [--ros-args ...]``
or through the thin ``dmp_recognizer_node`` / ``hmm_recognizer_node`` entry points.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import String

from movement_common.model_io import ModelFileError
from movement_common.movement_book import MovementBook, MovementBuffer, MovementKey
from movement_common.online import OnlineMovement
from movement_common.recognizer import (
    SEGMENT_MIN_DURATION_S,
    SEGMENT_MIN_EXTENT_M,
    SEGMENT_MIN_POINTS,
    Recognizer,
    SegmentRejected,
    check_segment,
    load_model_for,
)
from movement_common.stats import percentile
from movement_common.trajectory import TrajectoryError
from movement_interfaces.msg import ClassHypothesis, MotionSample, MovementSegment, Recognition

from . import qos
from .connections import InputWatch, ReadyFlag
from .conversions import s_to_duration, s_to_stamp, segment_to_arrays, stamp_to_s
from .diagnostics import NodeDiagnostics, event_input
from .faults import FaultLog
from .model_paths import auto_train_target, default_model_path, model_candidates, train_default_model
from .params import Param, declare_all, on_set_parameters
from .runner import run_node

PARAMS = (
    Param('model_path', '', 'model file (.npz); empty means the default model the README set-up trains'),
    Param('auto_train', False, 'when model_path is empty and no default model is found, train it on the LASA '
          'training demonstrations into the user cache (~/.cache/movrec/models) before starting (first start of '
          'an install tree; tens of seconds)'),
    Param('reject_below', -1.0, 'label a movement "unknown" when its confidence is below this; -1 keeps the '
          'threshold stored in the model file', (-1.0, 1.0), read_only=False),
    Param('open_set', True, 'label a final "unknown" (scores kept) when the model\'s calibrated fit measure says none '
          'of its classes explains the movement (movement_common/open_set.py); false: the best class always',
          read_only=False),
    Param('primary_recognizer', 'dmp', 'the recognizer kind that also publishes letter_topic'),
    Param('letter_topic', 'recognized_letter', 'where the primary recognizer publishes the label (relative: '
          'follows the namespace; volatile: no old letters to late joiners)'),
    Param('partial_rate_hz', 10.0, 'early recognitions per second of movement time; 0 disables them', (0.0, 30.0),
          read_only=False),
    Param('partial_max_duty', 0.2, 'at most this fraction of wall time goes to partial recognitions, so a '
          'slow model at a fast replay never delays the final one', (0.01, 1.0), read_only=False),
    Param('partial_trim_s', 0.3, 'a partial recognition starts at the slowest instant within this much of the '
          'movement\'s first sample (the end of the arm\'s approach, as the detector refines the final start); '
          '0 = from the first sample', (0.0, 2.0), read_only=False),
    Param('min_points', SEGMENT_MIN_POINTS, 'fewest samples a trajectory needs to be recognized', (3, 10000),
          read_only=False),
    Param('min_duration_s', SEGMENT_MIN_DURATION_S, 'shortest trajectory (sensor time) worth recognizing',
          (0.0, 30.0), read_only=False),
    Param('min_extent_m', SEGMENT_MIN_EXTENT_M, 'a segment whose largest extent is smaller is no movement',
          (0.0, 2.0), read_only=False),
    Param('max_open_movements', 64, 'most movements in progress followed at once (bodies x cameras); the '
          'longest untouched is dropped first', (1, 10000)),
)

def load_class(class_path: str) -> type[Recognizer]:
    module, _, name = class_path.partition(':')
    return getattr(importlib.import_module(module), name)


class RecognizerNode(Node):
    """Recognize every movement (final) and each body's movement in progress (partial) with one model."""

    def __init__(self, kind: str, recognizer_cls: type[Recognizer], node_name: str | None = None):
        super().__init__(node_name or f'{kind}_recognizer')
        self.kind = kind
        self.p = declare_all(self, PARAMS)
        path = Path(self.p['model_path']) if self.p['model_path'] else default_model_path(kind)
        if not self.p['model_path'] and not path.is_file() and self.p['auto_train']:
            path = self._train_default(kind, recognizer_cls)
        self.recognizer = load_model_for(kind, recognizer_cls, path)
        self.dims = int(self.recognizer.n_dims or 2)
        self.model_reject_below = self.recognizer.reject_below
        if self.p['reject_below'] >= 0:
            self.recognizer.reject_below = float(self.p['reject_below'])
        self.recognizer.use_open_set = bool(self.p['open_set'])
        if self.recognizer.open_set is None:
            self.get_logger().warning(f'{path} has no open-set calibration (trained before it existed): shapes '
                                      'outside its vocabulary get a letter; retrain it (movrec train)')
        self._warm_up()
        self.faults = FaultLog(self.get_logger().warning)
        self.is_primary = self.p['primary_recognizer'] == kind
        self.pub = self.create_publisher(Recognition, '~/recognition', qos.RECOGNITION)
        self.letter_pub = (self.create_publisher(String, self.p['letter_topic'], qos.LETTER)
                           if self.is_primary else None)
        self.ready_flag = ReadyFlag(self)
        inputs = [self.create_subscription(MovementSegment, 'motion/segments', self.on_segment, qos.SEGMENT),
                  self.create_subscription(MotionSample, 'motion/samples', self.on_sample, qos.SAMPLES)]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(10.0, self.faults.summary, clock=steady)
        self.diagnostics = NodeDiagnostics(self, self.faults, (event_input('motion/segments'), 'motion/samples'),
                                           extra=self.diagnostic_values)
        on_set_parameters(self, PARAMS, self.apply_parameters)
        #: Movements in progress, held (may go on) and closed, per camera and body (movement_common.movement_book).
        self.book: MovementBook[OnlineMovement] = MovementBook(self._new_movement, self.p['max_open_movements'])
        self.partial_free_at = 0.0
        self.n_final = 0
        self.n_partial = 0
        self.final_ms: list[float] = []
        self.get_logger().info(
            f'{kind} model {path} ({len(self.recognizer.class_names)} classes, {self.dims}-D); '
            f'primary: {self.is_primary}; partial rate {self.p["partial_rate_hz"]} Hz of movement time; ready')
        self.input_watch = InputWatch(self, inputs, on_connected=self.ready_flag.set)

    def _train_default(self, kind: str, recognizer_cls: type[Recognizer]) -> Path:
        """First start without a model (``auto_train``): train the default one where the next start finds it."""
        target = auto_train_target(kind)
        looked = ', '.join(str(c) for c in model_candidates(kind))
        self.get_logger().warning(f'no default {kind} model ({looked}); auto_train: training it on the LASA '
                                  f'training demonstrations into {target}')
        started = time.monotonic()
        try:
            train_default_model(recognizer_cls, target)
        except (ValueError, OSError) as exc:  # DataError (no LASA wheel), an unwritable cache
            raise ModelFileError(f'auto_train of the default {kind} model into {target} failed: {exc}') from None
        self.get_logger().info(f'trained the default {kind} model in {time.monotonic() - started:.1f} s: {target}')
        return target

    def _warm_up(self) -> None:
        """One final and one partial recognition of a made-up stroke before ready: the first calls are slow
        (caches, lazy set-up), and a slow first partial would hold the duty limit over the first real letter."""
        t = np.linspace(0.0, 2.0, 60)
        x = np.column_stack([0.2 * np.cos(np.pi * t), 0.2 * np.sin(np.pi * t), np.zeros_like(t)])[:, : self.dims]
        try:
            warm = OnlineMovement(self.recognizer, min_points=3)
            for ti, xi in zip(t, x, strict=True):
                warm.add(ti, xi)
            warm.partial()
            warm.final()
        except (TrajectoryError, ValueError):
            pass

    def apply_parameters(self, changes: dict) -> str | None:
        if 'reject_below' in changes:
            v = float(changes['reject_below'])
            self.recognizer.reject_below = v if v >= 0 else self.model_reject_below
        if 'open_set' in changes:
            self.recognizer.use_open_set = bool(changes['open_set'])
        return None

    # -- final recognition -------------------------------------------------------------------
    def on_segment(self, msg: MovementSegment) -> None:
        started = time.perf_counter()
        self.diagnostics.input('motion/segments', stamp_to_s(msg.header.stamp))
        key = (msg.camera, msg.body_id, int(msg.movement_id))
        self.book.segment(key)  # over for now: its early recognitions too (a revision continues its buffer)
        if not msg.positions:
            self.faults.report('empty segment', f'a motion/segments message without positions (body {msg.body_id})')
            return
        if len(msg.times) != len(msg.positions):
            self.faults.report('malformed segment', f'{len(msg.times)} times for {len(msg.positions)} positions')
            return
        t, x = segment_to_arrays(msg)
        result = self._recognize(t, x)
        if result is None:
            return
        t_used, rec = result
        # One final per revision: a movement that went on is recognized again, whole, and says which revision.
        self.publish(rec, key, t_used[0], t_used[-1], msg.header.frame_id, partial=False, started=started,
                     revision=int(msg.revision))
        self.n_final += 1
        self.final_ms.append(1000.0 * (time.perf_counter() - started))
        if self.letter_pub is not None:
            self.letter_pub.publish(String(data=rec.label))
        who = f'body {msg.body_id}' + (f' on {msg.camera}' if msg.camera else '') + (
            f' (revision {msg.revision})' if msg.revision else '')
        self.get_logger().info(
            f'movement {t_used[0]:.2f}-{t_used[-1]:.2f} s of {who}: {rec.label} ({rec.confidence:.2f}) '
            f'in {self.final_ms[-1]:.1f} ms')

    def _recognize(self, t: np.ndarray, x: np.ndarray, partial: bool = False):
        try:
            t, x = check_segment(t, x[:, : self.dims], self.p['min_points'], self.p['min_duration_s'],
                                 0.0 if partial else self.p['min_extent_m'])
            return t, self.recognizer.recognize(t, x, partial=partial)  # partial: the beginning of a movement
        except TrajectoryError as exc:
            if not partial:
                self.faults.report(exc.kind if isinstance(exc, SegmentRejected) else 'unusable segment',
                                   f'{len(t)} samples: {exc}')
            return None

    def publish(self, rec, key: MovementKey, t0: float, t1: float, frame_id: str, partial: bool,
                started: float, revision: int = 0) -> None:
        msg = Recognition()
        msg.header.stamp = s_to_stamp(t1)
        msg.header.frame_id = frame_id
        msg.recognizer = self.kind
        msg.camera, msg.body_id, msg.movement_id = key
        msg.revision = revision
        msg.label = rec.label
        msg.confidence = float(rec.confidence)
        msg.results = [ClassHypothesis(class_id=c, score=float(s))
                       for c, s in zip(rec.class_names, rec.scores, strict=True)]
        msg.movement_start = s_to_stamp(t0)
        msg.movement_end = s_to_stamp(t1)
        msg.partial = partial
        msg.processing_time = s_to_duration(time.perf_counter() - started)
        self.pub.publish(msg)

    # -- early recognition -------------------------------------------------------------------
    def on_sample(self, msg: MotionSample) -> None:
        t = stamp_to_s(msg.header.stamp)
        self.diagnostics.input('motion/samples', t)
        key = (msg.camera, msg.body_id, int(msg.movement_id))
        p = (msg.position.x, msg.position.y, msg.position.z)
        result = self.book.sample(key, msg.state == MotionSample.ACTIVE, t, p)
        if result.restarted:
            self.get_logger().info(f'body {msg.body_id}{" on " + msg.camera if msg.camera else ""}: movement numbers '
                                   'went back (a restarted detector reuses its body ids); its movements start afresh')
        for dropped in result.dropped:
            self.faults.report('too many open movements', f'movement {dropped} dropped')
        if result.fault is not None:
            self.faults.report(*result.fault)
        if result.buffer is not None:
            self._maybe_partial(result.buffer, msg.header.frame_id)

    def _new_movement(self) -> OnlineMovement:
        self.partial_free_at = 0.0  # the duty limit starts afresh: every movement gets early results
        return OnlineMovement(self.recognizer, self.p['partial_trim_s'], self.p['min_points'], self.p['min_duration_s'])

    def _maybe_partial(self, buf: MovementBuffer[OnlineMovement], frame_id: str) -> None:
        rate = self.p['partial_rate_hz']
        if rate <= 0:
            return
        t = buf.last_t
        if t - buf.last_partial_t < 1.0 / rate or time.perf_counter() < self.partial_free_at:
            return
        started = time.perf_counter()
        rec = buf.movement.partial()
        if rec is None:
            return
        buf.last_partial_t = t
        spent = time.perf_counter() - started
        self.partial_free_at = time.perf_counter() + spent * (1.0 / self.p['partial_max_duty'] - 1.0)
        self.publish(rec, buf.key, buf.movement.letter_start_time, t, frame_id, partial=True, started=started)
        self.n_partial += 1

    def diagnostic_values(self) -> dict[str, object]:
        ms = np.asarray(self.final_ms[-200:])
        return {'final recognitions': self.n_final, 'partial recognitions': self.n_partial,
                'movements in progress': len(self.book),
                'final recognition p50 (ms)': f'{percentile(ms, 50):.1f}' if ms.size else '-',
                'reject_below': self.recognizer.reject_below,
                'open_set threshold': (f'{self.recognizer.open_set.threshold:.3f}'
                                       if self.recognizer.open_set is not None and self.recognizer.use_open_set
                                       else 'off')}

    def close(self) -> None:
        ms = np.asarray(self.final_ms)
        timing = (f', final recognition p50 {percentile(ms, 50):.1f} ms p99 {percentile(ms, 99):.1f} ms'
                  if ms.size else '')
        self.get_logger().info(f'{self.n_final} final and {self.n_partial} partial recognitions{timing}')
        self.faults.summary(final=True)



def main(kind: str, class_path: str, argv: list[str] | None = None) -> int:
    """Entry point shared by the recognizer packages: ``main('dmp', 'dmp_recognizer.recognizer:DmpRecognizer')``."""
    # The Python executor takes one message per subscription per turn, segments first: a final never waits
    # behind a backlog of hand samples (the events executor runs callbacks in arrival order; measured with 13
    # cameras on the loaded machine, finals were then late by up to 2 s and some missed the end of the run).
    return run_node(lambda: RecognizerNode(kind, load_class(class_path)), f'{kind}_recognizer', argv,
                    executor='single')


if __name__ == '__main__':
    # python -m movement_ros.recognizer_node KIND MODULE:CLASS [--ros-args ...]
    if len(sys.argv) < 3:
        print('usage: python -m movement_ros.recognizer_node KIND MODULE:CLASS [--ros-args ...]', file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2], [sys.argv[0], *sys.argv[3:]]))
