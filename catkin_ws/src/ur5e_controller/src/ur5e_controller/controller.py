"""The controller's core (ROS-free): from lip detections to tracks, and from a chosen track to a
pick goal (the original's ur5e_controller_node loop, without ROS).

Perception: pixels -> the lip plane (the heights scheme) in the robot's base frame, through the
camera's calibrated model and pose at the image's stamp -> tracks -> the belt's velocity ->
predictions. Frames are used only while the camera is at the observation pose (within a few mm
and a degree): the wrist camera sees the belt from there; elsewhere (while picking) it looks at
other things, and the tracks coast on the belt's motion until it is back.

Picking: the horizon x (how far ahead the bottle is predicted) comes from the planner's own time
estimate: predict at now + x, plan the pick to there, set x = the plan's duration + a margin,
and repeat until it settles (or use a fixed x from the parameters). The close is timed so the
pads touch the lip when it is centred between them: the close starts the time to contact,
T (stroke - d)/stroke, before the predicted arrival (the original started it the full closing
time T before, which at 0.10 m/s leaves no tolerance: see gripper_timing), i.e.
close_gripper_time = arrival + T d / stroke.

Strategy follow (the original's proposal for faster belts): the movement server waits above and
ahead of the bottle, matches its velocity, descends, closes and lifts moving with it. The goal is
the lip's predicted position at the predicted grasp time and its velocity there; the grasp time
comes from the same follow planner the server runs (ur5e_motion.follow), so the prediction is
made for the moment the fingers close.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from .adapt import PassLedger, reason
from .tracking import CameraModel, Track
from .tracking import config as tcfg
from .tracking.prediction import OK

CONFIRMED_STATES = ("confirmed", "coasting", "out_of_view")
#: s the waiting grasp's horizon adds to the planned motion (goal transport, the server's
#: re-planning): what they leave unused the arm spends at the grasp pose (controller.launch
#: horizon_margin; 0.35 until 2026-12-25, docs/controller.md)
HORIZON_MARGIN = 0.20


@dataclass
class PickGoal:
    track_id: int
    lip: np.ndarray            # (3,) predicted lip top in the tracking (base) frame
    arrival: float             # sim time the bottle is predicted there
    horizon: float             # s from `now`
    planned_duration: float    # s of the motion to the grasp pose
    max_duration: float        # s, for the movement goal
    close_gripper_time: float  # sim time (wait); 0 for follow
    method: str
    strategy: str = "wait"
    velocity: Optional[np.ndarray] = None  # (3,) follow: the lip's velocity at `arrival`


def _method(pred) -> str:
    """A goal's prediction method for the pick log: the predictor's name, with the prediction's
    status where it is not plain ("arc: fallback: constant velocity (no fit yet)")."""
    return pred.method if pred.status == OK else f"{pred.method}: {pred.status}"


class FollowCorrection:
    """Corrects a follow pick in flight from the frames the wrist camera takes while the arm moves
    towards the bottle (it still sees it then).

    The goal says where the lip will be at `arrival` and how it moves; each frame's lips on the
    lip plane (the camera's pose at the frame's stamp from TF, as at the observation pose) are
    compared with where the goal puts the lip at that stamp. The nearest within `gate` m is
    taken for the target; after `frames` such frames the median offset (along and across the
    belt) is the correction, given once if it is at least `min_offset` m. Only frames stamped
    `lead` s or more before `arrival` count: the movement server must get the correction before
    the descent (it replans from the moving arm)."""

    def __init__(self, goal: PickGoal, gate: float = 0.012, frames: int = 2, min_offset: float = 0.0015,
                 lead: float = 0.45):
        if goal.velocity is None:
            raise ValueError("a follow correction needs the goal's velocity")
        self.goal = goal
        self.gate, self.frames, self.min_offset, self.lead = float(gate), int(frames), float(min_offset), float(lead)
        self.offsets: List[np.ndarray] = []
        self.done = False
        self.correction: Optional[np.ndarray] = None   # (3,) m, the one given (None: none)

    def predicted(self, stamp: float) -> np.ndarray:
        return np.asarray(self.goal.lip, float) + np.asarray(self.goal.velocity, float) * (stamp - self.goal.arrival)

    def observe(self, stamp: float, points: np.ndarray) -> Optional[np.ndarray]:
        """points (N, 3): the frame's lips on the lip plane (tracking frame). Returns the corrected
        lip position for the goal's `arrival` when a correction is due (once), else None."""
        if self.done or stamp > self.goal.arrival - self.lead:
            return None
        P = np.asarray(points, float).reshape(-1, 3)
        P = P[np.all(np.isfinite(P), axis=1)]
        if not len(P):
            return None
        pred = self.predicted(stamp)
        d = np.linalg.norm(P[:, :2] - pred[:2], axis=1)
        j = int(np.argmin(d))
        if d[j] > self.gate:
            return None
        self.offsets.append(P[j, :2] - pred[:2])
        if len(self.offsets) < self.frames:
            return None
        self.done = True
        r = np.median(np.array(self.offsets), axis=0)
        if float(np.linalg.norm(r)) < self.min_offset:
            return None
        self.correction = np.array([r[0], r[1], 0.0])
        return np.asarray(self.goal.lip, float) + self.correction


