<?xml version="1.0"?>
<package format="3">
  <name>model_spawner</name>
  <version>0.1.0</version>
  <description>
    The bottle model (xacro: body, neck, 20 mm lip; sizes configurable) and the spawner node that
    puts bottles on the simulated belt at a minimum spacing with lateral jitter and random
    colours, seeded (the original's model_spawner).
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>ur5e_pybullet</exec_depend>
  <exec_depend>ur5e_station_msgs</exec_depend>
  <test_depend>rostest</test_depend>
</package>
