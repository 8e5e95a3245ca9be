# The controller's state (latched; on every change). state is one of the constants below
# (ur5e_controller/cycle.py's State); a string constant takes its whole line, so their meaning is here:
#   starting: waiting for the gripper's and the robot's first state
#   idle:     nothing to do, or waiting (message says for what)
#   picking / placing: a pick / place goal is running
#   homing:   going back to the observation pose
#   stopped:  the robot stopped, Stop was pressed or a calibration check failed: waits for the operator
#   checking / calibrating: the calibration's health check / a recalibration is running
string STARTING=starting
string IDLE=idle
string PICKING=picking
string PLACING=placing
string HOMING=homing
string STOPPED=stopped
string CHECKING=checking
string CALIBRATING=calibrating
Header header
string mode                       # auto | manual
string state                      # one of the constants above
uint32 target_id                  # track being picked (0: none)
int32 progress                    # the movement action's last feedback (0: none)
string message                    # why it waits, what it does, why it stopped
uint32 attempts
uint32 successes
string strategy                   # wait | follow
bool robot_ok                     # the robot can move (program running, no protective stop)
string robot                      # "running", or why it cannot move or pick timed (speed scaling)
float64 speed_scaling             # the UR driver's speed_scaling_factor (1: unknown or full speed)
bool holding                      # the gripper holds something (the movement server's gripper state)
string calibration                # the last calibration check's verdict and residuals ("" before the first)
string drift                      # what the drift monitor between checks watches now, or its alarm
string setup                      # what the controller chose from the belt it sees, and why: strategy, prediction,
                                  # observation pose, camera rate ("" before the belt is measured)
string passed                     # after 30 sim-s without an attempt while bottles pass: how many passed, by reason
string pick_log                   # "" while the pick log is written; else why not (the rows are kept in memory)
