<?xml version="1.0"?>
<package format="3">
  <name>ur5e_motion</name>
  <version>0.1.0</version>
  <description>
    Motion without MoveIt: UR5e forward and closed-form inverse kinematics from the same yaml the
    description reads; trajectory planning and collision checks (the original's MoveIt and
    moveit_config).
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>ur5e_description</exec_depend>
  <exec_depend>robotiq_2f85_description</exec_depend>
  <exec_depend>ur5e_pybullet</exec_depend>
</package>
