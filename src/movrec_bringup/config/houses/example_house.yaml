# An example house model for movrec (movement_common/house.py reads it; house_fusion's `house_file`,
# `movrec house-eval --house`, `movrec scale-bench --house` and `movrec tag-editor --house` take it).
#
# frame: the house frame, REP-105 style: metres, x forward, y left, z up (any fixed origin, e.g. a corner).
# Each camera's pose is that of its body (<name>_link, REP-103 axes: x its viewing direction, y its left,
# z up): position in metres and the orientation as rpy_deg (roll, pitch, yaw about fixed x, y, z; a positive
# pitch looks down), rpy (radians) or orientation_xyzw. `layout` says the axes its skeletons come in;
# `frame_id` is the frame of its skeleton messages (default <name>_skeleton_frame, or
# <name>_depth_camera_link for azure_kinect). `name` is the detector's `camera` parameter.
#
# shared_views: cameras that can see the same person. Only views of such cameras are ever merged into one
# letter, and only where the bodies they report stand within merge_distance_m of each other (house frame).
# Cameras not listed together are never merged, even in one room. A camera missing from this file is a
# warning and its own room; without any house file every camera is its own room.
frame: house
merge_distance_m: 0.6
cameras:
  - name: living_room
    room: living_room
    layout: kinect_v2
    position: [0.0, 0.0, 0.9]
    rpy_deg: [0.0, 0.0, 0.0]
  - name: living_room_side
    room: living_room
    layout: kinect_v2
    position: [0.9, -1.6, 1.1]
    rpy_deg: [0.0, 6.0, 62.0]
  - name: kitchen
    room: kitchen
    layout: azure_kinect
    position: [8.0, 3.0, 1.2]
    rpy_deg: [0.0, 10.0, 180.0]
  - name: hall
    room: hall
    layout: kinect_v1
    position: [3.0, 6.0, 1.0]
    orientation_xyzw: [0.0, 0.0, -0.7071068, 0.7071068]
shared_views:
  - [living_room, living_room_side]
