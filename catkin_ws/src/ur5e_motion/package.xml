<?xml version="1.0"?>
<package format="3">
  <name>ur5e_motion</name>
  <version>0.1.0</version>
  <description>
    Motion without MoveIt: UR5e forward and closed-form inverse kinematics from the same yaml the
    description reads; trajectory planning (Ruckig) and collision checks (PyBullet, in a client of
    its own, on the station's URDF), the original's MoveIt and moveit_config. Also the small ROS
    pieces both sides share (ur5e_motion.ros) and the data lookup (ur5e_motion.share). Cell side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <!-- its data: kinematics, limits, the gripper -->
  <exec_depend>ur5e_description</exec_depend>
  <exec_depend>robotiq_2f85_description</exec_depend>
  <!-- ROS-free core (pybullet and ruckig from PyPI: requirements/runtime.txt, catkin_ws/rosdep.yaml) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-ruckig-pip</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <!-- ur5e_motion.ros -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
</package>
