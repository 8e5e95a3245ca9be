<?xml version="1.0"?>
<package format="3">
  <name>base_station_description</name>
  <version>0.1.0</version>
  <description>
    The station's furniture: the platform the robot stands on (whose base link is the fixed
    planning frame), the drop-off bin beside it, and the calibration table with its checkerboard
    and ChArUco board, as xacro macros.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
