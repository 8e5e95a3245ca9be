"""Property tests of the trajectories and the planner: for random start and goal joints within the
planning limits (and random picks along the belt), durations are positive and finite, times strictly
increase, the samples stay within the yaml limits (positions, velocities, accelerations and jerks of
joint motions; positions and velocities of straight lines, which is what they promise), the
trajectory starts and ends exactly where asked, a speed scaling in (0, 1] never makes a motion faster
than 1, and a scaling outside (0, 1] (0, negative, > 1, NaN, inf) raises PlanningError."""
import math

import numpy as np
import pytest
from hypothesis import event, example, given, settings
from hypothesis import strategies as st

from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.trajectory import PlanningError, cartesian_line, joint_motion

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None)
P = default_paths()
LIM = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
CFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
KIN = UR5eKinematics.from_yaml(P["kinematics"], tool=CFG.tool_transform())
HOME = CFG.home_joints
T_W_BASE = np.eye(4)
T_W_BASE[2, 3] = 0.65          # base_station height (layout.yaml), as tests/ur5e_motion/test_planner.py
T_W_BASE = T_W_BASE @ T_BASE_LINK_BASE
PLANNER = MotionPlanner(KIN, LIM, CFG, T_W_BASE, checker=None)   # collision checks have their own tests
TOL = 1e-9


def to_plan(p):
    return (np.linalg.inv(T_W_BASE) @ np.r_[p, 1.0])[:3]


def joints():
    return st.tuples(*[st.floats(float(a), float(b)) for a, b in zip(LIM.lower, LIM.upper)]).map(np.array)


scalings = st.floats(0.05, 1.0)
BAD_SCALINGS = st.sampled_from([0.0, -0.5, -1.0, 1.0 + 1e-9, 1.5, 10.0, math.nan, math.inf, -math.inf])


def check_samples(tr, q0, q1, sv=1.0, sa=1.0, joint_space=True):
    t, q, qd, qdd = tr.t, tr.q, tr.qd, tr.qdd
    assert t[0] == 0.0 and np.isfinite(tr.duration) and tr.duration >= 0.0
    assert np.all(np.diff(t) > 0), "times strictly increase"
    assert np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()
    np.testing.assert_allclose(q[0], q0, rtol=0, atol=TOL)
    np.testing.assert_allclose(q[-1], q1, rtol=0, atol=TOL)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, rtol=0, atol=TOL)
    assert np.all(q >= LIM.lower - TOL) and np.all(q <= LIM.upper + TOL), "positions within the limits"
    vmax = LIM.velocity * sv
    assert np.all(np.abs(qd) <= vmax * (1 + 1e-9) + TOL), "velocities within the scaled limits"
    if len(t) > 1:
        # what the arm's controller checks: the mean speed between consecutive points
        assert np.all(np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] <= vmax * (1 + 1e-9) + TOL)
    if joint_space:
        amax, jmax = LIM.acceleration * sa, LIM.jerk * sa
        assert np.all(np.abs(qdd) <= amax * (1 + 1e-9) + TOL), "accelerations within the scaled limits"
        if len(t) > 1:
            assert np.all(np.abs(np.diff(qdd, axis=0)) <= jmax * np.diff(t)[:, None] * (1 + 1e-6) + 1e-6), "jerk"
        # time-optimal rest-to-rest motions do not overshoot
        lo, hi = np.minimum(q0, q1), np.maximum(q0, q1)
        assert np.all(q >= lo - TOL) and np.all(q <= hi + TOL)


@SETTINGS
@given(q0=joints(), q1=joints(), sv=scalings, sa=scalings)
@example(q0=HOME, q1=HOME, sv=1.0, sa=1.0)         # already there: a trajectory of one point, not two at t = 0
def test_joint_motions_respect_the_limits_and_end_where_asked(q0, q1, sv, sa):
    tr = joint_motion(q0, q1, LIM, velocity_scaling=sv, acceleration_scaling=sa)
    check_samples(tr, q0, q1, sv, sa)
    if np.abs(q1 - q0).max() > 1e-6:
        assert tr.duration > 0.0
    assert tr.phases == [("move", 0.0, tr.duration)]


@SETTINGS
@given(q0=joints(), q1=joints(), s=scalings, which=st.sampled_from(["velocity", "acceleration", "both"]))
def test_a_scaling_below_one_is_never_faster(q0, q1, s, which):
    kw = {"velocity": dict(velocity_scaling=s), "acceleration": dict(acceleration_scaling=s),
          "both": dict(velocity_scaling=s, acceleration_scaling=s)}[which]
    full = joint_motion(q0, q1, LIM).duration
    slow = joint_motion(q0, q1, LIM, **kw).duration
    assert slow >= full * (1 - 1e-6) - 1e-9, (slow, full)
    # and a smaller factor is never faster than a larger one
    slower = joint_motion(q0, q1, LIM, **{k: v * 0.5 for k, v in kw.items()}).duration
    assert slower >= slow * (1 - 1e-6) - 1e-9, (slower, slow)


@SETTINGS
@given(q0=joints(), s=scalings)
@example(q0=HOME, s=1.0)
def test_home_from_anywhere_in_the_limits(q0, s):
    tr = PLANNER.plan_home(q0, velocity_scaling=s, acceleration_scaling=s)
    check_samples(tr, q0, HOME, s, s)
    assert [p[0] for p in tr.phases] == ["home"]
    assert tr.duration >= PLANNER.plan_home(q0).duration * (1 - 1e-6) - 1e-9


# lips along the station's belt (world, m), as tests/ur5e_motion/test_planner.py picks them
lips = st.tuples(st.floats(-0.35, 0.45), st.floats(0.45, 0.55), st.floats(0.88, 0.92))


