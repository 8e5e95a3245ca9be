<?xml version="1.0"?>
<package format="3">
  <name>robotiq_2f85_description</name>
  <version>0.1.0</version>
  <description>
    Robotiq 2F-85 gripper: xacro macro (two prismatic fingers, 85 mm stroke, 20 mm pads) and its
    data in yaml (stroke, closing time, forces) with sources cited.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
