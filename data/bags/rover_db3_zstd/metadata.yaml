rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  duration:
    nanoseconds: 66666667
  starting_time:
    nanoseconds_since_epoch: 1700000000005000000
  message_count: 11
  topics_with_message_count:
    - topic_metadata:
        name: /camera/image_raw/compressed
        type: sensor_msgs/msg/CompressedImage
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 2
    - topic_metadata:
        name: /camera/camera_info
        type: sensor_msgs/msg/CameraInfo
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 2
    - topic_metadata:
        name: /joint_states
        type: sensor_msgs/msg/JointState
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 7
  compression_format: "zstd"
  compression_mode: "MESSAGE"
  relative_file_paths:
    - rover_db3_zstd_0.db3
