<?xml version="1.0"?>
<!-- The lip detector: GetPoses service object_detect/get_poses and the per-frame stream
     object_detect/detections (ur5e_station_msgs/LipDetections) of the wrist camera. -->
<launch>
  <arg name="backend" default="onnx" doc="onnx (onnxruntime, the station's), or ultralytics (needs the optional ultralytics package and YOLOv8 weights); the torch backend is the training tools' (scripts/bench detection)"/>
  <arg name="weights" default="" doc="weights file; empty: the package's models/lip_detector.onnx or .pt"/>
  <arg name="refiner" default="default" doc="the second stage (onnx backend): default (the package's models/lip_refiner.onnx), none (the first stage alone), or an .onnx file"/>
  <arg name="second_look" default="8" doc="with the refiner: how many secondary cells (beside stage 1's peaks, unexplained by a lip found) it also crops per frame; 0: none"/>
  <arg name="threads" default="1" doc="CPU threads for the network"/>
  <arg name="score_threshold" default="0.3" doc="minimum lip score"/>
  <arg name="image_topic" default="ur5e/camera/image_raw" doc="camera image topic"/>
  <arg name="stream" default="true" doc="detect every frame of image_topic and publish object_detect/detections"/>
  <arg name="machine" default="" doc="name of a machine (declared with &lt;machine&gt;) to run the detector on; empty: this one"/>
  <arg name="launch_prefix" default="" doc="a command the detector runs under (roslaunch's launch-prefix: gdb, nice, or ip netns exec as the two-host test does); empty: none"/>
  <node name="object_detect" pkg="ur5e_controller" type="object_detect_node" output="screen" respawn="true"
        machine="$(arg machine)" launch-prefix="$(arg launch_prefix)">
    <param name="backend" value="$(arg backend)"/>
    <param name="weights" value="$(arg weights)"/>
    <param name="refiner" value="$(arg refiner)"/>
    <param name="second_look" value="$(arg second_look)"/>
    <param name="threads" value="$(arg threads)"/>
    <param name="score_threshold" value="$(arg score_threshold)"/>
    <param name="image_topic" value="$(arg image_topic)"/>
    <param name="stream" value="$(arg stream)"/>
  </node>
</launch>
