<?xml version="1.0"?>
<!-- Hand-eye (eye-in-hand) calibration: the arm moves the camera through views of the ChArUco
     board; with the calibrated intrinsics, cv2.calibrateHandEye's methods are compared and the
     best flange -> camera_optical transform written to `output` if every check passes. -->
<launch>
  <arg name="views" default="20" doc="viewpoints to visit (at least 15 for a real calibration)"/>
  <arg name="min_views" default="12" doc="fewer views with the board found is an error"/>
  <arg name="seed" default="1" doc="viewpoint sequence"/>
  <arg name="intrinsics_file" default="$(find ur5e_station_description)/calibration/wrist_camera.yaml" doc="intrinsics to use"/>
  <arg name="output" default="$(find ur5e_station_description)/calibration/camera_mount.yaml" doc="mount file"/>
  <node name="calibration" pkg="ur5e_calibration" type="calibrate_node" output="screen" required="true">
    <param name="mode" value="handeye"/>
    <param name="views" value="$(arg views)"/>
    <param name="min_views" value="$(arg min_views)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="intrinsics_file" value="$(arg intrinsics_file)"/>
    <param name="output" value="$(arg output)"/>
  </node>
</launch>
