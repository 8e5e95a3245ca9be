"""A pick that follows the bottle: the gripper grasps while moving with it (ROS-free).

The original waits: the gripper stands open above the belt at the predicted point and closes as
the bottle arrives between the fingers. Its section 5.4 notes that this limits the belt speed by
the gripper's closing time (0.85 s for the 2F-85; see gripper_timing.py: the catch window
vanishes at about 0.10 m/s) and proposes instead to move with the bottle while closing. This
module plans that motion; the relative velocity between pads and lip is zero while they close,
so the closing time no longer limits the belt speed, only the arm's reach along the belt does.

With the TCP orientation fixed (the planner's tool orientation), p_b(t) the grasp point (the
lip's predicted position, constant velocity v, planar, v^ its direction, less grasp_depth) and
t_s the start of the follow, there are two modes (FollowConfig.mode):

"intercept" (the default): the joint-space approach ends moving.
  approach  one jerk-limited joint-space motion (Ruckig) from the current joints at rest to the
            start state at exactly t_s: the TCP approach_height above p_b(t_s), its velocity v
            (the joints' velocity and acceleration those of the follow path there), so the TCP
            meets the bottle already moving with it; no dwell, no speed ramp, no lead
  descend   moving with the bottle, down to the grasp pose (grasp_depth below the lip's top)
  hold      still moving with it at the grasp pose: the gripper closes (sent at t_grasp), for
            its closing time plus a margin
  lift      moving with it, up by lift_height (the bottle leaves the belt at the belt's speed)
            and lift_aside across the belt towards the arm's base, so that the next bottle,
            which gains on the held one while the arm stops, passes beside it
  stop      at lift height the speed ramps down to 0 (a quintic over T = |v| / acceleration),
            the arm ends at rest
  The joints' acceleration at t_s is the follow path's (the IK's second difference along
  p + v t), not 0: the TCP's acceleration is then 0 there and the joint acceleration continuous.
  A joint-space motion that ends moving can swing the TCP: the approach is sampled and refused
  if the TCP comes lower than APPROACH_DIP below the start point (into the bottles), if the open
  pads, while lower than the lips' tops, leave the corridor across the belt in which a lip
  passes between them (PAD_REACH, LIP_CLEARANCE), if a joint leaves its limits, or if it collides
  with the station. Where Ruckig has no profile of exactly t_s - now (a duration inside a
  blocked interval) the start moves to the end of the profile it returns.

"match" (the first design): the approach ends at rest.
  approach  joint-space motion from the current joints, at rest, to the follow start point
  dwell     at rest there until the follow starts at t_s
  match     the TCP accelerates along v^ from 0 to |v| (a smooth, quintic ramp of the speed over
            T_m = |v| / acceleration); it starts `lead` ahead of the bottle, downstream, which the
            bottle gains on it while it accelerates (lead = |v| T_m - the ramp's distance), so at
            t_matched the TCP is exactly above the lip, approach_height above the grasp pose
  descend, hold, lift, stop as above.
  The bottle travels while the arm accelerates from rest twice (approach, match) and dwells:
  at 0.3 m/s and more the start must be planned while the bottle is upstream of the camera's view.

The start is grasp_time's (if given and the arm can be there by then: the controller predicted
the lip for that time) or else the earliest, t_s >= now + approach duration + start_margin, found by a fixed-point
iteration (the approach's time-optimal duration depends on the start state, which moves with
t_s); in intercept mode the approach is then stretched (Ruckig's minimum_duration) to end
exactly at t_s. The follow part is sampled on a time grid, every sample solved by the
closed-form IK seeded by the previous one; joint velocities and accelerations come from finite
differences. Nothing is slowed down to fit the limits (the timing must match the bottle's): a
follow beyond the arm's reach, through a singularity, or faster than the joint limits is refused
with the phase that fails. Only while the bottle is still upstream (the follow path's middle
before the arm's base) is a later start tried (the approach then takes longer): the first that
works, up to 10 s (or max_duration) ahead.

The follow path is |v| (descend_time + closing_time + hold_margin + lift_time) + |v|^2 / (2 a)
long (intercept; match adds |v|^2 / (2 a) for its ramp), closing_time being the time from the
grasp pose to the pads on the lip: with motion.yaml's defaults (the fingers at approach_gap, the
close sent while descending, contact_delay 0.05 s) about 0.26 m at 0.3 m/s and 0.48 m at
0.5 m/s; fully open, with the close sent at the grasp pose (0.65 s to the lip), 0.44 and 0.78 m. On the
station's belt (its centre line 0.5 m from the base) the stop at lift height must end by about
world x = +0.6 (beyond, the elbow's accelerations grow past the limits, then the arm runs out of
reach), so the bottle travels |v| (approach + follow) before that: from the home pose the
approach alone takes about 0.7-0.8 s. motion.yaml's follow section lists the latest bottle
positions at planning time that work for each speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import List, Optional, Sequence, Tuple

import numpy as np
from ruckig import InputParameter

from .config import _load
from .errors import MotionError, UnreachableError
from .planner import MotionPlanner
from .trajectory import JointTrajectory, PlanningError, _calculate, _time_grid, joint_motion
from .trajectory import _sample as _sample_profile

#: the follow's modes: the approach ends moving with the bottle / at rest, then a speed ramp
MODES = ("intercept", "match")
#: largest joint step (rad) between consecutive samples of the follow (else the arm would flip)
MAX_STEP = 0.15
#: finite-difference accelerations are refused beyond this multiple of the planning limits
ACCELERATION_TOLERANCE = 1.25
#: the fixed-point iteration of the start time stops when the slack beyond start_margin is in [0, this)
START_TOLERANCE = 1e-3
#: a follow that fails while the bottle is still upstream (the path's middle before the arm's base) is
#: tried again later by the time the bottle takes for START_DISTANCE m (at least START_STEP s), up
#: to START_HORIZON s (or max_duration) from now
START_DISTANCE, START_STEP, START_HORIZON = 0.02, 0.02, 10.0
#: m: an intercepting approach may not bring the TCP lower than this below the follow's start point
APPROACH_DIP = 0.005
#: m: while an intercepting approach has the pads (reaching PAD_REACH below the TCP) lower than the
#: lip's top, the TCP must stay within gripper_open_gap / 2 - LIP_CLEARANCE (the lip's radius and a
#: margin) of the bottles' line across the belt, so an open finger never sweeps into a lip from the side
PAD_REACH, LIP_CLEARANCE = 0.020, 0.018
#: s: the time step of the finite differences of the IK giving the follow's start velocity and acceleration
START_EPS = 1e-3


@dataclass
class FollowConfig:
    """motion.yaml's `follow:` section (lengths m, times s).

    mode: "intercept" (the approach ends above the bottle moving with it) or "match" (the
        approach ends at rest ahead of it, then a speed ramp); see the module's docstring.
    acceleration: mean acceleration (m/s^2) of the speed ramps along the belt (match: from 0 to
        |v|; both: the stop at the end), T = |v| / a; the ramp is a quintic smoothstep, so its
        peak is 1.875 a (and its jerk stays bounded).
    approach_height: above the grasp pose at the follow's start; None: motion.yaml's grasp.approach_height.
    descend_time / lift_time: the smooth (quintic) descent to / rise from the grasp pose.
    hold_margin: held at the grasp pose for the gripper's closing time plus this, then lifted.
    lift_height: risen this far above the grasp pose; None: motion.yaml's grasp.lift_height.
    lift_aside: moved this far across the belt, towards the arm's base, during the lift (still
        moving with the bottle along it), so that the stop after it does not meet the next
        bottle: the held bottle hangs among its neighbours' bodies at lift height, and while the
        arm slows the next one gains |v|^2 / (2 acceleration) on it. 0: straight up.
    approach_gap: m, the fingers' gap during the approach (set before it; the place leaves
        release_gap); None: fully open. The close is then timed so the pads reach the lip
        contact_delay s after the TCP reaches the grasp pose (close_timing): the stroke left is
        short, so the hold (and the follow path) is shorter. Still the gripper's own speed.
    contact_delay: see approach_gap.
    start_margin: slack between the time-optimal approach and the follow's start (match: at rest;
        intercept: the approach is slowed down by it).
    dt: sample step of the follow part.
    """

    mode: str = "intercept"
    acceleration: float = 1.0
    approach_height: Optional[float] = 0.03
    descend_time: float = 0.20
    hold_margin: float = 0.10
    lift_time: float = 0.45
    lift_height: Optional[float] = 0.06
    lift_aside: float = 0.09
    approach_gap: Optional[float] = 0.05
    contact_delay: float = 0.05
    start_margin: float = 0.05
    dt: float = 0.02

    def __post_init__(self):
        if self.mode not in MODES:
            raise MotionError(f"follow.mode must be one of {list(MODES)}, got {self.mode!r}")
        for f in fields(self):
            if f.name == "mode":
                continue
            v = getattr(self, f.name)
            if v is None and f.name in ("approach_height", "lift_height", "approach_gap"):
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise MotionError(f"follow.{f.name} must be a finite number, got {v!r}")
        if self.acceleration <= 0 or self.dt <= 0 or self.descend_time <= 0 or self.lift_time <= 0:
            raise MotionError("follow: acceleration, descend_time, lift_time and dt must be positive")
        if self.hold_margin < 0 or self.start_margin < 0 or self.contact_delay < 0 or self.lift_aside < 0:
            raise MotionError("follow: hold_margin, start_margin, contact_delay and lift_aside must not be negative")
        if self.approach_gap is not None and self.approach_gap <= 2.0 * LIP_CLEARANCE:
            raise MotionError(f"follow.approach_gap must be more than {2000 * LIP_CLEARANCE:.0f} mm (a lip and its "
                              f"clearance between the pads), got {self.approach_gap}")
        for name in ("approach_height", "lift_height"):
            v = getattr(self, name)
            if v is not None and v < 0:
                raise MotionError(f"follow.{name} must not be negative")

    def pads_gap(self, open_gap: float) -> float:
        """The fingers' gap during the approach: approach_gap, at most open_gap (None: open_gap)."""
        return open_gap if self.approach_gap is None else min(self.approach_gap, open_gap)

    def close_timing(self, closing_time: float, open_gap: float, lip_diameter: float) -> Tuple[float, float]:
        """(contact, send): s after the TCP reaches the grasp pose at which the pads touch the lip
        (plan_follow's closing_time: held that long plus hold_margin) and at which the close is
        sent (negative: before, while descending or approaching). The fingers close at
        open_gap / closing_time (the full stroke's speed) from approach_gap (None: open_gap)."""
        if not (closing_time > 0 and open_gap > lip_diameter > 0):
            raise MotionError(f"follow: closing_time and open_gap > lip_diameter > 0 needed, got "
                              f"{closing_time}, {open_gap}, {lip_diameter}")
        speed = open_gap / closing_time
        if self.approach_gap is None:
            return (open_gap - lip_diameter) / speed, 0.0
        stroke = max(0.0, self.pads_gap(open_gap) - lip_diameter) / speed
        return self.contact_delay, self.contact_delay - stroke

    @classmethod
    def from_yaml(cls, path: str) -> "FollowConfig":
        """The `follow:` section of motion.yaml at `path`; defaults where it (or an entry) is absent."""
        sec = (_load(path) or {}).get("follow") or {}
        if not isinstance(sec, dict):
            raise MotionError(f"{path}: follow must be a mapping")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(sec) - known)
        if unknown:
            raise MotionError(f"{path}: unknown follow entries {unknown} (known: {sorted(known)})")
        kw = dict(sec)
        if "mode" in kw and not isinstance(kw["mode"], str):
            raise MotionError(f"{path}: follow.mode must be one of {list(MODES)}, got {kw['mode']!r}")
        try:
            kw.update({k: (None if v is None else float(v)) for k, v in sec.items() if k != "mode"})
        except (TypeError, ValueError) as e:
            raise MotionError(f"{path}: follow entries must be numbers: {e}") from e
        return cls(**kw)


