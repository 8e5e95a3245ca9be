<?xml version="1.0"?>
<!-- The bare UR5e on a world link: for looking at the arm alone (launch/view_ur5e.launch). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="ur5e">
  <xacro:arg name="prefix" default=""/>
  <xacro:include filename="$(find ur5e_description)/urdf/inc/ur5e_macro.xacro"/>
  <link name="world"/>
  <xacro:ur5e_robot prefix="$(arg prefix)" parent="world">
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </xacro:ur5e_robot>
</robot>
