<?xml version="1.0"?>
<!--
  The controller side of the station: movement server, lip detector, controller node and,
  with panel:=true, the operator panel. Runs beside the simulated station (station.launch) or
  the real drivers; camera-only: nothing here reads the simulator's ground truth.
-->
<launch>
  <arg name="mode" default="manual" doc="manual: pick what the operator chooses (panel, rviz Publish Point, controller/pick_track); auto: random reachable bottles continuously"/>
  <arg name="panel" default="false" doc="start the operator panel (needs a display)"/>
  <arg name="panel_x" default="0" doc="the panel window's x position on the display (px)"/>
  <arg name="strategy" default="wait" doc="wait: the gripper waits at the predicted point and closes timed (the original's); follow: it matches the bottle's velocity and grasps moving with it (faster belts)"/>
  <arg name="horizon" default="0.0" doc="fixed prediction horizon (s); 0: from the planner's time estimate plus a margin"/>
  <arg name="horizon_margin" default="0.35" doc="s added to the planned motion's duration for the horizon"/>
  <arg name="seed" default="0" doc="auto mode's random choice"/>
  <arg name="follow_correction" default="false" doc="strategy follow: correct the pick in flight from the frames the wrist camera takes while the arm moves to the bottle (movement/follow_update)"/>
  <arg name="home_joints" default="" doc="the observation pose (where the camera's frames are used), 6 joint positions (rad) as a yaml list; empty: motion.yaml's home_joints"/>
  <arg name="min_fresh_hits" default="3" doc="auto mode picks a bottle only after this many detections of it since the arm came back from the last pick (0: off)"/>
  <arg name="pick_log" default="$(env HOME)/.ros/ur5e_station/pick_log.csv" doc="append-only CSV of every pick attempt and every bottle that passed (survives a crash; appended to across runs)"/>
  <arg name="detection_backend" default="onnx" doc="onnx, torch or ultralytics"/>
  <arg name="detection_refiner" default="default" doc="the detector's second stage: default, none, or a weights file"/>
  <arg name="detection_machine" default="" doc="machine (declared with &lt;machine&gt;) to run the detector on; empty: this one"/>

  <include file="$(find ur5e_controller)/launch/movement.launch">
    <arg name="home_joints" value="$(arg home_joints)"/>
  </include>
  <include file="$(find ur5e_controller)/launch/detection.launch">
    <arg name="backend" value="$(arg detection_backend)"/>
    <arg name="refiner" value="$(arg detection_refiner)"/>
    <arg name="machine" value="$(arg detection_machine)"/>
  </include>
  <node name="controller" pkg="ur5e_controller" type="ur5e_controller_node" output="screen" respawn="true">
    <param name="tracking_config" value="$(find ur5e_controller)/config/tracking.yaml"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="horizon" value="$(arg horizon)"/>
    <param name="horizon_margin" value="$(arg horizon_margin)"/>
    <param name="min_fresh_hits" value="$(arg min_fresh_hits)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="home_joints" type="str" value="$(arg home_joints)"/>
    <param name="follow_correction" value="$(arg follow_correction)"/>
    <param name="pick_log" value="$(arg pick_log)"/>
  </node>
  <node if="$(arg panel)" name="panel" pkg="ur5e_controller" type="panel_node" output="screen">
    <param name="x" value="$(arg panel_x)"/>
  </node>
</launch>
