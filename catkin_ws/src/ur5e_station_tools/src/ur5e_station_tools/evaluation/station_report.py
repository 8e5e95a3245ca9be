"""The demo report (ROS-free): how a run of the whole station went, judged from the simulator's
physics. Evaluation only: it reads the simulator's ground truth, which no controller-side node
may do; the recorder (scripts/demo) feeds it.

Inputs, all in the world frame and sim time:
    truth:    ground-truth samples (/sim/ground_truth): stamp, bottle ids, lip centres, states
    events:   the simulator's bottle events (/sim/bottle_events): spawned, state changes
    picks:    the controller's pick events (/controller/pick_events), paired attempt -> result
    frames:   the controller's tracks (/controller/tracks) per used camera frame, with the
              camera's pose and model at the stamp (for which bottles were in view)

A pick succeeds when a bottle the gripper took during the pick (the simulator's GRASPED state,
between the goal and its result) enters the bin (IN_BIN: inside the bin's walls, from its
contacts and pose) by a few seconds after the result. (Without the grasp, a miss followed within a
second by the next pick was credited with the next pick's bottle, and every pick after it with
the one after: on arc_auto_1.6.yaml 44 of 44 where the gripper had closed on nothing five times.) Each pick
is matched to the ground-truth bottle nearest the predicted lip at the predicted time; the
distance is the prediction error at grasp time. Failed picks are counted by cause: the
controller's (prediction, timing, reach, grasp, place), except that a "grasp" failure whose
prediction was off by more than `pred_tol` is a prediction failure. Every spawned bottle that did
not reach the bin gets a reason: the failed pick that aimed at it, or why it was not attempted.

The audit gives every spawned bottle exactly one fate (FATES): in the bin; dropped outside it
(held, then anywhere else); removed by a service call (and by whom); fallen (tipped over, on the
floor, or off the belt elsewhere); discarded (left the belt's end); on the belt or held at the
end; or unaccounted: never seen by the ground truth, or gone from it without a removal event (a
bottle that vanished). The run is sound only with none unaccounted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import numpy as np

# ur5e_station_msgs/BottleState states
ON_BELT, GRASPED, IN_BIN, FALLEN, DISCARDED, FREE = range(6)
STATE_NAMES = {ON_BELT: "on_belt", GRASPED: "grasped", IN_BIN: "in_bin", FALLEN: "fallen",
               DISCARDED: "discarded", FREE: "free"}
CAUSES = ("prediction", "timing", "reach", "grasp", "place", "other")
FATES = ("in_bin", "dropped_outside_bin", "removed", "fallen", "discarded", "on_belt_or_held", "unaccounted")


@dataclass
class TruthSample:
    stamp: float
    ids: np.ndarray          # (N,) int
    lips: np.ndarray         # (N, 3) world
    states: np.ndarray       # (N,) int


@dataclass
class BottleEvent:
    stamp: float
    id: int
    event: str               # "spawned", "state", "removed", ...
    new_state: int
    by: str = ""             # "removed": "simulator" (its clean-up) or the caller of sim/delete_bottle


@dataclass
class Pick:
    attempt: int
    track_id: int
    sent: Optional[float]            # stamp of the attempt event (None: no goal was sent)
    result: float                    # stamp of the result event
    success_reported: bool
    cause: str
    reason: str
    predicted: Optional[np.ndarray] = None   # (3,) world: what the arm went for (corrected in flight, if it was)
    predicted_time: float = math.nan
    horizon: float = math.nan
    close_gripper_time: float = math.nan
    track_age: float = math.nan      # s from the target's last detection to the newest frame, at the goal
    fresh_hits: float = math.nan     # the target's detections since the camera came back from the last pick
    goal_predicted: Optional[np.ndarray] = None  # (3,) world: the goal's prediction, where a follow was corrected
    predictor: str = ""              # the goal's prediction method (and its status where it fell back)
    target_reached: float = math.nan  # sim s the TCP reached the grasp pose (the movement result's), nan: never


@dataclass
class Frame:
    stamp: float
    T_world_cam: np.ndarray          # (4, 4)
    hyp_ids: List[int]
    hyp_points: np.ndarray           # (M, 3) world, confirmed tracks seen in this frame
    latency: float                   # s, image stamp -> tracks out


@dataclass
class Recording:
    truth: List[TruthSample] = field(default_factory=list)
    events: List[BottleEvent] = field(default_factory=list)
    picks: List[Pick] = field(default_factory=list)
    frames: List[Frame] = field(default_factory=list)
    belt_estimates: List[tuple] = field(default_factory=list)   # (stamp, speed estimated, valid)
    passed: List[tuple] = field(default_factory=list)           # the controller's log: (stamp, track id, why)
    controller_starts: int = 0                                  # 1: no restart
    t_start: float = 0.0
    t_end: float = 0.0
    wall_seconds: float = math.nan


def truth_at(truth: Sequence[TruthSample], t: float) -> Optional[TruthSample]:
    """The ground-truth sample nearest t, with every bottle's lip linearly interpolated to t
    between the samples around it (bottles present in both)."""
    if not truth:
        return None
    stamps = np.fromiter((s.stamp for s in truth), float, len(truth))
    i = int(np.searchsorted(stamps, t))
    if i <= 0:
        return truth[0]
    if i >= len(truth):
        return truth[-1]
    a, b = truth[i - 1], truth[i]
    w = (t - a.stamp) / (b.stamp - a.stamp) if b.stamp > a.stamp else 0.0
    common, ia, ib = np.intersect1d(a.ids, b.ids, return_indices=True)
    lips = a.lips[ia] * (1 - w) + b.lips[ib] * w
    states = (a if w < 0.5 else b).states[ia if w < 0.5 else ib]
    return TruthSample(t, common, lips, states)


def _round(x: float, n: int):
    """x rounded, or None where it is not a number (JSON has no NaN)."""
    return round(x, n) if math.isfinite(x) else None


def _percentile(x, q) -> float:
    x = [v for v in x if v is not None and math.isfinite(v)]
    return float(np.percentile(x, q)) if x else math.nan


STAGES = ("image_transport", "detector", "detections_transport", "tracking", "total")


def perception_stages(samples, camera_latency: float, published=None) -> dict:
    """The latency of each perception stage, wall time, ms (p50, p99 and the frames measured).

    samples: per tracks message (stamp, recorder's sim time, recorder's wall clock,
    image_received, detections_sent, detections_received, sent), the last four the nodes'
    wall clocks (TrackedBottleArray; 0 where not measured). published: {image stamp: the wall
    clock at which the simulator published it} (sim/camera_published); where a stamp is not in
    it (or it is None), the moment is estimated: the simulator publishes a frame when its clock
    reaches stamp + camera_latency, and that moment's wall clock is interpolated from the
    recorder's (sim, wall) pairs. The estimate reads late by however far the recorder's clock lags
    the simulator's (its /clock subscription in a busy process: the image's transport came out
    30-85 ms negative at p50 in the station runs of 2026-12-24/25). On a real cell, stamp is the
    wall clock of the exposure. Stages: image_transport (published -> detector's callback),
    detector (callback -> lips sent: waiting for the network, converting, detecting),
    detections_transport (-> controller's callback), tracking (-> tracks sent), total
    (published -> tracks sent); `published_measured`: how many frames had their measured
    publication time."""
    A = np.array([s for s in samples if all(x > 0 for x in s[3:7])], float).reshape(-1, 7)
    out = {k: {"p50": None, "p99": None} for k in STAGES}
    out["frames"] = int(len(A))
    out["published_measured"] = 0
    if len(A) < 2:
        return out
    order = np.argsort(A[:, 1], kind="stable")
    sim, wall = A[order, 1], A[order, 2]
    pub_sim = A[:, 0] + float(camera_latency)
    ok = (pub_sim >= sim[0]) & (pub_sim <= sim[-1])    # no extrapolation
    est = np.interp(pub_sim, sim, wall)
    pub = published or {}
    measured = np.array([pub.get(stamp_key(x), math.nan) for x in A[:, 0]], float)
    known = np.isfinite(measured)
    published_wall = np.where(known, measured, est)
    ok = ok | known
    out["published_measured"] = int(known.sum())
    t = {"image_transport": A[:, 3] - published_wall, "detector": A[:, 4] - A[:, 3],
         "detections_transport": A[:, 5] - A[:, 4], "tracking": A[:, 6] - A[:, 5], "total": A[:, 6] - published_wall}
    for k in STAGES:
        x = t[k][ok] if k in ("image_transport", "total") else t[k]
        if len(x):
            out[k] = {"p50": round(float(np.percentile(x, 50)) * 1e3, 2), "p99": round(float(np.percentile(x, 99)) * 1e3, 2)}
    return out


def stamp_key(stamp: float) -> int:
    """An image stamp as a dictionary key: whole microseconds (the stamps are sim times)."""
    return int(round(float(stamp) * 1e6))


def match_pick(p: Pick, truth: Sequence[TruthSample], max_dist: float = 0.05):
    """(bottle id, error vector (3,) m) of the ground-truth bottle nearest the predicted lip at the
    predicted time, or (None, None)."""
    if p.predicted is None or not math.isfinite(p.predicted_time):
        return None, None
    s = truth_at(truth, p.predicted_time)
    if s is None or not len(s.ids):
        return None, None
    d = s.lips - p.predicted[None]
    n = np.linalg.norm(d, axis=1)
    j = int(np.argmin(n))
    if n[j] > max_dist:
        return None, None
    return int(s.ids[j]), d[j]


def idf1(frames: Sequence[Frame], truth: Sequence[TruthSample], camera, max_dist: float = 0.015,
         margin_px: float = 10.0) -> dict:
    """py-motmetrics' identity scores of the controller's tracks against the bottles on the belt
    whose lips were in the camera's view (at least margin_px inside the image) in each used frame."""
    import motmetrics as mm

    acc = mm.MOTAccumulator(auto_id=True)
    n = 0
    for f in frames:
        s = truth_at(truth, f.stamp)
        if s is None:
            continue
        on = s.states == ON_BELT
        ids, lips = s.ids[on], s.lips[on]
        if len(ids):
            px, front = camera.project(lips, f.T_world_cam)
            vis = front & camera.in_image(px, margin_px)
            ids, lips = ids[vis], lips[vis]
        H = f.hyp_points.reshape(-1, 3)
        D = (mm.distances.norm2squared_matrix(lips, H, max_d2=max_dist ** 2) if len(lips) and len(H)
             else np.empty((len(lips), len(H))))
        acc.update([int(i) for i in ids], list(f.hyp_ids), np.sqrt(D))
        n += 1
    if n == 0:
        return {"idf1": math.nan, "num_switches": 0, "frames": 0}
    mh = mm.metrics.create()
    r = mh.compute(acc, metrics=["idf1", "num_switches", "mota", "num_unique_objects"], name="run")
    return {"idf1": float(r["idf1"].iloc[0]), "num_switches": int(r["num_switches"].iloc[0]),
            "mota": float(r["mota"].iloc[0]), "objects": int(r["num_unique_objects"].iloc[0]), "frames": n}


def toppled(rec: "Recording", camera=None, belt_z: float = 0.5, px_tol: float = 15.0, lying: float = 1.0) -> dict:
    """Bottles knocked over on the belt (FALLEN in the ground-truth samples, the lip still at the
    belt's height, above `belt_z` m in the world, for at least `lying` s: a bottle falling off
    the belt's end passes through FALLEN at that height for a moment) and what the station did
    about them:
    `grasped` (taken by the gripper after they fell) and `attempts` (picks whose target track, in
    its last frame before the goal, was within px_tol pixels of such a bottle's lip in the image:
    the track followed the lying bottle; needs the camera model)."""
    first: Dict[int, float] = {}
    last: Dict[int, float] = {}
    for smp in rec.truth:
        for i, z, st in zip(smp.ids, smp.lips[:, 2], smp.states):
            if st == FALLEN and z > belt_z:
                first.setdefault(int(i), smp.stamp)
                last[int(i)] = smp.stamp
    fell_at = {i: t for i, t in first.items() if last[i] - t >= lying}
    grasped = sorted({e.id for e in rec.events if e.event == "state" and e.new_state == GRASPED
                      and e.id in fell_at and e.stamp > fell_at[e.id]})
    attempts = []
    if camera is not None and fell_at and rec.frames:
        stamps = np.fromiter((f.stamp for f in rec.frames), float, len(rec.frames))
        for p in rec.picks:
            if p.sent is None:
                continue
            i = int(np.searchsorted(stamps, p.sent, side="right")) - 1
            while i >= 0 and p.track_id not in rec.frames[i].hyp_ids:
                i -= 1
            if i < 0 or p.sent - rec.frames[i].stamp > 5.0:
                continue
            f = rec.frames[i]
            s = truth_at(rec.truth, f.stamp)
            if s is None:
                continue
            lying = [j for j, b in enumerate(s.ids) if int(b) in fell_at and fell_at[int(b)] <= f.stamp
                     and s.states[j] == FALLEN]
            if not lying:
                continue
            hyp = f.hyp_points.reshape(-1, 3)[list(f.hyp_ids).index(p.track_id)]
            uv_t, _ = camera.project(hyp[None], f.T_world_cam)
            uv_b, front = camera.project(s.lips[lying], f.T_world_cam)
            d = np.linalg.norm(uv_b - uv_t, axis=1)
            if np.any(front & (d <= px_tol)):
                attempts.append(p.attempt)
    return {"bottles": len(fell_at), "ids": sorted(fell_at), "grasped": len(grasped), "attempts": len(attempts),
            "attempt_numbers": attempts}


def passed_class(why: str) -> str:
    """The kind of a controller's "passed" reason (its text without the numbers: adapt.REASONS)."""
    from ur5e_controller.adapt import REASONS

    for words in REASONS.values():
        if why.startswith(words):
            return words
    for prefix, k in (  # logs from before the reasons of adapt.py("no pick goal could be made", "no pick goal could be made"),
                      ("not selected", "not selected (manual mode)"), ("the arm was busy", "the arm was busy"),
                      ("not chosen", "not chosen")):
        if why.startswith(prefix):
            return k
    return "other"


def build(rec: Recording, camera=None, pred_tol: float = 0.010, bin_window: float = 4.0) -> dict:
    """The report (a JSON-able dict; see the module docstring)."""
    duration = max(rec.t_end - rec.t_start, 1e-9)
    in_bin_at: Dict[int, float] = {}
    spawned, last_state, grasped, spawn_time = [], {}, set(), {}
    grasped_at: Dict[int, List[float]] = {}   # when each bottle was taken by the gripper
    removed_by: Dict[int, str] = {}   # by a service call (not the simulator's own clean-up)
    removed_any = set()
    for e in rec.events:
        if e.event == "spawned":
            spawned.append(e.id)
            spawn_time[e.id] = e.stamp
        if e.event == "removed":
            removed_any.add(e.id)
            if e.by and e.by != "simulator":
                removed_by[e.id] = e.by
        if e.event == "state":
            last_state[e.id] = e.new_state
            if e.new_state == GRASPED:
                grasped.add(e.id)
                grasped_at.setdefault(e.id, []).append(e.stamp)
            if e.new_state == IN_BIN and e.id not in in_bin_at:
                in_bin_at[e.id] = e.stamp
    picks = sorted(rec.picks, key=lambda p: p.result)
    used_bins = set()
    rows, errs, goal_errs, causes = [], [], [], {c: 0 for c in CAUSES}
    corrected = 0
    aimed: Dict[int, str] = {}
    successes = 0
    for p in picks:
        bid, err = match_pick(p, rec.truth)
        err_mm = float(np.linalg.norm(err) * 1e3) if err is not None else math.nan
        # the goal's own prediction (before a correction in flight): err is true - predicted
        goal_err = err if err is None or p.goal_predicted is None else err + (p.predicted - p.goal_predicted)
        corrected += p.goal_predicted is not None
        start = p.sent if p.sent is not None else p.result
        # the bottle this pick placed: taken by the gripper during the pick and in the bin by a
        # few seconds after its result (a bottle the next pick placed soon after a miss is not it)
        binned = [b for b, t in sorted(in_bin_at.items(), key=lambda kv: kv[1])
                  if start <= t <= p.result + bin_window and b not in used_bins
                  and any(start <= tg <= p.result for tg in grasped_at.get(b, ()))]
        ok = bool(binned)
        if ok:
            used_bins.add(binned[0])
            successes += 1
            cause = ""
        else:
            cause = p.cause or ("place" if p.success_reported else "other")
            if cause not in CAUSES:
                cause = "other"
            if cause == "grasp" and (math.isnan(err_mm) or err_mm > pred_tol * 1e3):
                cause = "prediction"
            causes[cause] += 1
        if p.sent is not None and math.isfinite(err_mm):
            errs.append(err_mm)
            goal_errs.append(float(np.linalg.norm(goal_err) * 1e3))
        if bid is not None and not ok:
            aimed.setdefault(bid, cause)
        rows.append({"attempt": p.attempt, "track_id": p.track_id, "bottle": bid, "success": ok,
                     "reported_success": p.success_reported, "cause": cause, "reason": p.reason,
                     "sent": p.sent, "result": p.result, "predicted_time": p.predicted_time, "horizon": p.horizon,
                     "pred_err_mm": None if math.isnan(err_mm) else round(err_mm, 2),
                     # the error's parts (true - predicted lip, world frame, mm)
                     "pred_err_xyz_mm": None if err is None else [round(float(c) * 1e3, 2) for c in err],
                     "corrected": p.goal_predicted is not None,
                     "goal_pred_err_xyz_mm": None if goal_err is None or p.goal_predicted is None
                     else [round(float(c) * 1e3, 2) for c in goal_err],
                     "track_age": None if math.isnan(p.track_age) else round(p.track_age, 3),
                     "fresh_hits": None if math.isnan(p.fresh_hits) else int(p.fresh_hits),
                     "predictor": p.predictor or None,
                     "binned_bottle": binned[0] if ok else None})
    # every spawned bottle that is not in the bin: why
    missed: Dict[str, int] = {}
    end_state = {}
    if rec.truth:
        s = rec.truth[-1]
        end_state = {int(i): int(st) for i, st in zip(s.ids, s.states)}
    on_belt_at_end = 0
    seen_in_truth = set()
    for smp in rec.truth:
        seen_in_truth.update(int(i) for i in smp.ids)
    # bottles already there when the recording began (their spawn event came before it)
    before = sorted(seen_in_truth - set(spawned))
    spawned = list(spawned) + before
    audit = {"spawned": len(spawned), "spawned_before_recording": len(before), "in_bin": 0, "missed": 0,
             "on_belt_or_held_at_end": 0, "unaccounted": 0, "unaccounted_ids": [], "dropped_outside_bin": 0,
             "dropped_outside_bin_ids": [], "removed": 0, "removed_by": {}, "fates": {f: 0 for f in FATES}}
    last_truth = rec.truth[-1].stamp if rec.truth else -math.inf
    for b in spawned:
        st = last_state.get(b, end_state.get(b))
        if b in in_bin_at:
            fate = "in_bin"
        elif b in removed_by:
            fate = "removed"
        elif b in grasped and last_state.get(b) != GRASPED:
            fate = "dropped_outside_bin"  # once held, now anywhere but in the bin or the gripper
        elif b in seen_in_truth and b not in end_state and b not in removed_any:
            fate = "unaccounted"  # the ground truth lost it, and nothing removed it: it vanished
        elif st is None:
            # never seen by the simulator's ground truth, no state: spawned after its last sample
            # (the run ended first: on the belt), or where did it go?
            fate = "on_belt_or_held" if rec.truth and spawn_time.get(b, -math.inf) >= last_truth else "unaccounted"
        elif st in (ON_BELT, GRASPED):
            fate = "on_belt_or_held"
        elif st == DISCARDED:
            fate = "discarded"
        else:
            fate = "fallen"
        audit["fates"][fate] += 1
        if fate == "in_bin":
            audit["in_bin"] += 1
            continue
        if fate == "removed":
            audit["removed"] += 1
            audit["removed_by"][removed_by[b]] = audit["removed_by"].get(removed_by[b], 0) + 1
            continue
        if fate == "unaccounted":
            audit["unaccounted"] += 1
            audit["unaccounted_ids"].append(int(b))
            continue
        if fate == "dropped_outside_bin":
            audit["dropped_outside_bin"] += 1
            audit["dropped_outside_bin_ids"].append(int(b))
        if fate == "on_belt_or_held" and b not in aimed:
            on_belt_at_end += 1
            audit["on_belt_or_held_at_end"] += 1
            continue  # still coming: not missed yet
        if b in aimed:
            reason = f"failed pick ({aimed[b]})"
        elif fate == "discarded":
            reason = "not attempted (passed the belt's end)"
        else:
            reason = f"not attempted ({STATE_NAMES.get(st, st)})"
        missed[reason] = missed.get(reason, 0) + 1
        audit["missed"] += 1
    attempts = len(picks)
    passed: Dict[str, int] = {}
    for _stamp, _tid, why in rec.passed:
        k = passed_class(why)
        passed[k] = passed.get(k, 0) + 1
    sent = [p for p in picks if p.sent is not None]
    by_predictor: Dict[str, Dict[str, int]] = {}  # the goals by the prediction they were made from
    for r in rows:
        if r["sent"] is not None:
            c = by_predictor.setdefault(r["predictor"] or "unknown", {"goals": 0, "successes": 0})
            c["goals"] += 1
            c["successes"] += int(bool(r["success"]))
    # how long before the bottle's predicted arrival the arm was at the grasp pose: the close's lead
    # (from its start to the pads on the lip, less grasp.close_overlap) plus whatever part of
    # horizon_margin the goal's transport and planning did not use
    early = [p.predicted_time - p.target_reached for p in picks
             if p.sent is not None and math.isfinite(p.predicted_time) and math.isfinite(p.target_reached)]
    lat = [f.latency for f in rec.frames]
    report = {
        "attempts": attempts,
        "goals_sent": len(sent),
        "successes": successes,
        "success_rate": round(successes / attempts, 4) if attempts else 0.0,
        "picks_per_min": round(successes / (duration / 60.0), 3),
        "bottles_spawned": len(spawned),
        "bottles_in_bin": len(in_bin_at),
        "bottles_on_belt_at_end": on_belt_at_end,
        "bottles_missed": {"total": int(sum(missed.values())), "reasons": dict(sorted(missed.items()))},
        "misses_by_cause": causes,
        "goals_by_predictor": dict(sorted(by_predictor.items())),
        "bottles_unaccounted": audit["unaccounted"],
        "dropped_outside_bin": audit["dropped_outside_bin"],
        "audit": audit,
        "controller_passed": dict(sorted(passed.items())),
        "controller_restarts": max(0, rec.controller_starts - 1),
        "pred_err_mm_p50": round(_percentile(errs, 50), 2),
        "pred_err_mm_p90": round(_percentile(errs, 90), 2),
        # a follow corrected in flight from the wrist camera: how many, and the goals' own errors
        "follow_corrections": int(corrected),
        "goal_pred_err_mm_p50": round(_percentile(goal_errs, 50), 2),
        "goal_pred_err_mm_p90": round(_percentile(goal_errs, 90), 2),
        "arm_early_s": {"p1": _round(_percentile(early, 1), 3), "p50": _round(_percentile(early, 50), 3),
                        "picks": len(early)},
        "horizon_s_p50": round(_percentile([p.horizon for p in sent], 50), 3),
        "perception_latency_ms_p50": round(_percentile(lat, 50) * 1e3, 2),
        "perception_latency_ms_p99": round(_percentile(lat, 99) * 1e3, 2),
        "sim_seconds": round(duration, 2),
        "wall_seconds": round(rec.wall_seconds, 2),
        "real_time_factor": round(duration / rec.wall_seconds, 3) if rec.wall_seconds > 0 else math.nan,
        "camera_frames_used": len(rec.frames),
    }
    if camera is not None and rec.frames:
        m = idf1(rec.frames, rec.truth, camera)
        report["idf1"] = round(m["idf1"], 4) if math.isfinite(m["idf1"]) else math.nan
        report["id_switches"] = m["num_switches"]
    else:
        report["idf1"] = math.nan
    report["toppled"] = toppled(rec, camera)
    est = [s for _, s, v in rec.belt_estimates if v]
    report["belt_speed_estimated_p50"] = round(_percentile(est, 50), 4)
    return {"report": report, "picks": rows}


def markdown(report: dict, scenario: dict, files: Dict[str, str]) -> str:
    r = report
    lines = ["# Station run", "",
             f"Scenario: belt {scenario['belt']['speed']:.2f} m/s ({scenario['belt']['shape']}), bottles every "
             f"{scenario['bottles']['spacing'] * 100:.0f} cm, gripper closing time {scenario['gripper']['closing_time']} s, "
             f"seed {scenario['seed']}, {r['sim_seconds']:.0f} s of sim time "
             f"({r['wall_seconds']:.0f} s wall, real-time factor {r['real_time_factor']}).", ""]
    if r.get("aborted"):
        lines += [f"**The run was aborted**: {r['aborted'].splitlines()[0]} The figures cover what was recorded "
                  "until then.", ""]
    lines += ["| figure | value |", "|---|---|"]
    for k in ("attempts", "successes", "success_rate", "picks_per_min", "bottles_spawned", "bottles_in_bin",
              "pred_err_mm_p50", "pred_err_mm_p90", "horizon_s_p50", "perception_latency_ms_p50",
              "perception_latency_ms_p99", "idf1", "belt_speed_estimated_p50", "real_time_factor"):
        lines.append(f"| {k} | {r.get(k)} |")
    failed = ", ".join(f"{k} {v}" for k, v in r["misses_by_cause"].items() if v)
    lines += ["", "Failed picks by cause: " + (failed or "none"),
              "", "Bottles not in the bin, by reason:"]
    for k, v in r["bottles_missed"]["reasons"].items():
        lines.append(f"- {k}: {v}")
    lines.append(f"- (still on the belt at the end: {r['bottles_on_belt_at_end']})")
    a = r.get("audit")
    if a:
        lines += ["", f"Ground-truth audit: {a['spawned']} spawned = {a['in_bin']} in the bin + {a['missed']} missed + "
                      f"{a['on_belt_or_held_at_end']} on the belt or held at the end + {a.get('removed', 0)} removed "
                      f"{a.get('removed_by') or ''} + {a['unaccounted']} unaccounted "
                      f"{a['unaccounted_ids'] or ''}; dropped outside the bin: {a['dropped_outside_bin']} "
                      f"{a['dropped_outside_bin_ids'] or ''}".rstrip()]
        if a.get("fates"):
            lines.append("Fates: " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in a["fates"].items()))
    if r.get("controller_passed"):
        lines += ["", "Bottles the controller let pass (its pick log): " +
                  ", ".join(f"{k} {v}" for k, v in r["controller_passed"].items())]
    top = r.get("toppled")
    if top and top.get("bottles"):
        lines.append(f"Toppled on the belt: {top['bottles']} bottles {top['ids']}; picks sent at them: "
                     f"{top['attempts']} {top['attempt_numbers'] or ''}; grasped after they fell: {top['grasped']}")
    if r.get("controller_restarts"):
        lines.append(f"Controller restarts: {r['controller_restarts']}")
    if files:
        lines += ["", "Files:"] + [f"- {k}: `{v}`" for k, v in files.items()]
    return "\n".join(lines) + "\n"


def plots(result: dict, rec: Recording, out_dir: str, speed_of=None) -> Dict[str, str]:
    """PNG plots: picks over time (success/fail), prediction errors, perception latency, belt speed."""
    import os

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    rows = result["picks"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    t = [r["result"] - rec.t_start for r in rows]
    ok = [r["success"] for r in rows]
    ax[0, 0].step(t, np.cumsum(ok), where="post", label="successes")
    ax[0, 0].step(t, np.arange(1, len(rows) + 1), where="post", label="attempts")
    ax[0, 0].set_xlabel("sim time (s)")
    ax[0, 0].set_title("picks")
    ax[0, 0].legend()
    e = [r["pred_err_mm"] for r in rows if r["pred_err_mm"] is not None]
    ax[0, 1].hist(e, bins=20)
    ax[0, 1].set_xlabel("prediction error at grasp time (mm)")
    ax[0, 1].set_title("prediction error")
    lat = [f.latency * 1e3 for f in rec.frames]
    ax[1, 0].hist(lat, bins=30)
    ax[1, 0].set_xlabel("perception latency (ms, image stamp to tracks)")
    ax[1, 0].set_title("perception latency")
    if rec.belt_estimates:
        b = np.array([(s - rec.t_start, v) for s, v, ok_ in rec.belt_estimates if ok_]).reshape(-1, 2)
        ax[1, 1].plot(b[:, 0], b[:, 1], ".", ms=2, label="estimated from the camera")
        if speed_of is not None:
            ts = np.linspace(0, rec.t_end - rec.t_start, 200)
            ax[1, 1].plot(ts, [abs(speed_of(x)) for x in ts], "-", label="set (scenario)")
        ax[1, 1].set_xlabel("sim time (s)")
        ax[1, 1].set_ylabel("m/s")
        ax[1, 1].set_title("belt speed")
        ax[1, 1].legend()
    fig.tight_layout()
    path = os.path.join(out_dir, "plots.png")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    files["plots"] = path
    return files
