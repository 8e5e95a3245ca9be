# rosdep keys for the station's pip-only dependencies (Debian 12 packages none of them), as the
# package.xml files name them. Use with:
#   echo "yaml file://$PWD/catkin_ws/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/30-ur5e-station.list
#   rosdep update && rosdep install --from-paths catkin_ws/src --ignore-src
# The versions are pinned in requirements/{runtime,training,dev}.txt (scripts/setup installs them).
python3-pybullet-pip:
  debian: {pip: {packages: [pybullet]}}
  ubuntu: {pip: {packages: [pybullet]}}
python3-ruckig-pip:
  debian: {pip: {packages: [ruckig]}}
  ubuntu: {pip: {packages: [ruckig]}}
python3-onnxruntime-pip:
  debian: {pip: {packages: [onnxruntime]}}
  ubuntu: {pip: {packages: [onnxruntime]}}
python3-onnx-pip:
  debian: {pip: {packages: [onnx]}}
  ubuntu: {pip: {packages: [onnx]}}
python3-torch-pip:
  debian: {pip: {packages: [torch]}}
  ubuntu: {pip: {packages: [torch]}}
python3-motmetrics-pip:
  debian: {pip: {packages: [motmetrics]}}
  ubuntu: {pip: {packages: [motmetrics]}}
python3-mss-pip:
  debian: {pip: {packages: [mss]}}
  ubuntu: {pip: {packages: [mss]}}
