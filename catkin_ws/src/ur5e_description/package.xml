<?xml version="1.0"?>
<package format="3">
  <name>ur5e_description</name>
  <version>0.1.0</version>
  <description>
    UR5e arm: xacro macro with a prefix argument and the robot data it is built from
    (DH kinematics, joint limits, masses) in yaml with their sources cited, and the xacro
    wrapper every launch file runs (scripts/xacro). The same yaml is read by the simulator and by
    ur5e_motion's kinematics. Cell side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <!-- the xacro wrapper (scripts/xacro); xacro is the ROS package, here from PyPI (requirements/runtime.txt) -->
  <exec_depend>xacro</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
</package>
