<?xml version="1.0"?>
<!--
  The station on a real UR5e cell (docs/real_cell.md, step by step): the UR driver, the Robotiq
  2F-85 driver and its action server, a camera driver, the camera's calibrated mount TF, and the
  controller side (controller.launch) with the real drivers' contracts (driver real).
  Safe defaults for a first run: manual mode, the arm at 25 % of its planning speeds, nothing
  moves until the operator asks (panel, rviz Publish Point, controller/pick_track, controller/auto).

    roslaunch ur5e_controller real_station.launch robot_ip:=192.168.56.101 dry_run:=true   plans only
    roslaunch ur5e_controller real_station.launch robot_ip:=192.168.56.101                  slow run
    roslaunch ur5e_controller real_station.launch robot_ip:=... velocity_scaling:=1.0 mode:=auto
  Each driver can be left out (ur_driver:=false, gripper_driver:=false, camera:=none) when it is
  started elsewhere; the names the controller side uses stay launch arguments.
-->
<launch>
  <!-- the arm: ur_robot_driver (UniversalRobots/Universal_Robots_ROS_Driver) -->
  <arg name="ur_driver" default="true" doc="start ur_robot_driver's ur5e_bringup.launch (the package must be installed); false: it runs elsewhere"/>
  <arg name="robot_ip" doc="the UR5e controller's IP address"/>
  <arg name="kinematics" default="$(find ur5e_description)/config/ur5e/default_kinematics.yaml" doc="the cell's calibrated kinematics: ur_calibration's output (rosrun ur_calibration calibration_correction); the nominal file only until then"/>
  <arg name="headless_mode" default="false" doc="ur_robot_driver: send the program itself (e-Series in remote control) instead of the External Control URCap"/>
  <!-- the gripper: ros-industrial/robotiq (robotiq_2f_gripper_control + robotiq_2f_gripper_action_server) -->
  <arg name="gripper_driver" default="true" doc="start the Robotiq 2F RTU node and robotiq_2f_gripper_action_server (the packages must be installed)"/>
  <arg name="gripper_port" default="/tmp/ttyUR" doc="the gripper's serial port (/tmp/ttyUR: the UR tool communication's, with ur_driver's use_tool_communication)"/>
  <arg name="gripper_name" default="gripper" doc="the gripper action's namespace (robotiq_2f_gripper_action_server's gripper_name)"/>
  <arg name="gripper_min_effort" default="30.0" doc="N, the action server's min_effort"/>
  <arg name="gripper_max_effort" default="100.0" doc="N, the action server's max_effort"/>
  <arg name="gripper_closing_time" default="0.0" doc="s, the gripper's full stroke from a first measurement; 0: the saved file, else measured at start when nothing is held"/>
  <!-- the camera -->
  <arg name="camera" default="usb_cam" doc="usb_cam, realsense (realsense2_camera) or none (a camera driver started elsewhere)"/>
  <arg name="camera_device" default="/dev/video0" doc="usb_cam: the video device"/>
  <arg name="camera_width" default="640" doc="px"/>
  <arg name="camera_height" default="480" doc="px"/>
  <arg name="camera_rate" default="15" doc="Hz, the camera driver's frame rate"/>
  <arg name="camera_info_url" default="file://$(find ur5e_station_description)/calibration/wrist_camera.yaml" doc="the intrinsic calibration the camera driver publishes (ur5e_calibration calibrate_intrinsics.launch writes it)"/>
  <arg name="camera_mount_file" default="$(find ur5e_station_description)/calibration/camera_mount.yaml" doc="the hand-eye calibration, published as the camera's TF (ur5e_calibration calibrate_handeye.launch writes it)"/>
  <arg name="camera_frame" default="camera_optical_frame_calibrated" doc="the frame the camera driver stamps its images in (the calibrated optical frame)"/>
  <arg name="image_topic" default="ur5e/camera/image_raw" doc="the camera's images"/>
  <arg name="camera_info_topic" default="ur5e/camera/camera_info" doc="the camera's camera_info"/>
  <arg name="camera_stamp_offset" default="0.0" doc="s added to every image's stamp to give its exposure time (a driver that stamps on arrival: about minus the latency)"/>
  <!-- the controller side -->
  <arg name="dry_run" default="false" doc="plan every motion and show it in rviz (movement/planned_path); nothing moves"/>
  <arg name="velocity_scaling" default="0.25" doc="the arm's joint velocity and acceleration limits scaled, (0, 1]: 0.25 for the first runs, 1.0 once commissioned"/>
  <arg name="mode" default="manual" doc="manual (the operator chooses) or auto (random reachable bottles continuously)"/>
  <arg name="strategy" default="auto" doc="wait or follow from the measured belt speed and the gripper's measured closing time (the default, ur5e_controller/adapt.py), or fixed: wait (the gripper waits at the predicted point, the original's) or follow (it grasps moving with the bottle)"/>
  <arg name="home_joints" default="auto" doc="the observation pose: auto (the controller computes it for the measured belt once its estimate settles, and moves there in auto mode), empty (motion.yaml's home_joints) or 6 joint positions (rad) as a yaml list"/>
  <arg name="prediction" default="" doc="the predictor: empty (tracking.yaml's prediction.method, auto: the arc when the tracks curve, else constant velocity), or constant_velocity, arc, trajectory_analog, belt_motion"/>
  <arg name="detection_weights" default="" doc="the detector's ONNX weights retrained on the cell's frames (docs/real_cell.md); empty: the shipped ones (trained on simulated frames)"/>
  <arg name="pick_log" default="$(env HOME)/.ros/ur5e_station/pick_log.csv" doc="the pick log"/>
  <arg name="gui" default="true" doc="rviz with the station's config (plans, tracks, camera)"/>
  <arg name="panel" default="true" doc="the operator panel (Stop, auto, the camera image; needs a display)"/>

  <!-- the arm's driver, with the whole station as its robot_description -->
  <include if="$(arg ur_driver)" file="$(find ur_robot_driver)/launch/ur5e_bringup.launch">
    <arg name="robot_ip" value="$(arg robot_ip)"/>
    <arg name="kinematics_config" value="$(arg kinematics)"/>
    <arg name="robot_description_file" value="$(find ur5e_station_description)/launch/load_station_for_ur_driver.launch"/>
    <arg name="headless_mode" value="$(arg headless_mode)"/>
    <arg name="use_tool_communication" value="$(eval arg('gripper_driver') and arg('gripper_port') == '/tmp/ttyUR')"/>
  </include>
  <include unless="$(arg ur_driver)" file="$(find ur5e_station_description)/launch/inc/load_station.launch">
    <arg name="kinematics" value="$(arg kinematics)"/>
  </include>

  <!-- the gripper's driver and action server (ros-industrial/robotiq's launch, with the gripper's port) -->
  <group if="$(arg gripper_driver)" ns="$(arg gripper_name)">
    <node name="robotiq_2f_rtu" pkg="robotiq_2f_gripper_control" type="Robotiq2FGripperRtuNode.py" args="$(arg gripper_port)">
      <remap from="Robotiq2FGripperRobotInput" to="input"/>
      <remap from="Robotiq2FGripperRobotOutput" to="output"/>
    </node>
  </group>
  <node if="$(arg gripper_driver)" name="robotiq_2f_gripper_action_server" pkg="robotiq_2f_gripper_action_server"
        type="robotiq_2f_gripper_action_server_node">
    <param name="gripper_name" type="str" value="$(arg gripper_name)"/>
    <param name="min_gap" type="double" value="-0.017"/>
    <param name="max_gap" type="double" value="0.085"/>
    <param name="min_effort" type="double" value="$(arg gripper_min_effort)"/>
    <param name="max_effort" type="double" value="$(arg gripper_max_effort)"/>
    <remap from="input" to="$(arg gripper_name)/input"/>
    <remap from="output" to="$(arg gripper_name)/output"/>
  </node>

  <!-- the camera's driver -->
  <node if="$(eval camera == 'usb_cam')" name="camera" ns="ur5e" pkg="usb_cam" type="usb_cam_node">
    <param name="video_device" value="$(arg camera_device)"/>
    <param name="image_width" value="$(arg camera_width)"/>
    <param name="image_height" value="$(arg camera_height)"/>
    <param name="framerate" value="$(arg camera_rate)"/>
    <param name="pixel_format" value="yuyv"/>
    <param name="camera_frame_id" value="$(arg camera_frame)"/>
    <param name="camera_info_url" value="$(arg camera_info_url)"/>
  </node>
  <include if="$(eval camera == 'realsense')" file="$(find realsense2_camera)/launch/rs_camera.launch">
    <arg name="camera" value="ur5e/camera_rs"/>
    <arg name="color_width" value="$(arg camera_width)"/>
    <arg name="color_height" value="$(arg camera_height)"/>
    <arg name="color_fps" value="$(arg camera_rate)"/>
    <arg name="enable_depth" value="false"/>
  </include>
  <!-- the camera's mount as calibrated (hand-eye), below the flange -->
  <node name="camera_mount_publisher" pkg="ur5e_station_description" type="camera_mount_publisher">
    <param name="file" value="$(arg camera_mount_file)"/>
  </node>

  <!-- the controller side, speaking the real drivers' contracts -->
  <include file="$(find ur5e_controller)/launch/controller.launch">
    <arg name="driver" value="real"/>
    <arg name="kinematics" value="$(arg kinematics)"/>
    <arg name="dry_run" value="$(arg dry_run)"/>
    <arg name="velocity_scaling" value="$(arg velocity_scaling)"/>
    <arg name="mode" value="$(arg mode)"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="home_joints" value="$(arg home_joints)"/>
    <arg name="prediction" value="$(arg prediction)"/>
    <arg name="gripper_closing_time" value="$(arg gripper_closing_time)"/>
    <arg name="gripper_action" value="$(arg gripper_name)"/>
    <arg name="gripper_min_effort" value="$(arg gripper_min_effort)"/>
    <arg name="gripper_max_effort" value="$(arg gripper_max_effort)"/>
    <arg name="image_topic" value="$(eval arg('image_topic') if arg('camera') != 'realsense' else 'ur5e/camera_rs/color/image_raw')"/>
    <arg name="camera_info_topic" value="$(eval arg('camera_info_topic') if arg('camera') != 'realsense' else 'ur5e/camera_rs/color/camera_info')"/>
    <arg name="camera_frame" value="$(arg camera_frame)"/>
    <arg name="camera_stamp_offset" value="$(arg camera_stamp_offset)"/>
    <arg name="detection_weights" value="$(arg detection_weights)"/>
    <arg name="pick_log" value="$(arg pick_log)"/>
    <arg name="panel" value="$(arg panel)"/>
  </include>
  <node if="$(arg gui)" name="rviz" pkg="rviz" type="rviz" args="-d $(find ur5e_station_description)/rviz/station.rviz"/>
</launch>
