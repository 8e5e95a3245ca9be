# Python package setup for catkin (catkin_python_setup); dependencies live in package.xml.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["ur5e_controller", "ur5e_controller.detection", "ur5e_controller.tracking"],
                                 package_dir={"": "src"}))
