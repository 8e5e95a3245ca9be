<?xml version="1.0"?>
<!-- Loads the station's URDF (urdf/station.urdf.xacro) as robot_description. -->
<launch>
  <arg name="description_param" default="robot_description" doc="parameter to load the URDF into"/>
  <arg name="belt_shape" default="straight" doc="conveyor shape: straight or arc"/>
  <arg name="belt_length" default="2.0" doc="conveyor path length (m)"/>
  <arg name="belt_radius" default="0.6" doc="arc radius (m), arc belts only"/>
  <arg name="camera_z" default="0.10" doc="nominal camera mount: m along tool0 z"/>
  <arg name="camera_lateral" default="0.07" doc="nominal camera mount: m along tool0 -y, off the gripper axis"/>
  <arg name="camera_tilt" default="0.0" doc="nominal camera mount: tilt (rad) about tool0 y"/>
  <arg name="layout_file" default="$(find ur5e_station_description)/config/layout.yaml" doc="station layout yaml"/>
  <arg name="gripper_config" default="$(find robotiq_2f85_description)/config/robotiq_2f85.yaml" doc="gripper data yaml"/>
  <arg name="kinematics" default="$(find ur5e_description)/config/ur5e/default_kinematics.yaml" doc="the arm's kinematics: the nominal DH yaml, or a cell's ur_calibration output (x y z roll pitch yaw per joint)"/>
  <param name="$(arg description_param)"
         command="$(find ur5e_description)/scripts/xacro '$(find ur5e_station_description)/urdf/station.urdf.xacro'
                  belt_shape:=$(arg belt_shape) belt_length:=$(arg belt_length) belt_radius:=$(arg belt_radius)
                  camera_z:=$(arg camera_z) camera_lateral:=$(arg camera_lateral) camera_tilt:=$(arg camera_tilt)
                  layout_file:=$(arg layout_file) gripper_config:=$(arg gripper_config) kinematics_file:=$(arg kinematics)"/>
</launch>
