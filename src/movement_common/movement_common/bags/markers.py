"""The Azure Kinect ROS driver's ``MarkerArray`` of joints: built per instant, written as a bag."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..outputs import discard_staging, staging_dir
from .cdr import _CdrLayout
from .frames import SkeletonFrame
from .metadata import AZURE_TOPIC_NAME
from .typestore import MARKER_ARRAY_TYPE, typestore

_MARKER_DELETE, _MARKER_DELETEALL = 2, 3
def marker_array_message(frames: Sequence[SkeletonFrame], deleteall: bool = True) -> Any:
    """The Azure Kinect ROS driver's ``MarkerArray`` for the bodies of one instant (rosbags message).

    One SPHERE marker per joint, id = body_id * 100 + joint, positions in the layout's camera frame,
    after a DELETEALL marker as the driver sends; the first frame's stamp and frame id.
    """
    store = typestore()
    T = store.types
    sec, nsec = divmod(int(frames[0].stamp_ns), 1_000_000_000)
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                      frame_id=frames[0].frame_id or frames[0].layout.frame_id)

    def marker(mid: int, pos: Sequence[float], action: int = 0) -> Any:
        return T['visualization_msgs/msg/Marker'](
            header=header, ns='', id=mid, type=2, action=action,
            pose=T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=float(pos[0]), y=float(pos[1]),
                                                                                   z=float(pos[2])),
                                             orientation=T['geometry_msgs/msg/Quaternion'](x=0, y=0, z=0, w=1)),
            scale=T['geometry_msgs/msg/Vector3'](x=0.05, y=0.05, z=0.05),
            color=T['std_msgs/msg/ColorRGBA'](r=0.0, g=0.5, b=1.0, a=1.0),
            lifetime=T['builtin_interfaces/msg/Duration'](sec=0, nanosec=250_000_000), frame_locked=False,
            points=[], colors=[], texture_resource='',
            texture=T['sensor_msgs/msg/CompressedImage'](header=header, format='', data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text='', mesh_resource='',
            mesh_file=T['visualization_msgs/msg/MeshFile'](filename='', data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    markers = [marker(0, (0.0, 0.0, 0.0), action=_MARKER_DELETEALL)] if deleteall else []
    for f in frames:
        markers += [marker(f.body_id * 100 + j, p) for j, p in enumerate(f.positions)]
    return T[MARKER_ARRAY_TYPE](markers=markers)


def write_marker_bag(path: str | os.PathLike, instants: Iterable[Sequence[SkeletonFrame]],
                     topic: str = f'/{AZURE_TOPIC_NAME}', storage: str = 'mcap',
                     files: Mapping[str, str] | None = None) -> int:
    """A bag as the Azure Kinect driver records it: one ``MarkerArray`` per instant with every body seen then.

    Fast for long synthesised recordings: one message per set of bodies is serialised by rosbags;
    the others are that message's bytes with their stamps and positions written in (the field
    offsets of :class:`_CdrLayout`). Written atomically like :class:`SkeletonBagWriter`; ``files``
    (e.g. ``tags.xml``) are stored in the bag directory. Returns the number of messages.
    """
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

    path = Path(path)
    store = typestore()
    templates: dict[tuple, tuple[bytearray, list, list]] = {}
    count = 0
    tmp = staging_dir(path)
    try:  # nothing between the staging directory and the try: a SIGTERM there would leave it behind
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        writer = Writer(tmp / path.name, version=9, storage_plugin=plugin)
        if storage == 'mcap':
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        conn = writer.add_connection(topic, MARKER_ARRAY_TYPE, typestore=store)
        for frames in instants:
            if not frames:
                continue
            key = tuple((f.body_id, f.layout.n_joints) for f in frames)
            if key not in templates:
                raw = bytes(store.serialize_cdr(marker_array_message(frames), MARKER_ARRAY_TYPE))
                lay = _CdrLayout(store, MARKER_ARRAY_TYPE, raw)
                k = sum(f.layout.n_joints for f in frames) + 1
                stamps = [(lay.fields[f'markers.{i}.header.stamp.sec'][0],
                           lay.fields[f'markers.{i}.header.stamp.nanosec'][0]) for i in range(k)]
                pos = [lay.fields[f'markers.{i}.pose.position.x'][0] for i in range(1, k)]
                templates[key] = (bytearray(raw), stamps, pos)
            buf, stamps, pos = templates[key]
            sec, nsec = divmod(int(frames[0].stamp_ns), 1_000_000_000)
            stamp = np.array([sec], '<i4').tobytes() + np.array([nsec], '<u4').tobytes()
            for a, _b in stamps:
                buf[a:a + 8] = stamp  # sec then nanosec, adjacent
            xyz = np.concatenate([np.asarray(f.positions, '<f8') for f in frames])
            for off, p in zip(pos, xyz, strict=True):
                buf[off:off + 24] = p.tobytes()
            writer.write(conn, int(frames[0].stamp_ns), bytes(buf))
            count += 1
        writer.close()
        for name, text in (files or {}).items():
            (tmp / path.name / name).write_text(text, encoding='utf-8')
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp / path.name, path)
    finally:
        discard_staging(tmp)
    return count
