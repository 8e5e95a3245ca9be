<?xml version="1.0"?>
<!-- Shows the station description in rviz with every joint at zero (no simulator, no sim time).
     For the running simulated station use ur5e_pybullet/launch/station.launch gui:=true. -->
<launch>
  <arg name="belt_shape" default="straight" doc="conveyor shape: straight or arc"/>
  <arg name="belt_length" default="2.0" doc="conveyor path length (m)"/>
  <arg name="belt_radius" default="0.6" doc="arc radius (m)"/>
  <include file="$(find ur5e_station_description)/launch/inc/load_station.launch" pass_all_args="true"/>
  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
  <node name="rviz" pkg="rviz" type="rviz" args="-d $(find ur5e_station_description)/rviz/station.rviz"/>
</launch>
