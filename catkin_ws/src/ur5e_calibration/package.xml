<?xml version="1.0"?>
<package format="3">
  <name>ur5e_calibration</name>
  <version>0.1.0</version>
  <description>
    Wrist camera calibration (the original's moveit_calibration): intrinsics from a checkerboard
    and the camera-to-flange pose from a ChArUco board, both routines moving the arm themselves;
    the results are written into ur5e_station_description/calibration by default (station.launch
    reads them there). The targets themselves are furniture: base_station_description. Cell side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <!-- the boards and where the calibration goes -->
  <exec_depend>base_station_description</exec_depend>
  <exec_depend>ur5e_station_description</exec_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ur5e_station_msgs</exec_depend>
  <exec_depend>actionlib_msgs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>cv_bridge</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <!-- ROS-free cores -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
</package>
