# Parameters of the recognition graph, read by `movrec launch` / `movrec demo` and by
# `ros2 launch movrec_bringup recognition.launch.py` (installed as share/movrec_bringup/config).
# Ranges: see each node's parameter descriptors. `movrec launch --bag ... --rate R` adds
# skeleton_source.bags and .rate on top of this file. Sections are `/**/<node>` so that they also
# apply in a namespace (rcl matches a plain `<node>:` key only in the root namespace).
# This is the replay configuration (sim time from the bag, replay QoS); live sensors: live.yaml.

/**:
  ros__parameters:
    # Who publishes recognized_letter: house_fusion (the letter gate: one letter per real movement, DMP and HMM
    # fused over every camera, non-letters rejected); or dmp / hmm for that recognizer's raw label.
    primary_recognizer: house_fusion

/**/skeleton_source:
  ros__parameters:
    use_sim_time: false          # it is the clock source
    rate: 1.0
    loop: false
    start_offset: 0.0
    publish_clock: true
    markers_topic: skeleton_markers
    markers_rate_hz: 15.0
    on_end: exit
    end_delay_s: 1.0
    wait_for_subscribers: 1
    wait_for_ready: [dmp_recognizer/ready, hmm_recognizer/ready]   # latched: model loaded, inputs connected
    wait_timeout_s: 15.0
    progress_period_s: 10.0

/**/motion_detector:
  ros__parameters:
    # Detection profile: the defaults of the detector parameters below (letters: the right hand writing in the
    # air; actions: any movement of the hands, arms, head or legs relative to the torso, as movrec autotag
    # finds them). Parameters written here win over the profile's: for actions, leave them out.
    profile: letters
    use_sim_time: true
    input: skeleton              # skeleton | markers (Azure Kinect driver body_tracking_data) | both
    input_qos: replay            # replay: reliable 600, lossless; live drivers: sensor (best effort)
    camera: ""                   # camera name in the house; empty: a lone camera
    body_timeout_s: 1.0          # a body unseen this long is forgotten (comes back clean, with a new id)
    idle_sample_period_s: 1.0    # an idle body's MotionSample once a second (every frame of a movement); 0: every frame
    max_bodies: 16
    layout: auto
    joint: ""                    # empty: the layout's right hand
    output_frame: person         # person (body_<id>_skeleton_frame) | camera
    frame_tau_s: 1.0
    clock_jump_s: 1.0
    window_s: 0.3
    threshold: 0.08
    auto_threshold: true
    noise_factor: 4.0
    min_threshold: 0.05
    noise_window_s: 20.0
    hysteresis: 0.5
    min_duration_s: 0.5
    merge_gap_s: 1.0
    end_hold_s: 0.3               # a still hand in the writing plane: a pause inside the letter until then
    lift_onset_m: 0.04            # a lifted pen sets the end back to where the hand left the letter's depth
    complete_at: 0.9              # the running recognition (completion_model) holds it a whole letter: end early
    complete_hold_s: 0.1          # ... after this much stillness
    complete_leave_m: 0.05        # ... or where the hand was slowest once it moved this far on
    completion_model: default     # default: the graph's HMM model; a path; "": none
    max_duration_s: 10.0
    pad_s: 0.0
    max_bridge_s: 0.6
    max_missing_fraction: 0.3
    pen_depth_m: 0.3
    pen_window_s: 0.1
    plane_only: true
    max_depth_ratio: 0.0
    refine_s: 0.3
    refine_window_s: 0.3
    lag_fraction: 0.0
    tag_file: ""

/**/dmp_recognizer:
  ros__parameters:
    use_sim_time: true
    model_path: ""               # empty: the default model (movement_ros/model_paths.py)
    auto_train: true             # no default model anywhere: train it into ~/.cache/movrec/models first
    reject_below: -1.0            # "unknown" below this confidence (e.g. 0.5); -1: the model file's threshold
    open_set: true                # "unknown" (scores kept) for a shape none of the classes explains (calibrated)
    partial_rate_hz: 10.0
    partial_max_duty: 0.2
    partial_trim_s: 0.3           # partials start at the end of the arm's approach (movement_ros/partial.py)
    min_points: 8
    min_duration_s: 0.25
    min_extent_m: 0.005

/**/hmm_recognizer:
  ros__parameters:
    use_sim_time: true
    model_path: ""               # empty: the default model (movement_ros/model_paths.py)
    auto_train: true             # no default model anywhere: train it into ~/.cache/movrec/models first
    reject_below: -1.0            # "unknown" below this confidence (e.g. 0.5); -1: the model file's threshold
    open_set: true                # "unknown" (scores kept) for a shape none of the classes explains (calibrated)
    partial_rate_hz: 10.0
    partial_max_duty: 0.2
    partial_trim_s: 0.3           # partials start at the end of the arm's approach (movement_ros/partial.py)
    min_points: 8
    min_duration_s: 0.25
    min_extent_m: 0.005

/**/house_fusion:
  ros__parameters:
    use_sim_time: true
    recognition_topics: [dmp_recognizer/recognition, hmm_recognizer/recognition]
    segment_topics: [motion/segments]   # shape for the gate, body position, revisions, MOVEMENT_ENDED events
    sample_topics: [motion/samples]     # movements still open on cameras sharing a view
    # The house model (movement_common/house.py; example: config/houses/example_house.yaml): rooms, camera
    # poses, shared views. Empty: every camera is its own room and no two cameras are ever merged.
    house_file: ''

/**/hri_bridge:                  # ROS4HRI /humans/bodies (ros2 launch ... enable_hri_bridge:=true)
  ros__parameters:
    body_timeout_s: 1.0
    tracked_rate_hz: 10.0
