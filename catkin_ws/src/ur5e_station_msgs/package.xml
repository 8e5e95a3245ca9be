<?xml version="1.0"?>
<package format="3">
  <name>ur5e_station_msgs</name>
  <version>0.1.0</version>
  <description>
    Messages, services and actions of the conveyor picking station that no standard package
    provides: the simulator's ground truth (evaluation only) and its world services
    (spawn/delete bottles, belt speed).
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>actionlib_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
</package>
