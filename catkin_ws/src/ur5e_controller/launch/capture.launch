<?xml version="1.0"?>
<!-- The acquisition node: saves frames of an image topic into a data set (YOLO layout) on
     rosservice call /capture/capture, or Enter in its terminal (launch-prefix xterm -e for one). -->
<launch>
  <arg name="image_topic" default="ur5e/camera/image_raw" doc="camera image topic"/>
  <arg name="dataset" default="$(env HOME)/lip_dataset" doc="data set root"/>
  <arg name="split" default="train" doc="train, val or test"/>
  <node name="capture" pkg="ur5e_controller" type="capture_node" output="screen">
    <param name="image_topic" value="$(arg image_topic)"/>
    <param name="dataset" value="$(arg dataset)"/>
    <param name="split" value="$(arg split)"/>
  </node>
</launch>
