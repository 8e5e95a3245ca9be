"""The carried message definitions must be wire-compatible with the upstream packages, so a real
UR or Robotiq driver can replace the simulator: control_msgs (MD5 sums as published by
ros-controls, Noetic), ur_dashboard_msgs (RobotMode and SafetyMode, byte-for-byte from
UniversalRobots/Universal_Robots_ROS_Driver at 66510fd; the sums genmsg computes from those
files), and ur5e_station_msgs/SetSpeedSliderFraction, field-for-field ur_msgs/SetSpeedSliderFraction."""
from control_msgs.msg import FollowJointTrajectoryAction, GripperCommandAction
from ur5e_station_msgs.srv import SetSpeedSliderFraction
from ur_dashboard_msgs.msg import RobotMode, SafetyMode


def test_follow_joint_trajectory_md5_matches_noetic():
    assert FollowJointTrajectoryAction._md5sum == "bc4f9b743838566551c0390c65f1a248"


def test_gripper_command_md5_matches_noetic():
    assert GripperCommandAction._md5sum == "950b2a6ebe831f5d4f4ceaba3d8be01e"


def test_ur_dashboard_robot_mode_md5_matches_upstream():
    assert RobotMode._md5sum == "73b72d58742c4889c47118411b03a3b4"
    assert (RobotMode.NO_CONTROLLER, RobotMode.POWER_OFF, RobotMode.RUNNING) == (-1, 3, 7)


def test_ur_dashboard_safety_mode_md5_matches_upstream():
    assert SafetyMode._md5sum == "5da08725a63d4237bad689481131a84b"
    assert (SafetyMode.NORMAL, SafetyMode.PROTECTIVE_STOP) == (1, 3)


def test_speed_slider_service_md5_matches_ur_msgs():
    assert SetSpeedSliderFraction._md5sum == "172aeb6c49379a44cf68480fa5bfad3c"