class NoGoal(Exception):
    """No pick possible for this track now; `cause` is prediction, timing, reach or blocked
    (another bottle in the open fingers' way)."""

    def __init__(self, cause: str, reason: str):
        super().__init__(reason)
        self.cause = cause


class Perception:
    """Detections -> tracks -> belt velocity -> predictions (one per camera frame)."""

    def __init__(self, camera: CameraModel, cfg: Optional[dict] = None, frame: str = "base",
                 settled_span: float = 1.0, hold_time: float = 10.0, change_sigma: float = 4.0,
                 change_fraction: float = 0.05, settled_travel: float = 0.10, min_settled_span: float = 0.2,
                 renew_for: float = 60.0):
        """settled_span: s of track history a belt estimate needs to be trusted for picking, or
        less (at least min_settled_span) where the lips moved settled_travel m in it: the
        velocity's precision comes from the distance they moved (at 0.5 m/s a lip crosses the
        camera's view in under settled_span);
        hold_time: s the last such estimate stands in while the camera sees too little (the arm
        away picking, just back), once the fresh estimate is valid (min_span of history) and
        agrees with it; if the fresh one disagrees, by more than change_sigma of their combined
        standard deviations and more than change_fraction of the held speed (the belt changed
        speed while the camera was away), the held one is dropped, and picking waits until the
        fresh one has settled. Before the fresh one is valid, the held one is shown but `ready`
        is False. A fresh look that agrees renews it: hold_time then counts from that look, for
        up to renew_for s after the held estimate was measured (a station that picks as soon as
        it can stays at home about half a second, never the settled_span a fresh estimate needs
        at 0.10 m/s: without renewal the held one ran out every other pick, and that pick waited a
        second for a settled fresh one; after renew_for the next look waits for one)."""
        self.settled_span, self.hold_time = float(settled_span), float(hold_time)
        self.settled_travel, self.min_settled_span = float(settled_travel), float(min_settled_span)
        self.change_sigma, self.change_fraction = float(change_sigma), float(change_fraction)
        self.renew_for = float(renew_for)
        self._held_confirmed = -math.inf  # the last fresh look that agreed with the held estimate
        self.belt_changes = 0   # held estimates dropped because the fresh one disagreed
        self._held = None
        self._checked = True    # the belt estimate in use agrees with what the camera sees now
        self._tracks_agree = True  # after a gap: the tracks seen again are where the held estimate put them
        self.gap = 0.5          # s without frames after which the held estimate is checked again
        self.cfg = cfg or tcfg.load()
        self.camera = camera
        self.lip_z = tcfg.heights(self.cfg).lip_plane_z(frame)
        self.tracker = tcfg.make_tracker(self.cfg)
        self.predictor = tcfg.make_predictor(self.cfg)
        self.tracks: List[Track] = []
        self.belt = None
        self.frames = 0
        self.last_stamp = -math.inf   # the newest frame's stamp (s)
        self.back_stamp = -math.inf   # the first frame's after the last gap (the arm back from a pick)
        self.skipped_off_pose = 0
        self.cam_height = math.nan      # m, the camera's centre above the lip plane in the last frame
        self.gone: List[Track] = []     # confirmed tracks the last update dropped (they passed)
        self._confirmed = {}
        self._off_plane = {}            # off_plane's answers for this frame (the tracks, the marker, the pick)

    def update(self, stamp: float, pixels: np.ndarray, T_base_cam: np.ndarray) -> List[Track]:
        before = None
        back = stamp - self.last_stamp > self.gap
        if back:
            self.back_stamp = float(stamp)
        if back and self._held is not None:
            # back after a gap (a pick, a dropout): where the confirmed tracks were last seen
            self._tracks_agree = False
            before = {t.id: (np.array(t.last_measurement.position, float), t.last_seen) for t in self.confirmed()}
        self.cam_height = float(T_base_cam[2, 3]) - self.lip_z
        self._off_plane = {}
        rec = self.camera.reconstruct(np.asarray(pixels, float).reshape(-1, 2), T_base_cam, self.lip_z)
        self.tracks = self.tracker.update(stamp, rec.valid_points(), self.camera.view_checker(T_base_cam))
        if before:
            self._tracks_agree = self._held_explains(before, stamp)
        self.belt = self._settled(self.tracker.belt_velocity(stamp), stamp)
        self.predictor.update(self.tracks, self.belt, stamp)
        self.frames += 1
        self.last_stamp = max(self.last_stamp, float(stamp))
        now = {t.id: t for t in self.confirmed()}
        self.gone = [t for i, t in self._confirmed.items() if i not in now]
        self._confirmed = now
        return self.tracks

    def _settled(self, b, stamp: float):
        """The estimate to use: the fresh one once it rests on settled_span s of history, else
        the last one that did (within hold_time), else the fresh one (maybe invalid)."""
        if self._is_settled(b):  # what the camera sees now, on enough history: checked
            self._held, self._checked = b, True
            self._held_confirmed = -math.inf
            return b
        self._checked = True
        if self._held is not None and stamp - max(self._held.stamp, self._held_confirmed) <= self.hold_time:
            if b is not None and b.valid:
                if self._disagree(b, self._held):
                    self._held = None
                    self.belt_changes += 1
                    return b
                if stamp - self._held.stamp <= self.renew_for:
                    self._held_confirmed = float(stamp)
                return self._held
            # too little fresh history to compare yet (the first frames back): picked with only if
            # the tracks seen again are where the held estimate carried them
            self._checked = self._tracks_agree
            return self._held
        return b

    def _is_settled(self, b) -> bool:
        """Does the estimate rest on enough history: settled_span s, or settled_travel m of the
        lips' motion in at least min_settled_span s?"""
        if b is None or not b.valid:
            return False
        return b.span >= self.settled_span or (b.span >= self.min_settled_span
                                               and b.speed * b.span >= self.settled_travel)

    def _held_explains(self, before, stamp: float, tol: float = 0.006) -> bool:
        """Are the tracks seen again after a gap (at least two) where the held belt estimate
        carried them from where they were last seen (median within `tol` m)? A belt that changed
        speed meanwhile puts them centimetres off, or gives them new IDs."""
        held = self._held
        if held is None or held.motion is None:
            return False
        off = []
        for t in self.confirmed():
            if t.id in before and t.last_seen == stamp:
                p0, t0 = before[t.id]
                expected = held.displace(p0[None], stamp - t0)[0]
                off.append(float(np.linalg.norm(np.asarray(t.last_measurement.position, float)[:2] - expected[:2])))
        return len(off) >= 2 and float(np.median(off)) <= tol

    def _disagree(self, fresh, held) -> bool:
        dv = float(np.linalg.norm(np.asarray(fresh.velocity, float)[:2] - np.asarray(held.velocity, float)[:2]))
        sigma = math.hypot(fresh.speed_std, held.speed_std)
        if not (math.isfinite(dv) and math.isfinite(sigma)):
            return False
        return dv > self.change_sigma * sigma and dv > self.change_fraction * held.speed

    def fresh(self, now: float, max_age: float = 0.5) -> bool:
        """Has a frame been seen in the last `max_age` s? Back from a pick, the tracks and the
        belt estimate are those of before it until the first frames at the observation pose are
        in (the belt may have changed speed meanwhile): nothing is planned from them."""
        return now - self.last_stamp <= max_age

    @property
    def ready(self) -> bool:
        """Is the belt's motion known well enough to pick (a settled estimate, fresh or held)?"""
        return self._is_settled(self.belt) and self._checked

    def fresh_hits(self, track: Track) -> int:
        """Detections of `track` since the camera came back (the first frame after the last gap):
        what the camera has seen of it since the arm's last pick, which may have pushed it."""
        return track.hits_since(self.back_stamp)

    def confirmed(self) -> List[Track]:
        return [t for t in self.tracks if t.id >= 0 and t.status in CONFIRMED_STATES]

    def track(self, track_id: int) -> Optional[Track]:
        for t in self.tracks:
            if t.id == track_id and t.status in CONFIRMED_STATES:
                return t
        return None

    def predict(self, track: Track, stamp: float):
        return self.predictor.predict(track, stamp=stamp)

    def off_plane(self, track: Track, max_dz: float = 0.04, min_speed: float = 0.03, points: int = 15,
                  min_points: int = 6, min_span: float = 0.25) -> Optional[str]:
        """Why `track` is not a lip on the lip plane, or None (on it, or it cannot be told).

        Every detection is reconstructed on the lip plane; one of a point dz below it (the lip of a
        bottle lying on the belt, 0.13 m below) lands on the ray towards the camera, and as the
        belt carries it, its reconstruction moves at H / (H + dz) of the belt's speed, H the
        camera's height above the plane (exactly, for any tilt of a still camera). The track's own
        speed over its last `points` detections (at least `min_points` over `min_span` s) against
        the belt's estimate gives dz; beyond `max_dz` either way it is not a standing bottle's lip.
        Needs the belt moving (`min_speed`): on a still belt nothing is told. Computed once per
        track and frame (the published tracks, the planner and the chooser all ask)."""
        key = (track.id, track.last_seen, max_dz, min_speed, points, min_points, min_span)
        cache = self._off_plane
        if key not in cache:
            cache[key] = self._off_plane_reason(track, max_dz, min_speed, points, min_points, min_span)
        return cache[key]

    def _off_plane_reason(self, track: Track, max_dz: float, min_speed: float, points: int, min_points: int,
                          min_span: float) -> Optional[str]:
        b = self.belt
        H = self.cam_height
        if b is None or not b.valid or not math.isfinite(H) or H <= 0.05 or b.speed < min_speed:
            return None
        ts, P = track.measured_arrays(max_points=points)
        if len(ts) < min_points or ts[-1] - ts[0] < min_span:
            return None
        tc = ts - ts.mean()
        slope = (tc @ (P[:, :2] - P[:, :2].mean(axis=0))) / float(tc @ tc)  # (2,) m/s, least squares
        ratio = float(np.hypot(*slope)) / b.speed
        dz = H * (1.0 / ratio - 1.0) if ratio > 1e-3 else math.inf
        if abs(dz) <= max_dz:
            return None
        where = "below" if dz > 0 else "above"
        return (f"it moves at {ratio:.2f} x the belt's {b.speed:.3f} m/s over its last {len(ts)} detections: its lip "
                f"{abs(dz) * 100:.0f} cm {where} the lip plane (at most {max_dz * 100:.0f})")


