"""Property tests of the UR5e kinematics: FK(IK(pose)) == pose for every solution of every reachable
pose (made by FK of random joints, with and without the station's TCP), the original joints among
the solutions, ik_best nearest the seed within the limits, unreachable poses refused with
UnreachableError, non-finite or non-rigid input refused with KinematicsError."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
from ur5e_motion.errors import KinematicsError, UnreachableError
from ur5e_motion.kinematics import JointLimits, UR5eKinematics

SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None)
P = default_paths()
CFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
KIN = UR5eKinematics.from_yaml(P["kinematics"])
KIN_TCP = KIN.with_tool(CFG.tool_transform())
HW = JointLimits.from_yaml(P["hardware_limits"])
LIM = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
ARMS = {"tool0": KIN, "tcp": KIN_TCP}
TWO_PI = 2.0 * math.pi


def joints(lower, upper):
    return st.tuples(*[st.floats(float(a), float(b)) for a, b in zip(lower, upper)]).map(np.array)


def rotation_angle(Ra, Rb):
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    # acos is ill-conditioned near 0: use the skew part as well
    s = np.linalg.norm([Ra.T @ Rb - (Ra.T @ Rb).T]) / (2.0 * math.sqrt(2.0))
    return math.atan2(s, c)


def pose_error(Ta, Tb):
    return float(np.linalg.norm(Ta[:3, 3] - Tb[:3, 3])), rotation_angle(Ta[:3, :3], Tb[:3, :3])


def wrapped_distance(a, b):
    d = (np.asarray(a) - np.asarray(b) + math.pi) % TWO_PI - math.pi
    return float(np.abs(d).max())


def random_rotation(draw):
    q = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(4)])
    n = np.linalg.norm(q)
    q = np.array([1.0, 0.0, 0.0, 0.0]) if n < 1e-3 else q / n
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@SETTINGS
@given(arm=st.sampled_from(sorted(ARMS)), q=joints(HW.lower, HW.upper))
def test_every_ik_solution_reaches_the_pose(arm, q):
    kin = ARMS[arm]
    T = kin.fk(q)
    sols = kin.ik(T)
    if abs(math.sin(q[4])) < 1e-9:
        # wrist singular: q6 is undetermined and taken from q6_default (documented); with an arbitrary
        # one, a stretched elbow may not reach (then there is no solution), with the right one it does
        assert len(kin.ik(T, q6_default=q[5])) >= 1
    elif abs(math.sin(q[2])) > 1e-2 or abs(math.sin(q[4])) > 1e-5:
        # (not with the elbow (nearly) stretched or folded, the reach's edge, and the wrist nearly
        # singular: there the rounding of wrist 3, amplified by 1 / sin q5, decides whether the wrist
        # centre is in or out of reach by 1e-9)
        assert len(sols) >= 1, "a pose made by FK is reachable"
    assert len(sols) <= 8
    for s in sols:
        assert len(s) == 6 and all(-math.pi < a <= math.pi for a in s)
        dp, dr = pose_error(kin.fk(s), T)
        assert dp < 1e-6 and dr < 1e-6, (s, dp, dr)
    # away from the singularities (wrist: sin q5 = 0, elbow stretched: sin q3 = 0) the joints that
    # made the pose are one of the solutions
    if abs(math.sin(q[4])) > 1e-2 and abs(math.sin(q[2])) > 1e-2:
        assert min(wrapped_distance(s, q) for s in sols) < 1e-6


@SETTINGS
@given(arm=st.sampled_from(sorted(ARMS)), q=joints(HW.lower, HW.upper), q5=st.sampled_from([0.0, math.pi, -math.pi]))
def test_at_the_wrist_singularity_q6_default_is_the_wrist_3_angle(arm, q, q5):
    # q5 = 0 or pi: wrist 1 and wrist 3 turn about one axis, only their sum is determined; the
    # documented choice is q6 = q6_default, so with the angle that made the pose, the joints are found
    kin = ARMS[arm]
    q = q.copy()
    q[4] = q5
    T = kin.fk(q)
    sols = kin.ik(T, q6_default=q[5])
    assert sols
    for s in sols:
        dp, dr = pose_error(kin.fk(s), T)
        assert dp < 1e-6 and dr < 1e-6, (s, dp, dr)
        if abs(math.sin(s[4])) < 1e-9:         # (the other shoulder side is not singular)
            assert wrapped_distance([s[5]], [q[5]]) < 1e-9, "at the singularity q6 is q6_default"
    if abs(math.sin(q[2])) > 1e-2:
        assert min(wrapped_distance(s, q) for s in sols) < 1e-6


@SETTINGS
# q at least 1e-5 rad inside the limits: exactly on a limit, whether the solution comes out 1e-9 inside
# or outside is rounding (amplified near a singularity)
@given(arm=st.sampled_from(sorted(ARMS)), q=joints(LIM.lower + 1e-5, LIM.upper - 1e-5), seed=joints(LIM.lower, LIM.upper))
def test_ik_best_is_within_the_limits_reaches_the_pose_and_is_nearest_the_seed(arm, q, seed):
    kin = ARMS[arm]
    T = kin.fk(q)
    if abs(math.sin(q[4])) < 1e-9:
        # wrist singular: wrist 3 is taken from the seed (documented); an arbitrary one may leave no
        # solution (or none in the limits), the right one must not
        seed = seed.copy()
        seed[5] = q[5]
    best = kin.ik_best(T, seed, LIM)
    assert LIM.contains(best)
    dp, dr = pose_error(kin.fk(best), T)
    assert dp < 1e-6 and dr < 1e-6
    if abs(math.sin(q[4])) > 1e-2 and abs(math.sin(q[2])) > 1e-2:
        # q itself is a solution within the limits: the best one is no farther from the seed
        assert np.sum((best - seed) ** 2) <= np.sum((q - seed) ** 2) + 1e-9
        # and seeded with q, it is q
        np.testing.assert_allclose(kin.ik_best(T, q, LIM), q, atol=1e-6)


@st.composite
def far_poses(draw):
    """Tool poses at least 1.6 m from the shoulder (the arm's reach with the TCP is about 1.2 m)."""
    T = np.eye(4)
    T[:3, :3] = random_rotation(draw)
    d = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(3)])
    n = np.linalg.norm(d)
    d = np.array([1.0, 0.0, 0.0]) if n < 1e-3 else d / n
    T[:3, 3] = np.array([0.0, 0.0, KIN.d[0]]) + d * draw(st.floats(1.6, 50.0))
    return T


