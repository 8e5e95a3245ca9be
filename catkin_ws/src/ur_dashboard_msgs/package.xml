<?xml version="1.0"?>
<package format="3">
  <name>ur_dashboard_msgs</name>
  <version>2.4.1</version>
  <description>
    The subset of UniversalRobots/Universal_Robots_ROS_Driver's ur_dashboard_msgs (2.4.1) that the
    station speaks: RobotMode and SafetyMode, which ur_robot_driver publishes on
    ur_hardware_interface/robot_mode and ur_hardware_interface/safety_mode. Debian 12 does not
    package ur_dashboard_msgs, so the definitions are carried here byte-for-byte; their MD5 sums
    equal the upstream package's (checked by tests/control_msgs/test_md5.py), so the real UR
    driver built against the upstream package talks to the station unchanged. Remove this package
    where the upstream one is installed.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>Apache-2.0</license>
  <url type="website">https://github.com/UniversalRobots/Universal_Robots_ROS_Driver</url>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
</package>