def at_pose(T: np.ndarray, T_ref: np.ndarray, max_dist: float = 0.005, max_angle_deg: float = 1.0) -> bool:
    """Is pose T within max_dist (m) and max_angle (deg) of T_ref?"""
    if T_ref is None:
        return True
    d = float(np.linalg.norm(T[:3, 3] - T_ref[:3, 3]))
    c = (np.trace(T_ref[:3, :3].T @ T[:3, :3]) - 1) / 2
    return d <= max_dist and math.degrees(math.acos(max(-1.0, min(1.0, c)))) <= max_angle_deg


class PickPlanner:
    """Turns a track into a pick goal.

    Args:
        planner: ur5e_motion MotionPlanner (the planning frame = the tracking frame).
        closing_time: the gripper's full closing time, *measured* (the movement server's).
        stroke, lip_diameter: m, for the contact-centred close.
        margin: s added to the planned duration for the horizon (goal transport, start-up).
        fixed_horizon: s; > 0 uses it instead of the planner's estimate.
    """

    def __init__(self, planner, closing_time: float, stroke: float = 0.085, lip_diameter: float = 0.020,
                 margin: float = HORIZON_MARGIN, fixed_horizon: float = 0.0, max_horizon: float = 6.0,
                 strategy: str = "wait", follow_cfg=None, finger_width: float = 0.024,
                 finger_thickness: float = 0.020, finger_clearance: float = 0.004):
        if strategy not in ("wait", "follow"):
            raise ValueError(f"strategy must be wait or follow, got {strategy!r}")
        self.planner = planner
        self.strategy = strategy
        self.follow_cfg = follow_cfg
        self.closing_time = float(closing_time)
        self.stroke, self.lip_d = float(stroke), float(lip_diameter)
        self.margin, self.fixed_horizon, self.max_horizon = float(margin), float(fixed_horizon), float(max_horizon)
        # the waiting grasp's open fingers (finger_hit): the finger link's width and its thickness
        # with the pad (robotiq_2f85.yaml: pad 20 mm wide, 8 mm thick, on a 24 mm x 12 mm link),
        # and the clearance kept around them
        self.finger_width, self.finger_thickness = float(finger_width), float(finger_thickness)
        self.finger_clearance = float(finger_clearance)
        # s; the last pick's, for choosing (before the first: about what a pick from home takes; a
        # follow grasps sooner, and a guess too long would put every fast bottle out of reach)
        self.expected_horizon = self.fixed_horizon if self.fixed_horizon > 0 else (2.2 if strategy == "wait" else 1.2)

    def set_strategy(self, strategy: str):
        """Switch wait <-> follow (pick.strategy auto); the horizon guess starts again."""
        if strategy not in ("wait", "follow"):
            raise ValueError(f"strategy must be wait or follow, got {strategy!r}")
        if strategy != self.strategy:
            self.strategy = strategy
            if self.fixed_horizon <= 0:
                self.expected_horizon = 2.2 if strategy == "wait" else 1.2

    @property
    def contact_lead(self) -> float:
        """s between the pads touching a centred lip and the end of a full close."""
        return self.closing_time * self.lip_d / self.stroke

    @property
    def close_lead(self) -> float:
        """s from the start of the close to the pads touching a centred lip."""
        return self.closing_time - self.contact_lead

    @property
    def close_overlap(self) -> float:
        """s the close may start before the arm reaches the grasp pose (motion.yaml
        grasp.close_overlap, at most what leaves the lip close_clearance each side on arrival; the
        movement server allows the same)."""
        cfg = getattr(self.planner, "cfg", None)
        if cfg is None or not hasattr(cfg, "wait_close_overlap"):
            return 0.0
        return float(cfg.wait_close_overlap(self.stroke, self.closing_time, self.lip_d))

    @property
    def arrival_lead(self) -> float:
        """s from the arm reaching the grasp pose to the pads touching the lip: the close's lead
        less the part of it spent on the descent's end."""
        return self.close_lead - self.close_overlap

    def goal(self, perception: Perception, track: Track, now: float, q_now: Sequence[float]) -> PickGoal:
        if not perception.ready:
            raise NoGoal("prediction", "the belt's motion is not settled yet (too little track history)")
        if not perception.fresh(now):
            raise NoGoal("prediction", f"no camera frame for {now - perception.last_stamp:.2f} s (the arm away, or "
                                       "the camera silent): the tracks are not current")
        why = perception.off_plane(track)
        if why is not None:
            raise NoGoal("prediction", f"bottle {track.id} is not on the lip plane (a fallen bottle?): {why}")
        if self.strategy == "follow":
            return self.follow_goal(perception, track, now, q_now)
        return self.wait_goal(perception, track, now, q_now)

    def follow_goal(self, perception: Perception, track: Track, now: float, q_now: Sequence[float],
                    dv: float = 0.2) -> PickGoal:
        """The lip where it will be when the fingers close (the follow plan's grasp time) and its
        velocity there; the start is `margin` s from now (goal transport and planning)."""
        from ur5e_motion.follow import FollowConfig, plan_follow
        from ur5e_motion.trajectory import PlanningError

        cfg = self.follow_cfg or FollowConfig()
        contact, _ = cfg.close_timing(self.closing_time, self.stroke, self.lip_d)  # as the movement server's
        start = now + self.margin
        t_ref = now + (self.fixed_horizon if self.fixed_horizon > 0 else self.expected_horizon)
        plan = None
        for _ in range(3):  # the grasp time depends on where the lip is then: iterate
            a, b = perception.predict(track, t_ref), perception.predict(track, t_ref + dv)
            if not (a.ok and b.ok):
                raise NoGoal("prediction", f"no prediction for bottle {track.id}: {a.status if not a.ok else b.status}")
            v = (np.asarray(b.position) - np.asarray(a.position)) / dv
            try:
                plan = plan_follow(self.planner, q_now, a.position, t_ref, v, start, contact, cfg,
                                   max_duration=self.max_horizon)
            except PlanningError as e:
                raise NoGoal("reach", f"bottle {track.id}: {e}") from e
            if abs(plan.t_grasp - t_ref) < 0.01:
                break
            t_ref = plan.t_grasp
        a, b = perception.predict(track, plan.t_grasp), perception.predict(track, plan.t_grasp + dv)
        if not (a.ok and b.ok):
            raise NoGoal("prediction", f"no prediction for bottle {track.id} at the grasp time")
        v = (np.asarray(b.position) - np.asarray(a.position)) / dv
        h = plan.t_grasp - now
        self.expected_horizon = h
        return PickGoal(track.id, np.asarray(a.position, float), plan.t_grasp, h, plan.t_grasp - start,
                        max_duration=h + 0.5, close_gripper_time=0.0, method=_method(a), strategy="follow",
                        velocity=v)

    def _wait_plan(self, q_now, where, what: str):
        """The waiting grasp's checks: the horizon h at which the arm, leaving now, meets the lip
        at `where(h)` (a fixed point: the motion's duration + margin + close lead; or the fixed
        horizon), within max_horizon, with approach, grasp and lift in reach. Returns (h, the
        lip's position at h, the plan); raises NoGoal (timing, reach, or what `where` raises).
        `what` names the lip in the reasons."""
        from ur5e_motion.trajectory import PlanningError

        h = self.fixed_horizon if self.fixed_horizon > 0 else self.expected_horizon
        for _ in range(4):
            pos = np.asarray(where(h), float)
            try:
                plan = self.planner.plan_pick(q_now, pos)
            except PlanningError as e:
                raise NoGoal("reach", f"{what} at {np.round(pos, 3).tolist()}: {e}") from e
            need = plan.duration + self.margin + self.arrival_lead
            if self.fixed_horizon > 0 or abs(need - h) < 0.03:
                break
            h = need
        if self.fixed_horizon > 0 and plan.duration + 0.1 + self.arrival_lead > h:
            raise NoGoal("timing", f"the motion takes {plan.duration:.2f} s and the close {self.arrival_lead:.2f} s more, "
                                   f"more than the fixed horizon {h:.2f} s")
        if h > self.max_horizon:
            raise NoGoal("timing", f"horizon {h:.2f} s is beyond {self.max_horizon} s")
        if not self.reachable(pos, q_now):
            raise NoGoal("reach", f"{what} at {np.round(pos, 3).tolist()}: the lift after the grasp leaves the "
                                  "reachable space")
        return h, pos, plan

    def wait_goal(self, perception: Perception, track: Track, now: float, q_now: Sequence[float]) -> PickGoal:
        # the close must start after the arm is there and at least now + transport
        preds = []

        def where(h):
            pred = perception.predict(track, now + h)
            if not pred.ok:
                raise NoGoal("prediction", f"no prediction for bottle {track.id}: {pred.status}")
            preds.append(pred)
            return pred.position

        h, pos, plan = self._wait_plan(q_now, where, f"bottle {track.id}")
        self.expected_horizon = h
        arrival = now + h  # the lip is at the predicted point, centred between the pads as they touch it
        close = arrival + self.contact_lead  # the end of a full close (the movement server's close_gripper_time)
        hit = self.finger_hit(perception, track, pos, now + plan.trajectory.phase_end("approach"),
                              close - self.closing_time)
        if hit is not None:
            raise NoGoal("blocked", hit)
        # the arm must be at the grasp pose at most close_overlap after the close starts (close - closing_time)
        return PickGoal(track.id, pos, arrival, h, plan.duration,
                        max_duration=h - self.arrival_lead - 0.02, close_gripper_time=close, method=_method(preds[-1]))

    def finger_hit(self, perception: Perception, track: Track, lip: np.ndarray, t_low: float,
                   t_close: float, step: float = 0.04) -> Optional[str]:
        """Would another bottle run into an open finger of the waiting grasp? The fingers, fully
        open, come down around `lip` (the target's, planning frame) from t_low (the descent's
        start, the approach goal sent at once) and stand there until t_close (the close starts).
        A bottle the belt carries into a finger's footprint (the link and pad, widened by its
        lip's radius + `finger_clearance`) in that time stops the arm on its way down (the arm
        controller then aborts the approach: the soak of 2026-12-24) or is pinned or knocked over.
        Not checked: the close itself (the pads, force-limited, push a neighbour's lip aside) and
        after it (the held bottle stops the ones behind it). Returns the reason with its figures,
        or None. Camera-only: the other bottles' tracks and their predictions."""
        up = np.asarray(self.planner.up, float)
        c = np.asarray(self.planner.R_tool, float)[:, 0]          # the fingers' closing direction
        c = c - up * float(c @ up)
        c /= np.linalg.norm(c)
        w = np.cross(up, c)                                        # along the pads' width
        lip = np.asarray(lip, float)
        times = np.arange(t_low, max(t_close, t_low) + 1e-9, step)
        half = 0.5 * float(self.planner.cfg.gripper_open_gap)     # the pads' inner faces
        r = 0.5 * self.lip_d + self.finger_clearance
        lo, hi, along = half - r, half + self.finger_thickness + r, 0.5 * self.finger_width + r
        for other in perception.confirmed():
            if other.id == track.id:
                continue
            a, b = perception.predict(other, times[0]), perception.predict(other, times[-1])
            if not (a.ok and b.ok):
                continue
            pa, pb = np.asarray(a.position, float) - lip, np.asarray(b.position, float) - lip
            seg = pb - pa  # quick test: does the straight line between the ends come near the fingers?
            s = float(np.clip(-(pa @ seg) / max(float(seg @ seg), 1e-12), 0.0, 1.0))
            near = pa + s * seg
            if np.linalg.norm(near - up * float(near @ up)) > hi + 0.05:
                continue
            for t in times:
                p = perception.predict(other, t)
                if not p.ok:
                    continue
                d = np.asarray(p.position, float) - lip
                u, v = abs(float(d @ c)), abs(float(d @ w))
                if v < along and lo < u < hi:
                    return (f"bottle {other.id} would run into an open finger {t_close - t:.2f} s before the close "
                            f"starts ({u * 1000:.0f} mm across the fingers from the target's lip, {v * 1000:.0f} mm "
                            f"along; the pads' inner faces at {half * 1000:.1f} mm)")
        return None

    def feasible(self, q_now, lip: np.ndarray, velocity: np.ndarray) -> bool:
        """Could a pick be planned now, from q_now, of a lip at `lip` now moving at the constant
        `velocity` (the belt's)? The goal's own checks (wait: _wait_plan, as wait_goal; follow:
        the follow plan, from now + margin), without a track: the observation pose's reach
        analysis (adapt.plan_view)."""
        from ur5e_motion.follow import FollowConfig, plan_follow
        from ur5e_motion.trajectory import PlanningError

        lip, v = np.asarray(lip, float), np.asarray(velocity, float)
        try:
            if self.strategy == "follow":
                cfg = self.follow_cfg or FollowConfig()
                contact, _ = cfg.close_timing(self.closing_time, self.stroke, self.lip_d)
                plan_follow(self.planner, q_now, lip, 0.0, v, self.margin, contact, cfg, max_duration=self.max_horizon)
            else:
                self._wait_plan(q_now, lambda h: lip + v * h, "the lip")
            return True
        except (PlanningError, NoGoal):
            return False

    def reachable(self, lip: np.ndarray, q_now) -> bool:
        from ur5e_motion.trajectory import PlanningError

        """Are the approach, grasp and lift poses for a lip at `lip` within the arm's reach?"""
        cfg, up = self.planner.cfg, self.planner.up
        grasp = lip - up * cfg.grasp_depth
        try:
            for p in (grasp + up * cfg.approach_height, grasp, grasp + up * cfg.lift_height):
                self.planner.ik(p, q_now)
        except PlanningError:
            return False
        return True


