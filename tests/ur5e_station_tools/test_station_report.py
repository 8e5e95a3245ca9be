"""The demo report from a hand-made recording: success from the simulator's states, causes,
prediction errors, missed bottles, identity scores."""
import math

import numpy as np
import pytest

from ur5e_controller.tracking import CameraModel
from ur5e_station_tools.evaluation import station_report as sr
from ur5e_station_tools.evaluation.synthetic import look_down_pose

V = 0.1
Y = 0.5
Z = 0.9


def lip(bid, t):
    """Bottle bid on the belt at time t (world): x = -0.5 + 0.1 (t - 2 bid)."""
    return np.array([-0.5 + V * (t - 2.0 * bid), Y, Z])


def recording():
    rec = sr.Recording(t_start=0.0, t_end=60.0, wall_seconds=120.0)
    states = {1: sr.ON_BELT, 2: sr.ON_BELT, 3: sr.ON_BELT, 4: sr.ON_BELT}
    for k in range(0, 601):
        t = k * 0.1
        if t >= 12.0:
            states[1] = sr.IN_BIN
        if t >= 40.0:
            states[3] = sr.DISCARDED
        ids = np.array(sorted(states))
        rec.truth.append(sr.TruthSample(t, ids, np.array([lip(i, t) for i in ids]), np.array([states[i] for i in ids])))
    rec.events += [sr.BottleEvent(0.0, i, "spawned", sr.ON_BELT) for i in (1, 2, 3, 4)]
    rec.events += [sr.BottleEvent(8.0, 1, "state", sr.GRASPED), sr.BottleEvent(12.0, 1, "state", sr.IN_BIN),
                   sr.BottleEvent(40.0, 3, "state", sr.DISCARDED)]
    # pick 1: bottle 1, predicted 2 mm off, placed (in the bin at 12 s)
    rec.picks.append(sr.Pick(1, 11, sent=5.0, result=11.0, success_reported=True, cause="", reason="",
                             predicted=lip(1, 7.5) + [0.002, 0, 0], predicted_time=7.5, horizon=2.5, predictor="arc",
                             target_reached=7.2))
    # pick 2: bottle 2, the gripper closed on nothing, the prediction 25 mm off: a prediction failure
    rec.picks.append(sr.Pick(2, 12, sent=14.0, result=18.0, success_reported=False, cause="grasp",
                             reason="the gripper closed on nothing", predicted=lip(2, 16.5) + [0.025, 0, 0],
                             predicted_time=16.5, horizon=2.5,
                             predictor="arc: fallback: constant velocity (no fit yet)"))
    # pick 3: no goal (reach)
    rec.picks.append(sr.Pick(3, 14, sent=None, result=20.0, success_reported=False, cause="reach", reason="out of reach"))
    return rec


def test_success_is_judged_from_the_bin_and_failures_get_causes():
    out = sr.build(recording())
    r = out["report"]
    assert r["attempts"] == 3 and r["goals_sent"] == 2
    assert r["successes"] == 1
    assert r["success_rate"] == pytest.approx(1 / 3, abs=1e-3)
    assert r["picks_per_min"] == pytest.approx(1.0)
    assert r["misses_by_cause"]["prediction"] == 1, "a grasp failure with a 25 mm prediction error is the prediction's"
    assert r["misses_by_cause"]["reach"] == 1
    assert r["misses_by_cause"]["grasp"] == 0
    assert r["pred_err_mm_p50"] == pytest.approx((2.0 + 25.0) / 2, abs=0.01)
    assert r["real_time_factor"] == pytest.approx(0.5)
    rows = out["picks"]
    assert rows[0]["bottle"] == 1 and rows[0]["success"]
    assert rows[1]["bottle"] == 2 and not rows[1]["success"]
    # the goals by their prediction (judged from the bin): the fallback's miss is its own
    assert r["goals_by_predictor"] == {"arc": {"goals": 1, "successes": 1},
                                       "arc: fallback: constant velocity (no fit yet)": {"goals": 1, "successes": 0}}
    assert rows[1]["predictor"] == "arc: fallback: constant velocity (no fit yet)" and rows[2]["predictor"] is None
    # the arm at the grasp pose 0.3 s before the bottle (pick 1; pick 2 has no time there)
    assert r["arm_early_s"] == {"p1": 0.3, "p50": 0.3, "picks": 1}


