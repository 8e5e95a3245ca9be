<?xml version="1.0"?>
<!--
  UR5e arm as a xacro macro (after ur_description's urdf/inc/ur_macro.xacro).

  Kinematics, limits and masses come from config/ur5e/*.yaml (sources cited there); the same
  files are read by ur5e_motion's kinematics, so FK/IK and this model agree by construction.
  kinematics_file is either the nominal DH yaml (dh: d, a, alpha; theta_offset) or a cell's
  calibration as ur_calibration writes it (kinematics: shoulder .. wrist_3: x y z roll pitch yaw,
  each joint's origin from the previous link, as ur_description's macro reads it).

  Frames (as the UR ROS driver's description):
    ${prefix}base_link   ROS mounting frame of the robot
    ${prefix}base        the controller's base frame (DH frame 0): base_link rotated pi about z
    ${prefix}<link>_link one link per joint; joint i's origin is Tx(a[i-1]) Rx(alpha[i-1]) Tz(d[i])
                         from the previous link (the DH chain regrouped so each joint turns about z)
    ${prefix}tool0       DH frame 6, z out of the flange
    ${prefix}flange      tool flange with x out of the flange (UR convention)
  Geometry is primitive (cylinders) with plausible sizes; inertias are those of solid cylinders.

  Args: prefix (joint/link name prefix), parent (link to mount on), origin block (*origin).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:macro name="ur5e_cylinder_link" params="name mass radius length *origin color">
    <link name="${name}">
      <visual>
        <xacro:insert_block name="origin"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
        <material name="ur_${color}"/>
      </visual>
      <collision>
        <xacro:insert_block name="origin"/>
        <geometry><cylinder radius="${radius}" length="${length}"/></geometry>
      </collision>
      <inertial>
        <xacro:insert_block name="origin"/>
        <mass value="${mass}"/>
        <inertia ixx="${mass*(3*radius*radius+length*length)/12}" ixy="0" ixz="0"
                 iyy="${mass*(3*radius*radius+length*length)/12}" iyz="0"
                 izz="${mass*radius*radius/2}"/>
      </inertial>
    </link>
  </xacro:macro>

  <xacro:macro name="ur5e_joint" params="prefix name parent child i kin lim">
    <!-- joint i (1..6): origin Tx(a[i-2]) Rx(alpha[i-2]) Tz(d[i-1]), rotation about z -->
    <xacro:property name="jl" value="${lim['joint_limits'][name]}"/>
    <joint name="${prefix}${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <xacro:if value="${'kinematics' in kin}">
        <!-- a calibrated arm (ur_calibration): the joint's origin as measured -->
        <xacro:property name="seg" value="${kin['kinematics'][['shoulder', 'upper_arm', 'forearm', 'wrist_1', 'wrist_2', 'wrist_3'][i-1]]}"/>
        <origin xyz="${seg['x']} ${seg['y']} ${seg['z']}" rpy="${seg['roll']} ${seg['pitch']} ${seg['yaw']}"/>
      </xacro:if>
      <xacro:unless value="${'kinematics' in kin}">
        <xacro:property name="a_prev" value="${kin['dh']['a'][i-2] if i > 1 else 0.0}"/>
        <xacro:property name="al_prev" value="${kin['dh']['alpha'][i-2] if i > 1 else 0.0}"/>
        <xacro:property name="d_i" value="${kin['dh']['d'][i-1]}"/>
        <origin xyz="${a_prev} ${-sin(al_prev)*d_i} ${cos(al_prev)*d_i}" rpy="${al_prev} 0 ${kin['theta_offset'][i-1]}"/>
      </xacro:unless>
      <axis xyz="0 0 1"/>
      <limit lower="${jl['min_position']}" upper="${jl['max_position']}"
             velocity="${jl['max_velocity']}" effort="${jl['max_effort']}"/>
      <dynamics damping="0.0" friction="0.0"/>
    </joint>
  </xacro:macro>

  <xacro:macro name="ur5e_robot" params="prefix parent *origin
      kinematics_file:='$(find ur5e_description)/config/ur5e/default_kinematics.yaml'
      limits_file:='$(find ur5e_description)/config/ur5e/joint_limits.yaml'
      physical_file:='$(find ur5e_description)/config/ur5e/physical_parameters.yaml'">
    <xacro:property name="kin" value="${load_yaml(kinematics_file)}"/>
    <xacro:property name="lim" value="${load_yaml(limits_file)}"/>
    <xacro:property name="phy" value="${load_yaml(physical_file)}"/>
    <xacro:property name="m" value="${phy['mass']}"/>
    <xacro:property name="a2" value="${kin['kinematics']['forearm']['x'] if 'kinematics' in kin else kin['dh']['a'][1]}"/>
    <xacro:property name="a3" value="${kin['kinematics']['wrist_1']['x'] if 'kinematics' in kin else kin['dh']['a'][2]}"/>

    <material name="ur_grey"><color rgba="0.75 0.76 0.78 1"/></material>
    <material name="ur_blue"><color rgba="0.20 0.45 0.75 1"/></material>
    <material name="ur_dark"><color rgba="0.15 0.15 0.17 1"/></material>

    <link name="${prefix}base_link"/>
    <joint name="${prefix}base_link_mount" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}base_link"/>
      <xacro:insert_block name="origin"/>
    </joint>

    <!-- base housing; the DH chain starts here (same orientation as `base`) -->
    <xacro:ur5e_cylinder_link name="${prefix}base_link_inertia" mass="${m['base']}" radius="0.075" length="0.09" color="grey">
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
    </xacro:ur5e_cylinder_link>
    <joint name="${prefix}base_link-base_link_inertia" type="fixed">
      <parent link="${prefix}base_link"/>
      <child link="${prefix}base_link_inertia"/>
      <origin xyz="0 0 0" rpy="0 0 ${pi}"/>
    </joint>
    <link name="${prefix}base"/>
    <joint name="${prefix}base_link-base_fixed_joint" type="fixed">
      <parent link="${prefix}base_link"/>
      <child link="${prefix}base"/>
      <origin xyz="0 0 0" rpy="0 0 ${pi}"/>
    </joint>

    <!-- shoulder: housing around the pan axis -->
    <xacro:ur5e_cylinder_link name="${prefix}shoulder_link" mass="${m['shoulder']}" radius="0.06" length="0.14" color="blue">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
    </xacro:ur5e_cylinder_link>
    <xacro:ur5e_joint prefix="${prefix}" name="shoulder_pan_joint" parent="${prefix}base_link_inertia"
                      child="${prefix}shoulder_link" i="1" kin="${kin}" lim="${lim}"/>

    <!-- upper arm: lift housing, tube offset 0.138 m along the lift axis, elbow housing -->
    <link name="${prefix}upper_arm_link">
      <visual><origin xyz="0 0 0.07"/><geometry><cylinder radius="0.06" length="0.14"/></geometry><material name="ur_blue"/></visual>
      <visual><origin xyz="${a2/2} 0 0.138" rpy="0 ${pi/2} 0"/><geometry><cylinder radius="0.045" length="${-a2}"/></geometry><material name="ur_grey"/></visual>
      <visual><origin xyz="${a2} 0 0.09"/><geometry><cylinder radius="0.05" length="0.12"/></geometry><material name="ur_blue"/></visual>
      <collision><origin xyz="0 0 0.07"/><geometry><cylinder radius="0.06" length="0.14"/></geometry></collision>
      <collision><origin xyz="${a2/2} 0 0.138" rpy="0 ${pi/2} 0"/><geometry><cylinder radius="0.045" length="${-a2}"/></geometry></collision>
      <collision><origin xyz="${a2} 0 0.09"/><geometry><cylinder radius="0.05" length="0.12"/></geometry></collision>
      <inertial>
        <origin xyz="${a2/2} 0 0.138" rpy="0 ${pi/2} 0"/>
        <mass value="${m['upper_arm']}"/>
        <inertia ixx="${m['upper_arm']*(3*0.045*0.045+a2*a2)/12}" ixy="0" ixz="0"
                 iyy="${m['upper_arm']*(3*0.045*0.045+a2*a2)/12}" iyz="0" izz="${m['upper_arm']*0.045*0.045/2}"/>
      </inertial>
    </link>
    <xacro:ur5e_joint prefix="${prefix}" name="shoulder_lift_joint" parent="${prefix}shoulder_link"
                      child="${prefix}upper_arm_link" i="2" kin="${kin}" lim="${lim}"/>

    <!-- forearm: tube from the elbow to wrist 1 -->
    <link name="${prefix}forearm_link">
      <visual><origin xyz="${a3/2} 0 0.007" rpy="0 ${pi/2} 0"/><geometry><cylinder radius="0.038" length="${-a3}"/></geometry><material name="ur_grey"/></visual>
      <visual><origin xyz="${a3} 0 0.055"/><geometry><cylinder radius="0.04" length="0.11"/></geometry><material name="ur_blue"/></visual>
      <collision><origin xyz="${a3/2+0.03} 0 0.007" rpy="0 ${pi/2} 0"/><geometry><cylinder radius="0.038" length="${-a3-0.06}"/></geometry></collision>
      <collision><origin xyz="${a3} 0 0.055"/><geometry><cylinder radius="0.04" length="0.11"/></geometry></collision>
      <inertial>
        <origin xyz="${a3/2} 0 0.007" rpy="0 ${pi/2} 0"/>
        <mass value="${m['forearm']}"/>
        <inertia ixx="${m['forearm']*(3*0.038*0.038+a3*a3)/12}" ixy="0" ixz="0"
                 iyy="${m['forearm']*(3*0.038*0.038+a3*a3)/12}" iyz="0" izz="${m['forearm']*0.038*0.038/2}"/>
      </inertial>
    </link>
    <xacro:ur5e_joint prefix="${prefix}" name="elbow_joint" parent="${prefix}upper_arm_link"
                      child="${prefix}forearm_link" i="3" kin="${kin}" lim="${lim}"/>

    <xacro:ur5e_cylinder_link name="${prefix}wrist_1_link" mass="${m['wrist_1']}" radius="0.04" length="0.10" color="blue">
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </xacro:ur5e_cylinder_link>
    <xacro:ur5e_joint prefix="${prefix}" name="wrist_1_joint" parent="${prefix}forearm_link"
                      child="${prefix}wrist_1_link" i="4" kin="${kin}" lim="${lim}"/>

    <xacro:ur5e_cylinder_link name="${prefix}wrist_2_link" mass="${m['wrist_2']}" radius="0.04" length="0.10" color="blue">
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </xacro:ur5e_cylinder_link>
    <xacro:ur5e_joint prefix="${prefix}" name="wrist_2_joint" parent="${prefix}wrist_1_link"
                      child="${prefix}wrist_2_link" i="5" kin="${kin}" lim="${lim}"/>

    <!-- wrist 3: from the wrist-2 axis to the flange face (its frame origin is on the flange) -->
    <xacro:ur5e_cylinder_link name="${prefix}wrist_3_link" mass="${m['wrist_3']}" radius="0.0375" length="0.045" color="dark">
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
    </xacro:ur5e_cylinder_link>
    <xacro:ur5e_joint prefix="${prefix}" name="wrist_3_joint" parent="${prefix}wrist_2_link"
                      child="${prefix}wrist_3_link" i="6" kin="${kin}" lim="${lim}"/>

    <link name="${prefix}flange"/>
    <joint name="${prefix}wrist_3-flange" type="fixed">
      <parent link="${prefix}wrist_3_link"/>
      <child link="${prefix}flange"/>
      <origin xyz="0 0 0" rpy="0 ${-pi/2} ${-pi/2}"/>
    </joint>
    <link name="${prefix}tool0"/>
    <joint name="${prefix}flange-tool0" type="fixed">
      <parent link="${prefix}flange"/>
      <child link="${prefix}tool0"/>
      <origin xyz="0 0 0" rpy="${pi/2} 0 ${pi/2}"/>
    </joint>
  </xacro:macro>
</robot>
