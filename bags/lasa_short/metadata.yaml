rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    movrec.generator: movrec make-bag (movement_synthesis.synth)
    movrec.layout: kinect_v1
    movrec.letters: '10'
    movrec.note: 'SYNTHESISED, not a real Kinect recording: LASA Handwriting Dataset
      human demonstrations (tablet handwriting) written in the air by a simulated
      person on a simulated Kinect skeleton.'
    movrec.seed: '10'
    movrec.source: LASA Handwriting Dataset (test split)
    movrec.synthesised: 'true'
    movrec.tags: 'tags.xml and tags.csv in this directory: one tag per letter, sensor-time
      seconds'
  duration:
    nanoseconds: 86500000000
  files:
  - duration:
      nanoseconds: 86500000000
    message_count: 2587
    path: lasa_short.mcap
    starting_time:
      nanoseconds_since_epoch: 1372636800000000000
  message_count: 2587
  relative_file_paths:
  - lasa_short.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1372636800000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 2587
    topic_metadata:
      name: /skeleton
      offered_qos_profiles: []
      serialization_format: cdr
      type: movement_interfaces/msg/Skeleton
      type_description_hash: 
        RIHS01_e886bf7af2efa406c3de41b24b9e23f973694cab7dbfe1e9309a76ac6c6c9934
  version: 9
