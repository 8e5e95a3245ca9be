"""The pick/place planner with collision checks against the station."""
import dataclasses
import time

import numpy as np
import pytest

from conftest import find_package
from ur5e_motion.collision import CollisionChecker
from ur5e_motion.config import CollisionConfig, MotionConfig, PlanningLimits, default_paths
from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.trajectory import PlanningError

P = default_paths()
CFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
T_W_BASE = np.eye(4)
T_W_BASE[2, 3] = 0.65  # base_station height (layout.yaml)
T_W_BASE = T_W_BASE @ T_BASE_LINK_BASE


def to_plan(p):
    return (np.linalg.inv(T_W_BASE) @ np.r_[p, 1.0])[:3]


@pytest.fixture(scope="module")
def planner(station_urdf):
    chk = CollisionChecker(station_urdf, CollisionConfig.from_yaml(P["collision"]), find_package,
                           margin=CFG.collision_margin)
    kin = UR5eKinematics.from_yaml(P["kinematics"], tool=CFG.tool_transform())
    yield MotionPlanner(kin, PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"]), CFG, T_W_BASE, chk)
    chk.close()


def test_home_is_collision_free(planner):
    assert planner.checker.collision(CFG.home_joints, CFG.gripper_open_gap) is None


@pytest.mark.parametrize("x", [-0.35, 0.0, 0.45])
def test_picks_along_the_belt_plan_fast_and_end_around_the_lip(planner, x):
    lip = np.array([x, 0.5, 0.90])
    t0 = time.perf_counter()
    plan = planner.plan_pick(CFG.home_joints, to_plan(lip))
    assert time.perf_counter() - t0 < 0.5  # generous; the figure is in scripts/bench motion
    assert [p[0] for p in plan.trajectory.phases] == ["approach", "descend"]
    T = planner.kin.fk(plan.grasp_q)
    np.testing.assert_allclose((T_W_BASE @ np.r_[T[:3, 3], 1])[:3], lip - [0, 0, CFG.grasp_depth], atol=1e-9)
    R_w = T_W_BASE[:3, :3] @ T[:3, :3]
    np.testing.assert_allclose(R_w[:, 2], [0, 0, -1], atol=1e-9)        # straight down
    np.testing.assert_allclose(np.abs(R_w[:, 0]), [0, 1, 0], atol=1e-9)  # closing across the belt


def test_lift_home_and_place_plan(planner):
    plan = planner.plan_pick(CFG.home_joints, to_plan([0.1, 0.5, 0.9]))
    lh = planner.plan_lift_and_home(plan.grasp_q, gap=0.02)
    assert [p[0] for p in lh.phases] == ["lift", "home"]
    np.testing.assert_allclose(lh.final, CFG.home_joints, atol=1e-9)
    place = planner.plan_place(plan.grasp_q, to_plan(CFG.place_xyz), gap=0.02)
    T = planner.kin.fk(place.final)
    np.testing.assert_allclose((T_W_BASE @ np.r_[T[:3, 3], 1])[:3], CFG.place_xyz, atol=1e-9)


def _world(planner, q):
    return (T_W_BASE @ np.r_[planner.kin.fk(q)[:3, 3], 1])[:3]


@pytest.mark.parametrize("x, y", [(-0.35, 0.45), (0.0, 0.55), (0.45, 0.5)])
def test_a_held_pick_ends_lifted_and_its_place_keeps_the_bottle_above_the_lips(planner, x, y):
    plan = planner.plan_pick(CFG.home_joints, to_plan([x, y, 0.9]))
    up = planner.plan_after_pick(plan.grasp_q, held=True, gap=0.02)
    assert [p[0] for p in up.phases] == ["lift"]
    np.testing.assert_allclose(_world(planner, up.final), _world(planner, plan.grasp_q) + [0, 0, CFG.lift_height],
                               atol=1e-6)
    # nothing held: home, as before; and the original's lift and home when asked for
    assert [p[0] for p in planner.plan_after_pick(plan.grasp_q, held=False, gap=0.0).phases] == ["lift", "home"]
    original = MotionPlanner(planner.kin, planner.limits, dataclasses.replace(CFG, home_after_pick=True),
                             T_W_BASE, planner.checker)
    assert [p[0] for p in original.plan_after_pick(plan.grasp_q, held=True, gap=0.02).phases] == ["lift", "home"]
    # the place from up there: the held bottle (its bottom 0.138 m below the TCP: a 0.15 m bottle
    # held 12 mm below its lip) passes over the belt clear of the other bottles' lips (0.90 m)
    place = planner.plan_place(up.final, to_plan(CFG.place_xyz), gap=0.02)
    w = np.array([_world(planner, q) for q in place.q])
    over_belt = np.abs(w[:, 1] - 0.5) < 0.17
    assert over_belt.any()
    assert w[over_belt, 2].min() - (0.15 - CFG.grasp_depth) > 0.90 + 0.015, "the held bottle sweeps the lips"
    assert place.duration + up.duration < planner.plan_lift_and_home(plan.grasp_q, gap=0.02).duration + \
        planner.plan_place(CFG.home_joints, to_plan(CFG.place_xyz), gap=0.02).duration - 0.3


def test_the_release_is_sent_in_flight_only_where_the_bottle_lands_over_the_point(planner):
    plan = planner.plan_pick(CFG.home_joints, to_plan([-0.2, 0.5, 0.9]))
    target = to_plan(CFG.place_xyz)
    place = planner.plan_place(planner.plan_after_pick(plan.grasp_q, True, 0.02).final, target, gap=0.02)
    T = place.duration
    t = planner.release_time(place, target)
    assert T - CFG.release_max_lead - 1e-9 <= t < T - 0.05, f"released {T - t:.2f} s before arrival"

    def state(ts):  # the TCP (world) when the bottle is free, and its velocity
        q = lambda tt: np.array([np.interp(min(max(tt, 0), T), place.t, place.q[:, j]) for j in range(6)])  # noqa: E731
        t1 = ts + CFG.release_free_delay
        return _world(planner, q(t1)), (_world(planner, q(t1 + 0.01)) - _world(planner, q(t1 - 0.01))) / 0.02

    p, v = state(t)
    goal = np.asarray(CFG.place_xyz)
    assert np.linalg.norm((p - goal)[:2]) <= CFG.release_radius + 1e-6
    assert np.linalg.norm((p + v * CFG.release_fall_time - goal)[:2]) <= CFG.release_radius + 1e-6
    assert np.linalg.norm(v[:2]) > 0.05, "not in flight"
    # one sample earlier the bottle would not land within the radius (t is the earliest)
    k = int(np.searchsorted(place.t, t))
    if k > 0 and place.t[k - 1] >= T - CFG.release_max_lead:
        p0, v0 = state(float(place.t[k - 1]))
        assert max(np.linalg.norm((p0 - goal)[:2]), np.linalg.norm((p0 + v0 * CFG.release_fall_time - goal)[:2])) > \
            CFG.release_radius
    # radius 0: on arrival
    on_arrival = MotionPlanner(planner.kin, planner.limits, dataclasses.replace(CFG, release_radius=0.0),
                               T_W_BASE, planner.checker)
    assert on_arrival.release_time(place, target) == T


def test_after_the_release_the_arm_goes_home_directly_or_lifts_first_when_told(planner):
    q_bin = planner.ik(to_plan(CFG.place_xyz), CFG.home_joints)
    back = planner.plan_after_place(q_bin, gap=CFG.release_gap)
    assert [p[0] for p in back.phases] == ["home"]
    np.testing.assert_allclose(back.final, CFG.home_joints, atol=1e-9)
    lifting = MotionPlanner(planner.kin, planner.limits, dataclasses.replace(CFG, place_lift_height=0.1),
                            T_W_BASE, planner.checker)
    assert [p[0] for p in lifting.plan_after_place(q_bin, gap=CFG.release_gap).phases] == ["lift", "home"]
    assert back.duration < planner.plan_lift_and_home(q_bin, gap=CFG.release_gap).duration - 0.3


def test_a_colliding_plan_is_refused_with_the_reason(planner):
    # a TCP 3 cm into the belt: reachable, but the fingers would go through the belt
    with pytest.raises(PlanningError, match="conveyor_belt_link"):
        planner.move_to(CFG.home_joints, to_plan([0.0, 0.5, 0.72]), gap=CFG.gripper_open_gap)
    # from over the bin down into the platform the robot stands on
    q_bin = planner.ik(to_plan(CFG.place_xyz), CFG.home_joints)
    with pytest.raises(PlanningError, match="base_station_link"):
        planner.move_to(q_bin, to_plan([0.22, 0.0, 0.62]), gap=CFG.gripper_open_gap)


def test_the_checker_sees_self_collisions(planner):
    q = CFG.home_joints.copy()
    q[2] = 2.95  # elbow folded tight
    q[1] = -0.2
    why = planner.checker.collision(q, 0.085)
    assert why is not None


def test_unreachable_pick_is_refused(planner):
    with pytest.raises(PlanningError, match="out of reach"):
        planner.plan_pick(CFG.home_joints, to_plan([1.5, 0.5, 0.9]))


def test_a_motion_from_where_the_arm_is_leaves_out_the_planned_start():
    """cv.trajectory_msg(from_current=True): the plan's point at time 0 (the joints it was
    planned from) is left out, so a disturbed arm, 1.4 mm-rad away from them by the time the goal
    arrives, is not refused (the soak of 2026-12-24: an arm pressed against a bottle could not go
    home); the simulated arm controller takes the rest from where the arm is."""
    from ur5e_motion.ros import conversions as cv
    from ur5e_motion.trajectory import joint_motion
    from ur5e_pybullet.errors import TrajectoryError
    from ur5e_pybullet.trajectory import Waypoint, validate_points

    limits = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
    q0 = np.array([1.604, -1.455, 1.021, -1.137, -1.571, -1.538])
    tr = joint_motion(q0, q0 + 0.3, limits)
    names = [f"j{i}" for i in range(6)]
    full, cut = cv.trajectory_msg(tr, names), cv.trajectory_msg(tr, names, from_current=True)
    assert full.points[0].time_from_start.to_sec() == 0.0 and len(cut.points) == len(full.points) - 1
    assert [p.time_from_start for p in cut.points] == [p.time_from_start for p in full.points[1:]]
    arm_now = q0 + 0.0014          # where the pressed arm is when the goal arrives
    pts = lambda m: [Waypoint(p.time_from_start.to_sec(), np.array(p.positions), np.array(p.velocities))  # noqa: E731
                     for p in m.points]
    lo, hi, vmax = np.full(6, -6.28), np.full(6, 6.28), np.full(6, 3.14)
    with pytest.raises(TrajectoryError, match="not the current position"):
        validate_points(pts(full), lo, hi, vmax, arm_now, names)
    validate_points(pts(cut), lo, hi, vmax, arm_now, names)
    # one point only: nothing to leave out
    one = joint_motion(q0, q0, limits)
    assert len(cv.trajectory_msg(one, names, from_current=True).points) == len(one.t)
