<?xml version="1.0"?>
<!--
  A bottle standing upright: a cylindrical body, a domed shoulder, a cylindrical neck and lip, in
  one rigid link (`bottle_base`, frame at the bottom centre) plus a frame-only link `lip_top` at
  the centre of the lip's top face (the point the detector looks for and the gripper grasps).
  The shoulder is the part above the body of a sphere of the body's radius that meets the neck at
  shoulder_height, as a real bottle's shoulder slopes away from its neck. The cylinders collide
  as exact primitives and are drawn with meshes/cylinder.obj (flat caps with their own normals):
  PyBullet's cylinder primitive shares its rim vertices between the caps and the side, so its
  caps were shaded as if domed and, seen from above, a lip's top looked like the flat shoulder
  below it (docs/detection.md, "The bottle's shape").
  Every size is an argument (m, kg); model_spawner.bottle.BottleSpec holds the defaults and
  always passes all of them. Lip diameter 20 mm by default, as the original's tables assume.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="bottle">
  <xacro:arg name="body_radius" default="0.02"/>
  <xacro:arg name="body_height" default="0.10"/>
  <xacro:arg name="shoulder_height" default="0.015"/>
  <xacro:arg name="neck_radius" default="0.009"/>
  <xacro:arg name="neck_height" default="0.03"/>
  <xacro:arg name="lip_radius" default="0.010"/>
  <xacro:arg name="lip_height" default="0.005"/>
  <xacro:arg name="mass" default="0.15"/>
  <xacro:arg name="com_height" default="0.045"/>
  <xacro:arg name="rgba" default="0.1 0.5 0.9 1"/>

  <xacro:property name="br" value="$(arg body_radius)"/>
  <xacro:property name="bh" value="$(arg body_height)"/>
  <xacro:property name="sh" value="$(arg shoulder_height)"/>
  <xacro:property name="nr" value="$(arg neck_radius)"/>
  <xacro:property name="nh" value="$(arg neck_height)"/>
  <xacro:property name="lr" value="$(arg lip_radius)"/>
  <xacro:property name="lh" value="$(arg lip_height)"/>
  <xacro:property name="m" value="$(arg mass)"/>
  <xacro:property name="top" value="${bh + sh + nh + lh}"/>

  <material name="bottle_color"><color rgba="$(arg rgba)"/></material>

  <xacro:macro name="part" params="r h z">
    <visual><origin xyz="0 0 ${z + h/2}"/><geometry><mesh filename="package://model_spawner/meshes/cylinder.obj" scale="${r} ${r} ${h}"/></geometry><material name="bottle_color"/></visual>
    <collision><origin xyz="0 0 ${z + h/2}"/><geometry><cylinder radius="${r}" length="${h}"/></geometry></collision>
  </xacro:macro>

  <link name="bottle_base">
    <xacro:part r="${br}" h="${bh}" z="0"/>
    <!-- shoulder: the part above the body of a sphere of the body's radius that meets the neck
         at shoulder_height (its centre sh - sqrt(br^2 - nr^2) above the body's top, so at or a
         little below it: the dome starts at about the body's full width) -->
    <xacro:property name="zc" value="${bh + sh - sqrt(br*br - nr*nr)}"/>
    <visual><origin xyz="0 0 ${zc}"/><geometry><sphere radius="${br}"/></geometry><material name="bottle_color"/></visual>
    <collision><origin xyz="0 0 ${zc}"/><geometry><sphere radius="${br}"/></geometry></collision>
    <xacro:part r="${nr}" h="${nh}" z="${bh + sh}"/>
    <xacro:part r="${lr}" h="${lh}" z="${bh + sh + nh}"/>
    <inertial>
      <origin xyz="0 0 $(arg com_height)"/>
      <mass value="${m}"/>
      <inertia ixx="${m*(3*br*br + top*top)/12}" ixy="0" ixz="0"
               iyy="${m*(3*br*br + top*top)/12}" iyz="0" izz="${m*br*br/2}"/>
    </inertial>
  </link>
  <link name="lip_top">
    <inertial><mass value="1e-4"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>
  </link>
  <joint name="lip_top_joint" type="fixed">
    <parent link="bottle_base"/>
    <child link="lip_top"/>
    <origin xyz="0 0 ${top}" rpy="0 0 0"/>
  </joint>
</robot>
