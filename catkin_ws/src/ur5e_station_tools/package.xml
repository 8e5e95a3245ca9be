<?xml version="1.0"?>
<package format="3">
  <name>ur5e_station_tools</name>
  <version>0.1.0</version>
  <description>
    The tooling side of the station, never installed on a cell: the lip detector's data set
    (rendered by the simulator) and its PyTorch networks, training, metrics and export to ONNX;
    the evaluation that scores the station against the simulator's ground truth (tracking
    sequences, the station run's report, the calibration's truth); the scenarios the station
    runner and the benchmarks use; and the station's integration rostests.
  </description>
  <maintainer email="station@example.com">Station maintainers</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <!-- what it trains, runs and scores -->
  <exec_depend>ur5e_controller</exec_depend>
  <exec_depend>ur5e_motion</exec_depend>
  <exec_depend>ur5e_calibration</exec_depend>
  <exec_depend>ur5e_station_description</exec_depend>
  <exec_depend>conveyor_belt_description</exec_depend>
  <exec_depend>ur5e_pybullet</exec_depend>
  <exec_depend>model_spawner</exec_depend>
  <!-- training (torch, onnx, tqdm from PyPI: requirements/training.txt, catkin_ws/rosdep.yaml) and evaluation -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-torch-pip</exec_depend>
  <exec_depend>python3-onnx-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-motmetrics-pip</exec_depend>
  <!-- the station's rostests (test/) -->
  <test_depend>rostest</test_depend>
  <test_depend>actionlib</test_depend>
  <test_depend>actionlib_msgs</test_depend>
  <test_depend>control_msgs</test_depend>
  <test_depend>cv_bridge</test_depend>
  <test_depend>genpy</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>rosgraph</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>roslib</test_depend>
  <test_depend>rospy</test_depend>
  <test_depend>rosservice</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>tf2_ros</test_depend>
  <test_depend>trajectory_msgs</test_depend>
  <test_depend>ur_dashboard_msgs</test_depend>
  <test_depend>ur5e_station_msgs</test_depend>
  <test_depend>python3-mss-pip</test_depend>
</package>
