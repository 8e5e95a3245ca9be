"""The controller's ROS-free core: perception from pixels, the pick goal and its timing, the auto
choice. A synthetic belt seen through the camera model (no simulator)."""
import math

import numpy as np
import pytest

from ur5e_controller.controller import NoGoal, Perception, PickPlanner, at_pose, auto_goal, choose_auto
from ur5e_controller.tracking import CameraModel
from ur5e_controller.tracking import config as tcfg
from ur5e_motion.config import MotionConfig, PlanningLimits, default_paths
from ur5e_motion.kinematics import T_BASE_LINK_BASE, UR5eKinematics
from ur5e_motion.planner import MotionPlanner
from ur5e_station_tools.evaluation.synthetic import Scene, look_down_pose, pixel_frames

P = default_paths()
MCFG = MotionConfig.from_yaml(P["motion"], P["gripper"])
T_W_BASE = np.eye(4)
T_W_BASE[2, 3] = 0.65
T_W_BASE = T_W_BASE @ T_BASE_LINK_BASE
CLOSING = 0.85
LIP_Z = 0.25          # the lip plane in base (tracking.yaml's heights scheme)
SPEED = 0.10
FPS = 15.0


def camera():
    K = [554.0, 0, 319.5, 0, 554.0, 239.5, 0, 0, 1]
    return CameraModel.from_camera_info(640, 480, K, [-0.1, 0.02, 0, 0, 0])


