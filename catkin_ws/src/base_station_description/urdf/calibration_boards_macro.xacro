<?xml version="1.0"?>
<!--
  The station's calibration targets on a table beside the robot: a checkerboard (intrinsics) and
  a ChArUco board (hand-eye), sizes and places from config/calibration_boards.yaml (meshes written from it by ur5e_calibration/scripts/make_board_meshes). Each board link's frame
  is OpenCV's board frame (origin at the pattern's top-left corner, x along the columns, y along
  the rows, z into the board, i.e. down); the black areas are an exact mesh on a white plate.
  Args: prefix, parent, boards_file.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="calibration_boards" params="prefix parent
      boards_file:='$(find base_station_description)/config/calibration_boards.yaml'">
    <xacro:property name="cfg" value="${load_yaml(boards_file)}"/>
    <xacro:property name="tb" value="${cfg['table']}"/>
    <xacro:property name="plate" value="0.002"/>
    <material name="board_white"><color rgba="0.95 0.95 0.95 1"/></material>
    <material name="board_black"><color rgba="0.02 0.02 0.02 1"/></material>
    <material name="table_wood"><color rgba="0.55 0.42 0.28 1"/></material>

    <link name="${prefix}calibration_table">
      <visual><origin xyz="0 0 ${-tb['height']/2}"/><geometry><box size="${tb['size_x']} ${tb['size_y']} ${tb['height']}"/></geometry><material name="table_wood"/></visual>
      <collision><origin xyz="0 0 ${-tb['height']/2}"/><geometry><box size="${tb['size_x']} ${tb['size_y']} ${tb['height']}"/></geometry></collision>
      <inertial><origin xyz="0 0 ${-tb['height']/2}"/><mass value="20"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    </link>
    <joint name="${prefix}calibration_table_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}calibration_table"/>
      <origin xyz="${tb['x']} ${tb['y']} ${tb['height']}" rpy="0 0 0"/>
    </joint>

    <xacro:macro name="calibration_board" params="name w h o mesh">
      <link name="${prefix}${name}">
        <visual><origin xyz="${w/2} ${h/2} ${plate/2}"/><geometry><box size="${w + 0.02} ${h + 0.02} ${plate}"/></geometry><material name="board_white"/></visual>
        <visual><origin xyz="0 0 0"/><geometry><mesh filename="package://base_station_description/meshes/${mesh}"/></geometry><material name="board_black"/></visual>
        <collision><origin xyz="${w/2} ${h/2} ${plate/2}"/><geometry><box size="${w + 0.02} ${h + 0.02} ${plate}"/></geometry></collision>
        <inertial><origin xyz="${w/2} ${h/2} ${plate/2}"/><mass value="0.3"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
      </link>
      <joint name="${prefix}${name}_joint" type="fixed">
        <parent link="${parent}"/>
        <child link="${prefix}${name}"/>
        <!-- on the table top, pattern up: roll pi turns z down -->
        <origin xyz="${o['x']} ${o['y']} ${tb['height'] + plate}" rpy="${pi} 0 ${o['yaw']}"/>
      </joint>
    </xacro:macro>
    <xacro:property name="cb" value="${cfg['checkerboard']}"/>
    <xacro:property name="ch" value="${cfg['charuco']}"/>
    <xacro:calibration_board name="checkerboard" w="${cb['squares_x']*cb['square']}" h="${cb['squares_y']*cb['square']}"
                             o="${cb['origin']}" mesh="checkerboard.obj"/>
    <xacro:calibration_board name="charuco_board" w="${ch['squares_x']*ch['square']}" h="${ch['squares_y']*ch['square']}"
                             o="${ch['origin']}" mesh="charuco.obj"/>
  </xacro:macro>
</robot>
