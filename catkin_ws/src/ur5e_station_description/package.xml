<?xml version="1.0"?>
<package format="3">
  <name>ur5e_station_description</name>
  <version>0.1.0</version>
  <description>
    The whole station as one xacro (base station, UR5e, 2F-85, wrist camera, conveyor belt,
    drop-off bin), its layout yaml, the camera calibration it ships, the description-loading launch
    fragment, the camera mount publisher and the rviz config. Cell side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <!-- the descriptions it joins -->
  <exec_depend>ur5e_description</exec_depend>
  <exec_depend>robotiq_2f85_description</exec_depend>
  <exec_depend>wrist_camera_description</exec_depend>
  <exec_depend>base_station_description</exec_depend>
  <exec_depend>conveyor_belt_description</exec_depend>
  <exec_depend>xacro</exec_depend>
  <!-- view_station.launch -->
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
  <!-- nodes/camera_mount_publisher -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
</package>
