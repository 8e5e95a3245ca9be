"""ur5e_motion: UR5e kinematics, trajectory planning and collision checks without MoveIt.

Everything in this package's modules is ROS-free (numpy, scipy, pybullet, ruckig) except the
subpackage ``ur5e_motion.ros`` (conversions, the action client, parameters) and the data lookup
of ``share`` (rospkg); the movement action server in ur5e_controller builds on them.
"""
