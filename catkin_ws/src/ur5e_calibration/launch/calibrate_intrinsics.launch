<?xml version="1.0"?>
<!-- Intrinsic calibration of the wrist camera: beside a running station (simulated or real),
     the arm moves the camera through views of the checkerboard, the corners are found and the
     intrinsics + distortion solved; written to `output` (camera_calibration_parsers yaml) only
     if every check passes. The launch ends when the routine does. -->
<launch>
  <arg name="views" default="20" doc="viewpoints to visit (at least 15 for a real calibration)"/>
  <arg name="min_views" default="12" doc="fewer views with the board found is an error"/>
  <arg name="max_rms" default="0.5" doc="a fit worse than this RMS (px) is an error"/>
  <arg name="seed" default="0" doc="viewpoint sequence"/>
  <arg name="output" default="$(find ur5e_station_description)/calibration/wrist_camera.yaml" doc="calibration file"/>
  <node name="calibration" pkg="ur5e_calibration" type="calibrate_node" output="screen" required="true">
    <param name="mode" value="intrinsics"/>
    <param name="views" value="$(arg views)"/>
    <param name="min_views" value="$(arg min_views)"/>
    <param name="max_rms" value="$(arg max_rms)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="output" value="$(arg output)"/>
  </node>
</launch>
