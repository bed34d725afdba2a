rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 17000000000
  starting_time:
    nanoseconds_since_epoch: 5000000
  message_count: 8508
  topics_with_message_count:
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 3404
  - topic_metadata:
      name: /kks/rig_state
      type: knee_msgs/msg/RigState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 1
          nsec: 0
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_c5e4b47d1b68a7a58447e047df9ce7ec65bb8745135d09e95fa0e0079c21eef9
    message_count: 3404
  - topic_metadata:
      name: /optotrak/kinematics
      type: knee_msgs/msg/KneeKinematics
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8a8d710fb7cc05f33bf2797047bb29cac3d69fac42dafa96c0446e022aad2a59
    message_count: 1700
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - natural_gait_0.mcap
  files:
  - path: natural_gait_0.mcap
    starting_time:
      nanoseconds_since_epoch: 5000000
    duration:
      nanoseconds: 17000000000
    message_count: 8508
  custom_data:
    kneesim.run_id: natural_gait
    kneesim.activity: gait
    kneesim.seed: '103'
    kneesim.software_revision: f0930bdab83f9471d2ee83057541b34dbcfb980c
  ros_distro: jazzy
