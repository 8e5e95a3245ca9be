"""The station sets itself up for the belt it sees (ROS-free): the pick strategy from the measured
speed, and honest reasons for every bottle that passed without a pick.

Strategy (``pick.strategy: auto``): a waiting grasp closes at the predicted point; a bottle later
or earlier than predicted by more than the pads' catch window, (w + d) / 2 along the belt, is
missed (ur5e_motion.gripper_timing). The window is fixed in metres, so it shrinks in time as the
belt speeds up. The speed at which the original's timed close has no margin left,

    v_c = (w + d) stroke / (2 T d)          (T: the gripper's *measured* closing time)

is about 0.10 m/s for the 2F-85. The station's centred close keeps a margin beyond it, but the
measured figures (results/) show it going: the waiting grasp places 0.97 at 0.10 m/s, 0.75 at
0.20 and 0.81 at 0.30 while following places 1.00, 1.00 and 0.98. So ``auto`` waits up to
``up`` x v_c (1.3: 0.13 m/s) and follows beyond it, and returns to waiting only below ``down`` x
v_c (1.1: 0.11 m/s): the hysteresis keeps a belt measured at 0.12 +- 0.01 m/s from flipping the
strategy between picks, and the operating point (0.10 m/s) keeps the strategy it was measured
with. Explicit ``wait`` or ``follow`` is never changed.

Reasons (``PassLedger``): each time auto mode looks for a bottle, every confirmed track it passed
over gets the reason it was passed over *then* (choose_auto, auto_goal); when the track leaves,
its reason is its last one, or "the arm was busy" when a pick kept the arm away for most of the
time it was tracked. While nothing has been attempted for ``quiet_period`` s (sim time) and
bottles pass, ``summary`` gives one line with the counts by reason.
"""
from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass
from typing import Deque, Dict, Iterable, Optional, Tuple

import numpy as np

#: reason keys (PickEvent.cause of a "passed" event, and the pick log's `cause` column) and their words
REASONS = {
    "settling": "no settled belt estimate",
    "shape": "the belt's shape not measured yet",
    "no_frame": "no fresh camera frame",
    "few_hits": "too few detections",
    "few_fresh": "too few fresh detections",
    "off_plane": "not on the lip plane (a fallen bottle?)",
    "reach": "not reachable in time from this pose at this speed",
    "no_goal": "no pick goal could be made",
    "blocked": "another bottle would run into the waiting fingers",
    "not_chosen": "not chosen among the reachable ones",
    "busy": "the arm was busy",
    "manual": "not selected (manual mode)",
    "stopped": "the station was stopped",
    "unseen": "never considered (the controller did not look for a bottle while it was tracked)",
}


@dataclass(frozen=True)
class Reason:
    key: str    # one of REASONS
    text: str   # the words, with the figures (REASONS[key] + detail)


def reason(key: str, detail: str = "") -> Reason:
    if key not in REASONS:
        raise ValueError(f"unknown reason {key!r}; known: {sorted(REASONS)}")
    return Reason(key, REASONS[key] + (f": {detail}" if detail else ""))


class PassLedger:
    """Why each confirmed track was last passed over, and why the tracks that left were.

    note(): a track was passed over now, and why (the latest wins). passed(): the track left the
    tracker unpicked; its reason (counted for the summary). summary(): the counts by reason of the
    bottles that passed since the last attempt, when none was made for quiet_period s."""

    def __init__(self, quiet_period: float = 30.0, keep: int = 2000):
        self.quiet_period = float(quiet_period)
        self._last: Dict[int, Reason] = {}
        self._recent: Deque[Tuple[float, str]] = deque(maxlen=keep)  # (stamp, key) of passed bottles
        self.last_attempt = -math.inf
        self.started = None
        self.counts: Counter = Counter()  # all passed bottles by reason, since the start

    def note(self, track_id: int, r: Reason, keep: bool = False):
        """keep: only if the track has no reason yet (a track out of view keeps the one it had in view)."""
        if keep and int(track_id) in self._last:
            return
        self._last[int(track_id)] = r

    def note_all(self, track_ids: Iterable[int], r: Reason):
        for t in track_ids:
            self.note(t, r)

    def attempted(self, stamp: float, track_id: Optional[int] = None):
        self.last_attempt = float(stamp)
        if track_id is not None:
            self._last.pop(int(track_id), None)

    def passed(self, track_id: int, created: float, last_seen: float, busy_spans=(), manual: bool = False) -> Reason:
        """The reason for a track that left (created .. last_seen: the sim times it was tracked);
        busy_spans: [start, end] sim times the arm was picking (end None: still)."""
        r = self._last.pop(int(track_id), None)
        t0, t1 = float(created), float(last_seen)
        busy = sum(max(0.0, min(t1, e if e is not None else t1) - max(t0, b)) for b, e in busy_spans)
        if t1 > t0 and busy >= 0.5 * (t1 - t0):
            r = reason("busy", f"with other picks for {busy:.1f} of the {t1 - t0:.1f} s it was tracked")
        elif manual:
            r = reason("manual")
        elif r is None:
            r = reason("unseen")
        self._recent.append((t1, r.key))
        self.counts[r.key] += 1
        return r

    def summary(self, now: float) -> str:
        """'' while an attempt was made in the last quiet_period s (or bottles have not passed);
        else one line: how many bottles passed without an attempt since, by reason."""
        if self.started is None:
            self.started = float(now)
        since = max(self.last_attempt, self.started)
        if now - since < self.quiet_period:
            return ""
        c = Counter(k for s, k in self._recent if s >= since)
        if not c:
            return ""
        parts = ", ".join(f"{n} {REASONS[k]}" for k, n in c.most_common())
        return f"no pick attempted for {now - since:.0f} s; {sum(c.values())} bottles passed: {parts}"


