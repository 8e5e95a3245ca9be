<?xml version="1.0"?>
<!-- The movement action server: plans with ur5e_motion, executes through the arm's and the
     gripper's actions (the simulator's or the real drivers'). Needs robot_description, TF,
     joint_states and sim (or wall) time as the rest of the station.
     driver:=real (the default): the contracts of ur_robot_driver (scaled_pos_joint_traj_controller,
     speed_scaling_factor, robot_program_running, robot and safety modes) and of ros-industrial's
     robotiq_2f_gripper_action_server (action "gripper", effort 30-100 N, register positions);
     driver:=legacy: the simulator's legacy profile (gripper_controller/gripper_cmd, gap positions,
     no robot state). Every name can also be set by its own argument. -->
<launch>
  <arg name="driver" default="real" doc="real (ur_robot_driver + robotiq_2f_gripper_action_server contracts) or legacy (the simulator's legacy profile)"/>
  <arg name="motion_config" default="$(find ur5e_motion)/config/motion.yaml" doc="home/place poses, grasp geometry, speeds"/>
  <arg name="kinematics" default="$(find ur5e_description)/config/ur5e/default_kinematics.yaml" doc="the arm's kinematics (DH yaml, or a cell's ur_calibration output) for IK and FK"/>
  <arg name="dry_run" default="false" doc="commissioning: plan every goal and show it (movement/planned_path in rviz), move nothing (goals end with cause dry_run)"/>
  <arg name="velocity_scaling" default="0.0" doc="scale every joint velocity and acceleration limit, (0, 1] (0.25 for a slow first run on a cell); 0: motion.yaml's"/>
  <arg name="arm_action" default="scaled_pos_joint_traj_controller/follow_joint_trajectory" doc="FollowJointTrajectory action of the arm"/>
  <arg name="gripper_action" default="$(eval 'gripper' if arg('driver') == 'real' else 'gripper_controller/gripper_cmd')" doc="GripperCommand action of the gripper (robotiq_2f_gripper_action_server: its gripper_name)"/>
  <arg name="gripper_min_gap" default="$(eval -0.017 if arg('driver') == 'real' else 0.0)" doc="m, the smallest command position the gripper driver accepts (its min_gap)"/>
  <arg name="gripper_max_gap" default="0.085" doc="m, the largest command position the gripper driver accepts (its max_gap)"/>
  <arg name="gripper_min_effort" default="$(eval 30.0 if arg('driver') == 'real' else 0.0)" doc="N, the smallest max_effort the gripper driver accepts (its min_effort)"/>
  <arg name="gripper_max_effort" default="$(eval 100.0 if arg('driver') == 'real' else 235.0)" doc="N, the largest max_effort the gripper driver accepts (its max_effort)"/>
  <arg name="gripper_position" default="$(eval 'register' if arg('driver') == 'real' else 'gap')" doc="what the gripper result's position means: register (robotiq_2f_gripper_action_server: max_gap + min_gap - gap) or gap"/>
  <arg name="gripper_closing_time" default="0.0" doc="s, the gripper's full stroke (from a first measurement); 0: the saved file, else measured at start when nothing is held"/>
  <arg name="closing_time_file" default="$(env HOME)/.ros/ur5e_station/gripper_closing_time.yaml" doc="where the measured closing time is saved and read back at a restart ({log_dir}/{run_id}: this launch's log folder)"/>
  <arg name="probe_gripper" default="true" doc="at start, a gentle close tells whether something is held (the gripper is never opened at start)"/>
  <arg name="require_robot_state" default="$(eval arg('driver') == 'real')" doc="refuse goals until the arm driver has said its program runs (robot_program_running)"/>
  <arg name="robot_state_ns" default="ur_hardware_interface" doc="namespace of the UR driver's robot_program_running, robot_mode and safety_mode topics"/>
  <arg name="speed_scaling_topic" default="speed_scaling_factor" doc="the UR driver's speed scaling (std_msgs/Float64)"/>
  <arg name="check_collisions" default="true" doc="refuse plans that would hit the station"/>
  <arg name="home_joints" default="" doc="the observation pose, 6 joint positions (rad) as a yaml list; empty: motion.yaml's home_joints (scripts/observation_pose computes a camera turned upstream)"/>
  <arg name="world_frame" default="world" doc="the fixed frame the planning frame is looked up in (on a cell without 'world': base_link)"/>
  <node name="movement" pkg="ur5e_controller" type="movement_node" output="screen" respawn="true">
    <param name="motion_config" value="$(arg motion_config)"/>
    <param name="kinematics" value="$(arg kinematics)"/>
    <param name="velocity_scaling" value="$(arg velocity_scaling)"/>
    <param name="dry_run" value="$(arg dry_run)"/>
    <param name="arm_action" value="$(arg arm_action)"/>
    <param name="gripper_action" value="$(arg gripper_action)"/>
    <param name="gripper_min_gap" value="$(arg gripper_min_gap)"/>
    <param name="gripper_max_gap" value="$(arg gripper_max_gap)"/>
    <param name="gripper_min_effort" value="$(arg gripper_min_effort)"/>
    <param name="gripper_max_effort" value="$(arg gripper_max_effort)"/>
    <param name="gripper_position" value="$(arg gripper_position)"/>
    <param name="closing_time" value="$(arg gripper_closing_time)"/>
    <param name="closing_time_file" value="$(arg closing_time_file)"/>
    <param name="probe_gripper" value="$(arg probe_gripper)"/>
    <param name="require_robot_state" value="$(arg require_robot_state)"/>
    <param name="program_running_topic" value="$(arg robot_state_ns)/robot_program_running"/>
    <param name="safety_mode_topic" value="$(arg robot_state_ns)/safety_mode"/>
    <param name="robot_mode_topic" value="$(arg robot_state_ns)/robot_mode"/>
    <param name="speed_scaling_topic" value="$(arg speed_scaling_topic)"/>
    <param name="check_collisions" value="$(arg check_collisions)"/>
    <param name="home_joints" type="str" value="$(arg home_joints)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
  </node>
</launch>
