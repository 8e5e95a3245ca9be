<?xml version="1.0"?>
<package format="3">
  <name>ur5e_controller</name>
  <version>0.1.0</version>
  <description>
    The cell side's nodes: the movement action server, the lip detector (service and stream, ONNX
    weights run by onnxruntime) and its capture node, reconstruction, tracking, belt velocity and
    prediction, the controller node and the operator panel. Camera-only: nothing here reads the
    simulator's ground truth; nothing here imports the simulator, torch or the evaluation tools.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <exec_depend>ur5e_calibration</exec_depend>
  <exec_depend>ur5e_station_msgs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>ur_dashboard_msgs</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>actionlib_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>cv_bridge</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- ROS-free cores (onnxruntime from PyPI: requirements/runtime.txt, catkin_ws/rosdep.yaml) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>python3-onnxruntime-pip</exec_depend>
  <!-- the operator panel (panel_node only) -->
  <exec_depend>python3-pyqt5</exec_depend>
</package>
