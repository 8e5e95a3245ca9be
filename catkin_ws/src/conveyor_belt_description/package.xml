<?xml version="1.0"?>
<package format="3">
  <name>conveyor_belt_description</name>
  <version>0.1.0</version>
  <description>
    Conveyor belt as a xacro macro (length, width, height, straight or arc with a radius, legs and a
    discard tray past its end) and its path as pure geometry (Python: conveyor_belt_description.path),
    which the simulator drives its surface along. Cell side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>python3-numpy</exec_depend>
</package>