def test_reported_success_without_a_bottle_in_the_bin_is_not_a_success():
    rec = recording()
    rec.picks[1].success_reported = True
    rec.picks[1].cause = ""
    r = sr.build(rec)["report"]
    assert r["successes"] == 1
    assert r["misses_by_cause"]["place"] == 1


def test_a_miss_is_not_credited_with_the_next_picks_bottle():
    """Pick 2 closes on nothing and ends at 18 s; pick 3 starts at 18.5 s and puts bottle 4 in the
    bin at 21 s, inside pick 2's 4 s window: that bottle is pick 3's (the gripper took it during
    pick 3), and pick 2 stays a miss."""
    rec = recording()
    rec.picks[2] = sr.Pick(3, 14, sent=18.5, result=22.0, success_reported=True, cause="", reason="",
                           predicted=lip(4, 19.5), predicted_time=19.5, horizon=1.0)
    rec.events += [sr.BottleEvent(19.5, 4, "state", sr.GRASPED), sr.BottleEvent(21.0, 4, "state", sr.IN_BIN)]
    rows = {r["attempt"]: r for r in sr.build(rec)["picks"]}
    assert not rows[2]["success"] and rows[3]["success"] and rows[3]["binned_bottle"] == 4, rows


def test_every_bottle_not_in_the_bin_gets_a_reason():
    r = sr.build(recording())["report"]
    assert r["bottles_spawned"] == 4 and r["bottles_in_bin"] == 1
    reasons = r["bottles_missed"]["reasons"]
    assert reasons == {"failed pick (prediction)": 1, "not attempted (passed the belt's end)": 1}
    assert r["bottles_missed"]["total"] == 2
    assert r["bottles_on_belt_at_end"] == 1


def test_the_audit_accounts_for_every_spawned_bottle_and_finds_drops_outside_the_bin():
    rec = recording()
    r = sr.build(rec)["report"]
    a = r["audit"]
    assert a["spawned"] == a["in_bin"] + a["missed"] + a["on_belt_or_held_at_end"] + a["unaccounted"] + a["removed"]
    assert sum(a["fates"].values()) == a["spawned"]
    assert r["bottles_unaccounted"] == 0 and r["dropped_outside_bin"] == 0
    # bottle 2 grasped, then on the floor; bottle 5 spawned but never seen again
    rec.events += [sr.BottleEvent(15.0, 2, "state", sr.GRASPED), sr.BottleEvent(17.0, 2, "state", sr.FALLEN),
                   sr.BottleEvent(30.0, 5, "spawned", sr.ON_BELT)]
    rec.passed = [(25.0, 15, "not chosen (one bottle at a time)"), (26.0, 16, "the arm was busy with other picks "
                                                                              "for 3.0 of the 4.0 s it was tracked")]
    rec.controller_starts = 2
    r = sr.build(rec)["report"]
    assert r["dropped_outside_bin"] == 1 and r["audit"]["dropped_outside_bin_ids"] == [2]
    assert r["bottles_unaccounted"] == 1 and r["audit"]["unaccounted_ids"] == [5]
    assert r["controller_passed"] == {"not chosen": 1, "the arm was busy": 1}
    assert r["controller_restarts"] == 1
    # a bottle already on the belt when the recording began (no spawn event): still accounted for
    for smp in rec.truth:
        smp.ids = np.r_[smp.ids, 9]
        smp.lips = np.vstack([smp.lips, [[0.0, -Y, Z]]])
        smp.states = np.r_[smp.states, sr.ON_BELT]
    a = sr.build(rec)["report"]["audit"]
    assert a["spawned_before_recording"] == 1 and a["on_belt_or_held_at_end"] == 2
    assert a["spawned"] == a["in_bin"] + a["missed"] + a["on_belt_or_held_at_end"] + a["unaccounted"]
    # a bottle spawned after the last ground-truth sample (the run ended first): on the belt, not lost
    rec.events.append(sr.BottleEvent(rec.truth[-1].stamp + 0.02, 6, "spawned", sr.ON_BELT))
    a = sr.build(rec)["report"]["audit"]
    assert a["unaccounted_ids"] == [5] and a["on_belt_or_held_at_end"] == 3
    assert a["spawned"] == a["in_bin"] + a["missed"] + a["on_belt_or_held_at_end"] + a["unaccounted"]


