"""ur5e_calibration: the wrist camera's intrinsic (checkerboard) and hand-eye (ChArUco)
calibration. ROS-free cores: boards, intrinsics, handeye, viewpoints; ROS adapter: routine_ros."""
