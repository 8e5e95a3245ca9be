"""Learned bottle-lip detection at run time (ROS-free core): decoding and NMS of the network's
output, the refiner's crops, the inference backends (onnxruntime), the YOLO label format. The
ROS adapters are detect_ros (service and stream) and capture_ros (frames for retraining). The
networks are trained by ur5e_station_tools.detector (PyTorch); only the .onnx files ship here."""
