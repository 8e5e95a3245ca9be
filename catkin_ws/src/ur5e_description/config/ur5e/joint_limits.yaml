# UR5e joint limits (SI units: rad, rad/s, N m).
# Sources:
#  - Universal Robots, UR5e technical specifications (e-Series datasheet): working range of every
#    joint +-360 deg; maximum speed 180 deg/s for all joints (base, shoulder, elbow, wrist 1-3).
#  - ur_description config/ur5e/joint_limits.yaml (ros-industrial/universal_robot): elbow restricted
#    to +-180 deg (beyond it the arm collides with itself); efforts 150/150/150/28/28/28 N m
#    (joint sizes 3,3,3,1,1,1).
# Read by the xacro macro and by ur5e_motion. Acceleration limits used by the planner live in
# ur5e_motion/config (they are a planning choice, not a hardware limit UR publishes).
joint_limits:
  shoulder_pan_joint:  {min_position: -6.283185307179586, max_position: 6.283185307179586, max_velocity: 3.141592653589793, max_effort: 150.0}
  shoulder_lift_joint: {min_position: -6.283185307179586, max_position: 6.283185307179586, max_velocity: 3.141592653589793, max_effort: 150.0}
  elbow_joint:         {min_position: -3.141592653589793, max_position: 3.141592653589793, max_velocity: 3.141592653589793, max_effort: 150.0}
  wrist_1_joint:       {min_position: -6.283185307179586, max_position: 6.283185307179586, max_velocity: 3.141592653589793, max_effort: 28.0}
  wrist_2_joint:       {min_position: -6.283185307179586, max_position: 6.283185307179586, max_velocity: 3.141592653589793, max_effort: 28.0}
  wrist_3_joint:       {min_position: -6.283185307179586, max_position: 6.283185307179586, max_velocity: 3.141592653589793, max_effort: 28.0}
