<?xml version="1.0"?>
<!-- The station's description in the form ur_robot_driver's ur_common.launch includes as its
     robot_description_file (it passes only kinematics_params): the whole station (arm, gripper,
     camera, platform, belt, bin) with the cell's calibrated kinematics. -->
<launch>
  <arg name="kinematics_params" default="$(find ur5e_description)/config/ur5e/default_kinematics.yaml" doc="the arm's kinematics (the cell's ur_calibration output)"/>
  <arg name="belt_shape" default="straight" doc="conveyor shape: straight or arc"/>
  <arg name="belt_length" default="2.0" doc="conveyor path length (m)"/>
  <arg name="belt_radius" default="0.6" doc="arc radius (m), arc belts only"/>
  <include file="$(find ur5e_station_description)/launch/inc/load_station.launch">
    <arg name="kinematics" value="$(arg kinematics_params)"/>
    <arg name="belt_shape" value="$(arg belt_shape)"/>
    <arg name="belt_length" value="$(arg belt_length)"/>
    <arg name="belt_radius" value="$(arg belt_radius)"/>
  </include>
</launch>
