# What the collision checker looks at (the role of an SRDF): the robot's moving links, the
# station's fixed ones, and the pairs that may touch (neighbours in the chain, and shapes that
# overlap by construction). Names without the description's prefix.
robot_links: [shoulder_link, upper_arm_link, forearm_link, wrist_1_link, wrist_2_link, wrist_3_link,
              robotiq_coupling, left_finger, left_pad, right_finger, right_pad, camera_link]
environment_links: [floor_link, base_station_link, base_link_inertia, conveyor_belt_link, conveyor_frame_link,
                    conveyor_discard_link, dropoff_bin_stand, dropoff_bin_link, calibration_table, checkerboard,
                    charuco_board]   # those missing from a description are skipped
allowed_pairs:
  - [shoulder_link, base_link_inertia]
  - [shoulder_link, upper_arm_link]
  - [upper_arm_link, forearm_link]
  - [forearm_link, wrist_1_link]
  - [wrist_1_link, wrist_2_link]
  - [wrist_2_link, wrist_3_link]
  - [wrist_3_link, robotiq_coupling]
  - [robotiq_coupling, camera_link]
  - [robotiq_coupling, left_finger]
  - [robotiq_coupling, right_finger]
  - [left_finger, left_pad]
  - [right_finger, right_pad]
  - [left_finger, right_finger]
  - [left_pad, right_pad]
  - [left_finger, right_pad]
  - [right_finger, left_pad]
  - [base_station_link, base_link_inertia]