@pytest.fixture(scope="module")
def planner():
    kin = UR5eKinematics.from_yaml(P["kinematics"], tool=MCFG.tool_transform())
    return MotionPlanner(kin, PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"]), MCFG, T_W_BASE, None)


@pytest.fixture(scope="module")
def on_arrival(planner):
    """The planner with the original's rule, grasp.close_overlap 0: the close starts on arrival."""
    import dataclasses
    return MotionPlanner(planner.kin, planner.limits, dataclasses.replace(MCFG, close_overlap=0.0), T_W_BASE, None)


@pytest.fixture(scope="module")
def seen():
    """Perception after 3 s of a belt at 0.10 m/s (base +x, y = -0.5) seen from above."""
    scene = Scene(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, 3.0, noise_px=0.3, seed=4):
        per.update(t, px, T)
    return scene, per, 3.0 - 1.0 / FPS


def truth_of(scene, per, track, t):
    """The scene bottle nearest the track's last position, where it is at t."""
    ids, pts = scene.positions(track.last_seen)
    j = int(np.argmin(np.linalg.norm(pts - track.position, axis=1)))
    ids_t, pts_t = scene.positions(t)
    return pts_t[list(ids_t).index(ids[j])]


def test_perception_tracks_the_belt_and_measures_its_speed(seen):
    scene, per, now = seen
    assert len(per.confirmed()) >= 5, "the bottles in view are tracked"
    assert per.belt is not None and per.belt.valid, per.belt
    assert per.belt.speed == pytest.approx(SPEED, rel=0.02)


def test_pick_goal_times_the_close_for_the_gripper_and_predicts_the_lip(seen, on_arrival):
    scene, per, now = seen
    # the original's rule (grasp.close_overlap 0: none of the close is spent on the descent's end)
    picker = PickPlanner(on_arrival, CLOSING, margin=0.35)
    q = MCFG.home_joints
    tracks = [t for t in per.confirmed() if picker.reachable(per.predict(t, now + 2.5).position, q)]
    assert tracks, "some bottle is reachable"
    t = tracks[0]
    g = picker.goal(per, t, now, q)
    # the horizon is the planner's own estimate: plan + margin + the close's lead to contact
    assert picker.close_overlap == 0.0
    assert g.horizon == pytest.approx(g.planned_duration + 0.35 + picker.close_lead, abs=0.05)
    assert g.arrival == pytest.approx(now + g.horizon)
    # the movement server's rule: the close starts (close_gripper_time - closing) after the arm is there
    assert g.close_gripper_time - CLOSING >= now + g.planned_duration - 1e-6
    assert g.max_duration >= g.planned_duration
    # contact-centred: the pads (85 mm stroke) touch the 20 mm lip at the predicted arrival
    t_contact = (g.close_gripper_time - CLOSING) + CLOSING * (0.085 - 0.020) / 0.085
    assert t_contact == pytest.approx(g.arrival, abs=1e-9)
    true = truth_of(scene, per, t, g.arrival)
    assert np.linalg.norm(g.lip[:2] - true[:2]) < 0.004, (g.lip, true)


def test_fixed_horizon_too_short_for_the_motion_is_a_timing_nogoal(seen, planner):
    scene, per, now = seen
    picker = PickPlanner(planner, CLOSING, fixed_horizon=0.3)
    t = per.confirmed()[0]
    with pytest.raises(NoGoal) as e:
        picker.goal(per, t, now, MCFG.home_joints)
    assert e.value.cause in ("timing", "reach")


def test_a_bottle_beyond_reach_is_a_reach_nogoal(seen, planner):
    scene, per, now = seen
    picker = PickPlanner(planner, CLOSING)
    assert not picker.reachable(np.array([1.5, -0.5, LIP_Z]), MCFG.home_joints)
    far = max(per.confirmed(), key=lambda t: t.position[0])
    with pytest.raises(NoGoal) as e:
        picker.goal(per, far, now + 12.0, MCFG.home_joints)  # 1.2 m further along: out of reach
    assert e.value.cause in ("reach", "prediction")


def test_choose_auto_picks_reachable_unattempted_tracks(seen, planner):
    scene, per, now = seen
    picker = PickPlanner(planner, CLOSING)
    rng = np.random.default_rng(0)
    chosen = set()
    for _ in range(30):
        t = choose_auto(per, picker, now, MCFG.home_joints, rng, done=set())
        assert t is not None
        assert picker.reachable(per.predict(t, now + picker.expected_horizon).position, MCFG.home_joints)
        chosen.add(t.id)
    assert len(chosen) >= 2, "the choice is random among the candidates"
    all_ids = {t.id for t in per.confirmed()}
    passed = {}
    assert choose_auto(per, picker, now, MCFG.home_joints, rng, done=all_ids, passed=passed) is None
    assert passed == {"attempted": len(all_ids)}, "the log says why nothing was chosen"


def test_at_pose_tolerances():
    T = look_down_pose(0.1, -0.5, 0.55)
    assert at_pose(T, T)
    U = T.copy()
    U[0, 3] += 0.004
    assert at_pose(U, T)
    U[0, 3] += 0.002
    assert not at_pose(U, T)
    a = math.radians(1.5)
    R = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    V = T.copy()
    V[:3, :3] = T[:3, :3] @ R
    assert not at_pose(V, T)


def test_follow_goal_predicts_the_lip_and_its_velocity_at_the_follow_plans_grasp_time(seen, planner):
    from ur5e_motion.follow import FollowConfig, plan_follow

    scene, per, now = seen
    cfg = FollowConfig()
    picker = PickPlanner(planner, CLOSING, margin=0.1, strategy="follow", follow_cfg=cfg)
    q = MCFG.home_joints
    goals = []
    for t in sorted(per.confirmed(), key=lambda t: t.position[0]):
        try:
            goals.append((t, picker.goal(per, t, now, q)))
        except NoGoal:
            continue
    assert goals, "some bottle can be followed"
    t, g = goals[0]
    assert g.strategy == "follow" and g.close_gripper_time == 0.0
    assert np.allclose(g.velocity[:2], [SPEED, 0.0], atol=0.003), g.velocity   # base +x at the belt's speed
    true = truth_of(scene, per, t, g.arrival)
    assert np.linalg.norm(g.lip[:2] - true[:2]) < 0.004, (g.lip, true)
    # the same plan from the goal's own data grasps at the goal's time (what the movement server does)
    contact, _ = cfg.close_timing(CLOSING, picker.stroke, picker.lip_d)  # as the movement server times it
    plan = plan_follow(planner, q, g.lip, g.arrival, g.velocity, now + 0.1, contact, cfg)
    assert plan.t_grasp == pytest.approx(g.arrival, abs=0.03)
    assert g.horizon == pytest.approx(g.arrival - now)
    with pytest.raises(ValueError, match="strategy"):
        PickPlanner(planner, CLOSING, strategy="teleport")


def test_the_settled_belt_estimate_stands_in_while_the_camera_is_away():
    """After 3 s of frames the belt estimate is settled; the camera then looks elsewhere for 3 s
    (a pick) and comes back: the first frames' own estimate rests on a fraction of a second of
    history, so the settled one is used once the fresh one agrees with it (a fifth of a second),
    and picking goes on."""
    scene = Scene(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    assert not per.ready
    frames = list(pixel_frames(scene, cam, T, FPS, 8.0, noise_px=0.3, seed=4))
    for t, px, _lab, _n in frames:
        if t < 0.5:
            per.update(t, px, T)
            assert not per.ready, "a belt estimate from half a second of tracks is not trusted"
        elif t < 3.0 or t >= 6.0:
            per.update(t, px, T)
        if t >= 3.0 and per.belt is not None and per.belt.stamp < 3.0:
            held = per.belt
        if 6.0 <= t < 6.1:  # the first frames back: nothing fresh to check the held estimate against
            assert not per.ready, "the held estimate is not picked with before the camera confirms it"
        if 6.25 <= t < 6.5:  # just back: fresh tracks only, their own estimate valid but short
            assert per.ready and per.belt.stamp < 3.0, "the settled estimate stands in"
    assert per.ready and per.belt.stamp > 7.8, "a fresh estimate takes over once it has settled"
    assert held.speed == pytest.approx(SPEED, rel=0.02)


def test_a_belt_that_changed_speed_while_the_camera_was_away_is_not_taken_for_the_old_one():
    """As above, but the belt went from 0.10 to 0.13 m/s while the camera looked elsewhere: the
    first fresh estimate disagrees with the held one, which is dropped; picking waits until the
    fresh one has settled, at the new speed (the held one would put a 2 s prediction 6 cm off)."""
    import dataclasses

    @dataclasses.dataclass
    class Changing(Scene):
        t_change: float = 4.0
        speed2: float = 0.13

        def travel(self, t):
            return self.speed * min(t, self.t_change) + self.speed2 * max(0.0, t - self.t_change)

    scene = Changing(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    back_ready = []
    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, 9.0, noise_px=0.3, seed=4):
        if t < 3.0 or t >= 6.0:
            per.update(t, px, T)
        if t < 3.0 and per.ready:
            assert per.belt.speed == pytest.approx(SPEED, rel=0.03)
        if t >= 6.0:
            back_ready.append((t, per.ready, per.belt.speed if per.ready else None))
    assert per.belt_changes == 1
    used = [(t, v) for t, ok, v in back_ready if ok]
    assert used and all(v == pytest.approx(0.13, rel=0.03) for _t, v in used), \
        f"picking must not use the old speed after the change: {used[:5]}"
    assert used[0][0] < 7.5, "a fresh estimate settles again within about a second and a half"


def test_at_a_fast_belt_the_estimate_settles_on_distance_and_again_after_every_gap():
    """At 0.5 m/s a lip crosses the view in about 0.7 s, less than settled_span (1 s) of track
    history ever: the estimate is trusted once the lips moved settled_travel (0.10 m) in it.
    After a 6 s gap every track is new (the held estimate cannot be confirmed by tracks seen
    again), and the fresh estimate, settled at once, must count as checked (it stayed unchecked
    for ever, and nothing was picked after the first pick)."""
    speed = 0.5
    scene = Scene(speed=speed, spacing=0.10, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-4.0, s_end=6.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    ready_at = []
    for t, px, _lab, _n in pixel_frames(scene, cam, T, 30.0, 10.0, noise_px=0.3, seed=4):
        if t < 3.0 or t >= 9.0:
            per.update(t, px, T)
            ready_at.append((t, per.ready))
    assert per.belt.span < per.settled_span, "the test needs tracks shorter than settled_span"
    first = next(t for t, ok in ready_at if ok)
    assert first < 0.6, f"ready only at {first:.2f} s"
    assert all(ok for t, ok in ready_at if 1.0 <= t < 3.0)
    back = [(t, ok) for t, ok in ready_at if t >= 9.0]
    assert any(ok for _t, ok in back), "never ready again after the gap"
    t_back = next(t for t, ok in back if ok)
    assert t_back < 9.6, f"ready again only at {t_back:.2f} s"
    assert all(ok for t, ok in back if t >= t_back), "ready flickers after the gap"
    assert per.belt.speed == pytest.approx(speed, rel=0.02)


def test_brief_looks_that_agree_keep_the_settled_estimate_for_a_station_picking_at_its_pace():
    """A station that picks as fast as it can: 3 s of frames at first, then looks of 0.6 s at the
    observation pose between 4.5 s away (picks), for 45 s. No look lasts the settled_span (1 s) a
    fresh estimate needs at 0.10 m/s; each agrees with the settled one, which it renews, so every
    look is ready within 0.45 s of coming back (without renewal the held estimate ran out after
    hold_time, 10 s, and from then on no look was ever ready). Past renew_for the held one is
    not renewed: hold_time after its last renewal a look has to wait for a settled fresh
    estimate of its own."""
    scene = Scene(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-6.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base", renew_for=30.0)
    looks = [(3.0 + 4.5 + k * 5.1, 3.0 + 4.5 + k * 5.1 + 0.6) for k in range(11)]  # the last starts at 58.5 s
    ready_after = {}
    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, looks[-1][1], noise_px=0.3, seed=4):
        look = next((i for i, (a, b) in enumerate(looks) if a <= t < b), None)
        if t < 3.0 or look is not None:
            per.update(t, px, T)
            if look is not None and per.ready and look not in ready_after:
                ready_after[look] = t - looks[look][0]
    renewable = [i for i, (a, _b) in enumerate(looks) if a - 3.0 <= per.renew_for]
    assert all(i in ready_after and ready_after[i] < 0.45 for i in renewable), \
        f"looks within renew_for not ready at once: {ready_after}"
    assert per.belt_changes == 0
    # the last renewal (within renew_for) then stands in for hold_time more
    late = [i for i, (a, _b) in enumerate(looks) if a - 3.0 > per.renew_for + per.hold_time]
    assert late and all(i not in ready_after for i in late), \
        f"past renew_for a 0.6 s look has no settled estimate: {ready_after}"


def test_after_a_short_gap_the_tracks_seen_again_confirm_the_held_estimate():
    """A 1 s gap (a camera dropout at home): the confirmed tracks are seen again where the held
    belt estimate carried them, so picking goes on from the first frame back."""
    scene = Scene(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, 4.2, noise_px=0.3, seed=4):
        if t < 3.0 or t >= 4.0:
            per.update(t, px, T)
            if t >= 4.0:
                assert per.ready, f"not ready at {t:.3f} s, 1 s after the gap"


def test_nothing_is_planned_from_tracks_older_than_the_newest_frames(seen, planner):
    """Back from a pick the tracks and the belt estimate are those of before it until frames at
    the observation pose come in: no goal from them (the belt may have changed meanwhile)."""
    scene, per, now = seen
    picker = PickPlanner(planner, CLOSING)
    q = MCFG.home_joints
    assert per.fresh(now) and choose_auto(per, picker, now, q, np.random.default_rng(0), set()) is not None
    later = now + 3.0
    assert not per.fresh(later)
    assert choose_auto(per, picker, later, q, np.random.default_rng(0), set()) is None
    with pytest.raises(NoGoal) as e:
        picker.goal(per, per.confirmed()[0], later, q)
    assert e.value.cause == "prediction" and "no camera frame" in str(e.value)


def test_auto_goal_passes_over_candidates_whose_goal_cannot_be_made(seen, planner):
    scene, per, now = seen
    picker = PickPlanner(planner, CLOSING)
    rng = np.random.default_rng(1)
    t, g = auto_goal(per, picker, now, MCFG.home_joints, rng, done=set())
    assert g.track_id == t.id and g.arrival > now
    # a fixed horizon too short for any motion: every candidate's goal fails, none is attempted
    short = PickPlanner(planner, CLOSING, fixed_horizon=0.3)
    assert auto_goal(per, short, now, MCFG.home_joints, rng, done=set()) is None
    refused = {}
    assert auto_goal(per, short, now, MCFG.home_joints, rng, done=set(), refused=refused) is None
    assert refused and all("horizon" in r or "motion" in r or "time" in r for r in refused.values()), refused


def test_perception_says_which_confirmed_tracks_passed():
    """Bottles leave the view downstream; their tracks are dropped (after keep_out_of_view) and
    Perception.gone names each confirmed one exactly once."""
    scene = Scene(speed=0.3, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-0.6, s_end=0.6, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    gone, seen_ids = [], set()
    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, 20.0, noise_px=0.3, seed=4):
        per.update(t, px, T)
        seen_ids |= {tr.id for tr in per.confirmed()}
        gone += [tr.id for tr in per.gone]
        assert not {tr.id for tr in per.gone} & {tr.id for tr in per.confirmed()}
    assert len(gone) == len(set(gone)), "a track passed twice"
    assert len(gone) >= 5 and set(gone) <= seen_ids


def test_back_from_a_pick_only_bottles_seen_again_are_chosen(planner):
    """After the arm's absence (a pick) a track the camera has not seen again, or seen only once
    or twice, is not chosen: the pick may have pushed that bottle (its new detections start a new
    track while the old one coasts on where it was). Here one bottle is hidden after the gap: its
    track is never chosen; the others are once they have three detections since the camera came
    back; min_fresh_hits=0 turns the check off and the coasting track is a candidate."""
    scene = Scene(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    picker = PickPlanner(planner, CLOSING)
    q = MCFG.home_joints
    frames = pixel_frames(scene, cam, T, FPS, 7.0, noise_px=0.3, seed=4)
    before = [f for f in frames if f[0] < 3.0]
    after = [f for f in frames if f[0] >= 5.0][:15]     # 2 s away picking

    def run(hidden=None, **kw):
        per = Perception(cam, tcfg.load(), "base")
        for t, px, _lab, _n in before:
            per.update(t, px, T)
        out = []
        for t, px, lab, _n in after:
            per.update(t, px[lab != hidden], T)
            out.append({getattr(choose_auto(per, picker, t, q, np.random.default_rng(s), set(), **kw), "id", None)
                        for s in range(60)} - {None})
        return per, out

    # which bottle to hide: a candidate on the first frames back when the check is off
    per, off = run(min_fresh_hits=0)
    assert off[0], "with the check off the tracks from before the pick are candidates at once"
    hidden_track = min(off[0])
    tr = per.track(hidden_track)
    ids, pts = scene.positions(tr.last_seen)
    hidden = int(ids[int(np.argmin(np.linalg.norm(pts - tr.position, axis=1)))])

    per, on = run(hidden)
    assert on[0] == set() and on[1] == set(), f"chosen on too few fresh detections: {on[:2]}"
    assert set().union(*on[2:]), "nothing chosen though the bottles are seen again"
    assert all(hidden_track not in c for c in on), "the track not seen since the pick was chosen"
    assert per.track(hidden_track) is not None and per.fresh_hits(per.track(hidden_track)) == 0, \
        "the hidden bottle's track is still there, coasting"
    per, off = run(hidden, min_fresh_hits=0)
    assert any(hidden_track in c for c in off), "with the check off the coasting track is a candidate"


def test_a_follow_is_corrected_once_from_the_frames_taken_on_the_way_to_the_bottle():
    from ur5e_controller.controller import FollowCorrection, PickGoal

    v = np.array([0.5, 0.0, 0.0])
    goal = PickGoal(7, np.array([0.10, -0.50, LIP_Z]), 10.0, 1.2, 1.0, 1.7, 0.0, "motion", "follow", v)
    c = FollowCorrection(goal, gate=0.012, frames=2, min_offset=0.0015, lead=0.45)
    lip_at = lambda t, off: goal.lip + v * (t - goal.arrival) + off  # noqa: E731
    off = np.array([0.001, 0.004, 0.0])   # the bottle is 4 mm further across than the goal said
    other = lambda t: lip_at(t, np.array([0.10, 0.0, 0.0]))  # noqa: E731  its neighbour, 10 cm on
    assert c.observe(9.0, np.array([other(9.0)])) is None and not c.offsets, "a lip outside the gate is not it"
    assert c.observe(9.0, np.array([lip_at(9.0, off), other(9.0)])) is None, "one frame is not enough"
    lip = c.observe(9.05, np.array([other(9.05), lip_at(9.05, off + [0.0005, -0.0005, 0.0])]))
    assert lip is not None and c.done
    np.testing.assert_allclose(lip[:2], goal.lip[:2] + off[:2] + [0.00025, -0.00025], atol=1e-9)
    assert lip[2] == goal.lip[2]
    assert c.observe(9.1, np.array([lip_at(9.1, off)])) is None, "once per pick"
    late = FollowCorrection(goal)
    assert late.observe(9.6, np.array([lip_at(9.6, off)])) is None and not late.offsets, "too near the grasp"
    small = FollowCorrection(goal)
    for t in (9.0, 9.05):
        out = small.observe(t, np.array([lip_at(t, [0.0005, 0.0, 0.0]), [np.nan] * 3]))
    assert out is None and small.done and small.correction is None, "under min_offset: no correction"
    with pytest.raises(ValueError, match="velocity"):
        FollowCorrection(PickGoal(1, goal.lip, 10.0, 1.0, 1.0, 1.5, 12.0, "motion"))


def test_each_passed_bottle_gets_the_reason_that_stopped_it(seen, planner):
    """The pick log's reasons (issue 24): a bottle out of reach in time, no settled belt estimate
    and too few fresh detections each produce their own reason, not 'not chosen'."""
    from ur5e_controller.adapt import PassLedger

    scene, per, now = seen
    picker = PickPlanner(planner, CLOSING)
    q = MCFG.home_joints
    ids = {t.id for t in per.confirmed() if t.hits >= 6 and t.last_seen == per.last_stamp}
    assert len(ids) >= 3
    # out of reach in time: where the pick would be (12 s on, 1.2 m downstream) no bottle is reachable
    led = PassLedger()
    assert choose_auto(per, picker, now, q, np.random.default_rng(0), set(), lookahead=12.0, ledger=led) is None
    reasons = {tid: led.passed(tid, 0.0, 1.0) for tid in ids}
    assert {r.key for r in reasons.values()} == {"reach"}, reasons
    assert all("belt 0.10" in r.text for r in reasons.values()), reasons
    # several reachable: the others are 'not chosen among N reachable'
    led = PassLedger()
    t = choose_auto(per, picker, now, q, np.random.default_rng(0), set(), ledger=led)
    assert t is not None
    others = [tid for tid in ids if tid != t.id]
    keys = {led.passed(tid, 0.0, 1.0).key for tid in others}
    assert "not_chosen" in keys, keys
    # no settled estimate: two frames of a fresh perception
    fresh = Perception(camera(), tcfg.load(), "base")
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    for tt, px, _lab, _n in pixel_frames(scene, camera(), T, FPS, 0.3, noise_px=0.3, seed=4):
        fresh.update(tt, px, T)
    assert not fresh.ready and fresh.confirmed()
    led = PassLedger()
    assert choose_auto(fresh, picker, 0.3, q, np.random.default_rng(0), set(), ledger=led) is None
    assert {led.passed(tr.id, 0.0, 0.3).key for tr in fresh.confirmed()} == {"settling"}
    # the belt settled, but not yet its shape (prediction auto, no fit that tells a curve from a line)
    from ur5e_controller.tracking.prediction import AutoPredictor

    kept, per.predictor = per.predictor, AutoPredictor()
    try:
        led = PassLedger()
        assert per.ready and choose_auto(per, picker, now, q, np.random.default_rng(0), set(), ledger=led) is None
        assert {led.passed(tid, 0.0, 1.0).key for tid in ids} == {"shape"}
    finally:
        per.predictor = kept
    # too few fresh detections: the first frame after a 2 s gap (the arm away picking)
    gap = Perception(camera(), tcfg.load(), "base")
    frs = pixel_frames(scene, camera(), T, FPS, 6.0, noise_px=0.3, seed=4)
    for tt, px, _lab, _n in [f for f in frs if f[0] < 3.0]:
        gap.update(tt, px, T)
    back = [f for f in frs if f[0] >= 5.0][0]
    gap.update(back[0], back[1], T)
    led = PassLedger()
    assert choose_auto(gap, picker, back[0], q, np.random.default_rng(0), set(), ledger=led) is None
    r = [led.passed(tr.id, 0.0, back[0]) for tr in gap.confirmed() if tr.hits >= 6 and tr.last_seen == back[0]]
    assert r and {x.key for x in r} == {"few_fresh"}, r
    assert "since the camera came back" in r[0].text


def test_auto_goal_notes_a_refused_goal_as_out_of_reach_in_time(seen, planner):
    from ur5e_controller.adapt import PassLedger

    scene, per, now = seen
    short = PickPlanner(planner, CLOSING, fixed_horizon=0.3)
    led = PassLedger()
    assert auto_goal(per, short, now, MCFG.home_joints, np.random.default_rng(1), done=set(), ledger=led) is None
    keys = {led.passed(t.id, 0.0, 1.0).key for t in per.confirmed() if t.hits >= 6}
    assert "reach" in keys, keys


def _belt_with_offsets(offsets, spacing=0.05):
    """Perception after 3 s of a belt at 0.10 m/s whose bottles sit at the given lateral offsets
    (repeated), 5 cm apart: the soak's spacing."""
    scene = Scene(speed=SPEED, spacing=spacing, lateral=0.0, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    scene.lat = np.resize(np.asarray(offsets, float), scene.lat.shape)
    cam, T = camera(), look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, 3.0, noise_px=0.3, seed=4):
        per.update(t, px, T)
    return per, 3.0 - 1.0 / FPS


def test_a_waiting_grasp_is_refused_when_a_neighbour_would_run_into_an_open_finger(planner):
    """The soak's approach aborts (2026-12-24): a bottle 5 cm ahead of the target, 35 mm to the
    side of it, passes the grasp point while the open fingers come down, and a finger lands on
    its lip. Bottles in line pass between the fingers: no refusal; bottles 35 mm apart side to
    side: every goal whose neighbour crosses the fingers is refused with cause 'blocked', and
    auto mode's ledger says so."""
    from ur5e_controller.adapt import PassLedger

    picker = PickPlanner(planner, CLOSING)
    q = MCFG.home_joints
    per, now = _belt_with_offsets([0.0])
    inline = [picker.goal(per, t, now, q) for t in per.confirmed()
              if t.hits >= 6 and picker.reachable(per.predict(t, now + 2.5).position, q)]
    assert len(inline) >= 3, "bottles in line are picked"
    per, now = _belt_with_offsets([0.0175, -0.0175])
    causes = []
    for t in per.confirmed():
        if t.hits < 6 or not picker.reachable(per.predict(t, now + 2.5).position, q):
            continue
        with pytest.raises(NoGoal) as e:
            picker.goal(per, t, now, q)
        causes.append(e.value.cause)
        assert "would run into an open finger" in str(e.value), e.value
    assert len(causes) >= 3 and set(causes) == {"blocked"}, causes
    led = PassLedger()
    assert auto_goal(per, picker, now, q, np.random.default_rng(0), done=set(), ledger=led) is None
    keys = {led.passed(t.id, 0.0, 1.0).key for t in per.confirmed() if t.hits >= 6}
    assert "blocked" in keys, keys


@pytest.fixture(scope="module")
def mount():
    """The wrist camera's mount for these tests: straight down 0.30 m above the lip plane at the
    home pose, over tool0; the kinematics without a tool (tool0 in base)."""
    kin0 = UR5eKinematics.from_yaml(P["kinematics"])
    T0 = kin0.fk(MCFG.home_joints)
    return kin0, np.linalg.inv(T0) @ look_down_pose(T0[0, 3], T0[1, 3], LIP_Z + 0.30), (T0[0, 3], T0[1, 3])


def test_the_observation_pose_is_the_default_at_the_operating_point_and_turns_upstream_when_it_must(planner, mount):
    from ur5e_controller.adapt import plan_view
    from ur5e_motion.follow import FollowConfig

    kin0, T_tool0_cam, p0 = mount
    limits = PlanningLimits.from_yaml(P["planning_limits"], P["hardware_limits"])
    q = MCFG.home_joints
    wait = PickPlanner(planner, CLOSING, strategy="wait")
    vp = plan_view(wait, kin0, q, T_tool0_cam, camera(), LIP_Z, p0, (0.10, 0, 0), 15.0, limits=limits)
    assert vp.ok and vp.tilt_deg == 0 and np.allclose(vp.joints, q), vp.reason
    assert vp.window > 2.0, "at 0.10 m/s a bottle stays pickable for seconds from the straight-down view"
    follow = PickPlanner(planner, CLOSING, strategy="follow", follow_cfg=FollowConfig.from_yaml(P["motion"]))
    vp = plan_view(follow, kin0, q, T_tool0_cam, camera(), LIP_Z, p0, (0.30, 0, 0), 15.0, limits=limits)
    assert vp.ok and vp.tilt_deg > 0 and vp.window >= 0.1 and vp.min_hits == 6, vp.reason
    T_cam = kin0.fk(vp.joints) @ T_tool0_cam
    assert np.linalg.norm(T_cam[:3, 3] - (kin0.fk(q) @ T_tool0_cam)[:3, 3]) < 1e-3, "turned about its own centre"
    assert vp.seen[0] < -0.2, f"it sees further upstream: {vp.seen}"
    # faster: only with fewer detections before a pick (3, the floor) is a tilted view enough
    vp = plan_view(follow, kin0, q, T_tool0_cam, camera(), LIP_Z, p0, (0.38, 0, 0), 15.0, limits=limits)
    assert vp.ok and vp.min_hits < 6 and vp.tilt_deg > 0, vp.reason
    # faster still: no pose is enough at 15 Hz; it says so and what it would take
    vp = plan_view(follow, kin0, q, T_tool0_cam, camera(), LIP_Z, p0, (0.40, 0, 0), 15.0, limits=limits)
    assert not vp.ok and vp.rate_needed > 15.0 and "the camera needs" in vp.reason, vp.reason
    with pytest.raises(ValueError):
        plan_view(follow, kin0, q, T_tool0_cam, camera(), LIP_Z, p0, (0.0, 0, 0), 15.0, limits=limits)


def test_a_fallen_bottle_is_told_by_its_motion_and_never_picked(planner):
    """Issue 25, item 6: a bottle lying on the belt shows its lip 0.13 m below the lip plane. Its
    detections, reconstructed on the plane, move at H / (H + 0.13) of the belt's speed (H = 0.30
    m, the camera above the plane): 0.70. The standing bottles' tracks pass the check."""
    from ur5e_controller.adapt import PassLedger

    scene = Scene(speed=SPEED, spacing=0.08, lateral=0.01, y0=-0.5, z=LIP_Z, s_start=-1.0, s_end=1.0, seed=2)
    cam = camera()
    T = look_down_pose(0.15, -0.5, LIP_Z + 0.30)
    per = Perception(cam, tcfg.load(), "base")
    rng = np.random.default_rng(7)

    def lying(t):  # its lip, between two standing bottles' lanes, 0.13 m down
        return np.array([[-0.05 + SPEED * t, -0.46, LIP_Z - 0.13]])

    for t, px, _lab, _n in pixel_frames(scene, cam, T, FPS, 3.0, noise_px=0.3, seed=4):
        uv, _ = cam.project(lying(t), T)
        if cam.in_view(lying(t), T)[0]:
            px = np.concatenate([px, uv + rng.normal(0, 0.3, (1, 2))])
        per.update(t, px, T)
    now = 3.0 - 1.0 / FPS
    seen_at = cam.reconstruct(cam.project(lying(now), T)[0], T, per.lip_z).valid_points()[0]
    fallen = min(per.confirmed(), key=lambda tr: np.linalg.norm(tr.position[:2] - seen_at[:2]))
    assert np.linalg.norm(fallen.position[:2] - seen_at[:2]) < 0.005, "the lying bottle is tracked"
    why = per.off_plane(fallen)
    assert why is not None and "below the lip plane" in why, why
    assert "0.7" in why, why  # 0.30 / 0.43 of the belt's speed
    standing = [tr for tr in per.confirmed() if tr is not fallen and tr.hits >= 10]
    assert len(standing) >= 3
    assert [per.off_plane(tr) for tr in standing] == [None] * len(standing)
    picker = PickPlanner(planner, CLOSING)
    q = MCFG.home_joints
    with pytest.raises(NoGoal) as e:
        picker.goal(per, fallen, now, q)
    assert "not on the lip plane" in str(e.value)
    led = PassLedger()
    for k in range(40):
        t = choose_auto(per, picker, now, q, np.random.default_rng(k), set(), ledger=led)
        assert t is None or t is not fallen
    assert led.passed(fallen.id, 0.0, now).key == "off_plane"


def test_with_the_overlap_the_close_starts_during_the_descent_and_the_gap_bounds_it(seen, planner, on_arrival):
    """grasp.close_overlap 0.30 s: the fingers, at 100 mm/s from 85 mm, still leave the 20 mm lip
    17.5 mm each side on arrival; the same bottle is met 0.30 s sooner."""
    import dataclasses
    scene, per, now = seen
    q = MCFG.home_joints
    # motion.yaml's default is 0.30 (measured at the operating point); the original's rule is 0
    assert MCFG.close_overlap == pytest.approx(0.30)
    ocfg = dataclasses.replace(MCFG, close_overlap=0.30)
    over = MotionPlanner(planner.kin, planner.limits, ocfg, T_W_BASE, None)
    picker0, picker = PickPlanner(on_arrival, CLOSING, margin=0.35), PickPlanner(over, CLOSING, margin=0.35)
    assert picker.close_overlap == pytest.approx(0.30)
    assert picker0.close_overlap == 0.0 and picker0.arrival_lead == pytest.approx(picker0.close_lead)
    t = [t for t in per.confirmed() if picker.reachable(per.predict(t, now + 2.5).position, q)][0]
    g0 = picker0.goal(per, t, now, q)
    assert g0.horizon == pytest.approx(g0.planned_duration + 0.35 + picker0.close_lead, abs=0.05)
    assert g0.close_gripper_time - CLOSING >= now + g0.planned_duration - 1e-6
    # the overlap's saving is the whole cycle's: the same bottle is met 0.30 s sooner
    g = picker.goal(per, t, now, q)
    assert g0.horizon - g.horizon == pytest.approx(0.30, abs=0.05)
    # the movement server's rule: the close starts at most close_overlap before the arm is there
    assert g.close_gripper_time - CLOSING >= now + g.planned_duration - 0.30 - 1e-6
    # a faster gripper closes the gap sooner: the overlap shrinks so the lip keeps its clearance
    fast = PickPlanner(over, 0.40, margin=0.35)
    gap_on_arrival = ocfg.gripper_open_gap - 0.085 / 0.40 * fast.close_overlap
    assert fast.close_overlap < 0.30 and gap_on_arrival == pytest.approx(0.020 + 2 * ocfg.close_clearance)
