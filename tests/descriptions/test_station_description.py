"""The station's URDF: the frames and sizes the issue asks for, one truth with the yaml."""
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb
import pytest
import yaml

from conftest import SRC, STATION_XACRO, find_package, run_xacro
from ur5e_motion.pybullet_model import LoadedBody


def pose_matrix(p, q):
    T = np.eye(4)
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
    T[:3, 3] = p
    return T


@pytest.fixture(scope="module")
def body(station_urdf):
    cid = pb.connect(pb.DIRECT)
    yield LoadedBody(cid, station_urdf, find_package=find_package)
    pb.disconnect(cid)


def rel(body, a, b):
    return np.linalg.inv(pose_matrix(*body.link_pose(a))) @ pose_matrix(*body.link_pose(b))


def test_every_frame_of_the_design_exists(station_urdf):
    links = {l.get("name") for l in ET.fromstring(station_urdf).findall("link")}
    for name in ["world", "base_station_link", "base_link", "base", "tool0", "flange", "camera_link",
                 "camera_optical_frame", "conveyor_link", "conveyor_belt_link", "dropoff_bin_link",
                 "gripper_tcp", "left_pad", "right_pad"]:
        assert name in links, f"missing frame {name}"


def test_camera_is_10cm_along_tool0_z_and_optical_axes_follow_rep103(body):
    T = rel(body, "tool0", "camera_link")
    assert T[2, 3] == pytest.approx(0.10)
    np.testing.assert_allclose(T[:3, 0], [0, 0, 1], atol=1e-9)  # camera_link x looks along tool0 z
    O = rel(body, "camera_link", "camera_optical_frame")
    np.testing.assert_allclose(O[:3, 2], [1, 0, 0], atol=1e-9)   # optical z = body x (forward)
    np.testing.assert_allclose(O[:3, 0], [0, -1, 0], atol=1e-9)  # optical x = body -y (right)
    np.testing.assert_allclose(O[:3, 1], [0, 0, -1], atol=1e-9)  # optical y = body -z (down)


def test_joint_limits_come_from_the_yaml(station_urdf):
    with open(os.path.join(SRC, "ur5e_description", "config", "ur5e", "joint_limits.yaml")) as f:
        lim = yaml.safe_load(f)["joint_limits"]
    joints = {j.get("name"): j for j in ET.fromstring(station_urdf).findall("joint")}
    for name, l in lim.items():
        el = joints[name].find("limit")
        assert float(el.get("lower")) == l["min_position"] and float(el.get("upper")) == l["max_position"]
        assert float(el.get("velocity")) == pytest.approx(math.radians(180.0))


def test_gripper_stroke_and_pads(body, station_urdf):
    with open(os.path.join(SRC, "robotiq_2f85_description", "config", "robotiq_2f85.yaml")) as f:
        g = yaml.safe_load(f)
    assert g["stroke"] == 0.085 and g["pad_width"] == 0.020
    joints = {j.get("name"): j for j in ET.fromstring(station_urdf).findall("joint")}
    for side in ("left", "right"):
        assert float(joints[f"{side}_finger_joint"].find("limit").get("upper")) == pytest.approx(0.0425)
        shape = pb.getCollisionShapeData(body.id, body.link(f"{side}_pad"), physicsClientId=body.client)[0]
        assert shape[3][1] == pytest.approx(0.020)  # box extent across the closing direction


def test_fingers_close_across_the_belt_in_the_observation_pose(body):
    from conftest import OBSERVATION_Q
    from ur5e_motion.kinematics import JOINT_NAMES

    for n, q in zip(JOINT_NAMES, OBSERVATION_Q):
        pb.resetJointState(body.id, body.joint(n), q, physicsClientId=body.client)
    T = pose_matrix(*body.link_pose("gripper_tcp"))
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-3)        # pointing down
    assert abs(T[1, 0]) == pytest.approx(1.0, abs=1e-3)                 # closing along world y
    cam = pose_matrix(*body.link_pose("camera_optical_frame"))
    conv = pose_matrix(*body.link_pose("conveyor_link"))
    assert cam[1, 3] == pytest.approx(conv[1, 3], abs=0.01)             # over the belt's centre line


@pytest.mark.parametrize("args", [dict(belt_shape="straight", belt_length=3.0),
                                  dict(belt_shape="arc", belt_length=1.6, belt_radius=0.6)])
def test_belt_variants_build(args):
    urdf = run_xacro(STATION_XACRO, **args)
    root = ET.fromstring(urdf)
    belt = [l for l in root.findall("link") if l.get("name") == "conveyor_belt_link"][0]
    n = len(belt.findall("collision"))
    assert n == (1 if args["belt_shape"] == "straight" else 24)


def test_bad_belt_shape_is_refused():
    import subprocess

    with pytest.raises(subprocess.CalledProcessError) as e:
        run_xacro(STATION_XACRO, belt_shape="zigzag")
    assert "straight_or_arc" in e.value.stderr
