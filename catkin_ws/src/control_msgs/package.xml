<?xml version="1.0"?>
<package format="3">
  <name>control_msgs</name>
  <version>1.5.2</version>
  <description>
    The subset of ros-controls/control_msgs (Noetic, 1.5.x) that the station speaks:
    FollowJointTrajectory and GripperCommand. Debian 12 does not package control_msgs, so the
    definitions are carried here field-for-field; their MD5 sums equal the Noetic package's
    (checked by tests/control_msgs/test_md5.py), so a real UR or Robotiq driver built against the
    upstream package talks to the station unchanged. Remove this package where the upstream one
    is installed.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <url type="website">https://github.com/ros-controls/control_msgs</url>

  <buildtool_depend>catkin</buildtool_depend>
  <depend>actionlib_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
</package>
