"""The observation pose: another home given as joints, and the camera turned upstream where it is."""
import math
import os

import numpy as np
import pytest
import yaml

from conftest import SRC, find_package
from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
from ur5e_motion.errors import MotionError
from ur5e_motion.kinematics import UR5eKinematics
from ur5e_motion.observation import parse_home_joints, rotation_about, tilted_view_joints

P = default_paths()
CFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
LIMITS = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
KIN = UR5eKinematics.from_yaml(P["kinematics"])


@pytest.fixture(scope="module")
def mount(station_urdf):
    """(T_world_base, T_tool0_camera) of the station URDF's nominal camera mount."""
    from ur5e_pybullet.simulation import SimConfig, Simulation

    sim = Simulation(SimConfig(urdf=station_urdf, find_package=find_package, initial_joints=list(CFG.home_joints),
                               camera_enabled=False, render_process=False, belt_speed=0.0))

    try:
        T_w_base, T_w_tool0, T_w_cam = (sim.robot.link_transform(n) for n in ("base", "tool0", "camera_optical_frame"))
    finally:
        sim.close()
    # the kinematics agree with the simulator's arm at home
    np.testing.assert_allclose(T_w_base @ KIN.fk(CFG.home_joints), T_w_tool0, atol=1e-5)
    return T_w_base, np.linalg.inv(T_w_tool0) @ T_w_cam


def test_home_joints_from_a_parameter():
    for empty in (None, "", "  ", "[]", []):
        assert parse_home_joints(empty) is None
    np.testing.assert_allclose(parse_home_joints("[1.5, -1.5, 1.0, -1.2, -1.3, -1.6]"), [1.5, -1.5, 1.0, -1.2, -1.3, -1.6])
    np.testing.assert_allclose(parse_home_joints(list(CFG.home_joints), LIMITS), CFG.home_joints)
    for bad, what in (("[1, 2, 3]", "6 finite"), ("up", "6 numbers"), ("[1, 2, 3, 4, 5, .nan]", "6 finite"),
                      ("{a: 1", "yaml"), ([[1, 2], [3]], "6 numbers")):
        with pytest.raises(MotionError, match=what):
            parse_home_joints(bad)
    with pytest.raises(MotionError, match="joint 2 .* outside the planning limits"):
        parse_home_joints([1.6, 0.5, 1.0, -1.1, -1.57, -1.5], LIMITS)  # shoulder_lift above 0


@pytest.mark.parametrize("tilt", [10.0, 15.0, -10.0])
def test_the_camera_turns_where_it_is(mount, tilt):
    T_w_base, T_tool0_cam = mount
    q = tilted_view_joints(KIN, CFG.home_joints, T_tool0_cam, T_w_base, tilt, limits=LIMITS)
    home = T_w_base @ KIN.fk(CFG.home_joints) @ T_tool0_cam
    cam = T_w_base @ KIN.fk(q) @ T_tool0_cam
    np.testing.assert_allclose(cam[:3, 3], home[:3, 3], atol=1e-6)
    np.testing.assert_allclose(cam[:3, :3], rotation_about([0, 1, 0], math.radians(tilt)) @ home[:3, :3], atol=1e-6)
    z0, z = home[:3, 2], cam[:3, 2]
    assert math.degrees(math.acos(np.clip(z0 @ z, -1, 1))) == pytest.approx(abs(tilt), abs=1e-4)
    # positive: the optical axis leans towards world -x (the station's belt comes from there)
    assert np.sign(z[0]) == -np.sign(tilt)
    assert np.all(q >= LIMITS.lower) and np.all(q <= LIMITS.upper)


def test_the_fast_follow_scenario_s_observation_pose_is_the_camera_turned_15_degrees(mount):
    T_w_base, T_tool0_cam = mount
    with open(os.path.join(SRC, "ur5e_station_tools", "scenarios", "follow_0.50.yaml")) as f:
        s = yaml.safe_load(f)
    q = tilted_view_joints(KIN, CFG.home_joints, T_tool0_cam, T_w_base, 15.0, limits=LIMITS)
    np.testing.assert_allclose(s["pick"]["home_joints"], q, atol=1e-4)


def test_a_turn_out_of_reach_says_so(mount):
    T_w_base, T_tool0_cam = mount
    stretched = [0.0, -0.3, 0.05, 0.0, -1.57, 0.0]  # the arm nearly straight: turning the camera needs more reach
    with pytest.raises(MotionError, match="out of reach"):
        tilted_view_joints(KIN, stretched, T_tool0_cam, T_w_base, 30.0, limits=LIMITS)
    with pytest.raises(MotionError, match="non-zero"):
        rotation_about([0, 0, 0], 1.0)