def test_truth_is_interpolated_between_samples():
    s = sr.truth_at(recording().truth, 3.05)
    j = list(s.ids).index(2)
    assert s.lips[j] == pytest.approx(lip(2, 3.05))


def test_idf1_counts_identity_switches():
    rec = recording()
    K = [554.0, 0, 319.5, 0, 554.0, 239.5, 0, 0, 1]
    cam = CameraModel.from_camera_info(640, 480, K, [0, 0, 0, 0, 0])
    T = look_down_pose(0.95, Y, Z + 0.45)
    for k in range(30):
        t = 20.0 + k / 15.0
        s = sr.truth_at(rec.truth, t)
        on = s.states == sr.ON_BELT
        vis = cam.in_view(s.lips[on], T, 10.0)
        ids, pts = s.ids[on][vis], s.lips[on][vis]
        assert len(ids) >= 1
        rec.frames.append(sr.Frame(t, T, [100 + int(i) for i in ids], pts, 0.02))
    good = sr.build(rec, cam)["report"]
    assert good["idf1"] == pytest.approx(1.0) and good["id_switches"] == 0
    assert good["perception_latency_ms_p50"] == pytest.approx(20.0)
    # swap identities half way: IDF1 drops
    for f in rec.frames[15:]:
        f.hyp_ids = [i + 50 for i in f.hyp_ids]
    bad = sr.build(rec, cam)["report"]
    assert bad["idf1"] < 0.8 and bad["id_switches"] >= 1


def test_a_toppled_bottle_is_counted_and_a_pick_on_it_is_found():
    """Bottle 4 is knocked over at 20 s: it lies on the belt, its lip 0.13 m lower and 0.1 m to the
    side. Track 44 follows its lip reconstructed on the lip plane (where the camera's ray through
    it meets the plane); a pick sent on track 44 is an attempt on a toppled bottle, one on track
    42 (bottle 2, standing) is not; a grasp of it after it fell is counted too."""
    rec = recording()
    K = [554.0, 0, 319.5, 0, 554.0, 239.5, 0, 0, 1]
    cam = CameraModel.from_camera_info(640, 480, K, [0, 0, 0, 0, 0])
    T = look_down_pose(0.95, Y, Z + 0.45)
    for smp in rec.truth:
        if smp.stamp >= 20.0:
            j = list(smp.ids).index(4)
            smp.states[j] = sr.FALLEN
            smp.lips[j] = smp.lips[j] + [0.0, 0.1, -0.13]
    rec.events.append(sr.BottleEvent(20.0, 4, "state", sr.FALLEN))
    # bottle 3 passes through FALLEN for 0.3 s as it falls off the belt's end: not toppled
    for smp in rec.truth:
        if 39.7 <= smp.stamp < 40.0:
            smp.states[list(smp.ids).index(3)] = sr.FALLEN
    for k in range(30):
        t = 24.0 + k / 15.0
        s = sr.truth_at(rec.truth, t)
        P = s.lips[[list(s.ids).index(2), list(s.ids).index(4)]]
        on_plane = cam.reconstruct(cam.project(P, T)[0], T, Z).valid_points()
        rec.frames.append(sr.Frame(t, T, [42, 44], on_plane, 0.02))
    rec.picks += [sr.Pick(4, 44, sent=26.0, result=30.0, success_reported=False, cause="grasp", reason="nothing"),
                  sr.Pick(5, 42, sent=26.5, result=31.0, success_reported=False, cause="grasp", reason="nothing")]
    top = sr.build(rec, cam)["report"]["toppled"]
    assert top["bottles"] == 1 and top["ids"] == [4]
    assert top["attempt_numbers"] == [4], top
    assert top["grasped"] == 0
    rec.events.append(sr.BottleEvent(29.0, 4, "state", sr.GRASPED))
    assert sr.build(rec, cam)["report"]["toppled"]["grasped"] == 1
    # without a camera model the attempts cannot be told: none counted, the bottles still are
    assert sr.build(rec)["report"]["toppled"]["attempts"] == 0


