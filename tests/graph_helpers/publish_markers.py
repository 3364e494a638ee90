"""Play a bag's skeleton frames as the Azure Kinect ROS driver would publish them live: MarkerArray, real time.

``publish_markers.py BAG DURATION_S [--ros-args ...]``: the frames of the first ``DURATION_S`` seconds of
the bag, each converted to the driver's convention (``body_tracking_data``, one SPHERE marker per joint of
the 32-joint K4ABT layout, id = body * 100 + joint, metres in ``depth_camera_link``: x right, y down, z
forward) and stamped as a driver stamps at capture (wall clock, the bag's frame spacing, so a publisher
delayed by a loaded machine does not bunch the stamps), paced by the bag time. Joints the 20-joint Kinect
v1 bags lack take their nearest neighbour (the neck and clavicles the shoulder centre, hand tip and thumb
the hand, face points the head); a joint the bag marks NOT_TRACKED is sent as NaN, which the detector
rejects as the replay does. The bag is read here, in the test's publisher, never in the graph under test.

``--stall SEED``: the driver stalls and catches up (:func:`movement_synthesis.synth.stall_and_catch_up`: every
1.5-4 s nothing for 0.22 s, then the held frames 4-8 ms apart, each stamped and sent on arrival), as a
reviewer's Azure Kinect driver did.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from movement_common.bags import NOT_TRACKED, SkeletonBagReader
from movement_common.layouts import AZURE_KINECT
from movement_ros import qos
from movement_ros.conversions import s_to_stamp
from movement_synthesis.synth import CANON_OF, stall_and_catch_up

#: Azure canonical joints missing from the Kinect layouts, and the canonical joint that stands in for them.
STAND_IN = {'spine_chest': 'spine_shoulder', 'neck': 'spine_shoulder', 'clavicle_l': 'spine_shoulder',
            'clavicle_r': 'spine_shoulder', 'handtip_l': 'hand_l', 'thumb_l': 'hand_l', 'handtip_r': 'hand_r',
            'thumb_r': 'hand_r', 'nose': 'head', 'eye_l': 'head', 'eye_r': 'head', 'ear_l': 'head', 'ear_r': 'head'}


def azure_positions(frame) -> np.ndarray:
    """The frame's joints in the 32-joint Azure layout and the driver's axes (NaN where not tracked)."""
    canon = {CANON_OF[frame.layout.name][j]: k for k, j in enumerate(frame.layout.joints)}
    common = frame.common()
    common[frame.confidence == NOT_TRACKED] = np.nan
    out = np.empty((AZURE_KINECT.n_joints, 3))
    for i, joint in enumerate(AZURE_KINECT.joints):
        c = CANON_OF[AZURE_KINECT.name][joint]
        out[i] = common[canon[c] if c in canon else canon[STAND_IN[c]]]
    return AZURE_KINECT.from_common(out)


def marker_array(body_id: int, positions: np.ndarray, stamp) -> MarkerArray:
    msg = MarkerArray()
    for j, p in enumerate(positions):
        m = Marker(id=body_id * 100 + j, type=Marker.SPHERE, action=Marker.ADD, ns='')
        m.header.stamp = stamp
        m.header.frame_id = 'depth_camera_link'
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in p)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = 0.05
        m.color.a = 1.0
        msg.markers.append(m)
    return msg


def main() -> int:
    rclpy.init(args=sys.argv)
    args = rclpy.utilities.remove_ros_args(sys.argv)
    bag, duration = args[1], float(args[2])
    stall_seed = int(args[args.index('--stall') + 1]) if '--stall' in args else None
    node = Node('azure_kinect_stand_in')
    pub = node.create_publisher(MarkerArray, 'body_tracking_data', qos.SKELETON_REPLAY)  # reliable, deep
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    with SkeletonBagReader(bag) as reader:
        frames = list(reader.frames())
    bag0, wall0 = frames[0].stamp_s, time.monotonic() + 0.5
    sent_s = [f.stamp_s for f in frames]  # when each frame is sent (and stamped), bag time
    if stall_seed is not None:
        sent_s = list(stall_and_catch_up(np.array([f.stamp_ns for f in frames], dtype=np.int64),
                                         np.random.default_rng(stall_seed)) * 1e-9)
    epoch0 = time.time() + 0.5  # stamps: the capture time a driver would give, wall clock, the bag's spacing
    n = 0
    for frame, sent in zip(frames, sent_s, strict=True):
        if frame.stamp_s - bag0 > duration:
            break
        due = wall0 + sent - bag0
        while time.monotonic() < due:
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.01, due - time.monotonic())))
        pub.publish(marker_array(frame.body_id, azure_positions(frame), s_to_stamp(epoch0 + sent - bag0)))
        n += 1
    print(f'published {n} marker arrays in {time.monotonic() - wall0:.1f} s', flush=True)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
