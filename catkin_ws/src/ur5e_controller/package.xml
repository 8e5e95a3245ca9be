<?xml version="1.0"?>
<package format="3">
  <name>ur5e_controller</name>
  <version>0.1.0</version>
  <description>
    The station's controller side: the movement action server, the lip detector (service and
    stream) and capture node, reconstruction, tracking, belt velocity and prediction, the
    controller node, the operator panel, scenarios; and (evaluation only, never used by the
    nodes) the harness that scores them against the simulator's ground truth. Camera-only:
    no node here reads the simulator's ground truth.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>cv_bridge</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-pyqt5</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <exec_depend>ur5e_station_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- the evaluation harness and the demo report (not the nodes) -->
  <exec_depend>model_spawner</exec_depend>
  <exec_depend>ur5e_pybullet</exec_depend>
  <test_depend>rostest</test_depend>
</package>
