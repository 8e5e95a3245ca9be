# The simulator's driver:=real profile (docs/simulation.md, "Driver profiles"): private parameters
# of the sim node that station.launch loads on top of sim.yaml when driver:=real. Each value says
# where it comes from; "chosen" marks what the real drivers' sources could not tell.
#
# Robotiq 2F-85: ros-industrial robotiq_2f_gripper_action_server (its launch file's defaults)
gripper_name: gripper       # the GripperCommand action's namespace
min_gap: -0.017             # m (register 255)
max_gap: 0.085              # m (register 0)
min_effort: 30.0            # N
max_effort: 100.0           # N
gripper_status_rate: 50.0   # Hz (sim): chosen, the Modbus RTU node's polling rate (feedback, results, sim/gripper_joint_states)
ur:
  # ur_robot_driver, config/ur5e_controllers.yaml
  joint_state_rate: 500.0       # Hz (sim): joint_state_controller publish_rate (loop_hz)
  speed_scaling_rate: 125.0     # Hz (sim): chosen; ur5e_controllers.yaml has the speed_scaling_state_controller
                                # at loop_hz (500), which costs the simulator 375 more messages a
                                # second to each subscriber (set 500 here to have it)
  action_monitor_rate: 20.0     # Hz (sim): the trajectory action's feedback
  stop_trajectory_duration: 0.5 # s (controller time): a cancel's stop
  constraints:
    goal: 0.1                   # rad, every joint
    trajectory: 0.2             # rad, path tolerance of every joint
    goal_time: 0.6              # s
    stopped_velocity_tolerance: 0.05   # rad/s
  # chosen
  stop_time: 0.25               # s: a protective or program stop brings the arm to rest in this time
  program_start_delay: 0.5      # s (sim) from play / resend_robot_program to robot_program_running true
  program_stop_goal: preempted  # the running goal when the program stops: preempted (what
                                # controller_stopper + the JTC do) or aborted (with a reason)
