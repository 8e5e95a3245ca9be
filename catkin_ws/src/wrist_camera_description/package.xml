<?xml version="1.0"?>
<package format="3">
  <name>wrist_camera_description</name>
  <version>0.1.0</version>
  <description>
    Wrist camera: xacro macro with camera_link and camera_optical_frame (REP-103), and the
    nominal camera_info yaml (camera_calibration_parsers format).
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
</package>
