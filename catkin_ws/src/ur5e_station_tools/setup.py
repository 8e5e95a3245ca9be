# Python package setup for catkin (catkin_python_setup); dependencies live in package.xml.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["ur5e_station_tools", "ur5e_station_tools.detector",
                                           "ur5e_station_tools.evaluation"], package_dir={"": "src"}))
