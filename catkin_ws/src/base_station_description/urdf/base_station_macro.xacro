<?xml version="1.0"?>
<!--
  The base station: the platform the robot stands on (the original's base station CAD, here a
  box). `${prefix}base_station_link` is on the floor at the platform's centre and is the
  station's fixed planning frame; `${prefix}base_station_mount` is on the top face, where the
  robot's base_link goes.
  Args: prefix, parent, *origin (of base_station_link), height (m), size_x, size_y (m).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="base_station" params="prefix parent *origin height:=0.65 size_x:=0.50 size_y:=0.50">
    <material name="station_steel"><color rgba="0.45 0.47 0.50 1"/></material>
    <link name="${prefix}base_station_link">
      <visual><origin xyz="0 0 ${height/2}"/><geometry><box size="${size_x} ${size_y} ${height}"/></geometry><material name="station_steel"/></visual>
      <collision><origin xyz="0 0 ${height/2}"/><geometry><box size="${size_x} ${size_y} ${height}"/></geometry></collision>
      <inertial><origin xyz="0 0 ${height/2}"/><mass value="80"/><inertia ixx="5" ixy="0" ixz="0" iyy="5" iyz="0" izz="3"/></inertial>
    </link>
    <joint name="${prefix}base_station_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}base_station_link"/>
      <xacro:insert_block name="origin"/>
    </joint>
    <link name="${prefix}base_station_mount"/>
    <joint name="${prefix}base_station_mount_joint" type="fixed">
      <parent link="${prefix}base_station_link"/>
      <child link="${prefix}base_station_mount"/>
      <origin xyz="0 0 ${height}" rpy="0 0 0"/>
    </joint>
  </xacro:macro>
</robot>