@SETTINGS
@given(lip=lips, s=scalings)
def test_picks_along_the_belt_end_at_the_grasp_within_the_limits(lip, s):
    plan = PLANNER.plan_pick(HOME, to_plan(lip))
    tr = plan.trajectory
    assert [p[0] for p in tr.phases] == ["approach", "descend"]
    assert 0.0 < tr.duration < 10.0
    grasp = to_plan(lip) - PLANNER.up * CFG.grasp_depth
    T = KIN.fk(plan.grasp_q)
    np.testing.assert_allclose(T[:3, 3], grasp, rtol=0, atol=TOL)
    np.testing.assert_allclose(T[:3, :3], PLANNER.R_tool, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(plan.grasp_q, tr.q[-1])
    check_samples(tr, HOME, plan.grasp_q, joint_space=False)
    t_app = tr.phase_end("approach")
    app = tr.t <= t_app + 1e-12
    assert np.all(np.abs(tr.qdd[app]) <= LIM.acceleration * (1 + 1e-9) + TOL)
    # slower is never faster, and ends at the same grasp
    slow = PLANNER.plan_pick(HOME, to_plan(lip), velocity_scaling=s, acceleration_scaling=s)
    check_samples(slow.trajectory, HOME, slow.grasp_q, s, s, joint_space=False)
    assert slow.duration >= plan.duration * (1 - 1e-6) - 1e-9, (slow.duration, plan.duration)
    np.testing.assert_allclose(KIN.fk(slow.grasp_q)[:3, 3], grasp, rtol=0, atol=TOL)
    # lift and home, and the place, from the grasp
    lh = PLANNER.plan_lift_and_home(plan.grasp_q, gap=0.02)
    assert [p[0] for p in lh.phases] == ["lift", "home"]
    check_samples(lh, plan.grasp_q, HOME, joint_space=False)
    place = PLANNER.plan_place(plan.grasp_q, to_plan(CFG.place_xyz), gap=0.02)
    check_samples(place, plan.grasp_q, place.final)
    np.testing.assert_allclose((T_W_BASE @ np.r_[KIN.fk(place.final)[:3, 3], 1.0])[:3], CFG.place_xyz, rtol=0, atol=TOL)


@SETTINGS
@given(lip=lips, offset=st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(-0.1, 0.15)), s=scalings)
def test_straight_lines_are_straight_end_where_asked_and_respect_the_velocity_limits(lip, offset, s):
    q0 = PLANNER.ik(to_plan(lip), HOME)
    T0 = KIN.fk(q0)
    p1 = T0[:3, 3] + np.asarray(offset)
    try:
        tr = PLANNER.line(q0, p1, velocity_scaling=s, acceleration_scaling=s)
    except PlanningError as e:
        # refused with the reason (out of reach, a flip, or joint speeds): never a bad trajectory
        assert "line" in str(e)
        event("line refused")
        return
    check_samples(tr, q0, tr.q[-1], s, s, joint_space=False)
    np.testing.assert_allclose(KIN.fk(tr.q[-1])[:3, 3], p1, rtol=0, atol=TOL)
    L = float(np.linalg.norm(p1 - T0[:3, 3]))
    d = (p1 - T0[:3, 3]) / L if L > 0 else np.zeros(3)
    for qi in tr.q:
        T = KIN.fk(qi)
        off = T[:3, 3] - T0[:3, 3]
        assert np.linalg.norm(off - np.dot(off, d) * d) < 1e-9, "on the line"
        np.testing.assert_allclose(T[:3, :3], T0[:3, :3], rtol=0, atol=1e-9)


@SETTINGS
@given(bad=BAD_SCALINGS, which=st.sampled_from(["velocity_scaling", "acceleration_scaling"]),
       call=st.sampled_from(["joint_motion", "cartesian_line", "move_joints", "plan_home", "plan_place", "plan_pick",
                             "line", "plan_lift_and_home"]))
def test_a_scaling_outside_zero_to_one_raises_a_planning_error(bad, which, call):
    kw = {which: bad}
    q1 = HOME + np.array([0.2, -0.1, 0.1, 0.0, 0.0, 0.3])
    T0 = KIN.fk(HOME)
    calls = {
        "joint_motion": lambda: joint_motion(HOME, q1, LIM, **kw),
        "cartesian_line": lambda: cartesian_line(KIN, HOME, T0, T0[:3, 3] + [0.0, 0.0, 0.05], LIM, CFG.cartesian, **kw),
        "move_joints": lambda: PLANNER.move_joints(HOME, q1, **kw),
        "plan_home": lambda: PLANNER.plan_home(q1, **kw),
        "plan_place": lambda: PLANNER.plan_place(HOME, to_plan(CFG.place_xyz), **kw),
        "plan_pick": lambda: PLANNER.plan_pick(HOME, to_plan([0.0, 0.5, 0.9]), **kw),
        "line": lambda: PLANNER.line(HOME, T0[:3, 3] + [0.0, 0.0, 0.05], **kw),
        "plan_lift_and_home": lambda: PLANNER.plan_lift_and_home(HOME, **kw),
    }
    with pytest.raises(PlanningError, match="scaling"):
        calls[call]()


@SETTINGS
@given(q0=joints(), i=st.integers(0, 5), bad=st.sampled_from([math.nan, math.inf, -math.inf]),
       target=st.booleans())
def test_non_finite_joints_raise_a_planning_error(q0, i, bad, target):
    q = q0.copy()
    q[i] = bad
    with pytest.raises(PlanningError):
        if target:
            joint_motion(HOME, q, LIM)
        else:
            joint_motion(q, HOME, LIM)
