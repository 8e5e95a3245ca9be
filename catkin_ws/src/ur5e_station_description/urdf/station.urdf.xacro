<?xml version="1.0"?>
<!--
  The whole simulated station: base station platform, UR5e on it, Robotiq 2F-85 and the wrist
  camera on its flange, the conveyor belt in front and the drop-off bin beside it. One truth for
  robot_state_publisher/rviz, the PyBullet simulator and the motion planner's collision model.

  Args (all documented in ur5e_pybullet/launch/station.launch, which passes them):
    prefix, belt_shape, belt_length, belt_radius, camera_z, camera_lateral, camera_tilt,
    layout_file, gripper_config, calibration_boards (the calibration table and boards)
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="ur5e_station">
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="belt_shape" default="straight"/>
  <xacro:arg name="belt_length" default="2.0"/>
  <xacro:arg name="belt_radius" default="0.6"/>
  <xacro:arg name="camera_z" default="0.10"/>
  <xacro:arg name="camera_lateral" default="0.07"/>
  <xacro:arg name="camera_tilt" default="0.0"/>
  <xacro:arg name="layout_file" default="$(find ur5e_station_description)/config/layout.yaml"/>
  <xacro:arg name="gripper_config" default="$(find robotiq_2f85_description)/config/robotiq_2f85.yaml"/>
  <xacro:arg name="calibration_boards" default="true"/>
  <!-- the arm's kinematics: the nominal DH yaml, or the cell's ur_calibration output -->
  <xacro:arg name="kinematics_file" default="$(find ur5e_description)/config/ur5e/default_kinematics.yaml"/>

  <xacro:include filename="$(find ur5e_description)/urdf/inc/ur5e_macro.xacro"/>
  <xacro:include filename="$(find robotiq_2f85_description)/urdf/robotiq_2f85_macro.xacro"/>
  <xacro:include filename="$(find wrist_camera_description)/urdf/wrist_camera_macro.xacro"/>
  <xacro:include filename="$(find base_station_description)/urdf/base_station_macro.xacro"/>
  <xacro:include filename="$(find base_station_description)/urdf/dropoff_bin_macro.xacro"/>
  <xacro:include filename="$(find conveyor_belt_description)/urdf/conveyor_belt_macro.xacro"/>
  <xacro:include filename="$(find base_station_description)/urdf/calibration_boards_macro.xacro"/>

  <xacro:property name="prefix" value="$(arg prefix)"/>
  <xacro:property name="lay" value="${load_yaml('$(arg layout_file)')}"/>
  <xacro:property name="bs" value="${lay['base_station']}"/>
  <xacro:property name="cv" value="${lay['conveyor']}"/>
  <xacro:property name="bin" value="${lay['dropoff_bin']}"/>

  <link name="world"/>

  <!-- the floor of the cell (top face at world z = 0). Its visual is fully transparent: drawn,
       it would double the camera's rendering cost (it lies behind everything the camera looks
       at), and without a visual PyBullet would draw the collision box instead -->
  <material name="floor_invisible"><color rgba="0 0 0 0"/></material>
  <link name="${prefix}floor_link">
    <visual><origin xyz="0 0 -0.01"/><geometry><box size="4.0 4.0 0.02"/></geometry><material name="floor_invisible"/></visual>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="4.0 4.0 0.02"/></geometry></collision>
    <inertial><origin xyz="0 0 -0.01"/><mass value="100"/><inertia ixx="100" ixy="0" ixz="0" iyy="100" iyz="0" izz="200"/></inertial>
  </link>
  <joint name="${prefix}floor_joint" type="fixed">
    <parent link="world"/>
    <child link="${prefix}floor_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <xacro:base_station prefix="${prefix}" parent="world" height="${bs['height']}"
                      size_x="${bs['size_x']}" size_y="${bs['size_y']}">
    <origin xyz="${bs['x']} ${bs['y']} 0" rpy="0 0 0"/>
  </xacro:base_station>

  <xacro:ur5e_robot prefix="${prefix}" parent="${prefix}base_station_mount" kinematics_file="$(arg kinematics_file)">
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </xacro:ur5e_robot>

  <xacro:robotiq_2f85 prefix="${prefix}" parent="${prefix}tool0" config_file="$(arg gripper_config)"/>

  <xacro:wrist_camera prefix="${prefix}" parent="${prefix}tool0" z="$(arg camera_z)"
                      lateral="$(arg camera_lateral)" tilt="$(arg camera_tilt)"/>

  <xacro:conveyor_belt prefix="${prefix}" parent="world" x="${cv['x']}" y="${cv['y']}" yaw="${cv['yaw']}"
                       height="${cv['height']}" width="${cv['width']}" thickness="${cv['thickness']}"
                       length="$(arg belt_length)" shape="$(arg belt_shape)" radius="$(arg belt_radius)"/>

  <xacro:dropoff_bin prefix="${prefix}" parent="world" floor_height="${bin['floor_height']}"
                     inner_x="${bin['inner_x']}" inner_y="${bin['inner_y']}" wall_height="${bin['wall_height']}">
    <origin xyz="${bin['x']} ${bin['y']} 0" rpy="0 0 0"/>
  </xacro:dropoff_bin>

  <xacro:if value="$(arg calibration_boards)">
    <xacro:calibration_boards prefix="${prefix}" parent="world"/>
  </xacro:if>
</robot>
