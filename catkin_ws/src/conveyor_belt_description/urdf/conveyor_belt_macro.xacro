<?xml version="1.0"?>
<!--
  Conveyor belt as a xacro macro (the role of the original's conveyor plugin model).

  `${prefix}conveyor_link` lies on the belt's top surface at the middle of its path, x along the
  direction of travel there, z up. The path is parametrised by arc length s in [-length/2, length/2]:
    straight: p(s) = (s, 0)
    arc:      p(s) = (R sin(s/R), -R (1 - cos(s/R)))   (centre at (0, -R); R signed: R > 0 turns
              right, towards the robot in the default station layout, R < 0 left, away from it)
  The simulator builds the same path from the same arguments (ur5e_pybullet/belt.py) and moves
  what stands on `${prefix}conveyor_belt_link` along it; a curved belt moves as a rigid rotation
  about its centre, like a real curved-belt conveyor.
  Past the downstream end a discard tray catches what falls off.

  Args: prefix, parent, x y yaw (of conveyor_link in the parent, on the floor), height (belt top
  above the floor, m), length (path length, m), width (m), shape (straight|arc), radius (m, arc
  only, signed), segments (boxes approximating an arc).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- one box of the belt, centred on the path at s, top face at z = 0 (visual and/or collision) -->
  <xacro:macro name="conveyor_belt_box" params="s seg_len width thickness shape radius visual:=true collision:=true">
    <xacro:property name="phi" value="${s/radius if shape == 'arc' else 0.0}"/>
    <xacro:property name="px" value="${radius*sin(phi) if shape == 'arc' else s}"/>
    <xacro:property name="py" value="${-radius*(1 - cos(phi)) if shape == 'arc' else 0.0}"/>
    <xacro:if value="${visual}">
      <visual>
        <origin xyz="${px} ${py} ${-thickness/2}" rpy="0 0 ${-phi}"/>
        <geometry><box size="${seg_len} ${width} ${thickness}"/></geometry>
        <material name="conveyor_rubber"/>
      </visual>
    </xacro:if>
    <xacro:if value="${collision}">
      <collision>
        <origin xyz="${px} ${py} ${-thickness/2}" rpy="0 0 ${-phi}"/>
        <geometry><box size="${seg_len} ${width} ${thickness}"/></geometry>
      </collision>
    </xacro:if>
  </xacro:macro>

  <!-- arc: segments i .. n-1 of the path, recursively -->
  <xacro:macro name="conveyor_segments" params="i n length width thickness shape radius collision">
    <xacro:if value="${i &lt; n}">
      <xacro:conveyor_belt_box s="${-length/2 + (i + 0.5)*length/n}" seg_len="${length/n + (0.004 if shape == 'arc' else 0.0)}"
                               width="${width}" thickness="${thickness}" shape="${shape}" radius="${radius}"
                               visual="true" collision="${collision}"/>
      <xacro:conveyor_segments i="${i + 1}" n="${n}" length="${length}" width="${width}" thickness="${thickness}"
                               shape="${shape}" radius="${radius}" collision="${collision}"/>
    </xacro:if>
  </xacro:macro>

  <!-- a leg under the path at s -->
  <xacro:macro name="conveyor_leg" params="s height width thickness shape radius">
    <xacro:property name="phi" value="${s/radius if shape == 'arc' else 0.0}"/>
    <xacro:property name="px" value="${radius*sin(phi) if shape == 'arc' else s}"/>
    <xacro:property name="py" value="${-radius*(1 - cos(phi)) if shape == 'arc' else 0.0}"/>
    <visual>
      <origin xyz="${px} ${py} ${-(height + thickness)/2}" rpy="0 0 ${-phi}"/>
      <geometry><box size="0.06 ${width*0.8} ${height - thickness}"/></geometry>
      <material name="conveyor_frame"/>
    </visual>
    <collision>
      <origin xyz="${px} ${py} ${-(height + thickness)/2}" rpy="0 0 ${-phi}"/>
      <geometry><box size="0.06 ${width*0.8} ${height - thickness}"/></geometry>
    </collision>
  </xacro:macro>

  <xacro:macro name="conveyor_belt" params="prefix parent x:=0 y:=0 yaw:=0 height:=0.75
      length:=2.0 width:=0.30 shape:=straight radius:=0.6 segments:=24 thickness:=0.04">
    <xacro:if value="${shape not in ('straight', 'arc')}">
      <!-- no error tag in ROS 1 xacro: naming an undefined property stops it with this name -->
      ${ERROR_conveyor_belt_shape_must_be_straight_or_arc}
    </xacro:if>
    <xacro:if value="${shape == 'arc' and (radius*radius &lt;= width*width/4 or length*length &gt; 4*pi*pi*radius*radius)}">
      ${ERROR_conveyor_belt_arc_needs_radius_above_half_width_and_length_below_2pi_radius}
    </xacro:if>
    <material name="conveyor_rubber"><color rgba="0.12 0.12 0.13 1"/></material>
    <material name="conveyor_frame"><color rgba="0.55 0.57 0.60 1"/></material>
    <material name="conveyor_tray"><color rgba="0.50 0.30 0.15 1"/></material>

    <link name="${prefix}conveyor_link"/>
    <joint name="${prefix}conveyor_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}conveyor_link"/>
      <origin xyz="${x} ${y} ${height}" rpy="0 0 ${yaw}"/>
    </joint>

    <!-- the moving surface: everything on it is carried along the path by the simulator -->
    <link name="${prefix}conveyor_belt_link">
      <xacro:if value="${shape == 'arc'}">
        <xacro:conveyor_segments i="0" n="${int(segments)}" length="${length}" width="${width}" thickness="${thickness}"
                                 shape="arc" radius="${radius}" collision="true"/>
      </xacro:if>
      <xacro:if value="${shape == 'straight'}">
        <xacro:conveyor_belt_box s="0" seg_len="${length}" width="${width}" thickness="${thickness}"
                                 shape="straight" radius="${radius}"/>
      </xacro:if>
      <inertial><origin xyz="0 0 ${-thickness/2}"/><mass value="20"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    </link>
    <joint name="${prefix}conveyor_belt_joint" type="fixed">
      <parent link="${prefix}conveyor_link"/>
      <child link="${prefix}conveyor_belt_link"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>

    <link name="${prefix}conveyor_frame_link">
      <xacro:conveyor_leg s="${-length/2 + 0.1}" height="${height}" width="${width}" thickness="${thickness}" shape="${shape}" radius="${radius}"/>
      <xacro:conveyor_leg s="${length/2 - 0.1}" height="${height}" width="${width}" thickness="${thickness}" shape="${shape}" radius="${radius}"/>
      <inertial><origin xyz="0 0 ${-height/2}"/><mass value="30"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    </link>
    <joint name="${prefix}conveyor_frame_joint" type="fixed">
      <parent link="${prefix}conveyor_link"/>
      <child link="${prefix}conveyor_frame_link"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>

    <!-- discard tray on the floor past the downstream end (s = length/2) -->
    <xacro:property name="phi_end" value="${length/(2*radius) if shape == 'arc' else 0.0}"/>
    <xacro:property name="end_x" value="${radius*sin(phi_end) if shape == 'arc' else length/2}"/>
    <xacro:property name="end_y" value="${-radius*(1 - cos(phi_end)) if shape == 'arc' else 0.0}"/>
    <link name="${prefix}conveyor_discard_link">
      <visual><origin xyz="0 0 0.025"/><geometry><box size="0.50 0.50 0.05"/></geometry><material name="conveyor_tray"/></visual>
      <collision><origin xyz="0 0 0.025"/><geometry><box size="0.50 0.50 0.05"/></geometry></collision>
      <inertial><origin xyz="0 0 0.025"/><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"/></inertial>
    </link>
    <joint name="${prefix}conveyor_discard_joint" type="fixed">
      <parent link="${prefix}conveyor_link"/>
      <child link="${prefix}conveyor_discard_link"/>
      <origin xyz="${end_x + 0.30*cos(phi_end)} ${end_y - 0.30*sin(phi_end)} ${-height}" rpy="0 0 ${-phi_end}"/>
    </joint>
  </xacro:macro>
</robot>