@dataclass
class FollowPlan:
    """A follow pick. `trajectory` starts (t = 0) at sim time `t_start` (plan_follow's `now`) at
    rest; its phases (phase_names) are approach, descend, hold, lift, stop (intercept) or
    approach, dwell, match, descend, hold, lift, stop (match). The other times are absolute sim
    times: send the gripper's close at t_grasp. In intercept mode t_follow_start = t_matched (the
    end of the approach, moving with the bottle) and lead = 0."""

    trajectory: JointTrajectory
    t_start: float
    t_follow_start: float
    t_matched: float
    t_grasp: float
    t_lift: float
    t_end: float
    velocity: np.ndarray      # (3,) the bottle's (planar) velocity, planning frame
    grasp_q: np.ndarray       # joints at t_grasp
    lead: float               # m the follow starts ahead of the bottle, along the belt
    follow_length: float      # m the TCP travels along the belt from t_follow_start to t_end
    mode: str                 # FollowConfig.mode it was planned with

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    @property
    def approach_duration(self) -> float:
        return self.trajectory.phase_end("approach")

    @property
    def phase_names(self) -> List[str]:
        """The trajectory's phases in order."""
        return [n for n, _, _ in self.trajectory.phases]

    def trajectory_time(self, t_sim: float) -> float:
        """The trajectory's time (from its start) at sim time t_sim."""
        return float(t_sim) - self.t_start