class StrategyChooser:
    """``pick.strategy: auto``: wait or follow from the measured belt speed (see the module
    docstring). stroke, finger_width, lip_diameter in m."""

    def __init__(self, stroke: float = 0.085, finger_width: float = 0.020, lip_diameter: float = 0.020,
                 up: float = 1.3, down: float = 1.1, initial: str = "wait"):
        if not (up >= down > 0):
            raise ValueError(f"need up >= down > 0, got up {up}, down {down}")
        if initial not in ("wait", "follow"):
            raise ValueError(f"initial strategy must be wait or follow, got {initial!r}")
        if not (stroke > lip_diameter > 0 and finger_width > 0):
            raise ValueError("need stroke > lip diameter > 0 and a positive finger width")
        self.stroke, self.w, self.d = float(stroke), float(finger_width), float(lip_diameter)
        self.up, self.down = float(up), float(down)
        self.strategy = initial
        self.reason = f"{initial} until the belt's speed is measured"

    def crossover(self, closing_time: float) -> float:
        """m/s at which a waiting grasp timed the original's way has no margin (gripper_timing)."""
        return (self.w + self.d) / 2 * self.stroke / (float(closing_time) * self.d)

    def update(self, speed: float, closing_time: float) -> bool:
        """A new speed measurement (m/s, settled); True if the strategy changed (see .reason)."""
        if not (math.isfinite(speed) and math.isfinite(closing_time) and closing_time > 0):
            return False
        vc = self.crossover(closing_time)
        new = self.strategy
        if self.strategy == "wait" and speed > self.up * vc:
            new = "follow"
        elif self.strategy == "follow" and speed < self.down * vc:
            new = "wait"
        if new == "follow":
            why = (f"belt {speed:.3f} m/s is above {self.down * vc:.3f} m/s: follow" if new == self.strategy else
                   f"belt {speed:.3f} m/s is above {self.up * vc:.3f} m/s ({self.up:g} x {vc:.3f} m/s, where a waiting "
                   f"grasp timed the original's way has no margin with a {closing_time:.3f} s close): follow")
        else:
            why = (f"belt {speed:.3f} m/s is at most {self.up * vc:.3f} m/s ({self.up:g} x {vc:.3f} m/s for a "
                   f"{closing_time:.3f} s close): wait")
        changed = new != self.strategy
        self.strategy, self.reason = new, why
        return changed


@dataclass
class ViewPlan:
    """An observation pose for the measured belt (plan_view)."""

    joints: np.ndarray
    tilt_deg: float          # the camera turned this far upstream from the default pose
    seen: Tuple[float, float]  # m along the belt (from the tracks' mean position, downstream +) the camera sees
    window: float            # s a bottle is in view, detected often enough, and pickable from this pose
    rate_needed: float       # Hz the camera would need for `min_window` at the best pose (0: enough)
    min_hits: int            # detections of a track before it is picked, for this plan
    ok: bool
    reason: str
    speed: float             # m/s the plan is for


def plan_view(picker, kin_tool0, q_default, T_tool0_cam, camera, lip_z: float, p0, velocity, rate: float,
              min_hits: int = 6, latency: float = 0.1, min_window: float = 0.1, max_tilt_deg: float = 25.0,
              step_deg: float = 2.5, limits=None, ds: float = 0.02, min_hits_floor: int = 3) -> ViewPlan:
    """See _plan_view; when no tilt gives min_window with `min_hits` detections, fewer are tried
    (down to min_hits_floor: a track's position from 3 detections, its velocity from the belt's
    estimate over all tracks) before the camera is said to be too slow."""
    vp, cache = None, {}
    for hits in range(int(min_hits), int(min(min_hits_floor, min_hits)) - 1, -1):
        vp = _plan_view(picker, kin_tool0, q_default, T_tool0_cam, camera, lip_z, p0, velocity, rate, hits, latency,
                        min_window, max_tilt_deg, step_deg, limits, ds, cache)
        if vp.ok:
            return vp
    return vp