@st.composite
def poses_inside_the_shoulder_cylinder(draw):
    """tool0 poses whose wrist centre is closer than d4 to the shoulder's axis: out of reach."""
    T = np.eye(4)
    T[:3, :3] = random_rotation(draw)
    r, a = draw(st.floats(0.0, 0.95 * KIN.d[3])), draw(st.floats(-math.pi, math.pi))
    wrist = np.array([r * math.cos(a), r * math.sin(a), draw(st.floats(-1.0, 1.0))])
    T[:3, 3] = wrist + KIN.d[5] * T[:3, 2]
    return T


@SETTINGS
@given(data=st.data(), which=st.sampled_from(["far", "cylinder"]), seed=joints(LIM.lower, LIM.upper))
def test_unreachable_poses_have_no_solution_and_raise_unreachable(data, which, seed):
    if which == "far":
        kin, T = data.draw(st.sampled_from([KIN, KIN_TCP])), data.draw(far_poses())
    else:
        kin, T = KIN, data.draw(poses_inside_the_shoulder_cylinder())
    assert kin.ik(T) == []
    with pytest.raises(UnreachableError):
        kin.ik_best(T, seed, LIM)
    with pytest.raises(UnreachableError):
        kin.ik_best(T, seed)


NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")      # (T @ tool_inv with inf)
@SETTINGS
@given(arm=st.sampled_from(sorted(ARMS)), q=joints(LIM.lower, LIM.upper), i=st.integers(0, 3), j=st.integers(0, 3),
       bad=NONFINITE)
def test_non_finite_poses_raise_a_kinematics_error(arm, q, i, j, bad):
    kin = ARMS[arm]
    T = kin.fk(q)
    T[i, j] = bad
    with pytest.raises(KinematicsError):
        kin.ik(T)
    with pytest.raises(KinematicsError):
        kin.ik_best(T, q, LIM)


@SETTINGS
@given(arm=st.sampled_from(sorted(ARMS)), q=joints(LIM.lower, LIM.upper),
       defect=st.sampled_from(["scale", "shear", "reflection", "bottom_row"]), amount=st.floats(0.01, 2.0))
def test_non_rigid_poses_raise_a_kinematics_error(arm, q, defect, amount):
    kin = ARMS[arm]
    T = kin.fk(q)
    if defect == "scale":
        T[:3, :3] *= 1.0 + amount
    elif defect == "shear":
        T[:3, 0] += amount * T[:3, 1]
    elif defect == "reflection":
        T[:3, 2] *= -1.0
    else:
        T[3, 3] += amount           # not a homogeneous transform
    with pytest.raises(KinematicsError):
        kin.ik(T)
    with pytest.raises(KinematicsError):
        kin.ik_best(T, q, LIM)


@SETTINGS
@given(q=joints(LIM.lower, LIM.upper), i=st.integers(0, 5), bad=NONFINITE)
def test_non_finite_joints_raise_a_kinematics_error(q, i, bad):
    T = KIN_TCP.fk(q)
    q = q.copy()
    q[i] = bad
    with pytest.raises(KinematicsError):
        KIN_TCP.fk(q)
    with pytest.raises(KinematicsError):
        KIN_TCP.ik_best(T, q, LIM)        # a non-finite seed
