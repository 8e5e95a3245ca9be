<?xml version="1.0"?>
<!--
  Robotiq 2F-85 as a xacro macro: a body on the tool flange and two prismatic fingers that close
  along the body's x axis. Sizes from config/robotiq_2f85.yaml (the simulator reads the same file).

  Frames:
    ${prefix}robotiq_coupling   on the parent (tool0), z along the approach axis
    ${prefix}left_finger / right_finger   finger links; joint position q = distance of the pad's
                                inner face from the centre line (0 closed .. stroke/2 open)
    ${prefix}gripper_tcp        centre between the pads, z along the approach axis,
                                x along the closing direction
  The right finger mimics the left in the description (robot_state_publisher); the simulator
  drives both at the same speed.
  Args: prefix, parent, config_file.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="robotiq_2f85" params="prefix parent
      config_file:='$(find robotiq_2f85_description)/config/robotiq_2f85.yaml'">
    <xacro:property name="g" value="${load_yaml(config_file)}"/>
    <xacro:property name="half" value="${g['stroke']/2}"/>
    <xacro:property name="L" value="${g['body_length']}"/>
    <xacro:property name="pad_h" value="${g['pad_height']}"/>
    <xacro:property name="pad_t" value="${g['pad_thickness']}"/>
    <xacro:property name="pad_w" value="${g['pad_width']}"/>
    <xacro:property name="tcp" value="${g['tcp_offset']}"/>
    <xacro:property name="finger_mass" value="0.08"/>
    <xacro:property name="body_mass" value="${g['mass'] - 2*finger_mass}"/>

    <material name="robotiq_black"><color rgba="0.10 0.10 0.10 1"/></material>
    <material name="robotiq_pad"><color rgba="0.35 0.35 0.38 1"/></material>

    <link name="${prefix}robotiq_coupling">
      <visual><origin xyz="0 0 0.006"/><geometry><cylinder radius="0.0375" length="0.012"/></geometry><material name="robotiq_black"/></visual>
      <visual><origin xyz="0 0 ${0.012 + (L-0.012)/2}"/><geometry><box size="0.090 0.060 ${L-0.012}"/></geometry><material name="robotiq_black"/></visual>
      <collision><origin xyz="0 0 ${L/2}"/><geometry><box size="0.090 0.060 ${L}"/></geometry></collision>
      <inertial>
        <origin xyz="0 0 ${L/2}"/>
        <mass value="${body_mass}"/>
        <inertia ixx="${body_mass*(0.06*0.06+L*L)/12}" ixy="0" ixz="0"
                 iyy="${body_mass*(0.09*0.09+L*L)/12}" iyz="0" izz="${body_mass*(0.09*0.09+0.06*0.06)/12}"/>
      </inertial>
    </link>
    <joint name="${prefix}robotiq_coupling_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}robotiq_coupling"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>

    <!-- a finger: a proximal block from the body down to the pad, and the pad itself.
         side = +1 (left, opens towards +x) or -1 (right). Link frame: on the joint, x points
         away from the centre line; the pad's inner face lies on the link's x = 0 plane. -->
    <xacro:macro name="robotiq_finger" params="name side">
      <link name="${prefix}${name}_finger">
        <visual><origin xyz="${0.006} 0 ${(tcp - pad_h/2 - L)/2}"/><geometry><box size="0.012 0.024 ${tcp - pad_h/2 - L}"/></geometry><material name="robotiq_black"/></visual>
        <visual><origin xyz="${pad_t/2} 0 ${tcp - L}"/><geometry><box size="${pad_t} ${pad_w} ${pad_h}"/></geometry><material name="robotiq_pad"/></visual>
        <collision><origin xyz="${0.006} 0 ${(tcp - pad_h/2 - L)/2}"/><geometry><box size="0.012 0.024 ${tcp - pad_h/2 - L}"/></geometry></collision>
        <inertial>
          <origin xyz="0.005 0 ${(tcp - L)/2}"/>
          <mass value="${finger_mass}"/>
          <inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="5e-6"/>
        </inertial>
      </link>
      <!-- the pad is its own link so contacts with it can be told apart (grasp detection) -->
      <link name="${prefix}${name}_pad">
        <collision><origin xyz="${pad_t/2} 0 0"/><geometry><box size="${pad_t} ${pad_w} ${pad_h}"/></geometry></collision>
        <inertial><origin xyz="${pad_t/2} 0 0"/><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
      </link>
      <joint name="${prefix}${name}_pad_joint" type="fixed">
        <parent link="${prefix}${name}_finger"/>
        <child link="${prefix}${name}_pad"/>
        <origin xyz="0 0 ${tcp - L}" rpy="0 0 0"/>
      </joint>
    </xacro:macro>
    <xacro:robotiq_finger name="left" side="1"/>
    <xacro:robotiq_finger name="right" side="-1"/>

    <joint name="${prefix}left_finger_joint" type="prismatic">
      <parent link="${prefix}robotiq_coupling"/>
      <child link="${prefix}left_finger"/>
      <origin xyz="0 0 ${L}" rpy="0 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="0.0" upper="${half}" velocity="0.1" effort="${g['max_force']}"/>
    </joint>
    <joint name="${prefix}right_finger_joint" type="prismatic">
      <parent link="${prefix}robotiq_coupling"/>
      <child link="${prefix}right_finger"/>
      <!-- turned half a turn about z: its x (and opening direction) is the body's -x -->
      <origin xyz="0 0 ${L}" rpy="0 0 ${pi}"/>
      <axis xyz="1 0 0"/>
      <limit lower="0.0" upper="${half}" velocity="0.1" effort="${g['max_force']}"/>
      <mimic joint="${prefix}left_finger_joint" multiplier="1" offset="0"/>
    </joint>

    <link name="${prefix}gripper_tcp"/>
    <joint name="${prefix}gripper_tcp_joint" type="fixed">
      <parent link="${prefix}robotiq_coupling"/>
      <child link="${prefix}gripper_tcp"/>
      <origin xyz="0 0 ${tcp}" rpy="0 0 0"/>
    </joint>
  </xacro:macro>
</robot>
