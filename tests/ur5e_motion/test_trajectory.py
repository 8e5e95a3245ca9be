"""Planner trajectories: limits never exceeded (sampled), synchronized, Cartesian straightness."""
import numpy as np
import pytest

from ur5e_motion.config import CartesianLimits, MotionConfig, PlanningLimits, default_paths
from ur5e_motion.kinematics import UR5eKinematics
from ur5e_motion.trajectory import PlanningError, cartesian_line, joint_motion

P = default_paths()
LIM = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
CFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
KIN = UR5eKinematics.from_yaml(P["kinematics"], tool=CFG.tool_transform())
HOME = CFG.home_joints


def dense(tr, k=20):
    """Re-sample between the points with the quintic the arm controller uses, to check limits
    between samples as well."""
    from ur5e_pybullet.trajectory import PiecewiseTrajectory, Waypoint

    pts = [Waypoint(t, q, qd, qdd) for t, q, qd, qdd in zip(tr.t, tr.q, tr.qd, tr.qdd)]
    pw = PiecewiseTrajectory.from_waypoints(pts, tr.q[0], tr.qd[0])
    ts = np.linspace(0, tr.duration, len(tr.t) * k)
    return np.array([pw.sample(t)[0] for t in ts]), np.array([pw.sample(t)[1] for t in ts])


@pytest.mark.parametrize("scale", [1.0, 0.5, 0.1])
def test_joint_motions_stay_within_limits_and_finish_together(scale):
    rng = np.random.default_rng(int(scale * 10))
    for _ in range(20):
        q0 = rng.uniform(LIM.lower + 0.1, LIM.upper - 0.1)
        q1 = rng.uniform(LIM.lower + 0.1, LIM.upper - 0.1)
        tr = joint_motion(q0, q1, LIM, velocity_scaling=scale, acceleration_scaling=scale)
        np.testing.assert_allclose(tr.q[0], q0, atol=1e-9)
        np.testing.assert_allclose(tr.q[-1], q1, atol=1e-9)
        assert np.all(np.abs(tr.qd) <= LIM.velocity * scale + 1e-6)
        assert np.all(np.abs(tr.qdd) <= LIM.acceleration * scale + 1e-6)
        np.testing.assert_allclose(tr.qd[-1], 0.0, atol=1e-9)
        # synchronized: every joint that moves is still moving until close to the end
        moving = np.abs(q1 - q0) > 1e-3
        late = tr.t > 0.9 * tr.duration
        assert np.all(np.abs(tr.qd[late][:, moving]).max(axis=0) > 0)
        q, qd = dense(tr)
        assert np.all(np.abs(qd) <= LIM.velocity * scale * 1.02 + 1e-6)


def test_slower_scaling_takes_longer():
    q1 = HOME + np.array([0.8, -0.3, 0.4, 0.2, 0.1, 1.0])
    d = [joint_motion(HOME, q1, LIM, velocity_scaling=s, acceleration_scaling=s).duration for s in (1.0, 0.5, 0.25)]
    assert d[0] < d[1] < d[2]


def test_the_cartesian_line_is_straight_with_the_orientation_held():
    T0 = KIN.fk(HOME)
    p1 = T0[:3, 3] + np.array([0.10, -0.05, -0.20])
    tr = cartesian_line(KIN, HOME, T0, p1, LIM, CartesianLimits(0.5, 2.0, 20.0))
    d = (p1 - T0[:3, 3]) / np.linalg.norm(p1 - T0[:3, 3])
    q, _ = dense(tr)
    for qi in q:
        T = KIN.fk(qi)
        off = T[:3, 3] - T0[:3, 3]
        dist = np.linalg.norm(off - np.dot(off, d) * d)
        assert dist < 2e-4, f"{dist * 1000:.3f} mm off the line"
        np.testing.assert_allclose(T[:3, :3], T0[:3, :3], atol=2e-3)
    for qi in tr.q:  # at the samples themselves: exact
        T = KIN.fk(qi)
        off = T[:3, 3] - T0[:3, 3]
        assert np.linalg.norm(off - np.dot(off, d) * d) < 1e-9
    np.testing.assert_allclose(KIN.fk(tr.q[-1])[:3, 3], p1, atol=1e-9)
    assert np.all(np.abs(tr.qd) <= LIM.velocity + 1e-6)


def test_a_line_out_of_reach_is_refused():
    T0 = KIN.fk(HOME)
    with pytest.raises(PlanningError, match="reachable"):
        cartesian_line(KIN, HOME, T0, T0[:3, 3] + [1.5, 0, 0], LIM, CartesianLimits())


def test_targets_outside_the_planning_limits_are_refused():
    q1 = HOME.copy()
    q1[2] = -1.0  # elbow down
    with pytest.raises(PlanningError, match="planning limits"):
        joint_motion(HOME, q1, LIM)
    with pytest.raises(PlanningError):
        joint_motion(HOME, [np.nan] * 6, LIM)
