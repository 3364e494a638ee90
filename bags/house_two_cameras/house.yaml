# House model of house_two_cameras (synthesised scene; movement_common/house.py): rooms, camera poses, shared views.
frame: house
merge_distance_m: 0.6
cameras:
- name: cam_front
  room: living_room
  layout: kinect_v1
  frame_id: cam_front_kinect_v1_skeleton_frame
  position: [0.0, 0.0, 0.9]
  rpy_deg: [0.0, 0.0, 0.0]
- name: cam_side
  room: living_room
  layout: kinect_v1
  frame_id: cam_side_kinect_v1_skeleton_frame
  position: [0.9, -1.6, 1.1]
  rpy_deg: [0.0, 6.0, 62.0]
shared_views:
- [cam_front, cam_side]
