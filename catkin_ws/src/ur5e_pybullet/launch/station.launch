<?xml version="1.0"?>
<!--
  The simulated station: description (robot_description + robot_state_publisher), the PyBullet
  simulator with the drivers' interfaces, the bottle spawner, and rviz with gui:=true.
  Every node runs on sim time (/use_sim_time, /clock from the simulator).

    roslaunch ur5e_pybullet station.launch                      headless
    roslaunch ur5e_pybullet station.launch gui:=true            with rviz (needs a display)
    roslaunch ur5e_pybullet station.launch belt_shape:=arc belt_length:=1.6 belt_speed:=0.2
    roslaunch ur5e_pybullet station.launch driver:=real         the real drivers' contracts
-->
<launch>
  <!-- viewing -->
  <arg name="gui" default="false" doc="start rviz (needs a display, e.g. Xvfb + noVNC: docs/controller.md)"/>
  <arg name="rviz_config" default="$(find ur5e_station_description)/rviz/station.rviz" doc="rviz config file"/>
  <!-- simulator -->
  <arg name="sim_config" default="$(find ur5e_pybullet)/config/sim.yaml" doc="simulator defaults yaml (private params of the sim node)"/>
  <arg name="real_time_factor" default="1.0" doc="target sim/wall speed; 0 runs as fast as the machine allows"/>
  <arg name="physics_hz" default="240" doc="fixed physics step rate (Hz)"/>
  <arg name="render_process" default="true" doc="render camera frames in separate processes (on the other CPU core)"/>
  <arg name="renderer" default="tiny" doc="what draws the camera frames: tiny (PyBullet's TinyRenderer) or egl (OpenGL through PyBullet's eglRenderer plugin, Mesa's llvmpipe without a GPU: about 2.4 times less CPU; falls back to tiny where EGL does not draw; lighting faults beyond the light's direction drawn by tiny)"/>
  <arg name="seed" default="1" doc="random seed of the spawner and the camera noise"/>
  <arg name="driver" default="real" doc="driver profile of the simulator and the controller side: real (the contracts of ur_robot_driver and robotiq_2f_gripper_action_server: config/driver_real.yaml, docs/simulation.md 'Driver profiles') or legacy (the simulator's older interfaces: gripper_controller/gripper_cmd, finger joints on joint_states, no robot state)"/>
  <!-- belt -->
  <arg name="belt_shape" default="straight" doc="conveyor shape: straight or arc"/>
  <arg name="belt_length" default="2.0" doc="conveyor path length (m)"/>
  <arg name="belt_radius" default="0.6" doc="arc radius (m), arc belts only, signed: &gt; 0 turns right (towards the robot), &lt; 0 left (away from it)"/>
  <arg name="belt_speed" default="0.10" doc="belt speed at start (m/s); change it at run time with the sim/set_belt_speed service"/>
  <!-- bottles -->
  <arg name="spawn" default="true" doc="run the bottle spawner"/>
  <arg name="bottle_spacing" default="0.10" doc="minimum centre distance between bottles along the belt (m)"/>
  <arg name="spacing_jitter" default="0.0" doc="random extra gap added to each spacing, uniform in [0, this] (m)"/>
  <arg name="lateral_jitter" default="0.02" doc="random offset across the belt, uniform in [-this, this] (m)"/>
  <arg name="bottle_colors" default="random" doc="'random', a colour name, or a yaml list of names/rgba"/>
  <arg name="max_bottles" default="0" doc="stop spawning after this many bottles (0: never)"/>
  <!-- camera -->
  <arg name="camera_enabled" default="true" doc="render the wrist camera"/>
  <arg name="camera_width" default="640" doc="image width (px)"/>
  <arg name="camera_height" default="480" doc="image height (px)"/>
  <arg name="camera_rate" default="15" doc="frame rate (Hz, sim time)"/>
  <arg name="calibrated" default="true" doc="use the station's camera calibration (ur5e_station_description/calibration): camera_info from it, images in its calibrated optical frame; false: the nominal camera"/>
  <arg name="camera_intrinsics_file" default="$(find ur5e_station_description)/calibration/wrist_camera.yaml" doc="the camera's intrinsic calibration (with calibrated:=true): camera_info from it; a recalibration writes it"/>
  <arg name="camera_info_url" default="$(eval ('file://' + arg('camera_intrinsics_file')) if arg('calibrated') else 'package://wrist_camera_description/config/nominal_640x480.yaml')"
       doc="calibration the camera publishes as camera_info (file:// or package://)"/>
  <arg name="camera_mount_file" default="$(find ur5e_station_description)/calibration/camera_mount.yaml" doc="hand-eye calibration published as the camera's TF (with calibrated:=true)"/>
  <arg name="camera_frame" default="$(eval 'camera_optical_frame_calibrated' if arg('calibrated') else 'camera_optical_frame')" doc="frame_id of the images and camera_info"/>
  <arg name="camera_truth_file" default="$(find ur5e_pybullet)/config/camera_truth.yaml" doc="yaml of the TRUE camera (fx fy cx cy distortion mount_offset_*), loaded into the sim's camera namespace; empty: sim_config's (an ideal nominal camera)"/>
  <arg name="camera_noise" default="0.0" doc="Gaussian pixel noise sigma (0-255)"/>
  <arg name="camera_tilt" default="0.0" doc="nominal camera mount tilt about tool0 y (rad); the calibration must match it"/>
  <!-- gripper -->
  <arg name="gripper_closing_time" default="0.85" doc="time of the gripper's full stroke (s)"/>
  <!-- faults of the plant and its sensors (docs/simulation.md, "Faults"); also sim/inject_fault at run time -->
  <arg name="faults_file" default="" doc="yaml fault schedule the simulator loads at start ({kind: [{t: sim s, duration: s, ...}, ...]}); empty: none"/>
  <!-- the controller side (ur5e_controller/launch/controller.launch): camera-only picking -->
  <arg name="picking" default="false" doc="also start the controller side: movement server, lip detector, controller node"/>
  <arg name="mode" default="manual" doc="with picking: manual (panel, rviz Publish Point, controller/pick_track) or auto (random reachable bottles, continuously)"/>
  <arg name="panel" default="false" doc="with picking: the operator panel (a Qt window; needs a display)"/>
  <arg name="strategy" default="auto" doc="with picking: wait or follow from the measured belt speed and the gripper's measured closing time (the default, ur5e_controller/adapt.py), or fixed: wait (the gripper waits at the predicted point, the original's) or follow (it grasps moving with the bottle)"/>
  <arg name="horizon" default="0.0" doc="with picking: fixed prediction horizon (s); 0: the planner's time estimate plus a margin"/>
  <arg name="controller_seed" default="0" doc="with picking: auto mode's random choice"/>
  <arg name="follow_correction" default="false" doc="with picking and strategy follow: correct each pick in flight from the wrist camera's frames while the arm moves"/>
  <arg name="home_joints" default="auto" doc="with picking: the observation pose: auto (the controller computes it for the measured belt once its estimate settles, and moves there in auto mode), empty (motion.yaml's home_joints) or 6 joint positions (rad) as a yaml list"/>
  <arg name="prediction" default="" doc="with picking: the predictor: empty (tracking.yaml's prediction.method, auto: the arc when the tracks curve, else constant velocity), or constant_velocity, arc, trajectory_analog, belt_motion"/>
  <arg name="pick_log" default="$(env HOME)/.ros/ur5e_station/pick_log.csv" doc="with picking: the controller's append-only CSV of every pick attempt and every bottle that passed"/>
  <arg name="detection_backend" default="onnx" doc="with picking: onnx or ultralytics (see ur5e_controller detection.launch)"/>
  <arg name="detection_refiner" default="default" doc="with picking: the detector's second stage: default, none, or a weights file"/>
  <arg name="check_at_start" default="false" doc="with picking: check the calibration (the ChArUco board) before the first pick"/>
  <arg name="check_every_s" default="0" doc="with picking: sim s between calibration checks in auto mode (0: none)"/>
  <arg name="check_every_picks" default="0" doc="with picking: picks between calibration checks in auto mode (0: none)"/>
  <arg name="recalibrate_on_failure" default="false" doc="with picking: a failed check recalibrates by itself, checks again and resumes auto mode (the simulated station; on a cell the operator decides)"/>
  <arg name="drift_monitor" default="true" doc="with picking: watch for a moved camera between checks (lips jumping, the belt's heading and centre line) and check when it seems so"/>
  <arg name="detection_machine" default="" doc="with picking: a machine declared with &lt;machine&gt; to run the detector on; empty: this one"/>
  <arg name="detection_launch_prefix" default="" doc="with picking: a command the detector runs under (see detection.launch); empty: none"/>

  <param name="/use_sim_time" value="true"/>

  <include file="$(find ur5e_station_description)/launch/inc/load_station.launch">
    <arg name="belt_shape" value="$(arg belt_shape)"/>
    <arg name="belt_length" value="$(arg belt_length)"/>
    <arg name="belt_radius" value="$(arg belt_radius)"/>
    <arg name="camera_tilt" value="$(arg camera_tilt)"/>
  </include>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher">
    <param name="publish_frequency" value="125"/>
  </node>

  <node name="ur5e_sim" pkg="ur5e_pybullet" type="sim_node" output="screen" required="true">
    <rosparam command="load" file="$(arg sim_config)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
    <param name="physics_hz" value="$(arg physics_hz)"/>
    <param name="render_process" value="$(arg render_process)"/>
    <param name="renderer" value="$(arg renderer)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="belt/shape" value="$(arg belt_shape)"/>
    <param name="belt/length" value="$(arg belt_length)"/>
    <param name="belt/radius" value="$(arg belt_radius)"/>
    <param name="belt/speed" value="$(arg belt_speed)"/>
    <param name="camera/enabled" value="$(arg camera_enabled)"/>
    <param name="camera/width" value="$(arg camera_width)"/>
    <param name="camera/height" value="$(arg camera_height)"/>
    <param name="camera/rate" value="$(arg camera_rate)"/>
    <param name="camera/info_url" value="$(arg camera_info_url)"/>
    <param name="camera/noise_sigma" value="$(arg camera_noise)"/>
    <param name="camera/frame_id" value="$(arg camera_frame)"/>
    <rosparam if="$(eval camera_truth_file != '')" command="load" ns="camera" file="$(arg camera_truth_file)"/>
    <param name="gripper/closing_time" value="$(arg gripper_closing_time)"/>
    <param name="faults_file" value="$(arg faults_file)"/>
    <param name="driver" value="$(arg driver)"/>
    <rosparam if="$(eval driver == 'real')" command="load" file="$(find ur5e_pybullet)/config/driver_real.yaml"/>
  </node>

  <!-- driver:=real: no finger joints on /joint_states (as on the real cell); the simulator
       publishes them on sim/gripper_joint_states, and this second publisher gives rviz their TF -->
  <node if="$(eval driver == 'real')" name="gripper_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher">
    <param name="publish_frequency" value="50"/>
    <remap from="joint_states" to="sim/gripper_joint_states"/>
  </node>

  <node if="$(arg calibrated)" name="camera_mount_publisher" pkg="ur5e_station_description" type="camera_mount_publisher">
    <param name="file" value="$(arg camera_mount_file)"/>
  </node>

  <node if="$(arg spawn)" name="bottle_spawner" pkg="model_spawner" type="spawner_node" output="screen">
    <param name="spacing" value="$(arg bottle_spacing)"/>
    <param name="spacing_jitter" value="$(arg spacing_jitter)"/>
    <param name="lateral_jitter" value="$(arg lateral_jitter)"/>
    <rosparam param="colors" subst_value="true">$(arg bottle_colors)</rosparam>
    <param name="seed" value="$(arg seed)"/>
    <param name="max_bottles" value="$(arg max_bottles)"/>
    <param name="belt/shape" value="$(arg belt_shape)"/>
    <param name="belt/length" value="$(arg belt_length)"/>
    <param name="belt/radius" value="$(arg belt_radius)"/>
  </node>

  <include if="$(arg picking)" file="$(find ur5e_controller)/launch/controller.launch">
    <arg name="driver" value="$(arg driver)"/>
    <!-- the simulator's gripper differs from run to run: its measured closing time is kept per launch -->
    <arg name="closing_time_file" value="{log_dir}/{run_id}/gripper_closing_time.yaml"/>
    <arg name="mode" value="$(arg mode)"/>
    <arg name="panel" value="$(arg panel)"/>
    <arg name="panel_x" value="$(eval 1280 if arg('gui') else 0)"/>
    <arg name="strategy" value="$(arg strategy)"/>
    <arg name="horizon" value="$(arg horizon)"/>
    <arg name="seed" value="$(arg controller_seed)"/>
    <arg name="home_joints" value="$(arg home_joints)"/>
    <arg name="prediction" value="$(arg prediction)"/>
    <arg name="follow_correction" value="$(arg follow_correction)"/>
    <arg name="pick_log" value="$(arg pick_log)"/>
    <arg name="camera_mount_file" value="$(arg camera_mount_file)"/>
    <arg name="camera_intrinsics_file" value="$(arg camera_intrinsics_file)"/>
    <arg name="check_at_start" value="$(arg check_at_start)"/>
    <arg name="check_every_s" value="$(arg check_every_s)"/>
    <arg name="check_every_picks" value="$(arg check_every_picks)"/>
    <arg name="recalibrate_on_failure" value="$(arg recalibrate_on_failure)"/>
    <arg name="resume_after_recalibration" value="$(arg recalibrate_on_failure)"/>
    <arg name="drift_monitor" value="$(arg drift_monitor)"/>
    <arg name="detection_backend" value="$(arg detection_backend)"/>
    <arg name="detection_refiner" value="$(arg detection_refiner)"/>
    <arg name="detection_machine" value="$(arg detection_machine)"/>
    <arg name="detection_launch_prefix" value="$(arg detection_launch_prefix)"/>
  </include>

  <node if="$(arg gui)" name="rviz" pkg="rviz" type="rviz" args="-d $(arg rviz_config)"/>
</launch>
