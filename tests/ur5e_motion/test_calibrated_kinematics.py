"""Calibrated kinematics (ur_calibration's output) for IK, FK and the URDF: FK agrees with the
URDF xacro makes from the same file (read independently, from the URDF's joint origins) to
1e-6 m and better; IK inverts FK on the calibrated chain."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from conftest import STATION_XACRO, run_xacro
from ur5e_motion.errors import KinematicsError
from ur5e_motion.kinematics import (
    CALIBRATION_SEGMENTS,
    T_BASE_LINK_BASE,
    CalibratedUR5eKinematics,
    UR5eKinematics,
)

# ur_description's config/ur5e/default_kinematics.yaml (the ur_calibration format, nominal values)
NOMINAL = {"shoulder": dict(x=0, y=0, z=0.1625, roll=0, pitch=0, yaw=0),
           "upper_arm": dict(x=0, y=0, z=0, roll=1.570796327, pitch=0, yaw=0),
           "forearm": dict(x=-0.425, y=0, z=0, roll=0, pitch=0, yaw=0),
           "wrist_1": dict(x=-0.3922, y=0, z=0.1333, roll=0, pitch=0, yaw=0),
           "wrist_2": dict(x=0, y=-0.0997, z=-2.044881182297852e-11, roll=1.570796327, pitch=0, yaw=0),
           "wrist_3": dict(x=0, y=0.0996, z=-2.042830148012698e-11, roll=1.570796326589793, pitch=3.141592653589793,
                           yaw=3.141592653589793)}


def perturbed(seed=4, mm=0.8, mrad=2.0):
    """A calibration as a real cell's: every origin off by up to `mm` and `mrad`."""
    rng = np.random.default_rng(seed)
    out = {}
    for n in CALIBRATION_SEGMENTS:
        e = dict(NOMINAL[n])
        for k in ("x", "y", "z"):
            e[k] = float(e[k] + rng.uniform(-mm, mm) / 1000)
        for k in ("roll", "pitch", "yaw"):
            e[k] = float(e[k] + rng.uniform(-mrad, mrad) / 1000)
        out[n] = e
    return {"kinematics": out, "hash": "calib_test"}


@pytest.fixture(scope="module")
def calib_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("calib") / "my_robot_calibration.yaml"
    p.write_text(yaml.safe_dump(perturbed()))
    return str(p)


def _origin(el):
    o = el.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = xyz
    return T


def urdf_fk(urdf: str, q, start="base_link", end="tool0") -> np.ndarray:
    """The pose of `end` in `start` from the URDF's own joints (origins, axes), at joints q of the
    six arm joints: a reading of the URDF independent of the kinematics module."""
    joints = {j.find("child").get("link"): j for j in ET.fromstring(urdf).findall("joint")}
    names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
             "wrist_3_joint"]
    qmap = dict(zip(names, q))
    chain, link = [], end
    while link != start:
        j = joints[link]
        chain.append(j)
        link = j.find("parent").get("link")
    T = np.eye(4)
    for j in reversed(chain):
        T = T @ _origin(j)
        if j.get("type") == "revolute":
            axis = [float(v) for v in j.find("axis").get("xyz").split()]
            R = np.eye(4)
            R[:3, :3] = Rotation.from_rotvec(np.array(axis) * qmap[j.get("name")]).as_matrix()
            T = T @ R
    return np.linalg.inv(T_BASE_LINK_BASE) @ T  # in `base`, the kinematics' frame


def test_the_nominal_calibration_file_is_the_nominal_arm(tmp_path):
    p = tmp_path / "nominal.yaml"
    p.write_text(yaml.safe_dump({"kinematics": NOMINAL}))
    cal, dh = UR5eKinematics.from_yaml(str(p)), UR5eKinematics.from_yaml(
        run_xacro.__globals__["SRC"] + "/ur5e_description/config/ur5e/default_kinematics.yaml")
    assert isinstance(cal, CalibratedUR5eKinematics)
    for q in np.random.default_rng(0).uniform(-math.pi, math.pi, (50, 6)):
        np.testing.assert_allclose(cal.fk(q), dh.fk(q), atol=1e-8)


def test_fk_agrees_with_the_urdf_made_from_the_same_file(calib_file):
    kin = UR5eKinematics.from_yaml(calib_file)
    urdf = run_xacro(STATION_XACRO, kinematics_file=calib_file)
    nominal_urdf = run_xacro(STATION_XACRO)
    worst, moved = 0.0, 0.0
    for q in np.random.default_rng(1).uniform(-math.pi, math.pi, (100, 6)):
        T = urdf_fk(urdf, q)
        worst = max(worst, float(np.abs(T[:3, 3] - kin.fk(q)[:3, 3]).max()))
        np.testing.assert_allclose(T[:3, :3], kin.fk(q)[:3, :3], atol=1e-9)
        moved = max(moved, float(np.abs(urdf_fk(nominal_urdf, q)[:3, 3] - T[:3, 3]).max()))
    assert worst < 1e-6, f"FK and the URDF differ by {worst * 1e3:.6f} mm"
    assert moved > 1e-3, f"the calibration moved tool0 by only {moved * 1e3:.3f} mm: the test would not see a difference"


def test_ik_inverts_fk_on_the_calibrated_chain(calib_file):
    kin = UR5eKinematics.from_yaml(calib_file)
    rng = np.random.default_rng(2)
    found = 0
    for _ in range(100):
        q = rng.uniform(-math.pi, math.pi, 6)
        # away from the elbow's own singularities (stretched, folded), where two solutions merge
        q[2] = rng.choice([-1, 1]) * rng.uniform(0.2, 2.9)
        T = kin.fk(q)
        sols = kin.ik(T)
        assert sols, f"no IK solution for a reachable pose (q {np.round(q, 3)})"
        for s in sols:
            np.testing.assert_allclose(kin.fk(s), T, atol=1e-8)
        # seeded from near the configuration (as the planner seeds from the arm's joints), the
        # nearest solution is the configuration itself, near singularities too
        best = kin.ik_best(T, q + rng.uniform(-0.05, 0.05, 6))
        np.testing.assert_allclose(kin.fk(best), T, atol=1e-8)
        d = np.abs(np.angle(np.exp(1j * (best - q)))).max()
        assert d < 1e-6, f"ik_best seeded near q={np.round(q, 3)} found another solution ({d:.3g} rad away)"
        found += min(np.abs(np.angle(np.exp(1j * (np.array(s) - q)))).max() for s in sols) < 1e-6
    assert found >= 95, f"unseeded, the configuration was among the solutions {found} times of 100"


def test_a_tool_transform_works_on_the_calibrated_chain(calib_file):
    tool = np.eye(4)
    tool[2, 3] = 0.145
    kin = UR5eKinematics.from_yaml(calib_file, tool=tool)
    q = np.array([0.3, -1.2, 1.1, -1.4, -1.5, 0.2])
    np.testing.assert_allclose(kin.fk(q), UR5eKinematics.from_yaml(calib_file).fk(q) @ tool, atol=1e-12)
    np.testing.assert_allclose(kin.fk(kin.ik_best(kin.fk(q), q)), kin.fk(q), atol=1e-8)


@pytest.mark.parametrize("data, why", [({"kinematics": {"shoulder": {}}}, "x y z roll pitch yaw"),
                                       ({"something": 1}, "neither DH parameters"), ("[1, 2", "cannot read")])
def test_a_kinematics_file_that_is_neither_says_so(tmp_path, data, why):
    p = tmp_path / "k.yaml"
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    with pytest.raises(KinematicsError, match=why):
        UR5eKinematics.from_yaml(str(p))
