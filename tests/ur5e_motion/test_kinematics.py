"""UR5e FK/IK: agreement with the URDF in PyBullet, round trips, limits, singular and
unreachable poses."""
import math
import os

import numpy as np
import pybullet as pb
import pytest

from conftest import SRC, find_package
from ur5e_motion.errors import KinematicsError, UnreachableError
from ur5e_motion.kinematics import JOINT_NAMES, T_BASE_LINK_BASE, JointLimits, UR5eKinematics
from ur5e_motion.pybullet_model import LoadedBody

KIN = os.path.join(SRC, "ur5e_description", "config", "ur5e", "default_kinematics.yaml")
LIM = os.path.join(SRC, "ur5e_description", "config", "ur5e", "joint_limits.yaml")
LINKS = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]


@pytest.fixture(scope="module")
def kin():
    return UR5eKinematics.from_yaml(KIN)


def pose_matrix(p, q):
    T = np.eye(4)
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(q)).reshape(3, 3)
    T[:3, 3] = p
    return T


def test_zero_pose_matches_the_datasheet(kin):
    # UR5e at all-zero joints: tool0 at (a2 + a3, -(d4 + d6), d1 - d5) in base
    np.testing.assert_allclose(kin.fk([0] * 6)[:3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-12)


def test_fk_agrees_with_the_urdf_in_pybullet_at_every_link(kin, station_urdf):
    cid = pb.connect(pb.DIRECT)
    try:
        body = LoadedBody(cid, station_urdf, find_package=find_package)
        joints = [body.joint(n) for n in JOINT_NAMES]
        rng = np.random.default_rng(3)
        worst = 0.0
        for _ in range(200):
            q = rng.uniform(-math.pi, math.pi, 6)
            for j, v in zip(joints, q):
                pb.resetJointState(body.id, j, v, physicsClientId=cid)
            T_w_base = pose_matrix(*body.link_pose("base"))
            ours = kin.link_frames(q) + [kin.fk(q)]
            for name, T in zip(LINKS + ["tool0"], ours):
                T_pb = np.linalg.inv(T_w_base) @ pose_matrix(*body.link_pose(name))
                worst = max(worst, np.abs(T_pb[:3, 3] - T[:3, 3]).max())
                np.testing.assert_allclose(T_pb[:3, :3], T[:3, :3], atol=1e-5)
        assert worst < 1e-4, f"FK differs from the URDF by {worst * 1000:.4f} mm"
    finally:
        pb.disconnect(cid)


def test_base_link_to_base_is_a_half_turn(station_urdf):
    cid = pb.connect(pb.DIRECT)
    try:
        body = LoadedBody(cid, station_urdf, find_package=find_package)
        T_bl = pose_matrix(*body.link_pose("base_link"))
        T_b = pose_matrix(*body.link_pose("base"))
        np.testing.assert_allclose(np.linalg.inv(T_bl) @ T_b, T_BASE_LINK_BASE, atol=1e-9)
    finally:
        pb.disconnect(cid)


def test_ik_round_trip_on_random_reachable_poses(kin):
    rng = np.random.default_rng(0)
    worst, solved = 0.0, 0
    n = 10000
    for _ in range(n):
        q = rng.uniform(-math.pi, math.pi, 6)
        T = kin.fk(q)
        sols = kin.ik(T)
        assert sols, f"no solution for a pose made by FK from {q}"
        solved += 1
        for s in sols:
            worst = max(worst, np.abs(kin.fk(s)[:3, 3] - T[:3, 3]).max())
    assert solved == n
    assert worst < 1e-6, f"IK round-trip error {worst} m"


def test_ik_finds_the_original_configuration_among_its_solutions(kin):
    q = np.array([0.3, -1.2, 1.1, -1.4, -1.5, 0.4])
    sols = np.array(kin.ik(kin.fk(q)))
    assert len(sols) >= 4  # both elbows and both wrists; the other shoulder side may be out of reach
    assert np.min(np.abs(sols - q).max(axis=1)) < 1e-9


def test_ik_best_is_nearest_the_seed_and_within_limits(kin):
    lim = JointLimits.from_yaml(LIM)
    q = np.array([0.3, -1.2, 1.1, -1.4, -1.5, 0.4])
    best = kin.ik_best(kin.fk(q), seed=q + 0.05, limits=lim)
    np.testing.assert_allclose(best, q, atol=1e-9)
    # a wrist-3 angle beyond pi is reached by the equivalent nearest the seed
    q2 = q.copy()
    q2[5] = 4.0
    best = kin.ik_best(kin.fk(q2), seed=q2, limits=lim)
    assert best[5] == pytest.approx(4.0)


def test_planning_limits_exclude_solutions():
    lim = JointLimits(lower=np.array([-0.1, -3.2, -3.2, -6.3, -6.3, -6.3]),
                      upper=np.array([0.1, 0.0, 3.2, 6.3, 6.3, 6.3]),
                      velocity=np.ones(6), effort=np.ones(6))
    kin = UR5eKinematics.from_yaml(KIN)
    T = kin.fk([2.0, -1.2, 1.1, -1.4, -1.5, 0.4])
    with pytest.raises(UnreachableError, match="outside the planning joint limits"):
        kin.ik_best(T, seed=np.zeros(6), limits=lim)


def test_unreachable_pose_raises(kin):
    T = np.eye(4)
    T[:3, 3] = [1.5, 0.0, 0.3]
    assert kin.ik(T) == []
    with pytest.raises(UnreachableError, match="out of reach"):
        kin.ik_best(T, seed=np.zeros(6))
    T[:3, 3] = [0.0, 0.0, 0.3]  # on the shoulder axis: inside the d4 cylinder
    with pytest.raises(UnreachableError):
        kin.ik_best(T, seed=np.zeros(6))


def test_wrist_singularity_is_solved_with_the_seed_wrist_angle(kin):
    q = np.array([0.2, -1.0, 1.2, -0.5, 0.0, 0.7])  # q5 = 0: wrist singular
    T = kin.fk(q)
    best = kin.ik_best(T, seed=q)
    np.testing.assert_allclose(kin.fk(best)[:3, 3], T[:3, 3], atol=1e-9)
    np.testing.assert_allclose(kin.fk(best)[:3, :3], T[:3, :3], atol=1e-6)


@pytest.mark.parametrize("bad", [np.full((4, 4), np.nan), np.eye(3), np.diag([1, 1, 2, 1.0])])
def test_malformed_poses_raise(kin, bad):
    with pytest.raises(KinematicsError):
        kin.ik(bad)


def test_tool_transform_moves_the_tcp(kin):
    tool = np.eye(4)
    tool[2, 3] = 0.145
    k2 = kin.with_tool(tool)
    q = [0.1, -1.0, 1.0, -1.5, -1.5, 0.0]
    np.testing.assert_allclose(k2.fk(q), kin.fk(q) @ tool)
    best = k2.ik_best(k2.fk(q), seed=q)
    np.testing.assert_allclose(best, q, atol=1e-9)
