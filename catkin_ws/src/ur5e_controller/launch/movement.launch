<?xml version="1.0"?>
<!-- The movement action server: plans with ur5e_motion, executes through the arm's and the
     gripper's actions (the simulator's or the real drivers'). Needs robot_description, TF,
     joint_states and sim (or wall) time as the rest of the station. -->
<launch>
  <arg name="motion_config" default="$(find ur5e_motion)/config/motion.yaml" doc="home/place poses, grasp geometry, speeds"/>
  <arg name="arm_action" default="scaled_pos_joint_traj_controller/follow_joint_trajectory" doc="FollowJointTrajectory action of the arm"/>
  <arg name="gripper_action" default="gripper_controller/gripper_cmd" doc="GripperCommand action of the gripper"/>
  <arg name="check_collisions" default="true" doc="refuse plans that would hit the station"/>
  <arg name="home_joints" default="" doc="the observation pose, 6 joint positions (rad) as a yaml list; empty: motion.yaml's home_joints (scripts/observation_pose computes a camera turned upstream)"/>
  <node name="movement" pkg="ur5e_controller" type="movement_node" output="screen" respawn="true">
    <param name="motion_config" value="$(arg motion_config)"/>
    <param name="arm_action" value="$(arg arm_action)"/>
    <param name="gripper_action" value="$(arg gripper_action)"/>
    <param name="check_collisions" value="$(arg check_collisions)"/>
    <param name="home_joints" type="str" value="$(arg home_joints)"/>
  </node>
</launch>
