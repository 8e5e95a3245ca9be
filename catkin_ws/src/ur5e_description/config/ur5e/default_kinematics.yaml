# UR5e kinematics: standard Denavit-Hartenberg parameters, metres and radians.
# Source: Universal Robots, "DH parameters for calculations of kinematics and dynamics"
#   https://www.universal-robots.com/articles/ur/application-installation/dh-parameters-for-calculations-of-kinematics-and-dynamics/
#   (UR5e row: d1 0.1625, a2 -0.425, a3 -0.3922, d4 0.1333, d5 0.0997, d6 0.0996;
#    alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]); the same values as ur_description's
#   config/ur5e/default_kinematics.yaml (ros-industrial/universal_robot, UniversalRobots/Universal_Robots_ROS_Driver).
# Read by the xacro macro (urdf/inc/ur5e_macro.xacro) and by ur5e_motion's kinematics: one truth.
# Frame i is reached from frame i-1 by Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); frame 0 is the
# robot's `base` frame (the controller's base, rotated pi about z from ROS' base_link).
dh:
  d:     [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
  a:     [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
  alpha: [1.570796326794897, 0.0, 0.0, 1.570796326794897, -1.570796326794897, 0.0]
# Joint zero offsets (theta_i = q_i + offset_i). All zero for the nominal (uncalibrated) robot.
theta_offset: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
joint_names: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
