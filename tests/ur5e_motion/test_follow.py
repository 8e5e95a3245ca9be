"""The follow pick planner: the gripper moves with the bottle while it descends, closes and lifts.

Both modes: "intercept" (the default; the approach ends above the bottle moving with it) and
"match" (the approach ends at rest ahead of it, then a speed ramp)."""
import dataclasses
import time

import numpy as np
import pytest

from conftest import find_package
from ur5e_motion import follow as follow_mod
from ur5e_motion.collision import CollisionChecker
from ur5e_motion.config import CollisionConfig, MotionConfig, PlanningLimits, default_paths
from ur5e_motion.errors import MotionError
from ur5e_motion.follow import ACCELERATION_TOLERANCE, APPROACH_DIP, START_TOLERANCE, FollowConfig, plan_follow
from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
from ur5e_motion.planner import MotionPlanner
from ur5e_motion.trajectory import PlanningError

P = default_paths()
CFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
FCFG = FollowConfig.from_yaml(P["motion"])
MATCH = dataclasses.replace(FCFG, mode="match")
T_W_BASE = np.eye(4)
T_W_BASE[2, 3] = 0.65  # base_station height (layout.yaml)
T_W_BASE = T_W_BASE @ T_BASE_LINK_BASE
T_BASE_W = np.linalg.inv(T_W_BASE)
LIP_Z = 0.90           # belt top (0.75) + bottle height to the lip's top (0.15)
BELT_Y = 0.50          # the belt's centre line; it runs along world +x
CLOSING = 0.85         # the 2F-85's full closing time
NOW = 100.0
PHASES = ["approach", "dwell", "match", "descend", "hold", "lift", "stop"]
INTERCEPT_PHASES = ["approach", "descend", "hold", "lift", "stop"]


def to_plan(p):
    return (T_BASE_W @ np.r_[p, 1.0])[:3]


def to_world(p):
    return (T_W_BASE @ np.r_[p, 1.0])[:3]


