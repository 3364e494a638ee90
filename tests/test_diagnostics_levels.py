"""/diagnostics over DDS: the detector's level follows its causes (WARN for a lag appears and clears), STALE when
the camera falls silent, an hour-ahead stamp flagged, dropped frames counted; house_fusion reports too."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests' / 'graph_helpers'))
NS = '/diagnostics_test'


@pytest.fixture
def nodes(tmp_path, procs):
    logs = {n: tmp_path / f'{n}.log' for n in ('detector', 'fusion')}
    for name, module, args in (
            ('detector', 'motion_detector.node', ['-p', 'input_qos:=sensor', '-p', 'stale_after_s:=2.0',
                                                   '-p', 'body_timeout_s:=5.0']),
            ('fusion', 'movement_ros.house_fusion', [])):
        procs.popen([sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={NS}', *args],
                    stdout=open(logs[name], 'w'), stderr=subprocess.STDOUT)
    return logs


def test_levels_follow_their_causes_and_clear(nodes, ros_env):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.node import Node
    from skeletons import REST, body, skeleton

    from movement_interfaces.msg import Skeleton
    from movement_ros import qos

    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = Node('diagnostics_tester', namespace=NS)
    statuses: dict[str, list[tuple[int, str, dict[str, str]]]] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            level = st.level[0] if isinstance(st.level, bytes) else int(st.level)
            statuses.setdefault(st.name, []).append((level, st.message, {kv.key: kv.value for kv in st.values}))

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, qos.DIAGNOSTICS)
    pub = node.create_publisher(Skeleton, 'skeleton', qos.SENSOR)
    det, fusion = f'{NS[1:]}/motion_detector', f'{NS[1:]}/house_fusion'

    def spin(seconds: float, until=None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.02)
            if until is not None and until():
                return True
        return until is None

    def stream(seconds: float, offset: float = 0.0, skip: int = 0, until=None) -> bool:
        """30 Hz skeletons stamped now + offset; every ``skip``-th one not sent (stamps go on: a lost frame)."""
        end, k = time.monotonic() + seconds, 0
        while time.monotonic() < end:
            k += 1
            if not skip or k % skip:
                pub.publish(skeleton(time.time() + offset, body(REST)))
            if spin(1 / 30, until):
                return True
        return until is None

    def newest(name):
        return statuses.get(name, [(None, '', {})])[-1]

    def seen(level, text=''):
        return lambda: newest(det)[0] == level and text in newest(det)[1]

    try:
        assert spin(30.0, lambda: pub.get_subscription_count() > 0 and det in statuses and fusion in statuses)
        assert stream(6.0, offset=-5.0, until=seen(1, 'skeleton lag 5.0')), statuses.get(det, [])[-3:]
        assert stream(6.0, until=seen(0, 'ok')), statuses[det][-3:]                    # the WARN cleared
        assert spin(6.0, seen(3, 'no skeleton for')), statuses[det][-3:]                # silence: STALE
        assert stream(6.0, until=seen(0, 'ok')), statuses[det][-3:]                     # back: OK
        assert stream(6.0, offset=3600.0, until=seen(1, 'in the future')), statuses[det][-3:]
        assert int(newest(det)[2]['skeleton future stamps']) > 0
        assert stream(8.0, skip=3, until=seen(1, 'frames dropped')), statuses[det][-3:]
        assert int(newest(det)[2]['skeleton dropped frames']) > 0
        level, _, values = newest(fusion)
        assert level == 0 and values['letters'] == '0' and 'dmp_recognizer/recognition messages' in values
    finally:
        node.destroy_node()
        rclpy.shutdown()
