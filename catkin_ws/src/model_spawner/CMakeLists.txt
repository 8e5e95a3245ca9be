cmake_minimum_required(VERSION 3.0.2)
project(model_spawner)
find_package(catkin REQUIRED)
catkin_python_setup()
catkin_package()
catkin_install_python(PROGRAMS nodes/spawner_node DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY meshes urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# its rostest runs in the simulated station: ur5e_pybullet/test/spawner.test
