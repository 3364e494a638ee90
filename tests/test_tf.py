"""TF over DDS: each body's frame on /tf (the detector, in its camera's skeleton frame) and the house's camera frames
on /tf_static (house_fusion, from the house file), so a behaviour can place the writer in its map. tf2_msgs is
generated here from the official definition: its type hash is Jazzy's."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests' / 'graph_helpers'))
NS = '/tf_test'
HOUSE = """
frame: house
cameras:
  - {name: front, room: living, layout: kinect_v1, position: [0.0, 0.0, 1.0], rpy_deg: [0, 0, 0]}
  - {name: side, room: living, layout: kinect_v1, position: [2.0, -2.0, 1.0], rpy_deg: [0, 0, 90]}
shared_views: [[front, side]]
"""


def test_the_generated_tf2_msgs_has_the_type_hash_of_jazzy():
    import json

    from rosbags.typesys import Stores, get_typestore

    path = Path(sys.prefix) / 'share' / 'tf2_msgs' / 'msg' / 'TFMessage.json'
    hashes = {h['type_name']: h['hash_string'] for h in json.loads(path.read_text())['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == get_typestore(Stores.ROS2_JAZZY).hash_rihs01('tf2_msgs/msg/TFMessage')


@pytest.mark.ros
def test_body_frames_on_tf_and_camera_frames_on_tf_static(tmp_path, procs, ros_env):
    import rclpy
    from rclpy.node import Node
    from skeletons import REST, body, skeleton
    from tf2_msgs.msg import TFMessage

    from movement_common.house import load_house, quaternion_matrix
    from movement_interfaces.msg import Skeleton
    from movement_ros import qos

    house = tmp_path / 'house.yaml'
    house.write_text(HOUSE)
    logs = {n: tmp_path / f'{n}.log' for n in ('detector', 'fusion')}
    nodes = [procs.popen([sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={NS}', *args],
                         stdout=open(logs[name], 'w'), stderr=subprocess.STDOUT)
             for name, module, args in (
                 ('detector', 'motion_detector.node', ['-p', 'camera:=front', '-p', 'input_qos:=sensor']),
                 ('fusion', 'movement_ros.house_fusion', ['-p', f'house_file:={house}']))]
    rclpy.init(domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = Node('tf_tester', namespace=NS)
    got: dict[str, list] = {'tf': [], 'static': []}
    try:
        node.create_subscription(TFMessage, '/tf', lambda m: got['tf'].extend(m.transforms), qos.TF)
        node.create_subscription(TFMessage, '/tf_static', lambda m: got['static'].extend(m.transforms),
                                 qos.TF_STATIC)
        pub = node.create_publisher(Skeleton, 'skeleton', qos.SENSOR)
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and not (pub.get_subscription_count() and got['static']):
            rclpy.spin_once(node, timeout_sec=0.05)
        hip_x = 0.4
        end = time.monotonic() + 3.0
        while time.monotonic() < end:   # a person standing 0.4 m aside, 2 m in front of the front camera
            pub.publish(skeleton(time.time(), body(REST, x0=hip_x), frame_id='front_skeleton_frame'))
            for _ in range(3):
                rclpy.spin_once(node, timeout_sec=0.01)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for p in nodes:
            procs.stop(p, timeout=15)
    static = {t.child_frame_id: t for t in got['static']}
    assert set(static) == {'front_skeleton_frame', 'side_skeleton_frame'}, logs['fusion'].read_text()
    model = load_house(house)
    for name, cam in model.cameras.items():
        t = static[cam.frame_id]
        assert t.header.frame_id == 'house'
        assert np.allclose([t.transform.translation.x, t.transform.translation.y, t.transform.translation.z],
                           cam.position)
        q = t.transform.rotation
        assert np.allclose(quaternion_matrix((q.x, q.y, q.z, q.w)), cam.sensor_rotation, atol=1e-9), name
    bodies = [t for t in got['tf'] if t.child_frame_id.startswith('front_body_')]
    assert bodies, logs['detector'].read_text()
    assert {t.header.frame_id for t in bodies} == {'front_skeleton_frame'}
    assert len({t.child_frame_id for t in bodies}) == 1 and bodies[0].child_frame_id.endswith('_skeleton_frame')
    last = bodies[-1].transform
    # The person frame's origin is the middle of the shoulders: about 0.4 m aside, ~2 m away, in camera axes.
    shoulders = body(REST, x0=hip_x)
    assert abs(last.translation.z - shoulders[:, 2].mean()) < 0.3 and abs(last.translation.x - hip_x) < 0.15
    assert len(bodies) <= 3.0 * 10 + 3   # tf_rate_hz 10 of the 30 frames per second
