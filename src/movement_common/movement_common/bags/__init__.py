"""ROS-free bag I/O on ``rosbags``: skeleton frames in and out of rosbag2 bags (mcap or sqlite3).

The public API, one import path (``from movement_common.bags import SkeletonBagReader``); the modules:
:mod:`.metadata` (``metadata.yaml``, names, limits, :class:`BagError`), :mod:`.typestore` (message types),
:mod:`.frames` (:class:`SkeletonFrame`), :mod:`.reader` (frames, body streams, :func:`bag_info`),
:mod:`.writer`, :mod:`.markers` (the Azure Kinect driver's ``MarkerArray``), :mod:`.kinect_csv` (Kinect
skeleton CSV exports), and the private :mod:`.cdr` (bulk decoding of the detector's fields) and
:mod:`.mcap_chunks` (bounded mcap chunk reading).

Two kinds of skeleton topics are read, by the same :class:`SkeletonBagReader`:

- this project's ``movement_interfaces/msg/Skeleton`` (one body per message;
  any layout of :mod:`movement_common.layouts`);
- the Azure Kinect ROS driver's ``body_tracking_data`` topic,
  ``visualization_msgs/msg/MarkerArray``: one SPHERE marker per joint, marker
  id = body_id * 100 + joint index (K4ABT order), positions in metres in
  ``depth_camera_link``; all markers of one body share the header stamp.
  One :class:`SkeletonFrame` per body per message. The driver publishes no
  per-joint confidence, so every joint it sends is ``TRACKED``.

Frames come in bag time order with the message's own stamp, layout, positions
in the layout's camera frame (use :meth:`SkeletonFrame.common` for the common
axes) and the raw message and connection, so a replay node can republish the
original bytes or a converted ``Skeleton``. Anything unusable (missing
``metadata.yaml``, truncated storage file, unknown storage plugin, no skeleton
topic, a joint count no layout has, non-finite coordinates, stamps that do not
increase) raises :class:`BagError` naming the bag and, for a message, its topic
and 0-based index on that topic.

The project's message types are registered in a rosbags typestore from the
``.msg`` files of ``movement_interfaces`` (installed ``share/movement_interfaces/msg``
first, else the source tree), so the ``.msg`` files stay the one source of truth.
"""

from __future__ import annotations

from ..inputs import MAX_SPAN_S  # the longest recording read (bags re-exported it)
from .frames import INFERRED, NOT_TRACKED, TRACKED, SkeletonFrame, format_ns, serialize_skeleton, skeleton_message
from .markers import marker_array_message, write_marker_bag
from .metadata import (
    AZURE_TOPIC_NAME,
    DEFAULT_TOPIC,
    MAX_METADATA_BYTES,
    MAX_METADATA_INDENT,
    MAX_METADATA_NESTING,
    MAX_TOPIC_LENGTH,
    STORAGE_SUFFIXES,
    STORAGES,
    TAG_FILES,
    BagError,
    StorageError,
    check_topic_name,
    is_bag_dir,
    read_metadata,
)
from .reader import (
    LEAN_CHUNK,
    BagInfo,
    BodyStream,
    JointChoice,
    SkeletonBagReader,
    SpanWarning,
    TopicInfo,
    bag_info,
    bound_span,
    frames_from_markers,
    is_skeleton_topic,
    read_body_streams,
    read_frames,
)
from .typestore import INTERFACE_TYPES, MARKER_ARRAY_TYPE, SKELETON_TYPE, interface_msg_dir, typestore
from .writer import SkeletonBagWriter, find_tag_file

__all__ = [
    'AZURE_TOPIC_NAME',
    'DEFAULT_TOPIC',
    'INFERRED',
    'INTERFACE_TYPES',
    'LEAN_CHUNK',
    'MARKER_ARRAY_TYPE',
    'MAX_METADATA_BYTES',
    'MAX_METADATA_INDENT',
    'MAX_METADATA_NESTING',
    'MAX_SPAN_S',
    'MAX_TOPIC_LENGTH',
    'NOT_TRACKED',
    'SKELETON_TYPE',
    'STORAGES',
    'STORAGE_SUFFIXES',
    'TAG_FILES',
    'TRACKED',
    'BagError',
    'BagInfo',
    'BodyStream',
    'JointChoice',
    'SkeletonBagReader',
    'SkeletonBagWriter',
    'SkeletonFrame',
    'SpanWarning',
    'StorageError',
    'TopicInfo',
    'bag_info',
    'bound_span',
    'check_topic_name',
    'find_tag_file',
    'format_ns',
    'frames_from_markers',
    'interface_msg_dir',
    'is_bag_dir',
    'is_skeleton_topic',
    'marker_array_message',
    'read_body_streams',
    'read_frames',
    'read_metadata',
    'serialize_skeleton',
    'skeleton_message',
    'typestore',
    'write_marker_bag',
]
