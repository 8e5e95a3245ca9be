"""ur5e_controller: the cell side's nodes and their ROS-free cores: the lip detector (detection/),
reconstruction, tracking and prediction (tracking/), the controller (controller.py, its ROS
adapter controller_ros.py), the movement action server (movement_server.py), the pick log and the
operator panel. Camera-only: nothing here reads the simulator's ground truth."""