@pytest.fixture(scope="module")
def planner(station_urdf):
    chk = CollisionChecker(station_urdf, CollisionConfig.from_yaml(P["collision"]), find_package,
                           margin=CFG.collision_margin)
    kin = UR5eKinematics.from_yaml(P["kinematics"], tool=CFG.tool_transform())
    yield MotionPlanner(kin, PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"]), CFG, T_W_BASE, chk)
    chk.close()


def follow(planner, x0, speed, closing=CLOSING, cfg=FCFG, **kw):
    """A bottle on the belt's centre line at world x0 at sim time NOW, moving at `speed` along +x."""
    lip_w, v_w = np.array([x0, BELT_Y, LIP_Z]), np.array([speed, 0.0, 0.0])
    t0 = time.perf_counter()
    plan = plan_follow(planner, CFG.home_joints, to_plan(lip_w), NOW, T_BASE_W[:3, :3] @ v_w, NOW, closing, cfg, **kw)
    return plan, lip_w, v_w, time.perf_counter() - t0


def tcp_world(planner, q):
    T = planner.kin.fk(q)
    return to_world(T[:3, 3]), T[:3, :3]


def test_the_config_section_is_read_with_defaults_for_what_is_missing(tmp_path):
    assert FCFG == FollowConfig()  # motion.yaml states the defaults
    f = tmp_path / "motion.yaml"
    f.write_text("home_joints: [0, 0, 0, 0, 0, 0]\n")
    assert FollowConfig.from_yaml(str(f)) == FollowConfig()
    f.write_text("follow: {acceleration: 3.0, approach_height: null}\n")
    c = FollowConfig.from_yaml(str(f))
    assert c.acceleration == 3.0 and c.approach_height is None and c.lift_time == FollowConfig().lift_time
    f.write_text("follow: {accel: 3.0}\n")
    with pytest.raises(MotionError, match="unknown follow entries"):
        FollowConfig.from_yaml(str(f))
    with pytest.raises(MotionError, match="positive"):
        FollowConfig(descend_time=0.0)
    assert FollowConfig().mode == "intercept"
    f.write_text("follow: {mode: match, start_margin: 0.2}\n")
    c = FollowConfig.from_yaml(str(f))
    assert c.mode == "match" and c.start_margin == 0.2
    for bad in ("wait", "3.0"):
        f.write_text(f"follow: {{mode: {bad}}}\n")
        with pytest.raises(MotionError, match="mode"):
            FollowConfig.from_yaml(str(f))
    with pytest.raises(MotionError, match="mode"):
        FollowConfig(mode="wait")


# x0: where the bottle is at NOW. At 0.5 m/s the follow path is most of the belt the arm
# reaches: a bottle still far upstream makes the arm wait for it (a later start).
@pytest.mark.parametrize("speed, x0", [(0.30, -0.60), (0.30, -0.40), (0.50, -1.20)])
def test_match_mode_moves_the_tcp_with_the_bottle_from_matching_to_the_lift(planner, speed, x0):
    plan, lip_w, v_w, took = follow(planner, x0, speed, cfg=MATCH)
    print(f"\nplan_follow {speed} m/s from x = {x0}: {took * 1000:.1f} ms, follow {plan.follow_length:.3f} m, "
          f"grasp {plan.t_grasp - NOW:.2f} s from now")
    assert took < 0.5  # generous: ~5-20 ms, the checker included
    tr = plan.trajectory
    ts = NOW + tr.t
    p_b = lambda t: lip_w + v_w * (t - NOW)  # noqa: E731
    depth = np.array([0.0, 0.0, CFG.grasp_depth])
    assert [p[0] for p in tr.phases] == PHASES == plan.phase_names and plan.mode == "match"
    for (_, a0, a1), (_, b0, _) in zip(tr.phases, tr.phases[1:]):
        assert a1 == pytest.approx(b0, abs=1e-9) and a0 <= a1
    T_m = speed / MATCH.acceleration
    assert plan.t_matched - plan.t_follow_start == pytest.approx(T_m)
    assert plan.t_grasp - plan.t_matched == pytest.approx(MATCH.descend_time)
    assert plan.t_lift - plan.t_grasp == pytest.approx(CLOSING + MATCH.hold_margin)
    assert plan.t_end - plan.t_lift == pytest.approx(MATCH.lift_time + T_m)
    assert plan.t_end == pytest.approx(NOW + plan.duration)
    assert plan.t_follow_start - NOW == pytest.approx(tr.phase_end("dwell"))
    # starts at q_now at rest, ends at rest; at rest from the end of the approach to the start
    np.testing.assert_allclose(tr.q[0], CFG.home_joints, atol=1e-9)
    np.testing.assert_allclose(tr.qd[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.qd[-1], 0.0, atol=1e-9)
    resting = (ts >= NOW + plan.approach_duration - 1e-9) & (ts <= plan.t_follow_start + 1e-9)
    np.testing.assert_allclose(tr.qd[resting], 0.0, atol=1e-6)
    np.testing.assert_allclose(tr.q[resting] - tr.q[resting][0], 0.0, atol=1e-9)
    assert plan.t_follow_start >= NOW + plan.approach_duration + MATCH.start_margin - 1e-9
    # within the joint limits everywhere
    lim = planner.limits
    assert np.all(np.abs(tr.qd) <= lim.velocity + 1e-9)
    assert np.all(np.abs(tr.qdd) <= lim.acceleration * ACCELERATION_TOLERANCE + 1e-9)
    assert np.all(tr.q >= lim.lower - 1e-9) and np.all(tr.q <= lim.upper + 1e-9)
    # the TCP, from forward kinematics of the samples
    fol = ts >= plan.t_follow_start - 1e-9
    tcp = np.array([tcp_world(planner, q)[0] for q in tr.q[fol]])
    tf = ts[fol]
    for q in tr.q[fol]:  # orientation held: straight down, closing across the belt
        R = T_W_BASE[:3, :3] @ planner.kin.fk(q)[:3, :3]
        np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-9)
        np.testing.assert_allclose(np.abs(R[:, 0]), [0, 1, 0], atol=1e-9)
    bottle = np.array([p_b(t) for t in tf])
    lead = tcp[0] - bottle[0]  # at the start the TCP waits ahead (downstream) of the bottle
    assert lead[0] == pytest.approx(plan.lead, abs=1e-6) and plan.lead == pytest.approx(speed * T_m / 2)
    above = (tf >= plan.t_matched - 1e-9) & (tf <= plan.t_lift + MATCH.lift_time + 1e-9)
    assert np.max(np.abs((tcp - bottle)[above][:, 0])) < 1e-3  # along the belt, with the bottle
    assert np.max(np.abs((tcp - bottle)[above & (tf <= plan.t_lift + 1e-9)][:, 1])) < 1e-3
    i = np.argmin(np.abs(tf - plan.t_matched))
    assert tcp[i][2] == pytest.approx(LIP_Z - CFG.grasp_depth + MATCH.approach_height, abs=1e-6)
    hold = (tf >= plan.t_grasp - 1e-9) & (tf <= plan.t_lift + 1e-9)
    assert hold.sum() > 10
    assert np.max(np.linalg.norm(tcp[hold] - (bottle[hold] - depth), axis=1)) < 1e-3
    np.testing.assert_allclose(tcp_world(planner, plan.grasp_q)[0], p_b(plan.t_grasp) - depth, atol=1e-6)
    vel = np.diff(tcp[hold], axis=0) / np.diff(tf[hold])[:, None]
    np.testing.assert_allclose(vel, np.repeat(v_w[None], len(vel), 0), atol=0.01 * speed)
    # lifted at the end, moving along the belt only (downstream), never back
    assert tcp[-1][2] == pytest.approx(LIP_Z - CFG.grasp_depth + MATCH.lift_height, abs=1e-6)
    assert np.all(np.diff(tcp[:, 0]) >= -1e-9)
    # the lift moves lift_aside across the belt towards the arm's base (world -y), then stays
    np.testing.assert_allclose(tcp[tf <= plan.t_lift + 1e-9][:, 1], BELT_Y, atol=1e-6)
    np.testing.assert_allclose(tcp[tf >= plan.t_lift + MATCH.lift_time - 1e-9][:, 1], BELT_Y - MATCH.lift_aside, atol=1e-6)
    assert plan.follow_length == pytest.approx(tcp[-1][0] - tcp[0][0], abs=1e-6)


def tcp_velocity(planner, q, qd, eps=1e-6):
    """The TCP's velocity (world) J(q) qd, by central differences of the forward kinematics."""
    return (tcp_world(planner, q + qd * eps)[0] - tcp_world(planner, q - qd * eps)[0]) / (2 * eps)


# intercept: the approach ends moving with the bottle. x0 near the latest position that fits at
# 0.3 m/s (the camera sees x <= 0.02) and, at 0.5 m/s, one in the middle of the window.
@pytest.mark.parametrize("speed, x0", [(0.30, -0.40), (0.30, -0.12), (0.50, -0.70)])
def test_intercept_mode_meets_the_bottle_moving_with_it(planner, speed, x0):
    plan, lip_w, v_w, took = follow(planner, x0, speed)
    print(f"\nplan_follow (intercept) {speed} m/s from x = {x0}: {took * 1000:.1f} ms, approach "
          f"{plan.approach_duration:.2f} s, follow {plan.follow_length:.3f} m, grasp {plan.t_grasp - NOW:.2f} s from now")
    assert took < 0.5  # generous: ~5-20 ms, the checker included
    tr = plan.trajectory
    ts = NOW + tr.t
    p_b = lambda t: lip_w + v_w * (t - NOW)  # noqa: E731
    depth = np.array([0.0, 0.0, CFG.grasp_depth])
    h_app = np.array([0.0, 0.0, FCFG.approach_height])
    assert plan.mode == "intercept" and [p[0] for p in tr.phases] == INTERCEPT_PHASES == plan.phase_names
    for (_, a0, a1), (_, b0, _) in zip(tr.phases, tr.phases[1:]):
        assert a1 == pytest.approx(b0, abs=1e-9) and a0 <= a1
    # no dwell, no ramp: the follow starts when the approach ends, already matched
    assert plan.t_follow_start - NOW == pytest.approx(plan.approach_duration, abs=1e-9)
    assert plan.t_matched == plan.t_follow_start and plan.lead == 0.0
    assert plan.t_grasp - plan.t_follow_start == pytest.approx(FCFG.descend_time)
    assert plan.t_lift - plan.t_grasp == pytest.approx(CLOSING + FCFG.hold_margin)
    assert plan.t_end - plan.t_lift == pytest.approx(FCFG.lift_time + speed / FCFG.acceleration)
    assert plan.t_end == pytest.approx(NOW + plan.duration)
    # from q_now at rest, to rest at the end
    np.testing.assert_allclose(tr.q[0], CFG.home_joints, atol=1e-9)
    np.testing.assert_allclose(tr.qd[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.qd[-1], 0.0, atol=1e-9)
    # the approach's end, at t_s: exactly above the grasp point, the TCP moving at the bottle's velocity
    k = int(np.argmin(np.abs(ts - plan.t_follow_start)))
    assert ts[k] == pytest.approx(plan.t_follow_start, abs=1e-9)
    start = p_b(plan.t_follow_start) - depth + h_app
    np.testing.assert_allclose(tcp_world(planner, tr.q[k])[0], start, atol=1e-6)
    assert np.linalg.norm(tcp_velocity(planner, tr.q[k], tr.qd[k]) - v_w) < 0.02 * speed
    app = tr.t <= plan.approach_duration + 1e-9
    tcp_app = np.array([tcp_world(planner, q)[0] for q in tr.q[app]])
    # the approach's samples: their finite differences reach v at the end (1 % jerk error over one step)
    fd = (tcp_app[-1] - tcp_app[-2]) / (tr.t[app][-1] - tr.t[app][-2])
    assert np.linalg.norm(fd - v_w) < 0.02 * speed
    # moving all along (no dwell): the joints only rest at the very start
    assert np.all(np.abs(tr.qd[app][1:]).max(axis=1) > 1e-3)
    # it never dips towards the bottles
    assert tcp_app[:, 2].min() >= start[2] - APPROACH_DIP - 1e-9
    # within the limits: Ruckig's (no tolerance) on the approach, the finite differences' on the follow
    lim = planner.limits
    assert np.all(np.abs(tr.qd[app]) <= lim.velocity + 1e-9)
    assert np.all(np.abs(tr.qdd[app]) <= lim.acceleration + 1e-6)
    assert np.all(np.abs(tr.qd) <= lim.velocity + 1e-9)
    assert np.all(np.abs(tr.qdd) <= lim.acceleration * ACCELERATION_TOLERANCE + 1e-9)
    assert np.all(tr.q >= lim.lower - 1e-9) and np.all(tr.q <= lim.upper + 1e-9)
    # the follow: orientation held, above the bottle from the start to the end of the lift, at the grasp pose holding
    fol = ts >= plan.t_follow_start - 1e-9
    tf = ts[fol]
    tcp = np.array([tcp_world(planner, q)[0] for q in tr.q[fol]])
    for q in tr.q[fol]:
        R = T_W_BASE[:3, :3] @ planner.kin.fk(q)[:3, :3]
        np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-9)
        np.testing.assert_allclose(np.abs(R[:, 0]), [0, 1, 0], atol=1e-9)
    bottle = np.array([p_b(t) for t in tf])
    above = tf <= plan.t_lift + FCFG.lift_time + 1e-9
    # moving with the bottle along the belt until the lift's end (the stop after it)
    assert np.max(np.abs((tcp - bottle)[above][:, 0])) < 1e-3
    hold = (tf >= plan.t_grasp - 1e-9) & (tf <= plan.t_lift + 1e-9)
    assert hold.sum() > 10
    assert np.max(np.linalg.norm(tcp[hold] - (bottle[hold] - depth), axis=1)) < 1e-3
    np.testing.assert_allclose(tcp_world(planner, plan.grasp_q)[0], p_b(plan.t_grasp) - depth, atol=1e-6)
    vel = np.diff(tcp[hold], axis=0) / np.diff(tf[hold])[:, None]
    np.testing.assert_allclose(vel, np.repeat(v_w[None], len(vel), 0), atol=0.01 * speed)
    assert tcp[-1][2] == pytest.approx(LIP_Z - CFG.grasp_depth + FCFG.lift_height, abs=1e-6)
    assert np.all(np.diff(tcp[:, 0]) >= -1e-9)
    # across the belt: on its line until the lift, then lift_aside towards the arm's base
    # (world -y) by the lift's end, before the stop: the next bottle passes beside the held one
    lifting = tf > plan.t_lift + 1e-9
    np.testing.assert_allclose(tcp[~lifting][:, 1], BELT_Y, atol=1e-6)
    assert FCFG.lift_aside >= 2 * 0.02 + 2 * 0.02, "two body radii and two lateral jitters (the bottle's 0.02 m each)"
    assert np.all(np.diff(tcp[:, 1]) <= 1e-9)
    stopping = tf >= plan.t_lift + FCFG.lift_time - 1e-9
    np.testing.assert_allclose(tcp[stopping][:, 1], BELT_Y - FCFG.lift_aside, atol=1e-6)
    assert plan.follow_length == pytest.approx(tcp[-1][0] - tcp[0][0], abs=1e-6)


def test_intercept_starts_the_earliest_the_approach_allows_and_grasps_before_match(planner):
    x0, speed = -0.40, 0.30
    plan, lip_w, v_w, _ = follow(planner, x0, speed)
    start = to_plan(lip_w + v_w * (plan.t_follow_start - NOW) - [0, 0, CFG.grasp_depth - FCFG.approach_height])
    D = follow_mod._start_moving(planner, start, T_BASE_W[:3, :3] @ v_w, CFG.home_joints)[3]  # time-optimal
    slack = plan.t_follow_start - NOW - D
    assert FCFG.start_margin <= slack < FCFG.start_margin + START_TOLERANCE + 1e-9
    # the bottle travels less before the grasp than when the arm stops and ramps up (match mode)
    slow, *_ = follow(planner, x0, speed, cfg=MATCH)
    assert plan.t_grasp < slow.t_grasp - 0.2


def test_an_intercepting_approach_that_swings_is_refused(planner, monkeypatch):
    x0, speed = -0.20, 0.30  # the path's middle downstream of the base: no later start is tried
    follow(planner, x0, speed)
    monkeypatch.setattr(follow_mod, "APPROACH_DIP", -0.01)  # the TCP would have to stay 10 mm above its end
    with pytest.raises(PlanningError, match=r"approach.*below the start point"):
        follow(planner, x0, speed)
    monkeypatch.undo()
    monkeypatch.setattr(follow_mod, "LIP_CLEARANCE", 0.0425)  # no corridor between the open fingers left
    with pytest.raises(PlanningError, match=r"approach.*finger would hit a lip"):
        follow(planner, x0, speed)


def test_an_approach_ruckig_cannot_end_at_the_start_time_makes_the_start_later(planner, monkeypatch):
    real, asked = follow_mod._calculate, []

    def blocked(inp, dofs):  # as if Ruckig had no profile of [T, T + 0.1) s: it returns a longer one
        if inp.minimum_duration is not None and not asked:
            asked.append(inp.minimum_duration)
            inp.minimum_duration += 0.1
        return real(inp, dofs)

    monkeypatch.setattr(follow_mod, "_calculate", blocked)
    plan, lip_w, v_w, _ = follow(planner, -0.40, 0.30)
    assert asked and plan.approach_duration >= asked[0] + 0.1 - 1e-9
    assert plan.t_follow_start - NOW == pytest.approx(plan.approach_duration, abs=1e-9)
    tr = plan.trajectory
    k = int(np.argmin(np.abs(tr.t - plan.approach_duration)))
    start = lip_w + v_w * (plan.t_follow_start - NOW) - [0, 0, CFG.grasp_depth - FCFG.approach_height]
    np.testing.assert_allclose(tcp_world(planner, tr.q[k])[0], start, atol=1e-6)
    assert np.linalg.norm(tcp_velocity(planner, tr.q[k], tr.qd[k]) - v_w) < 0.02 * 0.30


@pytest.mark.parametrize("cfg", [FCFG, MATCH], ids=["intercept", "match"])
def test_the_arm_controller_s_interpolation_keeps_the_grasp_between_the_samples(planner, cfg):
    from ur5e_pybullet.trajectory import PiecewiseTrajectory, Waypoint

    plan, lip_w, v_w, _ = follow(planner, -0.5, 0.30, cfg=cfg)
    tr = plan.trajectory
    pts = [Waypoint(t, q, qd, qdd) for t, q, qd, qdd in zip(tr.t, tr.q, tr.qd, tr.qdd)]
    pw = PiecewiseTrajectory.from_waypoints(pts, tr.q[0], tr.qd[0])
    for t in np.linspace(plan.t_grasp, plan.t_lift, 97):
        p = tcp_world(planner, pw.sample(t - NOW)[0])[0]
        want = lip_w + v_w * (t - NOW) - [0, 0, CFG.grasp_depth]
        assert np.linalg.norm(p - want) < 1e-3
    qd = np.array([pw.sample(t)[1] for t in np.linspace(0, tr.duration, 20 * len(tr.t))])
    assert np.all(np.abs(qd) <= planner.limits.velocity * 1.02)
    # from the follow's start (intercept: the end of the moving approach) above the bottle, and
    # never lower than the start before it
    z0 = LIP_Z - CFG.grasp_depth + cfg.approach_height
    for t in np.linspace(NOW, plan.t_matched, 200):
        assert tcp_world(planner, pw.sample(t - NOW)[0])[0][2] >= z0 - APPROACH_DIP
    for t in np.linspace(plan.t_matched, plan.t_grasp, 50):
        p = tcp_world(planner, pw.sample(t - NOW)[0])[0]
        assert np.linalg.norm((p - (lip_w + v_w * (t - NOW)))[:2]) < 1e-3


def test_match_mode_starts_the_earliest_the_approach_allows(planner):
    plan, *_ = follow(planner, -0.6, 0.30, cfg=MATCH)
    dwell = plan.t_follow_start - NOW - plan.approach_duration
    assert MATCH.start_margin <= dwell < MATCH.start_margin + START_TOLERANCE + 1e-9


def test_the_vertical_part_of_the_velocity_is_ignored(planner):
    lip, v = to_plan([-0.6, BELT_Y, LIP_Z]), T_BASE_W[:3, :3] @ np.array([0.3, 0.0, 0.0])
    a = plan_follow(planner, CFG.home_joints, lip, NOW, v, NOW, CLOSING, FCFG)
    b = plan_follow(planner, CFG.home_joints, lip, NOW, v + planner.up * 0.05, NOW, CLOSING, FCFG)
    np.testing.assert_allclose(a.trajectory.q, b.trajectory.q, atol=1e-12)
    np.testing.assert_allclose(b.velocity, v, atol=1e-12)


def test_a_follow_ends_where_the_lift_after_it_fits(planner, monkeypatch):
    """At 0.5 m/s a bottle at -0.58 m is followed to world x = 0.67, where straight up leaves the
    reach: the lift after it goes up and LIFT_RETREAT towards the base instead (away from the
    bottles coming; going home directly from low down swept the held bottle through them). A
    follow whose end admits no lift at all is refused, naming it."""
    from ur5e_motion.planner import LIFT_RETREAT
    plan, *_ = follow(planner, -0.58, 0.50)
    q = plan.trajectory.q[-1]
    lift = planner.plan_lift(q, CFG.gripper_open_gap)
    a, b = tcp_world(planner, q)[0], tcp_world(planner, lift.final)[0]
    assert b[2] - a[2] == pytest.approx(CFG.lift_height, abs=1e-6)
    assert a[1] - b[1] == pytest.approx(LIP_RETREAT_Y(LIFT_RETREAT, a), abs=2e-3), "towards the base"
    with pytest.raises(PlanningError):
        planner.line(q, planner.kin.fk(q)[:3, 3] + planner.up * CFG.lift_height, "lift", CFG.gripper_open_gap)
    monkeypatch.setattr(planner, "plan_lift", lambda *a, **k: (_ for _ in ()).throw(PlanningError("no line")))
    with pytest.raises(PlanningError, match="the lift from its end does not fit"):
        follow(planner, -0.80, 0.50)


def LIP_RETREAT_Y(d, p_world):
    """The world y a horizontal retreat of d m towards the base (at world x, y = 0) takes off."""
    base = to_world(np.zeros(3))
    g = (p_world - base)[:2]
    return d * g[1] / np.linalg.norm(g)


def test_a_bottle_out_of_reach_is_refused_with_the_reason(planner):
    with pytest.raises(PlanningError, match="out of reach"):   # a belt 1.5 m to the side
        plan_follow(planner, CFG.home_joints, to_plan([-0.3, 1.5, LIP_Z]), NOW,
                    T_BASE_W[:3, :3] @ [0.3, 0, 0], NOW, CLOSING, FCFG)
    with pytest.raises(PlanningError, match=r"follow \((hold|lift|stop)"):  # already past the arm: it would run away
        follow(planner, 0.1, 0.30)


def test_a_standing_bottle_bad_inputs_and_a_late_grasp_are_refused(planner):
    lip, v = to_plan([-0.5, BELT_Y, LIP_Z]), T_BASE_W[:3, :3] @ np.array([0.3, 0.0, 0.0])
    args = dict(planner=planner, q_now=CFG.home_joints, lip=lip, lip_time=NOW, velocity=v, now=NOW,
                closing_time=CLOSING, cfg=FCFG)
    for bad, match in [(dict(velocity=np.zeros(3)), "moving bottle"),
                       (dict(velocity=planner.up * 0.3), "moving bottle"),
                       (dict(lip=[np.nan, 0, 0]), "lip must be finite"),
                       (dict(velocity=[0.3, np.inf, 0]), "velocity must be finite"),
                       (dict(now=np.nan), "now must be finite"),
                       (dict(lip_time=np.inf), "lip_time must be finite"),
                       (dict(q_now=CFG.home_joints[:5]), "q_now must have shape"),
                       (dict(closing_time=-1.0), "closing_time"),
                       (dict(max_duration=0.5), "max_duration")]:
        with pytest.raises(PlanningError, match=match):
            plan_follow(**{**args, **bad})
    ok = plan_follow(**args, max_duration=5.0)
    assert ok.t_grasp - NOW < 5.0
    with pytest.raises(PlanningError, match="max_duration"):
        plan_follow(**args, max_duration=ok.t_grasp - NOW - 0.05)


def test_the_close_is_timed_from_the_approach_gap_so_the_pads_touch_just_after_the_grasp_pose():
    cfg = FollowConfig(approach_gap=0.05, contact_delay=0.05)
    # 0.085 m in 0.85 s: 0.1 m/s; from 50 mm to a 20 mm lip 0.3 s, sent 0.25 s before the grasp pose
    contact, send = cfg.close_timing(0.85, 0.085, 0.020)
    assert contact == pytest.approx(0.05) and send == pytest.approx(-0.25)
    # fully open (the first design): sent at the grasp pose, the pads on the lip 0.65 s later
    contact, send = FollowConfig(approach_gap=None).close_timing(0.85, 0.085, 0.020)
    assert contact == pytest.approx(0.65) and send == 0.0
    # a gap wider than the stroke is the stroke
    assert FollowConfig(approach_gap=0.2).close_timing(0.85, 0.085, 0.020) == pytest.approx((0.05, 0.05 - 0.65))
    with pytest.raises(MotionError, match="approach_gap"):
        FollowConfig(approach_gap=0.03)   # no room for a lip and its clearance between the pads
    with pytest.raises(MotionError, match="negative"):
        FollowConfig(contact_delay=-0.1)
    with pytest.raises(MotionError, match="lip_diameter"):
        cfg.close_timing(0.85, 0.085, 0.1)


def test_the_pads_corridor_of_the_approach_is_that_of_the_approach_gap(planner, monkeypatch):
    x0, speed = -0.20, 0.30
    wide, narrow = dataclasses.replace(FCFG, approach_gap=None), dataclasses.replace(FCFG, approach_gap=0.05)
    follow(planner, x0, speed, cfg=narrow)
    monkeypatch.setattr(follow_mod, "LIP_CLEARANCE", 0.03)  # 12.5 mm of corridor fully open, none at 50 mm
    follow(planner, x0, speed, cfg=wide)
    with pytest.raises(PlanningError, match=r"approach.*finger would hit a lip"):
        follow(planner, x0, speed, cfg=narrow)


def test_the_grasp_is_at_the_asked_time_when_the_arm_can_be_there_by_then(planner):
    x0, speed = -0.40, 0.30
    earliest, *_ = follow(planner, x0, speed)
    later, lip_w, v_w, _ = follow(planner, x0, speed, grasp_time=earliest.t_grasp + 0.3)
    assert later.t_grasp == pytest.approx(earliest.t_grasp + 0.3, abs=1e-9)
    # still over the bottle at the grasp, the approach stretched to the later start
    np.testing.assert_allclose(tcp_world(planner, later.grasp_q)[0],
                               lip_w + v_w * (later.t_grasp - NOW) - [0, 0, CFG.grasp_depth], atol=1e-6)
    assert later.approach_duration > earliest.approach_duration + 0.25
    too_soon, *_ = follow(planner, x0, speed, grasp_time=NOW + 0.1)
    assert too_soon.t_grasp == pytest.approx(earliest.t_grasp, abs=1e-9)


def test_a_follow_replanned_from_the_moving_arm_takes_over_where_it_is(planner):
    """A correction in flight: 0.3 s into the approach the bottle is found 4 mm further across
    the belt; the plan from the arm's state there (moving) starts exactly at that state, grasps
    at the same time and over the corrected lip."""
    x0, speed = -0.70, 0.50  # the tests' hold is the full closing time: a long follow, planned early
    first, lip_w, v_w, _ = follow(planner, x0, speed)
    tr = first.trajectory
    k = int(np.argmin(np.abs(tr.t - 0.3)))
    q, qd, qdd, t_now = tr.q[k], tr.qd[k], tr.qdd[k], NOW + tr.t[k]
    assert np.abs(qd).max() > 0.1, "the arm is moving there"
    corrected = lip_w + np.array([0.0, 0.004, 0.0])
    again = plan_follow(planner, q, to_plan(corrected), NOW, T_BASE_W[:3, :3] @ v_w, t_now, CLOSING, FCFG,
                        grasp_time=first.t_grasp, qd_now=qd, qdd_now=qdd)
    t2 = again.trajectory
    np.testing.assert_allclose(t2.q[0], q, atol=1e-9)
    np.testing.assert_allclose(t2.qd[0], qd, atol=1e-6)
    np.testing.assert_allclose(t2.qdd[0], qdd, atol=1e-6)
    # the arm was on a time-optimal approach plus start_margin, and the new plan keeps its own
    # start_margin of slack: the grasp may come up to that much later
    assert first.t_grasp - 1e-9 <= again.t_grasp <= first.t_grasp + FCFG.start_margin + START_TOLERANCE
    # without that slack, and without a correction, it is the plan the arm was on
    same = plan_follow(planner, q, to_plan(lip_w), NOW, T_BASE_W[:3, :3] @ v_w, t_now, CLOSING,
                       dataclasses.replace(FCFG, start_margin=0.0), grasp_time=first.t_grasp, qd_now=qd, qdd_now=qdd)
    assert same.t_grasp == pytest.approx(first.t_grasp, abs=1e-9), "no correction: the plan it was on"
    np.testing.assert_allclose(same.grasp_q, first.grasp_q, atol=1e-6)
    np.testing.assert_allclose(tcp_world(planner, again.grasp_q)[0],
                               corrected + v_w * (again.t_grasp - NOW) - [0, 0, CFG.grasp_depth], atol=1e-6)
    lim = planner.limits
    assert np.all(np.abs(t2.qd) <= lim.velocity + 1e-9)
    assert np.all(np.abs(t2.qdd) <= lim.acceleration * ACCELERATION_TOLERANCE + 1e-6)
    # from rest it is the plan it was; match mode does not take over from a moving arm
    with pytest.raises(PlanningError, match="match mode plans from rest"):
        plan_follow(planner, q, to_plan(corrected), NOW, T_BASE_W[:3, :3] @ v_w, t_now, CLOSING, MATCH, qd_now=qd)
