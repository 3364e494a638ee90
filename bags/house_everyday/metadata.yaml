rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    movrec.bodies: '{"1": "writer"}'
    movrec.camera: ''
    movrec.camera_pose: '{"fov_deg": 57.0, "frame_id": "kinect_v1_skeleton_frame",
      "layout": "kinect_v1", "parent_frame": "house", "pitch_deg": 0.0, "range_m":
      [0.8, 4.5], "rotation_xyzw": [0.5, 0.5, 0.5, 0.5], "translation_m": [0.0, 0.0,
      0.9], "yaw_deg": 0.0}'
    movrec.generator: movrec make-bag --scene (movement_synthesis.scene)
    movrec.layout: kinect_v1
    movrec.letters: '40'
    movrec.note: 'SYNTHESISED, not a real Kinect recording: LASA Handwriting Dataset
      human demonstrations (tablet handwriting) written in the air by a simulated
      person on a simulated Kinect skeleton.'
    movrec.scene: everyday
    movrec.seed: '21'
    movrec.source: LASA Handwriting Dataset (test split) and 
      movement_synthesis.everyday
    movrec.synthesised: 'true'
    movrec.tags: 'tags.xml and tags.csv in this directory: one tag per letter and
      per everyday movement (label _other:<kind>), sensor-time seconds; source names
      actor and body'
  duration:
    nanoseconds: 600466666667
  files:
  - duration:
      nanoseconds: 600466666667
    message_count: 17930
    path: house_everyday.mcap
    starting_time:
      nanoseconds_since_epoch: 1372636800000000000
  message_count: 17930
  relative_file_paths:
  - house_everyday.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1372636800000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 17930
    topic_metadata:
      name: /skeleton
      offered_qos_profiles: []
      serialization_format: cdr
      type: movement_interfaces/msg/Skeleton
      type_description_hash: 
        RIHS01_e886bf7af2efa406c3de41b24b9e23f973694cab7dbfe1e9309a76ac6c6c9934
  version: 9
