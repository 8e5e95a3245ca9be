<?xml version="1.0"?>
<package format="3">
  <name>model_spawner</name>
  <version>0.1.0</version>
  <description>
    The bottle model (xacro: body, domed shoulder, neck, 20 mm lip; sizes configurable) and the
    spawner node that puts bottles on the simulated belt at a minimum spacing with lateral jitter and
    random colours, seeded (the original's model_spawner). Simulation side.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>conveyor_belt_description</exec_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <exec_depend>ur5e_station_msgs</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>xacro</exec_depend>
</package>