def choose_auto(perception: Perception, picker: PickPlanner, now: float, q_now, rng: np.random.Generator,
                done: set, lookahead: Optional[float] = None, min_hits: int = 6,
                slack: float = 0.5, min_fresh_hits: int = 3, max_age: float = 0.15,
                passed: Optional[Dict[str, int]] = None, ledger: Optional[PassLedger] = None) -> Optional[Track]:
    """A random confirmed, not yet attempted track whose lip will be reachable `lookahead` s from
    now (default: the picker's last horizon, the time a pick takes to get there), detected at
    least `min_fresh_hits` times since the camera came back from the last pick and in a frame of
    the last `max_age` s before the newest one. A track only carried on from before the pick (not
    seen since, or seen once or twice) is not chosen: the pick's fingers may have pushed that
    bottle, and a pushed bottle's new detections are a new track while the old one coasts on
    where it was (0 disables the check). `passed`, if given, counts the confirmed tracks passed
    over by why: "attempted", "few hits", "not seen again", "out of reach"; `ledger`, if given,
    gets each passed-over track's reason (adapt.REASONS) with its figures."""
    note = ledger.note if ledger is not None else (lambda tid, r: None)
    if not perception.ready or not perception.fresh(now):  # the belt's motion not settled yet (start-up), or
        if ledger is not None:                              # no frame since the arm came back
            b = perception.belt
            if not perception.ready:
                r = reason("settling", f"{b.span:.2f} s of track history at {b.speed:.3f} m/s" if b is not None and b.valid
                           else "no valid belt velocity yet")
            else:
                r = reason("no_frame", f"the newest is {now - perception.last_stamp:.2f} s old")
            ledger.note_all([t.id for t in perception.confirmed() if t.id not in done], r)
        return None
    pred = getattr(perception, "predictor", None)
    if not getattr(pred, "settled", True):  # prediction auto: is the belt straight or curved?
        if ledger is not None:
            ledger.note_all([t.id for t in perception.confirmed() if t.id not in done],
                            reason("shape", f"{pred.reason}"))
        return None
    if lookahead is None:
        lookahead = picker.expected_horizon
    cands = []
    passed = {} if passed is None else passed

    def skip(why: str):
        passed[why] = passed.get(why, 0) + 1

    speed = perception.belt.speed if perception.belt is not None else math.nan
    for t in perception.confirmed():
        if t.id in done:
            skip("attempted")
            continue
        if t.hits < min_hits:
            skip("few hits")
            note(t.id, reason("few_hits", f"{t.hits} of the {min_hits} a pick needs"))
            continue
        fresh = perception.fresh_hits(t)
        if min_fresh_hits > 0 and (fresh < min_fresh_hits or perception.last_stamp - t.last_seen > max_age):
            skip("not seen again")
            age = perception.last_stamp - t.last_seen
            if fresh < min_fresh_hits:
                note(t.id, reason("few_fresh", f"{fresh} since the camera came back (a pick needs {min_fresh_hits})"))
            elif ledger is not None:  # out of view: it keeps the reason it had while in view
                ledger.note(t.id, reason("few_fresh", f"not in the newest frames (last seen {age:.2f} s before)"),
                            keep=True)
            continue
        why = perception.off_plane(t)
        if why is not None:  # a fallen bottle, seen from above, is not a lip to grasp
            skip("off plane")
            note(t.id, reason("off_plane", why))
            continue
        # reachable where the pick will be, and still a little later (the goal's own horizon may
        # come out longer than the last one)
        p, p2 = perception.predict(t, now + lookahead), perception.predict(t, now + lookahead + slack)
        if p.ok and p2.ok and picker.reachable(p.position, q_now) and picker.reachable(p2.position, q_now):
            cands.append(t)
        else:
            skip("out of reach")
            where = (f"predicted at ({p.position[0]:.3f}, {p.position[1]:.3f}) in {lookahead:.2f} s" if p.ok
                     else f"no prediction ({p.status})")
            note(t.id, reason("reach", f"{where}, belt {speed:.3f} m/s, strategy {picker.strategy}"))
    if not cands:
        return None
    chosen = cands[int(rng.integers(len(cands)))]
    for t in cands:
        if t is not chosen:
            note(t.id, reason("not_chosen", f"one of {len(cands)} reachable, one bottle at a time, at random"))
    return chosen


def auto_goal(perception: Perception, picker: PickPlanner, now: float, q_now, rng: np.random.Generator,
              done: set, tries: int = 4, reasons: Optional[list] = None, refused: Optional[dict] = None,
              ledger: Optional[PassLedger] = None, **kw):
    """Auto mode's pick: a random candidate of choose_auto whose pick goal can be made; candidates
    for which it cannot (NoGoal: the plan's own horizon puts it out of reach, say) are passed
    over, not attempted, and may be chosen again later (their reasons appended to `reasons`, kept
    by track id in `refused`, and noted in `ledger`). Returns (track, goal) or None."""
    skipped = set(done)
    for _ in range(tries):
        t = choose_auto(perception, picker, now, q_now, rng, skipped, ledger=ledger, **kw)
        if t is None:
            return None
        try:
            return t, picker.goal(perception, t, now, q_now)
        except NoGoal as e:
            skipped.add(t.id)
            if reasons is not None:
                reasons.append(str(e))
            if refused is not None:
                refused[t.id] = str(e)
            if ledger is not None:
                ledger.note(t.id, reason("reach" if e.cause in ("reach", "timing") else
                                         "blocked" if e.cause == "blocked" else "no_goal", str(e)))
    return None