def _plan_view(picker, kin_tool0, q_default, T_tool0_cam, camera, lip_z: float, p0, velocity, rate: float,
               min_hits: int, latency: float, min_window: float, max_tilt_deg: float,
               step_deg: float, limits, ds: float, cache: dict) -> ViewPlan:
    """The observation pose for a belt moving at `velocity` (base frame, m/s) through p0 (a point on
    the lips' path, base frame): the least camera tilt upstream (about the horizontal axis across
    the belt through the camera's centre, ur5e_motion.observation.tilted_view_joints) from
    q_default at which a bottle, once the camera has had (min_hits + 1) frames of it at `rate` Hz
    plus `latency` s, is still in view and pickable (picker.feasible: the goal's own planning from
    that pose) for at least `min_window` s. The default pose itself (tilt 0) when it suffices.
    None suffices: the pose with the longest window, ok False, and the frame rate that would
    give min_window there (rate_needed), said in `reason`.

    The tilt is limited to max_tilt_deg (25): beyond it the lips are seen at grazing angles the
    detector was not trained on and the lip plane's reconstruction error grows with the slant; the
    camera's mount is calibrated, so any arm pose is covered by the calibration."""
    from ur5e_motion.errors import MotionError
    from ur5e_motion.observation import tilted_view_joints

    v = np.asarray(velocity, float).copy()
    v[2] = 0.0
    speed = float(np.linalg.norm(v))
    if not (speed > 1e-3 and rate > 0):
        raise ValueError(f"need a moving belt and a camera rate, got {speed:.4f} m/s, {rate} Hz")
    u = v / speed
    axis = np.cross([0.0, 0.0, 1.0], u)  # positive turns the optical axis upstream (-u)
    p0 = np.array([p0[0], p0[1], lip_z], float)
    t_need = (min_hits + 1) / rate + latency
    s = np.arange(-1.5, 1.5 + 1e-9, 0.005)
    line = p0 + s[:, None] * u
    best = None
    tilt = 0.0
    while tilt <= max_tilt_deg + 1e-9:
        if tilt not in cache:  # the pose, what it sees and where a pick is feasible from it (planning: the cost)
            try:
                q = (np.asarray(q_default, float) if tilt == 0 else
                     tilted_view_joints(kin_tool0, q_default, T_tool0_cam, np.eye(4), tilt, axis, limits))
            except MotionError:
                cache[tilt] = None
            else:
                inside = camera.in_view(line, kin_tool0.fk(q) @ T_tool0_cam, 20.0)
                if inside.any():
                    s_in, s_out = float(s[inside].min()), float(s[inside].max())
                    cache[tilt] = (q, s_in, s_out, [x for x in np.arange(s_in, s_out + 1e-9, ds)
                                                    if picker.feasible(q, p0 + x * u, v)])
                else:
                    cache[tilt] = None
        if cache[tilt] is not None:
            q, s_in, s_out, ok_s = cache[tilt]
            # pickable stretch of the view, from where a bottle is first ready (seen long enough)
            s_ready = s_in + speed * t_need
            reach = [x for x in ok_s if x >= s_ready]
            window = (max(reach) - s_ready) / speed if reach else 0.0
            # with every frame counted: how long a bottle is in view and pickable at all
            span = (max(ok_s) - s_in) / speed if ok_s else 0.0
            cand = (window, tilt, q, (s_in, s_out), span)
            if best is None or (window, span) > (best[0] + 1e-9, best[4] + 1e-9):
                best = cand
            if window >= min_window:
                break
        tilt += step_deg
    if best is None:
        raise ValueError("the camera sees none of the belt's path from any pose tried")
    window, tilt, q, seen, span = best
    ok = window >= min_window
    rate_needed = 0.0
    if not ok:
        avail = span - latency - min_window
        rate_needed = (min_hits + 1) / avail if avail > 0 else math.inf
    where = "the default observation pose" if tilt == 0 else f"the camera turned {tilt:g} deg upstream"
    reason_ = (f"{where}: a bottle at {speed:.3f} m/s is in view from {seen[0]:+.2f} to {seen[1]:+.2f} m and pickable "
               f"for {window:.2f} s after {min_hits + 1} frames at {rate:.1f} Hz (strategy {picker.strategy}, "
               f"{min_hits} detections before a pick)")
    if not ok:
        reason_ += (f"; too short (at least {min_window:.2f} s): the camera needs "
                    + (f"{rate_needed:.0f} Hz" if math.isfinite(rate_needed) else "a view further upstream")
                    + f" for this belt, it gives {rate:.1f} Hz")
    return ViewPlan(np.asarray(q, float), float(tilt), seen, float(window), float(rate_needed), int(min_hits), bool(ok),
                    reason_, speed)
