# Planning limits of the UR5e (the role of moveit_config's joint_limits.yaml). Hardware limits
# (positions, 180 deg/s) are in ur5e_description/config/ur5e/joint_limits.yaml; these are the
# planner's own choice:
#  - position ranges narrower than the hardware's +-360 deg, so IK picks the arm configuration
#    the station works in (shoulder on the robot's belt side, elbow up, wrist down) and never a
#    flipped one;
#  - acceleration and jerk limits, which UR does not publish per joint: values well inside what
#    a UR5e does (its controller allows far higher), and what the simulated joints track to
#    within a few mrad.
# velocity_scaling / acceleration_scaling in motion.yaml scale them down globally.
joint_limits:
  shoulder_pan_joint:  {min_position: -3.1416, max_position: 3.1416, max_velocity: 3.1416, max_acceleration: 8.0, max_jerk: 80.0}
  shoulder_lift_joint: {min_position: -3.1416, max_position: 0.0, max_velocity: 3.1416, max_acceleration: 8.0, max_jerk: 80.0}
  elbow_joint:         {min_position: 0.05, max_position: 3.0, max_velocity: 3.1416, max_acceleration: 8.0, max_jerk: 80.0}
  wrist_1_joint:       {min_position: -4.7124, max_position: 1.5708, max_velocity: 3.1416, max_acceleration: 10.0, max_jerk: 100.0}
  wrist_2_joint:       {min_position: -3.1416, max_position: 0.0, max_velocity: 3.1416, max_acceleration: 10.0, max_jerk: 100.0}
  wrist_3_joint:       {min_position: -6.2832, max_position: 6.2832, max_velocity: 3.1416, max_acceleration: 10.0, max_jerk: 100.0}
