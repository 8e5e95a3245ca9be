<?xml version="1.0"?>
<!--
  Wrist camera as a xacro macro: a small body with `camera_link` (REP-103 body axes: x forward,
  y left, z up) and `camera_optical_frame` (REP-103 optical axes: z forward, x right, y down).

  Default mount (eye-in-hand): 10 cm along the parent's (tool0's) z, looking along tool0 z, and
  `lateral` metres off the gripper's centre line along tool0 -y so that the gripper body does not
  fill the view. This is the NOMINAL mount: the simulator's true camera may sit a few mm and
  degrees off it, and hand-eye calibration finds the true one.
  Args: prefix, parent, z (m along parent z), lateral (m along parent -y), tilt (rad, about the
  parent's y axis; positive turns the view direction from the parent's z towards its +x).
  With tilt 0 the image's right (optical x) is the parent's -y and its down (optical y) the
  parent's +x, the direction in which the gripper's fingers close.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="wrist_camera" params="prefix parent z:=0.10 lateral:=0.07 tilt:=0.0">
    <material name="camera_grey"><color rgba="0.25 0.25 0.28 1"/></material>
    <link name="${prefix}camera_link">
      <visual><origin xyz="-0.012 0 0"/><geometry><box size="0.024 0.090 0.025"/></geometry><material name="camera_grey"/></visual>
      <collision><origin xyz="-0.012 0 0"/><geometry><box size="0.024 0.090 0.025"/></geometry></collision>
      <inertial><origin xyz="-0.012 0 0"/><mass value="0.072"/><inertia ixx="5e-5" ixy="0" ixz="0" iyy="5e-6" iyz="0" izz="5e-5"/></inertial>
    </link>
    <joint name="${prefix}camera_mount_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}camera_link"/>
      <!-- Ry(-pi/2) turns camera_link's x onto the parent's z; tilt then turns about camera_link y -->
      <origin xyz="0 ${-lateral} ${z}" rpy="0 ${-pi/2 + tilt} 0"/>
    </joint>
    <link name="${prefix}camera_optical_frame"/>
    <joint name="${prefix}camera_optical_joint" type="fixed">
      <parent link="${prefix}camera_link"/>
      <child link="${prefix}camera_optical_frame"/>
      <origin xyz="0 0 0" rpy="${-pi/2} 0 ${-pi/2}"/>
    </joint>
  </xacro:macro>
</robot>
