"""Pick and place motions of the station: what MoveIt's MoveGroupInterface did for the original
(plan to a pose, know the plan's duration, scale the speed), ROS-free.

All positions are TCP positions (the centre between the finger pads) in the planning frame (the
robot's `base`); the tool's orientation is fixed in the world (motion.yaml: straight down, the
fingers closing across the belt). A pick is: a joint-space motion to a point `approach_height`
above the grasp point, then a straight line down to it (TCP `grasp_depth` below the lip's top,
so the pads enclose lip and neck); after the close, a straight line up and a joint motion home.
A place is a joint motion to the place point; after the open, the same lift and home.
Every plan is collision-checked against the station when a checker is given.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .collision import CollisionChecker
from .config import MotionConfig, PlanningLimits, rpy_matrix
from .errors import UnreachableError
from .kinematics import UR5eKinematics
from .trajectory import JointTrajectory, PlanningError, cartesian_line, joint_motion


@dataclass
class PickPlan:
    """The motion to the grasp pose: `trajectory` ends there; grasp_q its last joints."""

    trajectory: JointTrajectory
    grasp_q: np.ndarray
    grasp_tcp: np.ndarray     # (3,) planning frame

    @property
    def duration(self) -> float:
        return self.trajectory.duration


#: m towards the arm's base of the lift where straight up does not fit (MotionPlanner.plan_lift)
LIFT_RETREAT = 0.10

class MotionPlanner:
    """Args:
        kin: kinematics with the TCP as tool (cfg.tool_transform()).
        limits: planning limits. cfg: motion.yaml.
        T_world_plan: pose (4, 4) of the planning frame in the world (for the tool's orientation
            and "up").
        checker: collision checker, or None (no checks).
    """

    def __init__(self, kin: UR5eKinematics, limits: PlanningLimits, cfg: MotionConfig,
                 T_world_plan: np.ndarray, checker: Optional[CollisionChecker] = None):
        self.kin, self.limits, self.cfg, self.checker = kin, limits, cfg, checker
        R_wp = np.asarray(T_world_plan, float)[:3, :3]
        self.R_tool = R_wp.T @ rpy_matrix(cfg.tool_rpy_world)   # tool orientation in the plan frame
        self.up = R_wp.T @ np.array([0.0, 0.0, 1.0])            # world up in the plan frame
        self._kw = dict(velocity_scaling=cfg.velocity_scaling, acceleration_scaling=cfg.acceleration_scaling,
                        dt=cfg.trajectory_dt)

    # ---------------------------------------------------------------- poses
    def tool_pose(self, p_tcp: Sequence[float]) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.R_tool
        T[:3, 3] = np.asarray(p_tcp, float)
        return T

    def ik(self, p_tcp: Sequence[float], seed: Sequence[float]) -> np.ndarray:
        """Joints putting the TCP at p_tcp with the tool orientation, nearest seed, in limits."""
        try:
            return self.kin.ik_best(self.tool_pose(p_tcp), seed, self.limits)
        except UnreachableError as e:
            raise PlanningError(f"TCP position {np.round(np.asarray(p_tcp, float), 3).tolist()} m (planning frame): {e}") from e

    # ---------------------------------------------------------------- primitives
    def move_joints(self, q0, q1, name="move", gap: Optional[float] = None, **kw) -> JointTrajectory:
        tr = joint_motion(q0, q1, self.limits, name=name, **{**self._kw, **kw})
        self._check(tr, gap)
        return tr

    def move_to(self, q0, p_tcp, name="move", gap: Optional[float] = None, **kw) -> JointTrajectory:
        return self.move_joints(q0, self.ik(p_tcp, q0), name, gap, **kw)

    def line(self, q0, p_tcp, name="line", gap: Optional[float] = None, **kw) -> JointTrajectory:
        T0 = self.kin.fk(q0)
        tr = cartesian_line(self.kin, q0, T0, p_tcp, self.limits, self.cfg.cartesian, name=name,
                            **{**self._kw, **kw})
        self._check(tr, gap)
        return tr

    def _check(self, tr: JointTrajectory, gap: Optional[float]) -> None:
        if self.checker is None:
            return
        why = self.checker.check_path(tr.q, gap=gap, ts=tr.t)
        if why:
            raise PlanningError(f"{tr.phases[0][0]} motion collides: {why}")

    # ---------------------------------------------------------------- station motions
    def plan_pick(self, q0: Sequence[float], lip: Sequence[float], **kw) -> PickPlan:
        """From q0 to the grasp pose around a lip whose top centre is at `lip` (planning frame):
        phases 'approach' (joint space) and 'descend' (straight down)."""
        lip = np.asarray(lip, float)
        grasp = lip - self.up * self.cfg.grasp_depth
        above = grasp + self.up * self.cfg.approach_height
        open_gap = self.cfg.gripper_open_gap
        q_above = self.ik(above, q0)
        approach = self.move_joints(q0, q_above, "approach", open_gap, **kw)
        descend = self.line(q_above, grasp, "descend", open_gap, **kw)
        tr = approach.then(descend)
        return PickPlan(tr, tr.final.copy(), grasp)

    def plan_lift(self, q0: Sequence[float], gap: Optional[float] = None, height: Optional[float] = None,
                  **kw) -> JointTrajectory:
        """Straight up by `height` (default lift_height) ('lift'). Where that line does not fit
        (near the reach's end, through a singularity: a follow ending far downstream), the line up
        and LIFT_RETREAT m horizontally towards the arm's base instead, away from the belt's line
        the bottles come along (going home directly from low down swept the held bottle through
        them). The straight line's error when neither fits."""
        p0 = self.kin.fk(q0)[:3, 3]
        p = p0 + self.up * (self.cfg.lift_height if height is None else height)
        try:
            return self.line(q0, p, "lift", gap, **kw)
        except PlanningError as e:
            g = p0 - self.up * float(p0 @ self.up)
            n = float(np.linalg.norm(g))
            if n < 1e-6:
                raise
            try:
                return self.line(q0, p - g / n * LIFT_RETREAT, "lift", gap, **kw)
            except PlanningError:
                raise e from None

    def plan_lift_and_home(self, q0: Sequence[float], gap: Optional[float] = None, height: Optional[float] = None,
                           **kw) -> JointTrajectory:
        """Straight up by `height` (default lift_height) ('lift'), then home ('home')."""
        lift = self.plan_lift(q0, gap, height, **kw)
        home = self.move_joints(lift.final, self.cfg.home_joints, "home", gap, **kw)
        return lift.then(home)

    def plan_after_pick(self, q0: Sequence[float], held: bool, gap: Optional[float] = None, **kw) -> JointTrajectory:
        """After a pick's close: with a bottle held and home_after_pick false, the lift alone (the
        place goes to the bin from up there); else lift and home."""
        if held and not self.cfg.home_after_pick:
            return self.plan_lift(q0, gap, **kw)
        return self.plan_lift_and_home(q0, gap, **kw)

    def plan_after_place(self, q0: Sequence[float], gap: Optional[float] = None, **kw) -> JointTrajectory:
        """After the release over the bin: home directly (place.lift_height 0) where that joint
        motion is collision-free, else straight up (place.lift_height, or lift_height where it is
        0) and home."""
        h = self.cfg.place_lift_height
        if h <= 0.0:
            try:
                return self.plan_home(q0, gap, **kw)
            except PlanningError:
                h = self.cfg.lift_height
        return self.plan_lift_and_home(q0, gap, height=h, **kw)

    def release_time(self, tr: JointTrajectory, target: Sequence[float]) -> float:
        """When, in s from the start of `tr` (a place motion ending over the bin at `target`, a TCP
        position in the planning frame), to send the release so that the bottle lands within
        place.release_radius of the point: the earliest trajectory sample, at most
        release_max_lead before the end, from which on the bottle, free release_free_delay s after
        the send, is over the point (horizontally within the radius) and would land there (that
        position plus its horizontal velocity times release_fall_time). tr.duration when the
        radius is 0 or no earlier sample qualifies (open on arrival)."""
        cfg = self.cfg
        T = tr.duration
        if cfg.release_radius <= 0.0 or len(tr.t) < 2:
            return T
        target = np.asarray(target, float)
        up = self.up / np.linalg.norm(self.up)

        def horizontal(v):
            return v - up * float(up @ v)

        def pos(t):
            t = min(max(t, 0.0), T)
            return self.kin.fk(np.array([np.interp(t, tr.t, tr.q[:, j]) for j in range(tr.q.shape[1])]))[:3, 3]

        def lands(t_send):
            t, d = t_send + cfg.release_free_delay, 0.01
            p = pos(t)
            v = (pos(t + d) - pos(t - d)) / (2 * d)
            return (np.linalg.norm(horizontal(p - target)) <= cfg.release_radius
                    and np.linalg.norm(horizontal(p + v * cfg.release_fall_time - target)) <= cfg.release_radius)

        ok = np.array([t >= T - cfg.release_max_lead and lands(float(t)) for t in tr.t])
        # the earliest sample from which every later one qualifies
        k = len(ok)
        while k > 0 and ok[k - 1]:
            k -= 1
        return float(tr.t[k]) if k < len(ok) else T

    def plan_place(self, q0: Sequence[float], p_tcp: Sequence[float], gap: Optional[float] = None, **kw) -> JointTrajectory:
        """To the place point ('place', joint space)."""
        return self.move_to(q0, p_tcp, "place", gap, **kw)

    def plan_home(self, q0: Sequence[float], gap: Optional[float] = None, **kw) -> JointTrajectory:
        return self.move_joints(q0, self.cfg.home_joints, "home", gap, **kw)
