<?xml version="1.0"?>
<!--
  Drop-off bin beside the station: an open box on a stand. `${prefix}dropoff_bin_link` is at the
  centre of the bin's inner floor (top face); the simulator counts a bottle as "in the bin" when
  its base lies inside the inner walls below the rim.
  Args: prefix, parent, *origin (of the stand's foot on the floor), floor_height (inner floor
  above the foot, m), inner_x, inner_y, wall_height, wall (thickness) in m.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="dropoff_bin" params="prefix parent *origin floor_height:=0.45 inner_x:=0.30 inner_y:=0.30 wall_height:=0.20 wall:=0.01">
    <material name="bin_green"><color rgba="0.20 0.55 0.30 1"/></material>
    <material name="bin_stand"><color rgba="0.40 0.42 0.45 1"/></material>
    <xacro:property name="ox" value="${inner_x + 2*wall}"/>
    <xacro:property name="oy" value="${inner_y + 2*wall}"/>
    <link name="${prefix}dropoff_bin_stand">
      <visual><origin xyz="0 0 ${(floor_height - wall)/2}"/><geometry><box size="${ox*0.6} ${oy*0.6} ${floor_height - wall}"/></geometry><material name="bin_stand"/></visual>
      <collision><origin xyz="0 0 ${(floor_height - wall)/2}"/><geometry><box size="${ox*0.6} ${oy*0.6} ${floor_height - wall}"/></geometry></collision>
      <inertial><origin xyz="0 0 ${floor_height/2}"/><mass value="10"/><inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.2"/></inertial>
    </link>
    <joint name="${prefix}dropoff_bin_stand_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}dropoff_bin_stand"/>
      <xacro:insert_block name="origin"/>
    </joint>
    <link name="${prefix}dropoff_bin_link">
      <!-- floor -->
      <visual><origin xyz="0 0 ${-wall/2}"/><geometry><box size="${ox} ${oy} ${wall}"/></geometry><material name="bin_green"/></visual>
      <collision><origin xyz="0 0 ${-wall/2}"/><geometry><box size="${ox} ${oy} ${wall}"/></geometry></collision>
      <!-- walls: +x, -x, +y, -y -->
      <visual><origin xyz="${(inner_x + wall)/2} 0 ${wall_height/2}"/><geometry><box size="${wall} ${oy} ${wall_height}"/></geometry><material name="bin_green"/></visual>
      <visual><origin xyz="${-(inner_x + wall)/2} 0 ${wall_height/2}"/><geometry><box size="${wall} ${oy} ${wall_height}"/></geometry><material name="bin_green"/></visual>
      <visual><origin xyz="0 ${(inner_y + wall)/2} ${wall_height/2}"/><geometry><box size="${inner_x} ${wall} ${wall_height}"/></geometry><material name="bin_green"/></visual>
      <visual><origin xyz="0 ${-(inner_y + wall)/2} ${wall_height/2}"/><geometry><box size="${inner_x} ${wall} ${wall_height}"/></geometry><material name="bin_green"/></visual>
      <collision><origin xyz="${(inner_x + wall)/2} 0 ${wall_height/2}"/><geometry><box size="${wall} ${oy} ${wall_height}"/></geometry></collision>
      <collision><origin xyz="${-(inner_x + wall)/2} 0 ${wall_height/2}"/><geometry><box size="${wall} ${oy} ${wall_height}"/></geometry></collision>
      <collision><origin xyz="0 ${(inner_y + wall)/2} ${wall_height/2}"/><geometry><box size="${inner_x} ${wall} ${wall_height}"/></geometry></collision>
      <collision><origin xyz="0 ${-(inner_y + wall)/2} ${wall_height/2}"/><geometry><box size="${inner_x} ${wall} ${wall_height}"/></geometry></collision>
      <inertial><origin xyz="0 0 0.05"/><mass value="2"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial>
    </link>
    <joint name="${prefix}dropoff_bin_joint" type="fixed">
      <parent link="${prefix}dropoff_bin_stand"/>
      <child link="${prefix}dropoff_bin_link"/>
      <origin xyz="0 0 ${floor_height}" rpy="0 0 0"/>
    </joint>
  </xacro:macro>
</robot>
