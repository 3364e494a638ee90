"""Small, exact inputs for the packages' tests: one place for the skeleton every detector test stands up."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from movement_common.layouts import KINECT_V1, KINECT_V2, Layout

#: A person standing 2.5 m in front of a Kinect v2, arms down (common axes, metres): the joints the actions
#: profile and its tests read.
STANDING_V2 = {'SpineBase': (0, 0.9, 2.5), 'SpineShoulder': (0, 1.4, 2.5), 'ShoulderLeft': (-0.2, 1.4, 2.5),
               'ShoulderRight': (0.2, 1.4, 2.5), 'HandLeft': (-0.25, 0.9, 2.5), 'HandRight': (0.25, 0.9, 2.5),
               'ElbowLeft': (-0.25, 1.15, 2.5), 'ElbowRight': (0.25, 1.15, 2.5), 'Head': (0, 1.6, 2.5),
               'KneeLeft': (-0.1, 0.5, 2.5), 'KneeRight': (0.1, 0.5, 2.5)}


def standing_v2_pose() -> np.ndarray:
    """(joints, 3) :data:`STANDING_V2` in the Kinect v2 layout, the other joints at the origin."""
    base = np.zeros((KINECT_V2.n_joints, 3))
    for name, p in STANDING_V2.items():
        base[KINECT_V2.index(name)] = p
    return base


def standing_skeleton(hand: np.ndarray, x0: float = 0.0, layout: Layout = KINECT_V1) -> np.ndarray:
    """(n_joints, 3) joints of a person standing 2 m in front of the camera (shifted ``x0`` sideways), torso
    upright and square to it, right hand at ``hand`` (+ the shift); every other joint on the torso plane."""
    p = np.zeros((layout.n_joints, 3))
    p[:, 2] = 2.0
    p[layout.index('HipCenter')] = (0.0, 0.0, 2.0)
    p[layout.index('ShoulderCenter')] = (0.0, 0.45, 2.0)
    p[layout.index('ShoulderLeft')] = (-0.18, 0.43, 2.0)
    p[layout.index('ShoulderRight')] = (0.18, 0.43, 2.0)
    p[layout.index('HandRight')] = hand
    p[:, 0] += x0
    return p


def driver_marker_array(store: Any, bodies: Iterable[tuple[int, Sequence[Sequence[float]]]], stamp_ns: int,
                        frame_id: str = 'depth_camera_link', deleteall: bool = False) -> Any:
    """A rosbags ``MarkerArray`` as the Azure Kinect ROS driver publishes it, for ``bodies`` of (body id, joint
    positions in the depth camera's frame): one SPHERE per joint, id = body * 100 + joint.

    Written here from the driver's convention, independently of :func:`movement_common.bags.marker_array_message`,
    so that tests of the bag readers do not check the project's writer against itself.
    """
    T = store.types
    sec, nsec = divmod(stamp_ns, 10**9)
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                      frame_id=frame_id)

    def marker(mid: int, pos: Sequence[float], action: int = 0) -> Any:
        return T['visualization_msgs/msg/Marker'](
            header=header, ns='', id=mid, type=2, action=action,
            pose=T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=pos[0], y=pos[1], z=pos[2]),
                                             orientation=T['geometry_msgs/msg/Quaternion'](x=0, y=0, z=0, w=1)),
            scale=T['geometry_msgs/msg/Vector3'](x=0.05, y=0.05, z=0.05),
            color=T['std_msgs/msg/ColorRGBA'](r=0.0, g=0.5, b=1.0, a=1.0),
            lifetime=T['builtin_interfaces/msg/Duration'](sec=0, nanosec=250_000_000), frame_locked=False,
            points=[], colors=[], texture_resource='',
            texture=T['sensor_msgs/msg/CompressedImage'](header=header, format='', data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text='', mesh_resource='',
            mesh_file=T['visualization_msgs/msg/MeshFile'](filename='', data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    markers = [marker(0, (0.0, 0.0, 0.0), action=3)] if deleteall else []
    for body_id, positions in bodies:
        markers += [marker(body_id * 100 + j, p) for j, p in enumerate(positions)]
    return T['visualization_msgs/msg/MarkerArray'](markers=markers)
