<?xml version="1.0"?>
<package format="3">
  <name>ur5e_calibration</name>
  <version>0.1.0</version>
  <description>
    Wrist camera calibration (the original's moveit_calibration): intrinsics from a checkerboard
    and the camera-to-flange pose from a ChArUco board, both routines moving the arm themselves;
    the calibration results are written into ur5e_station_description/calibration (station.launch
    reads them there). The targets themselves are furniture: base_station_description.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>base_station_description</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>cv_bridge</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <exec_depend>ur5e_controller</exec_depend>
  <exec_depend>ur5e_station_description</exec_depend>
  <test_depend>rostest</test_depend>
</package>
