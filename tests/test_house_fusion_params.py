"""house_fusion's gate tuned on a running node over DDS (rclpy's AsyncParameterClient, as ``ros2 param set``):
the next decision follows the new threshold, refused values (out of range, min above max) change nothing."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests' / 'graph_helpers'))
NS = '/fusion_params_test'


@pytest.fixture
def fusion(tmp_path, procs):
    log = tmp_path / 'fusion.log'
    procs.popen([sys.executable, '-m', 'movement_ros.house_fusion', '--ros-args', '-r', f'__ns:={NS}'],
                stdout=open(log, 'w'), stderr=subprocess.STDOUT)
    return log


def test_min_confidence_set_at_run_time_decides_the_next_movement(fusion, ros_env):
    import rclpy
    from feed_house_fusion import recognition
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from movement_interfaces.msg import LetterEvent, Recognition
    from movement_ros import qos

    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = Node('fusion_param_tester', namespace=NS)
    try:
        pubs = {r: node.create_publisher(Recognition, f'{r}_recognizer/recognition', qos.RECOGNITION)
                for r in ('dmp', 'hmm')}
        letters: list[str] = []
        node.create_subscription(LetterEvent, 'letters', lambda m: letters.append(m.label), qos.RECOGNITION)
        client = AsyncParameterClient(node, f'{NS}/house_fusion')

        def spin_until(done, timeout=20.0):
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and not done():
                rclpy.spin_once(node, timeout_sec=0.05)
            return done()

        assert spin_until(lambda: all(p.get_subscription_count() for p in pubs.values())
                          and node.count_publishers('letters') and client.services_are_ready()), fusion.read_text()

        def movement(mid: int) -> None:   # both recognizers say A with 0.7: a letter at 0.5, none at 0.8
            for r in ('dmp', 'hmm'):
                pubs[r].publish(recognition(r, 'front', 'b1', mid, (0.7, 0.2, 0.1), 10.0 * mid, 10.0 * mid + 3))

        def set_params(**values):
            future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
            assert spin_until(future.done), 'no answer from set_parameters'
            return future.result().results

        movement(1)
        assert spin_until(lambda: letters == ['A']), fusion.read_text()
        [ok] = set_params(min_confidence=0.8)
        assert ok.successful, ok.reason
        movement(2)
        assert spin_until(lambda: 'no letter (confidence 0.70 < 0.80' in fusion.read_text()), fusion.read_text()
        [out_of_range] = set_params(min_confidence=1.5)
        [crossed] = set_params(min_duration_s=20.0)          # above max_duration_s (10)
        assert not out_of_range.successful and not crossed.successful
        assert 'min_duration_s' in crossed.reason and 'max_duration_s' in crossed.reason, crossed.reason
        future = client.get_parameters(['min_confidence', 'min_duration_s'])
        assert spin_until(future.done)
        assert [v.double_value for v in future.result().values] == [0.8, 0.8]   # the refused sets changed nothing
        [ok] = set_params(min_confidence=0.6)
        assert ok.successful
        movement(3)
        assert spin_until(lambda: letters == ['A', 'A']), fusion.read_text()
        assert letters == ['A', 'A']   # movement 2 gave none
    finally:
        node.destroy_node()
        rclpy.shutdown()
