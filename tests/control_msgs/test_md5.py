"""The carried control_msgs definitions must be wire-compatible with the Noetic package, so a
real UR or Robotiq driver can replace the simulator (MD5 sums as published by ros-controls)."""
from control_msgs.msg import FollowJointTrajectoryAction, GripperCommandAction


def test_follow_joint_trajectory_md5_matches_noetic():
    assert FollowJointTrajectoryAction._md5sum == "bc4f9b743838566551c0390c65f1a248"


def test_gripper_command_md5_matches_noetic():
    assert GripperCommandAction._md5sum == "950b2a6ebe831f5d4f4ceaba3d8be01e"
