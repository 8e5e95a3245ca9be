"""Learned bottle-lip detection (ROS-free core): label geometry, the data set generator, the
network, training, inference backends. The ROS adapters are detect_ros and capture_ros."""
