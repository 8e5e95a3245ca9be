"""The cell's bringup lists its arguments on a machine without the real drivers installed, and
the controller side's launch files name the real drivers' contracts by default."""
import subprocess

import pytest


def ros_args(pkg, launch):
    r = subprocess.run(["roslaunch", "--ros-args", pkg, launch], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"roslaunch --ros-args {pkg} {launch} failed:\n{r.stdout}\n{r.stderr}"
    return r.stdout


def test_the_real_cell_bringup_lists_its_arguments_without_the_drivers():
    for pkg in ("ur_robot_driver", "robotiq_2f_gripper_action_server", "usb_cam"):
        assert subprocess.run(["rospack", "find", pkg], capture_output=True).returncode != 0, \
            f"{pkg} is installed here: this test is about a machine without it"
    out = ros_args("ur5e_controller", "real_station.launch")
    for arg in ("robot_ip", "kinematics", "gripper_port", "camera", "dry_run", "velocity_scaling", "camera_stamp_offset"):
        assert f"  {arg}" in out, f"real_station.launch does not list {arg}:\n{out}"
    assert 'velocity_scaling (default "0.25")' in out and 'mode (default "manual")' in out, "the first run's defaults"


@pytest.mark.parametrize("launch", ["controller.launch", "movement.launch"])
def test_the_controller_side_defaults_to_the_real_drivers(launch):
    out = ros_args("ur5e_controller", launch)
    assert 'driver (default "real")' in out, out