def test_markdown_names_the_figures():
    rep = sr.build(recording())["report"]
    scen = {"belt": {"speed": 0.1, "shape": "straight"}, "bottles": {"spacing": 0.05}, "gripper": {"closing_time": 0.85},
            "seed": 1}
    md = sr.markdown(rep, scen, {"plots": "plots.png"})
    assert "success_rate" in md and "prediction 1" in md and "plots.png" in md
    assert not math.isnan(rep["pred_err_mm_p50"])


def test_a_corrected_follow_is_judged_by_what_the_arm_went_for_and_the_goal_s_error_is_kept():
    rec = recording()
    # pick 1 was corrected in flight: the goal said 6 mm off, the correction brought it to 2 mm
    rec.picks[0].goal_predicted = lip(1, 7.5) + [0.006, 0.0, 0.0]
    out = sr.build(rec)
    r = out["report"]
    assert r["follow_corrections"] == 1
    assert r["pred_err_mm_p50"] == pytest.approx((2.0 + 25.0) / 2, abs=0.01)
    assert r["goal_pred_err_mm_p50"] == pytest.approx((6.0 + 25.0) / 2, abs=0.01)
    row = out["picks"][0]
    assert row["corrected"] and row["goal_pred_err_xyz_mm"] == pytest.approx([-6.0, 0.0, 0.0], abs=1e-6)
    assert not out["picks"][1]["corrected"] and out["picks"][1]["goal_pred_err_xyz_mm"] is None


def _fates(rec):
    a = sr.build(rec)["report"]["audit"]
    assert sum(a["fates"].values()) == a["spawned"], "every bottle has exactly one fate"
    return a


def test_the_audit_fails_when_a_bottle_vanishes():
    """A bottle the ground truth loses without a removal event is unaccounted: the audit does not
    balance by construction."""
    rec = recording()
    assert _fates(rec)["unaccounted"] == 0
    for smp in rec.truth:  # bottle 4 leaves the ground truth at 30 s; nothing removed it
        if smp.stamp >= 30.0:
            keep = smp.ids != 4
            smp.ids, smp.lips, smp.states = smp.ids[keep], smp.lips[keep], smp.states[keep]
    a = _fates(rec)
    assert a["unaccounted"] == 1 and a["unaccounted_ids"] == [4], a
    assert a["fates"]["on_belt_or_held"] == 1, "bottle 2 (its pick failed) is still on the belt, 4 is not"


def test_a_removal_is_its_fate_with_who_asked_and_the_simulators_clean_up_is_not():
    rec = recording()
    for smp in rec.truth:  # 4 deleted by a test node at 30 s; 3 cleaned up after its discard at 41 s
        keep = ~(((smp.ids == 4) & (smp.stamp >= 30.0)) | ((smp.ids == 3) & (smp.stamp >= 41.0)))
        smp.ids, smp.lips, smp.states = smp.ids[keep], smp.lips[keep], smp.states[keep]
    rec.events += [sr.BottleEvent(30.0, 4, "removed", sr.ON_BELT, "/fuzz_test"),
                   sr.BottleEvent(41.0, 3, "removed", sr.DISCARDED, "simulator")]
    a = _fates(rec)
    assert a["unaccounted"] == 0, a
    assert a["fates"]["removed"] == 1 and a["removed_by"] == {"/fuzz_test": 1}
    assert a["fates"]["discarded"] == 1 and a["fates"]["in_bin"] == 1
