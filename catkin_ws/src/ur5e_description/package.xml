<?xml version="1.0"?>
<package format="3">
  <name>ur5e_description</name>
  <version>0.1.0</version>
  <description>
    UR5e arm: xacro macro with a prefix argument and the robot data it is built from
    (DH kinematics, joint limits, masses) in yaml with their sources cited. The same yaml is
    read by the simulator and by ur5e_motion's kinematics.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
</package>
