"""Probe a running motion_detector + dmp_recognizer pair through their ROS interfaces; print what it saw as JSON.

Run by tests/test_graph_interfaces.py (DDS settings from the environment), with the
tag file path as argument. One JSON object per line: ``{"check": name, ...}``. Skeletons go out best effort
(sensor-data QoS, as a live driver publishes), two bodies per frame, the writer being the second body.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from skeletons import REST, body, skeleton, writing_hands
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from movement_interfaces.msg import MotionSample, MovementSegment, Recognition
from movement_ros import qos


def say(check: str, **data) -> None:
    print(json.dumps({'check': check, **data}), flush=True)


class Probe:
    def __init__(self) -> None:
        self.node = Node('interface_probe')
        self.pub = self.node.create_publisher(type(skeleton(0.0, body(REST))), 'skeleton', qos.SENSOR)
        self.samples: list[tuple[str, int, int]] = []
        self.segments: list[str] = []
        self.finals: list[dict] = []
        self.letters: list[str] = []
        self.late_letters: list[str] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.ready = False
        n = self.node
        n.create_subscription(MotionSample, 'motion/samples',
                              lambda m: self.samples.append((m.body_id, m.movement_id, m.state)), qos.SAMPLES)
        n.create_subscription(MovementSegment, 'motion/segments', lambda m: self.segments.append(m.body_id),
                              qos.SEGMENT)
        n.create_subscription(Recognition, 'dmp_recognizer/recognition', self.on_recognition, qos.RECOGNITION)
        n.create_subscription(String, 'recognized_letter', lambda m: self.letters.append(m.data), qos.LETTER)
        n.create_subscription(Bool, 'dmp_recognizer/ready', lambda m: setattr(self, 'ready', m.data), qos.LATCHED)
        n.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, qos.DIAGNOSTICS)
        self.t = time.time()  # live: sensor stamps are wall time (the lag in /diagnostics compares them)

    def on_recognition(self, m: Recognition) -> None:
        if not m.partial:
            self.finals.append({'body_id': m.body_id, 'movement_id': m.movement_id, 'label': m.label,
                                'confidence': m.confidence, 'camera': m.camera,
                                'score_sum': sum(h.score for h in m.results), 'n_results': len(m.results)})

    def on_diagnostics(self, m: DiagnosticArray) -> None:
        for st in m.status:
            self.diagnostics[st.name] = {'level': int.from_bytes(st.level, 'little') if isinstance(st.level, bytes)
                                         else int(st.level), 'message': st.message,
                                         **{kv.key: kv.value for kv in st.values}}

    def spin(self, seconds: float, until=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)
            if until is not None and until():
                return True
        return until is None or until()

    def write(self, writer_id: int = 2, idle_id: int = 1, both: bool = False) -> None:
        """One movement by body ``writer_id`` while body ``idle_id`` stands beside it (or writes too, a quarter
        of a second later), 3x real time."""
        hands = writing_hands()
        for k, hand in enumerate(hands):
            self.t += 1 / 30
            other = hands[max(0, k - 8)] if both else REST
            self.pub.publish(skeleton(self.t, body(other, x0=-0.6), body_id=idle_id))
            self.pub.publish(skeleton(self.t, body(hand, x0=0.6), body_id=writer_id))
            self.spin(0.01)

    def call(self, client, request):
        future = client.call_async(request)
        self.spin(10.0, until=future.done)
        return future.result()


def main() -> int:
    tag_file = sys.argv[1]
    rclpy.init()
    p = Probe()
    ok = p.spin(30.0, until=lambda: p.ready and p.pub.get_subscription_count() > 0)
    say('ready', ok=ok)
    tags = p.node.create_client(Trigger, 'motion_detector/write_tags')
    p.spin(10.0, until=tags.service_is_ready)
    r = p.call(tags, Trigger.Request())
    say('write_tags without tag_file', success=r.success, message=r.message)

    # Two bodies, the writer second; each has its own state and movement numbers.
    p.write()
    p.spin(10.0, until=lambda: p.finals)
    say('two bodies', samples=sorted({b for b, _, _ in p.samples}), segments=p.segments, finals=p.finals,
        letters=list(p.letters))

    # Two people writing at the same time: two movements, each recognized and attributed to its writer.
    n_segments, n_finals = len(p.segments), len(p.finals)
    p.write(both=True)
    p.spin(10.0, until=lambda: len(p.finals) >= n_finals + 2)
    say('two writers', segments=p.segments[n_segments:], finals=p.finals[n_finals:])

    # A late joiner subscribes with the QoS the letter publisher offers (as `ros2 topic echo` does).
    offered = p.node.get_publishers_info_by_topic('/recognized_letter')
    profile = QoSProfile(depth=20, reliability=offered[0].qos_profile.reliability,
                         durability=offered[0].qos_profile.durability) if offered else qos.LETTER
    p.node.create_subscription(String, 'recognized_letter', lambda m: p.late_letters.append(m.data), profile)
    p.spin(2.0)
    say('late joiner before a new letter', letters=list(p.late_letters),
        durability=str(offered[0].qos_profile.durability) if offered else None)

    # reject_below at run time: refused out of range, taken in range, and the next letter is rejected.
    rec_params = AsyncParameterClient(p.node, 'dmp_recognizer')
    p.spin(10.0, until=rec_params.services_are_ready)
    bad = rec_params.set_parameters([Parameter('reject_below', value=5.0)])
    p.spin(10.0, until=bad.done)
    good = rec_params.set_parameters([Parameter('reject_below', value=1.0)])
    p.spin(10.0, until=good.done)
    say('set reject_below', refused=[not r.successful for r in bad.result().results],
        accepted=[r.successful for r in good.result().results])
    n_finals = len(p.finals)
    p.write()
    p.spin(10.0, until=lambda: len(p.finals) > n_finals and p.late_letters)
    say('after reject_below 1.0', finals=p.finals[n_finals:], late_letters=list(p.late_letters))

    # open_set at run time (the node started with it off): the circle, in no LASA vocabulary, is unknown with its
    # scores kept although its confidence passes reject_below.
    f = rec_params.set_parameters([Parameter('reject_below', value=0.0), Parameter('open_set', value=True)])
    p.spin(10.0, until=f.done)
    n_finals = len(p.finals)
    p.write()
    p.spin(10.0, until=lambda: len(p.finals) > n_finals)
    say('after open_set true', accepted=[r.successful for r in f.result().results], finals=p.finals[n_finals:])

    # The detector's threshold at run time: far above any hand speed, the next movement is not one.
    det_params = AsyncParameterClient(p.node, 'motion_detector')
    p.spin(10.0, until=det_params.services_are_ready)
    f = det_params.set_parameters([Parameter('auto_threshold', value=False), Parameter('threshold', value=5.0)])
    p.spin(10.0, until=f.done)
    n_segments = len(p.segments)
    p.write()
    p.spin(3.0)
    say('threshold 5.0', accepted=[r.successful for r in f.result().results], new_segments=p.segments[n_segments:])

    f = det_params.set_parameters([Parameter('tag_file', value=tag_file)])
    p.spin(10.0, until=f.done)
    r = p.call(tags, Trigger.Request())
    say('write_tags', success=r.success, message=r.message)
    p.spin(1.5)
    say('diagnostics', statuses=p.diagnostics)
    p.node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
