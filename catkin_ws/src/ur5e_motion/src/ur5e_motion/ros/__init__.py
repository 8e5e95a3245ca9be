"""The small ROS pieces both sides share (the cell side's nodes, the simulator's tests, the
tools): message <-> numpy conversions, actionlib's SimpleActionClient without its race, and the
private-parameter helper. Everything else in ur5e_motion is ROS-free."""
