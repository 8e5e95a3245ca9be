<?xml version="1.0"?>
<package format="3">
  <name>ur5e_pybullet</name>
  <version>0.1.0</version>
  <description>
    The PyBullet simulation of the station (physics, rendered wrist camera, belt, bottles,
    physical grasp) and its ROS bridge, which offers the same interfaces as the real UR and
    Robotiq drivers and a camera driver; plus station.launch, which brings up the simulated
    station (and, with picking:=true, the cell side's controller.launch). Simulation side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <!-- the world it simulates -->
  <exec_depend>ur5e_station_description</exec_depend>
  <exec_depend>conveyor_belt_description</exec_depend>
  <exec_depend>model_spawner</exec_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <!-- station.launch -->
  <exec_depend>ur5e_controller</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>actionlib_msgs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rosnode</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>ur5e_station_msgs</exec_depend>
  <exec_depend>ur_dashboard_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- rostests (test/): the station, its faults, rviz, the spawner -->
  <test_depend>rostest</test_depend>
  <test_depend>tf2_ros</test_depend>
  <test_depend>python3-mss-pip</test_depend>
</package>
