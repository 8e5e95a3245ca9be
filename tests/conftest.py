"""Shared fixtures of the ROS-free tests: no roscore, only the built workspace on sys.path
(make test sources scripts/env.sh) for the message modules and package lookups."""
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, "catkin_ws", "src")
XACRO = os.path.join(SRC, "ur5e_description", "scripts", "xacro")
STATION_XACRO = os.path.join(SRC, "ur5e_station_description", "urdf", "station.urdf.xacro")

# observation pose of config/sim.yaml: camera above the belt, looking down
OBSERVATION_Q = [1.6040, -1.4548, 1.0207, -1.1367, -1.5708, -1.5376]


def find_package(name: str) -> str:
    path = os.path.join(SRC, name)
    if not os.path.isdir(path):
        raise KeyError(name)
    return path


def run_xacro(path: str, **args) -> str:
    env = dict(os.environ)
    env["ROS_PACKAGE_PATH"] = SRC + os.pathsep + env.get("ROS_PACKAGE_PATH", "")
    cmd = [XACRO, path] + [f"{k}:={v}" for k, v in args.items()]
    return subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout


@pytest.fixture(scope="session")
def station_urdf() -> str:
    return run_xacro(STATION_XACRO)


@pytest.fixture(scope="session")
def station_urdf_arc() -> str:
    return run_xacro(STATION_XACRO, belt_shape="arc", belt_length=1.6, belt_radius=0.6)


@pytest.fixture(scope="session")
def station_urdf_left_arc() -> str:
    """A 2.0 m arc of radius 0.6 m turning left, away from the robot (arc_auto_2.0.yaml)."""
    return run_xacro(STATION_XACRO, belt_shape="arc", belt_length=2.0, belt_radius=-0.6)
