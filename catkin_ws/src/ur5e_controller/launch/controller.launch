<?xml version="1.0"?>
<!--
  The controller side of the station: movement server, lip detector, controller node and,
  with panel:=true, the operator panel. Runs beside the simulated station (station.launch) or
  the real drivers; camera-only: nothing here reads the simulator's ground truth.
-->
<launch>
  <arg name="driver" default="real" doc="the drivers' contracts: real (ur_robot_driver, robotiq_2f_gripper_action_server) or legacy (the simulator's legacy profile); see movement.launch"/>
  <arg name="arm_action" default="scaled_pos_joint_traj_controller/follow_joint_trajectory" doc="the arm's FollowJointTrajectory action"/>
  <arg name="gripper_action" default="$(eval 'gripper' if arg('driver') == 'real' else 'gripper_controller/gripper_cmd')" doc="the gripper's GripperCommand action (robotiq_2f_gripper_action_server: its gripper_name)"/>
  <arg name="gripper_min_effort" default="$(eval 30.0 if arg('driver') == 'real' else 0.0)" doc="N, the smallest max_effort the gripper driver accepts"/>
  <arg name="gripper_max_effort" default="$(eval 100.0 if arg('driver') == 'real' else 235.0)" doc="N, the largest max_effort the gripper driver accepts"/>
  <arg name="camera_mount_file" default="$(find ur5e_station_description)/calibration/camera_mount.yaml" doc="the hand-eye calibration in use (its board_in_base is the check's reference; a recalibration writes it)"/>
  <arg name="camera_intrinsics_file" default="$(find ur5e_station_description)/calibration/wrist_camera.yaml" doc="the intrinsic calibration in use (a recalibration of the lens writes it)"/>
  <arg name="check_at_start" default="false" doc="check the calibration (the camera sees the ChArUco board from check poses) before the first pick"/>
  <arg name="check_every_s" default="0" doc="sim s between calibration checks in auto mode (0: none)"/>
  <arg name="check_every_picks" default="0" doc="picks between calibration checks in auto mode (0: none)"/>
  <arg name="recalibrate_on_failure" default="false" doc="a failed check starts the recalibration by itself (else the operator calls controller/recalibrate)"/>
  <arg name="resume_after_recalibration" default="false" doc="after such a recalibration passes its check, auto mode resumes if it was on"/>
  <arg name="drift_monitor" default="true" doc="watch for a moved camera between checks (lips jumping, the belt's heading and centre line): check when it seems so"/>
  <arg name="detection_weights" default="" doc="the detector's ONNX weights (retrained on a cell's frames); empty: the shipped ones"/>
  <arg name="dry_run" default="false" doc="commissioning: the movement server plans and shows every goal (movement/planned_path), nothing moves"/>
  <arg name="velocity_scaling" default="0.0" doc="scale the arm's joint velocity and acceleration limits, (0, 1] (0.25: a slow first run on a cell); 0: motion.yaml's"/>
  <arg name="gripper_closing_time" default="0.0" doc="s, the gripper's full stroke from a first measurement; 0: the saved file, else measured at start when nothing is held"/>
  <arg name="closing_time_file" default="$(env HOME)/.ros/ur5e_station/gripper_closing_time.yaml" doc="where the movement server keeps the measured closing time ({log_dir}/{run_id}: this launch's log folder)"/>
  <arg name="kinematics" default="$(find ur5e_description)/config/ur5e/default_kinematics.yaml" doc="the arm's kinematics for IK and FK: the nominal DH yaml, or the cell's ur_calibration output (docs/real_cell.md)"/>
  <arg name="world_frame" default="world" doc="the fixed frame place poses are given in; empty: the tracking frame (a cell without 'world')"/>
  <arg name="image_topic" default="ur5e/camera/image_raw" doc="the wrist camera's images (sensor_msgs/Image)"/>
  <arg name="camera_info_topic" default="ur5e/camera/camera_info" doc="the wrist camera's calibration (sensor_msgs/CameraInfo; plumb_bob, rational_polynomial or equidistant)"/>
  <arg name="camera_frame" default="" doc="the camera's optical frame in TF; empty: camera_info's frame_id"/>
  <arg name="camera_stamp_offset" default="0.0" doc="s added to every image's stamp to give its exposure time (a camera driver that stamps on arrival: negative)"/>
  <arg name="robot_state_ns" default="ur_hardware_interface" doc="namespace of the UR driver's robot_program_running and safety_mode topics"/>
  <arg name="mode" default="manual" doc="manual: pick what the operator chooses (panel, rviz Publish Point, controller/pick_track); auto: random reachable bottles continuously"/>
  <arg name="panel" default="false" doc="start the operator panel (needs a display)"/>
  <arg name="panel_x" default="0" doc="the panel window's x position on the display (px)"/>
  <arg name="strategy" default="auto" doc="wait or follow from the measured belt speed and the gripper's measured closing time (the default, ur5e_controller/adapt.py), or fixed: wait (the gripper waits at the predicted point, the original's) or follow (it grasps moving with the bottle)"/>
  <arg name="horizon" default="0.0" doc="fixed prediction horizon (s); 0: from the planner's time estimate plus a margin"/>
  <arg name="horizon_margin" default="0.20" doc="s added to the planned motion's duration for the horizon (goal transport and the server's re-planning; what they leave unused the arm waits at the grasp pose)"/>
  <arg name="seed" default="0" doc="auto mode's random choice"/>
  <arg name="follow_correction" default="false" doc="strategy follow: correct the pick in flight from the frames the wrist camera takes while the arm moves to the bottle (movement/follow_update)"/>
  <arg name="home_joints" default="auto" doc="the observation pose: auto (the controller computes it for the measured belt once its estimate settles, and moves there in auto mode), empty (motion.yaml's home_joints) or 6 joint positions (rad) as a yaml list"/>
  <arg name="prediction" default="" doc="the predictor: empty (tracking.yaml's prediction.method, auto: the arc when the tracks curve, else constant velocity), or constant_velocity, arc, trajectory_analog, belt_motion"/>
  <arg name="min_fresh_hits" default="3" doc="auto mode picks a bottle only after this many detections of it since the arm came back from the last pick (0: off)"/>
  <arg name="pick_log" default="$(env HOME)/.ros/ur5e_station/pick_log.csv" doc="append-only CSV of every pick attempt and every bottle that passed (survives a crash; appended to across runs)"/>
  <arg name="detection_backend" default="onnx" doc="onnx or ultralytics (see detection.launch)"/>
  <arg name="detection_refiner" default="default" doc="the detector's second stage: default, none, or a weights file"/>
  <arg name="detection_machine" default="" doc="machine (declared with &lt;machine&gt;) to run the detector on; empty: this one"/>
  <arg name="detection_launch_prefix" default="" doc="a command the detector runs under (see detection.launch); empty: none"/>

  <include file="$(find ur5e_controller)/launch/movement.launch">
    <arg name="driver" value="$(arg driver)"/>
    <arg name="home_joints" value="$(arg home_joints)"/>
    <arg name="velocity_scaling" value="$(arg velocity_scaling)"/>
    <arg name="dry_run" value="$(arg dry_run)"/>
    <arg name="arm_action" value="$(arg arm_action)"/>
    <arg name="gripper_action" value="$(arg gripper_action)"/>
    <arg name="gripper_min_effort" value="$(arg gripper_min_effort)"/>
    <arg name="gripper_max_effort" value="$(arg gripper_max_effort)"/>
    <arg name="gripper_closing_time" value="$(arg gripper_closing_time)"/>
    <arg name="closing_time_file" value="$(arg closing_time_file)"/>
    <arg name="kinematics" value="$(arg kinematics)"/>
    <arg name="world_frame" value="$(eval arg('world_frame') or 'base_link')"/>
    <arg name="robot_state_ns" value="$(arg robot_state_ns)"/>
  </include>
  <include file="$(find ur5e_controller)/launch/detection.launch">
    <arg name="backend" value="$(arg detection_backend)"/>
    <arg name="refiner" value="$(arg detection_refiner)"/>
    <arg name="machine" value="$(arg detection_machine)"/>
    <arg name="launch_prefix" value="$(arg detection_launch_prefix)"/>
    <arg name="image_topic" value="$(arg image_topic)"/>
    <arg name="weights" value="$(arg detection_weights)"/>
  </include>
  <node name="controller" pkg="ur5e_controller" type="ur5e_controller_node" output="screen" respawn="true">
    <param name="tracking_config" value="$(find ur5e_controller)/config/tracking.yaml"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="strategy" value="$(arg strategy)"/>
    <param name="horizon" value="$(arg horizon)"/>
    <param name="horizon_margin" value="$(arg horizon_margin)"/>
    <param name="min_fresh_hits" value="$(arg min_fresh_hits)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="home_joints" type="str" value="$(arg home_joints)"/>
    <param name="prediction" type="str" value="$(arg prediction)"/>
    <param name="follow_correction" value="$(arg follow_correction)"/>
    <param name="pick_log" value="$(arg pick_log)"/>
    <param name="kinematics" value="$(arg kinematics)"/>
    <param name="velocity_scaling" value="$(arg velocity_scaling)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="image_topic" value="$(arg image_topic)"/>
    <param name="camera_info_topic" value="$(arg camera_info_topic)"/>
    <param name="camera_frame" value="$(arg camera_frame)"/>
    <param name="camera_stamp_offset" value="$(arg camera_stamp_offset)"/>
    <param name="require_robot_state" value="$(eval arg('driver') == 'real')"/>
    <param name="program_running_topic" value="$(arg robot_state_ns)/robot_program_running"/>
    <param name="safety_mode_topic" value="$(arg robot_state_ns)/safety_mode"/>
    <param name="camera_mount_file" value="$(arg camera_mount_file)"/>
    <param name="camera_intrinsics_file" value="$(arg camera_intrinsics_file)"/>
    <param name="check_at_start" value="$(arg check_at_start)"/>
    <param name="check_every_s" value="$(arg check_every_s)"/>
    <param name="check_every_picks" value="$(arg check_every_picks)"/>
    <param name="recalibrate_on_failure" value="$(arg recalibrate_on_failure)"/>
    <param name="resume_after_recalibration" value="$(arg resume_after_recalibration)"/>
    <param name="drift_monitor" value="$(arg drift_monitor)"/>
  </node>
  <node if="$(arg panel)" name="panel" pkg="ur5e_controller" type="panel_node" output="screen">
    <param name="x" value="$(arg panel_x)"/>
  </node>
</launch>
