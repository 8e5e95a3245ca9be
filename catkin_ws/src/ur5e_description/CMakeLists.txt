cmake_minimum_required(VERSION 3.0.2)
project(ur5e_description)
find_package(catkin REQUIRED)
catkin_package()
install(DIRECTORY config urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# the xacro wrapper stays where launch files name it, $(find ur5e_description)/scripts/xacro, in
# an install space too (share/ur5e_description/scripts/xacro)
install(PROGRAMS scripts/xacro DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/scripts)