# ------------------------------------------------------------------ profiles (x in [0, 1])
def _smooth(x):
    """Quintic smoothstep 0 -> 1 with zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x))


def _smooth_integral(x):
    """Integral of _smooth from 0 to x (1/2 at x = 1)."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 4 * (2.5 + x * (-3.0 + x))


def _finite(name: str, x, shape: Tuple[int, ...]) -> np.ndarray:
    try:
        a = np.asarray(x, float)
    except (TypeError, ValueError) as e:
        raise PlanningError(f"follow: {name} must be numbers: {e}") from e
    if a.shape != shape:
        raise PlanningError(f"follow: {name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise PlanningError(f"follow: {name} must be finite, got {a.tolist()}")
    return a


class _Path:
    """The TCP's Cartesian follow path as a function of tau = t - t_s (planning frame).

    names: its phases, ("match",) + FOLLOW (it starts at rest, speed ramp first) or FOLLOW (it
    starts moving at |v|); durations: theirs."""

    FOLLOW = ("descend", "hold", "lift", "stop")

    def __init__(self, speed: float, T_m: float, names: Sequence[str], durations: Sequence[float],
                 h_approach: float, h_lift: float, aside: float = 0.0):
        self.speed, self.T_m = speed, T_m
        self.names, self.d = list(names), list(durations)
        self.b = np.concatenate([[0.0], np.cumsum(self.d)])
        self.h_approach, self.h_lift, self.d_aside = h_approach, h_lift, aside
        self.ramp_in = self.names[0] == "match"
        self.x_ramp = speed * T_m * float(_smooth_integral(1.0))  # distance of one speed ramp
        self.lead = speed * T_m - self.x_ramp if self.ramp_in else 0.0

    def start_of(self, name: str) -> float:
        return float(self.b[self.names.index(name)])

    def along(self, tau: np.ndarray) -> np.ndarray:
        """Distance travelled along the belt direction since the start."""
        v, T_m, t_stop = self.speed, self.T_m, self.start_of("stop")
        t_in, x_in = (T_m, self.x_ramp) if self.ramp_in else (0.0, 0.0)
        cruise = x_in + v * (np.minimum(tau, t_stop) - t_in)
        u = np.clip(tau - t_stop, 0.0, T_m)
        stop = v * (u - T_m * _smooth_integral(u / T_m))
        if not self.ramp_in:
            return cruise + stop
        ramp = v * T_m * _smooth_integral(tau / T_m)
        return np.where(tau <= T_m, ramp, cruise + stop)

    def height(self, tau: np.ndarray) -> np.ndarray:
        """Height above the grasp pose."""
        t_d, t_h, t_l = self.start_of("descend"), self.start_of("hold"), self.start_of("lift")
        h = np.full_like(tau, self.h_approach)
        h = np.where(tau > t_d, self.h_approach * (1.0 - _smooth((tau - t_d) / (t_h - t_d))), h)
        h = np.where(tau > t_h, 0.0, h)
        h = np.where(tau > t_l, self.h_lift * _smooth((tau - t_l) / (self.start_of("stop") - t_l)), h)
        return h

    def aside(self, tau: np.ndarray) -> np.ndarray:
        """Distance moved across the belt (towards the arm): during the lift, then kept."""
        t_l, t_stop = self.start_of("lift"), self.start_of("stop")
        return self.d_aside * _smooth(np.clip((tau - t_l) / (t_stop - t_l), 0.0, 1.0))

    def grid(self, dt: float) -> np.ndarray:
        """Sample times: each phase's own grid, so the phase boundaries are samples."""
        parts = [np.zeros(1)]
        for a, d in zip(self.b[:-1], self.d):
            parts.append(a + _time_grid(d, dt)[1:])
        tau = np.concatenate(parts)
        tau[-1] = self.b[-1]
        return tau


def plan_follow(planner: MotionPlanner, q_now: Sequence[float], lip: Sequence[float], lip_time: float,
                velocity: Sequence[float], now: float, closing_time: float, cfg: Optional[FollowConfig] = None,
                max_duration: Optional[float] = None, grasp_time: Optional[float] = None,
                qd_now: Optional[Sequence[float]] = None, qdd_now: Optional[Sequence[float]] = None) -> FollowPlan:
    """Plan a follow pick of a bottle whose lip's top centre is at `lip` (planning frame) at sim
    time `lip_time`, moving at the constant `velocity` (planning frame; its component along
    planner.up is dropped), from joints `q_now` at sim time `now` (at rest unless qd_now, qdd_now say otherwise).

    closing_time: s the gripper takes to close on the lip (held that long plus cfg.hold_margin).
    max_duration: refuse (PlanningError) if the grasp (t_grasp) is later than now + this.
    grasp_time: sim time to grasp at (the TCP at the grasp pose) if the arm can be there by then
        (the controller's prediction is for it); None or too soon: the earliest it can.
    qd_now, qdd_now: the joints' velocity and acceleration at `now` (default at rest): a plan that
        takes over from a moving arm (a follow corrected in flight; intercept mode only).
    Raises PlanningError (naming the phase) for a standing bottle, non-finite inputs, a follow
    out of reach, through a singularity or beyond the joint limits, an intercepting approach
    that dips towards the belt, or a collision."""
    cfg = cfg or FollowConfig()
    q_now = _finite("q_now", q_now, (6,))
    qd_now = np.zeros(6) if qd_now is None else _finite("qd_now", qd_now, (6,))
    qdd_now = np.zeros(6) if qdd_now is None else _finite("qdd_now", qdd_now, (6,))
    lip = _finite("lip", lip, (3,))
    v = _finite("velocity", velocity, (3,))
    lip_time, now, closing_time = (float(_finite(n, x, ())) for n, x in
                                   (("lip_time", lip_time), ("now", now), ("closing_time", closing_time)))
    if closing_time < 0:
        raise PlanningError(f"follow: closing_time must not be negative, got {closing_time}")
    if max_duration is not None and not (math.isfinite(max_duration) and max_duration > 0):
        raise PlanningError(f"follow: max_duration must be positive and finite, got {max_duration}")
    up = np.asarray(planner.up, float)
    v = v - up * float(v @ up)
    speed = float(np.linalg.norm(v))
    if speed < 1e-4:
        raise PlanningError("follow needs a moving bottle (speed below 0.1 mm/s); a standing one is picked waiting")
    vhat = v / speed
    mc = planner.cfg
    h_app = mc.approach_height if cfg.approach_height is None else cfg.approach_height
    h_lift = mc.lift_height if cfg.lift_height is None else cfg.lift_height
    T_m = speed / cfg.acceleration
    intercept = cfg.mode == "intercept"
    if not intercept and (np.any(qd_now != 0.0) or np.any(qdd_now != 0.0)):
        raise PlanningError("follow: match mode plans from rest only (its approach ends at rest); intercept "
                            "takes over from a moving arm")
    names = _Path.FOLLOW if intercept else ("match",) + _Path.FOLLOW
    durations = [cfg.descend_time, closing_time + cfg.hold_margin, cfg.lift_time, T_m]
    path = _Path(speed, T_m, names, durations if intercept else [T_m] + durations, h_app, h_lift, cfg.lift_aside)
    grasp0 = lip - up * mc.grasp_depth            # the grasp point at lip_time
    t_to_grasp = path.start_of("hold")             # from t_s

    def start_point(t_s: float) -> np.ndarray:
        return grasp0 + v * (t_s - lip_time) + vhat * path.lead + up * h_app

    def start(t_s: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """The joints, velocities, accelerations at the follow's start and the time-optimal approach's duration."""
        if intercept:
            return _start_moving(planner, start_point(t_s), v, q_now, qd_now, qdd_now)
        q, D = _start(planner, start_point(t_s), q_now)
        return q, np.zeros(6), np.zeros(6), D

    tau = path.grid(cfg.dt)
    # the TCP on the follow path, relative to its start point at grasp height
    offsets = vhat[None] * path.along(tau)[:, None] + up[None] * path.height(tau)[:, None]
    if cfg.lift_aside > 0:
        # across the belt towards the arm's base (the planning frame's origin), horizontal
        g = grasp0 - up * float(grasp0 @ up)
        side = -(g - vhat * float(g @ vhat))
        n = float(np.linalg.norm(side))
        side = side / n if n > 1e-6 else np.cross(up, vhat)
        offsets = offsets + side[None] * path.aside(tau)[:, None]
    open_gap = mc.gripper_open_gap
    approach_gap = cfg.pads_gap(open_gap)
    horizon = max_duration if max_duration is not None else START_HORIZON
    step = max(START_STEP, START_DISTANCE / speed)
    t_lo, tries, stretched = now + cfg.start_margin, 0, 0
    if grasp_time is not None:
        grasp_time = float(_finite("grasp_time", grasp_time, ()))
        t_lo = max(t_lo, grasp_time - t_to_grasp)
    approach = None
    while True:
        # ---- the earliest start t_s >= t_lo with t_s - now - D(t_s) - start_margin in [0, START_TOLERANCE)
        t_s = t_lo
        try:
            q_start, qd_start, qdd_start, D = start(t_s)
            for _ in range(12):
                need = now + D + cfg.start_margin
                if t_s >= need and (t_s - need < START_TOLERANCE or t_s <= t_lo):
                    break
                t_s = max(t_lo, need + 0.5 * START_TOLERANCE)
                q_start, qd_start, qdd_start, D = start(t_s)
            else:
                raise PlanningError("follow: the start time does not converge (the start point runs away from the arm)")
            if max_duration is not None and t_s + t_to_grasp - now > max_duration:
                raise _Final(f"follow: the grasp would be {t_s + t_to_grasp - now:.2f} s from now, "
                             f"more than max_duration {max_duration:.2f} s")
            # ---- the follow part, sampled and checked
            P = (start_point(t_s) - up * h_app)[None] + offsets
            qs, qd, qdd = _sample(planner, P, tau, q_start, path.b, names, speed,
                                  (qd_start, qdd_start) if intercept else None)
            # the movement server lifts from the follow's end (held or not; plan_lift: straight up,
            # else up and towards the base); where neither fits it would go home directly, the held
            # bottle low across the belt's line through the bottles coming (auto_0.50.yaml,
            # 2026-12-25: the 6th to 12th bottle upstream of each pick toppled). A later start ends
            # further downstream: no retry
            try:
                planner.plan_lift(qs[-1], open_gap)
            except PlanningError as e:
                raise _Final(f"follow (stop): the lift from its end does not fit ({e})") from None
            if intercept:  # ending at t_s moving with the bottle; checked but for collisions
                approach = _intercepting_approach(planner, q_now, q_start, qd_start, qdd_start, t_s - now,
                                                  start_point(t_s), vhat, h_app, approach_gap, qd_now, qdd_now)
            if planner.checker is not None:
                # the checker has no bottles: the whole follow with the fingers open
                for n, a, b in zip(names, path.b[:-1], path.b[1:]):
                    idx = (tau >= a - 1e-12) & (tau <= b + 1e-12)
                    why = planner.checker.check_path(qs[idx], gap=open_gap, ts=tau[idx] + (t_s - now))
                    if why:
                        raise PlanningError(f"follow ({n}) motion collides: {why}")
                if intercept:  # the approach with the fingers open (planner.move_joints' check)
                    planner._check(approach, open_gap)
            break
        except _Final as e:
            raise PlanningError(str(e)) from None
        except _Stretched as e:
            # Ruckig has no profile of exactly t_s - now (a blocked interval): start when it ends
            stretched += 1
            if stretched > 8:
                raise PlanningError(f"follow: no intercepting approach ends at the start time ({e})") from None
            t_lo = now + e.duration
        except PlanningError as e:
            # a bottle still upstream (the follow path's middle before the arm's base): try later
            mid = start_point(t_s) - up * h_app + 0.5 * (offsets[0] + offsets[-1])
            if float(mid @ vhat) >= 0.0 or t_s + step - now > horizon:
                if tries:
                    raise PlanningError(f"{e} (and no later start up to {t_s - now:.2f} s from now works)") from e
                raise
            t_lo, tries = t_s + step, tries + 1
    follow = JointTrajectory(tau, qs, qd, qdd, [(n, float(a), float(b)) for n, a, b in zip(names, path.b[:-1], path.b[1:])])

    if intercept:
        tr = approach.then(follow)
    else:
        # ---- approach (collision-checked by the planner) and dwell
        approach = planner.move_joints(q_now, q_start, "approach", open_gap)
        dwell_T = max(0.0, t_s - now - approach.duration)
        td = _time_grid(dwell_T, cfg.dt) if dwell_T > 1e-9 else np.zeros(1)   # always a phase, maybe empty
        z = np.zeros((len(td), 6))
        dwell = JointTrajectory(td, np.repeat(q_start[None], len(td), 0), z, z.copy(), [("dwell", 0.0, float(td[-1]))])
        tr = JointTrajectory.chain([approach, dwell, follow])
    i_grasp = int(np.argmin(np.abs(tau - t_to_grasp)))
    return FollowPlan(tr, now, float(t_s), float(t_s + path.start_of("descend")), float(t_s + t_to_grasp),
                      float(t_s + path.start_of("lift")), float(t_s + path.b[-1]), v, qs[i_grasp].copy(),
                      float(path.lead), float(path.along(np.array([path.b[-1]]))[0]), cfg.mode)


class _Final(PlanningError):
    """A refusal that a later start cannot help."""


class _Stretched(PlanningError):
    """Ruckig's profile with the minimum duration asked for lasts longer (`duration` s)."""

    def __init__(self, msg: str, duration: float):
        super().__init__(msg)
        self.duration = duration


def _ik(planner: MotionPlanner, p: np.ndarray, seed: np.ndarray) -> np.ndarray:
    try:
        return planner.kin.ik_best(planner.tool_pose(p), seed, planner.limits)
    except UnreachableError as e:
        raise PlanningError(f"follow start point {np.round(p, 3).tolist()} m (planning frame): {e}") from e


def _start(planner: MotionPlanner, p: np.ndarray, q_now: np.ndarray) -> Tuple[np.ndarray, float]:
    """The joints at the follow's start point p and the duration of the approach there (at rest)."""
    q = _ik(planner, p, q_now)
    return q, joint_motion(q_now, q, planner.limits, name="approach", **planner._kw).duration


def _approach_input(planner: MotionPlanner, q0: np.ndarray, q1: np.ndarray, qd1: np.ndarray,
                    qdd1: np.ndarray, qd0: Optional[np.ndarray] = None, qdd0: Optional[np.ndarray] = None) -> InputParameter:
    lim, mc = planner.limits, planner.cfg
    inp = InputParameter(6)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * 6 if qd0 is None else np.asarray(qd0, float).tolist()
    inp.current_acceleration = [0.0] * 6 if qdd0 is None else np.asarray(qdd0, float).tolist()
    inp.target_position = q1.tolist()
    inp.target_velocity = qd1.tolist()
    inp.target_acceleration = qdd1.tolist()
    inp.max_velocity = (lim.velocity * mc.velocity_scaling).tolist()
    inp.max_acceleration = (lim.acceleration * mc.acceleration_scaling).tolist()
    inp.max_jerk = (lim.jerk * mc.acceleration_scaling).tolist()
    return inp


def _start_moving(planner: MotionPlanner, p: np.ndarray, v: np.ndarray, q_now: np.ndarray,
                  qd_now: Optional[np.ndarray] = None,
                  qdd_now: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The joints at the follow's start point p, their velocity and acceleration there with the TCP
    moving at v (central differences of the IK along p + v t), and the duration of the
    time-optimal approach from q_now (at rest, or moving at qd_now, qdd_now) to that state."""
    q = _ik(planner, p, q_now)
    qp, qm = _ik(planner, p + v * START_EPS, q), _ik(planner, p - v * START_EPS, q)
    if max(np.abs(qp - q).max(), np.abs(qm - q).max()) > MAX_STEP:
        raise PlanningError(f"follow start point {np.round(p, 3).tolist()} m (planning frame): at a singularity")
    qd = (qp - qm) / (2.0 * START_EPS)
    qdd = (qp - 2.0 * q + qm) / START_EPS ** 2
    lim, mc = planner.limits, planner.cfg
    for arr, bound, what in ((qd, lim.velocity * mc.velocity_scaling, "velocity"),
                             (qdd, lim.acceleration * mc.acceleration_scaling, "acceleration")):
        j = int(np.argmax(np.abs(arr) / bound))
        if abs(arr[j]) > bound[j]:
            raise PlanningError(f"follow (start): joint {j + 1} {what} {abs(arr[j]):.2f} beyond its limit "
                                f"{bound[j]:.2f} moving with the bottle at {np.round(p, 3).tolist()} m (planning frame)")
    D = _calculate(_approach_input(planner, q_now, q, qd, qdd, qd_now, qdd_now), 6).duration
    return q, qd, qdd, D


def _intercepting_approach(planner: MotionPlanner, q_now: np.ndarray, q1: np.ndarray, qd1: np.ndarray,
                           qdd1: np.ndarray, T: float, p1: np.ndarray, vhat: np.ndarray, h_app: float,
                           gap: float, qd0: Optional[np.ndarray] = None,
                           qdd0: Optional[np.ndarray] = None) -> JointTrajectory:
    """The approach from q_now (at rest, or at qd0, qdd0) to (q1, qd1, qdd1) in exactly T s (Ruckig, all joints
    synchronized, jerk-limited), sampled and checked: joint limits, the TCP never lower than
    APPROACH_DIP below p1 (the follow's start point, h_app above the grasp point, the bottles
    moving along vhat), the pads (`gap` apart) never beside the bottles' line while lower than
    the lips' tops (PAD_REACH, LIP_CLEARANCE); the collision check is the caller's (it is the costliest).
    Raises _Stretched if Ruckig's profile lasts longer than T, else PlanningError with the reason."""
    inp = _approach_input(planner, q_now, q1, qd1, qdd1, qd0, qdd0)
    inp.minimum_duration = T
    try:
        prof = _calculate(inp, 6)
    except PlanningError as e:
        raise PlanningError(f"follow (approach): no joint-space motion to the moving start state in {T:.2f} s ({e})") from e
    if prof.duration > T + 1e-6:
        raise _Stretched(f"the profile lasts {prof.duration:.3f} s, not {T:.3f} s", prof.duration)
    if prof.duration < T - 1e-6:
        raise PlanningError(f"follow (approach): Ruckig's profile lasts {prof.duration:.3f} s, less than the {T:.3f} s asked for")
    tr = _sample_profile(prof, planner.cfg.trajectory_dt, "approach")
    if np.abs(tr.q[-1] - q1).max() > 1e-6 or np.abs(tr.qd[-1] - qd1).max() > 1e-5:
        raise PlanningError("follow (approach): Ruckig's profile misses the moving start state")
    tr.t[-1], tr.q[-1], tr.qd[-1], tr.qdd[-1] = T, q1, qd1, qdd1
    tr.phases = [("approach", 0.0, float(T))]
    lim, mc = planner.limits, planner.cfg
    if not (np.all(tr.q >= lim.lower - 1e-9) and np.all(tr.q <= lim.upper + 1e-9)):
        k = int(np.argmax(np.any((tr.q < lim.lower - 1e-9) | (tr.q > lim.upper + 1e-9), axis=1)))
        raise PlanningError(f"follow (approach, {tr.t[k]:.2f} s): the joints {np.round(tr.q[k], 3).tolist()} "
                            "leave the planning limits")
    for arr, bound, what in ((tr.qd, lim.velocity * mc.velocity_scaling, "velocity"),
                             (tr.qdd, lim.acceleration * mc.acceleration_scaling, "acceleration")):
        if np.any(np.abs(arr) > bound + 1e-6):
            raise PlanningError(f"follow (approach): a joint {what} beyond its limit")
    up = np.asarray(planner.up, float)
    across = np.cross(up, vhat)
    d = np.array([planner.kin.fk(q)[:3, 3] for q in tr.q]) - p1
    h, off = d @ up, d @ across        # above the start point; across the belt from the bottles' line
    k = int(np.argmin(h))
    if h[k] < -APPROACH_DIP:
        raise PlanningError(f"follow (approach, {tr.t[k]:.2f} s of {T:.2f} s): the joint-space swing brings the TCP "
                            f"{-1000 * h[k]:.0f} mm below the start point (at most {1000 * APPROACH_DIP:.0f} mm: "
                            "the bottles are there)")
    low = h + h_app - PAD_REACH < mc.grasp_depth  # the pads lower than the lips' tops
    corridor = 0.5 * gap - LIP_CLEARANCE
    if np.any(np.abs(off[low]) > corridor):
        k = int(np.argmax(np.where(low, np.abs(off), -1.0)))
        raise PlanningError(f"follow (approach, {tr.t[k]:.2f} s of {T:.2f} s): the pads, below the lips' tops, swing "
                            f"{1000 * abs(off[k]):.0f} mm across the belt from the bottles' line (at most "
                            f"{1000 * corridor:.0f} mm: a finger would hit a lip)")
    return tr


def _sample(planner: MotionPlanner, P: np.ndarray, tau: np.ndarray, q_start: np.ndarray, bounds: np.ndarray,
            names: Sequence[str], speed: float,
            start_state: Optional[Tuple[np.ndarray, np.ndarray]] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joints (IK seeded by the previous sample), velocities and accelerations of the TCP path P
    (N, 3) at times tau (N,), starting at rest or with start_state (joint velocity, acceleration);
    PlanningError naming the phase where it is infeasible."""

    def where(k: int) -> str:
        n = names[min(len(names) - 1, int(np.searchsorted(bounds, tau[k], side="right")) - 1)]
        return f"follow ({n}, {tau[k]:.2f} s after its start)"

    qs = np.empty((len(tau), 6))
    qs[0] = q = q_start
    T = planner.tool_pose(P[0])
    for k in range(1, len(tau)):
        T[:3, 3] = P[k]
        try:
            q_new = planner.kin.ik_best(T, q, planner.limits)
        except UnreachableError as e:
            raise PlanningError(f"{where(k)}: TCP {np.round(P[k], 3).tolist()} m (planning frame) leaves the "
                                f"reachable space: {e}") from e
        if np.abs(q_new - q).max() > MAX_STEP:
            raise PlanningError(f"{where(k)}: the arm would flip (a singularity) at TCP {np.round(P[k], 3).tolist()} m")
        qs[k] = q = q_new
    qd = np.gradient(qs, tau, axis=0)
    qd[0] = 0.0 if start_state is None else start_state[0]
    qd[-1] = 0.0
    qdd = np.gradient(qd, tau, axis=0)
    if start_state is not None:
        qdd[0] = start_state[1]
    lim = planner.limits
    for arr, bound, what, unit in ((qd, lim.velocity, "velocity", "rad/s"),
                                   (qdd, lim.acceleration * ACCELERATION_TOLERANCE, "acceleration", "rad/s^2")):
        ratio = np.abs(arr) / bound
        if ratio.max() > 1.0:
            k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            raise PlanningError(f"{where(k)}: joint {j + 1} {what} {abs(arr[k, j]):.2f} {unit} beyond its limit "
                                f"{bound[j]:.2f} at belt speed {speed:.2f} m/s (the follow cannot be slowed down)")
    return qs, qd, qdd
