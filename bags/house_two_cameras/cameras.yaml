# Camera poses of house_two_cameras (synthesised scene), frame 'house': REP-103, z up, metres.
# rotation_xyzw: orientation of frame_id (the layout's camera axes) in the house frame.
cameras:
  cam_front:
    bag: cam_front
    frame_id: "cam_front_kinect_v1_skeleton_frame"
    parent_frame: "house"
    layout: "kinect_v1"
    translation_m: [0.0, 0.0, 0.9]
    rotation_xyzw: [0.5, 0.5, 0.5, 0.5]
    yaw_deg: 0.0
    pitch_deg: 0.0
    fov_deg: 57.0
    range_m: [0.8, 4.5]
  cam_side:
    bag: cam_side
    frame_id: "cam_side_kinect_v1_skeleton_frame"
    parent_frame: "house"
    layout: "kinect_v1"
    translation_m: [0.9, -1.6, 1.1]
    rotation_xyzw: [0.179783005, 0.721070248, 0.649254568, 0.161877345]
    yaw_deg: 62.0
    pitch_deg: 6.0
    fov_deg: 57.0
    range_m: [0.8, 4.5]
