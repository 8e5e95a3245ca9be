"""The simulated arm controller: executes joint trajectories with joint position control.

It plays the part of the UR driver's ``scaled_pos_joint_traj_controller``: each physics step
the active trajectory is sampled and the joints' position motors (PyBullet POSITION_CONTROL,
force-limited at the joints' effort limits) are given the setpoint and its velocity. A goal
ends successfully once its time is over and every joint is within the goal tolerance; it
aborts if the arm stays off the goal past the goal time tolerance or leaves a path tolerance.
Cancelling replaces the trajectory by a constant-deceleration stop. A new goal preempts the
running one at once, and its trajectory takes over at its start time (the header stamp): until
then the arm goes on along the one it had (as the joint_trajectory_controller's trajectory
replacement does), so a trajectory stamped ahead and starting where the old one will be then
continues the motion without a jump (a follow corrected in flight).

In scaled mode (:meth:`ArmController.use_scaled_time`, the `driver:=real` profile) it is the UR
driver's scaled_pos_joint_traj_controller: trajectories run on the controller's own clock, which
advances at dt x :attr:`ArmController.scaling` (the speed scaling) instead of dt, as the scaled
JTC's uptime does (a goal's header stamp is mapped onto that clock 1:1 from now, as the JTC maps
it); a cancel brings the arm to rest in ``stop_trajectory_duration`` of that clock along the JTC's
stop segment (:meth:`PiecewiseTrajectory.jtc_stop`); :meth:`ArmController.halt` is the robot's own
stop (a protective or program stop), in sim time.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .trajectory import PiecewiseTrajectory

SUCCESSFUL = 0
PATH_TOLERANCE_VIOLATED = -4
GOAL_TOLERANCE_VIOLATED = -5


@dataclass
class GoalOutcome:
    goal_id: int
    code: int          # FollowJointTrajectory error code (0 success)
    message: str
    preempted: bool = False


class ArmController:
    """Position-controlled joints following a :class:`PiecewiseTrajectory`.

    Args:
        pb, client, body: pybullet module, client, body id.
        joints: joint indices, shape (n,), in the controller's joint order.
        effort: per-joint force/torque limit (n,) N m.
        position_gain, velocity_gain: PyBullet motor gains.
        stop_decel: deceleration of a cancel stop (rad/s^2).
        default_goal_tolerance: rad, used where a goal gives none.
        default_goal_time_tolerance: s, used where a goal gives none.
    """

    def __init__(self, pb, client, body, joints, effort, position_gain=0.3, velocity_gain=1.0,
                 stop_decel=3.0, default_goal_tolerance=0.005, default_goal_time_tolerance=0.5,
                 stopped_velocity_tolerance=None):
        self.pb, self.client, self.body = pb, client, body
        self.joints = list(joints)
        self.n = len(self.joints)
        self.effort = np.asarray(effort, float)
        self.kp = [position_gain] * self.n
        self.kd = [velocity_gain] * self.n
        self.stop_decel = float(stop_decel)
        self.default_goal_tol = float(default_goal_tolerance)
        self.default_goal_time_tol = float(default_goal_time_tolerance)
        self.traj: Optional[PiecewiseTrajectory] = None
        self.t_start = 0.0
        self.goal_id: Optional[int] = None
        self.goal_tol = np.full(self.n, self.default_goal_tol)
        self.goal_time_tol = self.default_goal_time_tol
        self.path_tol: Optional[np.ndarray] = None
        # a goal succeeds only with every joint slower than this (rad/s; None: not checked)
        self.stopped_vel_tol = stopped_velocity_tolerance
        # scaled time (use_scaled_time): the controller's clock and the speed scaling
        self.scaled = False
        self.scaling = 1.0
        self.stop_trajectory_duration = 0.0
        self._uptime = 0.0
        self._t_ref = 0.0
        for j in self.joints:  # disable the default velocity motors; we command every step
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, force=0, physicsClientId=client)
        self.desired = (np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))
        self._holding = False
        self._prev: Optional[tuple] = None  # (trajectory, its start): followed until the new one starts

    # ---------------------------------------------------------------- clock
    def use_scaled_time(self, stop_trajectory_duration: float, t_now: float = 0.0) -> None:
        """Run on the scaled JTC's clock from sim time t_now on (see the module doc)."""
        self.scaled = True
        self._uptime = self._t_ref = float(t_now)
        self.stop_trajectory_duration = float(stop_trajectory_duration)

    def clock(self, t: float) -> float:
        """The controller's time at sim time t: t itself, or (scaled) the clock now plus t - now."""
        if not self.scaled:
            return t
        return self._uptime + (t - self._t_ref)

    # ---------------------------------------------------------------- state
    def state(self):
        """(q, qd, effort) arrays of shape (n,)."""
        js = self.pb.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return (np.array([s[0] for s in js]), np.array([s[1] for s in js]),
                np.array([s[3] for s in js]))

    def reset(self, q) -> None:
        """Put the joints at q instantly (start-up), holding there."""
        for j, v in zip(self.joints, q):
            self.pb.resetJointState(self.body, j, float(v), 0.0, physicsClientId=self.client)
        self.traj = PiecewiseTrajectory.hold(np.asarray(q, float))
        self.t_start = 0.0
        self.goal_id = None
        self._holding = False
        self._prev = None

    # ---------------------------------------------------------------- goals
    def start(self, goal_id: int, traj: PiecewiseTrajectory, t_start: float,
              goal_tolerance=None, goal_time_tolerance=None, path_tolerance=None) -> Optional[GoalOutcome]:
        """Start executing a new goal at sim time t_start; returns the outcome of a goal it
        preempts (or None)."""
        preempted = None
        if self.goal_id is not None:
            preempted = GoalOutcome(self.goal_id, SUCCESSFUL, "preempted by a new goal", preempted=True)
        # until t_start the arm goes on along what it was doing (moving, or holding)
        self._prev = (self.traj, self.t_start) if self.traj is not None else None
        self.traj, self.t_start, self.goal_id = traj, float(self.clock(t_start)), goal_id
        self._holding = False
        gt = np.full(self.n, self.default_goal_tol) if goal_tolerance is None else np.asarray(goal_tolerance, float)
        self.goal_tol = np.where(gt > 0, gt, self.default_goal_tol)
        self.goal_time_tol = (self.default_goal_time_tol if not goal_time_tolerance or goal_time_tolerance <= 0
                              else float(goal_time_tolerance))
        self.path_tol = None if path_tolerance is None else np.asarray(path_tolerance, float)
        return preempted

    def setpoint_at(self, t: float):
        """(q, qd, qdd) the arm is commanded at sim time t by what it executes now (before a new
        goal's start: the one it replaces)."""
        return self._setpoint(self.clock(t))

    def _setpoint(self, t: float):
        """setpoint_at on the controller's clock."""
        if t < self.t_start and self._prev is not None:
            traj, t0 = self._prev
            return traj.sample(t - t0)
        if self.traj is None:
            q, qd, _ = self.state()
            return q, qd, np.zeros(self.n)
        return self.traj.sample(t - self.t_start)

    def cancel(self, t_now: float) -> Optional[GoalOutcome]:
        """Stop smoothly from the current state; returns the cancelled goal's outcome."""
        q, qd, _ = self.state()
        if self.scaled:   # the JTC's setHoldPosition
            self.traj = PiecewiseTrajectory.jtc_stop(q, qd, self.stop_trajectory_duration)
        else:
            self.traj = PiecewiseTrajectory.stopping(q, qd, self.stop_decel)
        self.t_start = float(self.clock(t_now))
        self._holding = False
        self._prev = None
        if self.goal_id is None:
            return None
        out = GoalOutcome(self.goal_id, SUCCESSFUL, "cancelled: arm stopped", preempted=True)
        self.goal_id = None
        return out

    def halt(self, t_now: float, stop_time: float, why: str) -> Optional[GoalOutcome]:
        """The robot stops by itself (a protective or program stop): to rest in stop_time s from
        the current state; the active goal, if any, ends (PATH_TOLERANCE_VIOLATED, `why`)."""
        q, qd, _ = self.state()
        self.traj = PiecewiseTrajectory.jtc_stop(q, qd, stop_time)
        self.t_start = float(self.clock(t_now))
        self._holding = False
        self._prev = None
        if self.goal_id is None:
            return None
        gid, self.goal_id = self.goal_id, None
        return GoalOutcome(gid, PATH_TOLERANCE_VIOLATED, why)

    def hold(self, t_now: float) -> None:
        """Hold where the arm is (a restarted controller's starting()); ends no goal."""
        q, qd, _ = self.state()
        self.traj = PiecewiseTrajectory.jtc_stop(q, qd, self.stop_trajectory_duration)
        self.t_start = float(self.clock(t_now))
        self._holding = False
        self._prev = None

    @property
    def busy(self) -> bool:
        return self.goal_id is not None

    # ---------------------------------------------------------------- stepping
    def step(self, t_now: float) -> Optional[GoalOutcome]:
        """Command the motors for time t_now; returns the active goal's outcome when it ends."""
        t_sim = t_now
        if self.scaled:
            self._uptime += (t_now - self._t_ref) * self.scaling
            self._t_ref = t_now
            t_now = self._uptime
        if self.traj is None:
            return None
        tau = t_now - self.t_start
        if self.goal_id is None and tau > self.traj.duration and self._holding:
            return None  # at rest on the last setpoint, already commanded: motors keep it
        self._holding = self.goal_id is None and tau > self.traj.duration
        if tau >= 0.0:
            self._prev = None
        qd_des = self._setpoint(t_now)
        self.desired = qd_des
        # on the scaled clock a setpoint moves at its velocity x the scaling
        v_cmd = qd_des[1] * self.scaling if self.scaled else qd_des[1]
        self.pb.setJointMotorControlArray(
            self.body, self.joints, self.pb.POSITION_CONTROL,
            targetPositions=qd_des[0].tolist(), targetVelocities=v_cmd.tolist(),
            forces=self.effort.tolist(), positionGains=self.kp, velocityGains=self.kd,
            physicsClientId=self.client,
        )
        if self.goal_id is None:
            return None
        q, qd, _ = self.state()
        if self.path_tol is not None and 0.0 <= tau < self.traj.duration:
            err = np.abs(q - qd_des[0])
            bad = np.nonzero((self.path_tol > 0) & (err > self.path_tol))[0]
            if bad.size:
                gid = self.goal_id
                if self.scaled:   # the JTC aborts the goal and goes on along the trajectory
                    self.goal_id = None
                else:
                    self.cancel(t_sim)
                j = bad[0]
                return GoalOutcome(gid, PATH_TOLERANCE_VIOLATED,
                                   f"joint {j} off the path by {err[j]:.4f} rad (tolerance {self.path_tol[j]:.4f})")
        if tau >= self.traj.duration:
            final = self.traj.final_position
            err = np.abs(q - final)
            if np.all(err <= self.goal_tol) and (self.stopped_vel_tol is None
                                                 or np.all(np.abs(qd) <= self.stopped_vel_tol)):
                gid, self.goal_id = self.goal_id, None
                return GoalOutcome(gid, SUCCESSFUL, "")
            if tau > self.traj.duration + self.goal_time_tol:
                gid, self.goal_id = self.goal_id, None
                if np.all(err <= self.goal_tol):
                    j = int(np.argmax(np.abs(qd)))
                    return GoalOutcome(gid, GOAL_TOLERANCE_VIOLATED,
                                       f"joint {j} still moves at {qd[j]:.4f} rad/s after the goal time tolerance "
                                       f"(stopped velocity tolerance {self.stopped_vel_tol:.4f} rad/s)")
                j = int(np.argmax(err - self.goal_tol))
                return GoalOutcome(gid, GOAL_TOLERANCE_VIOLATED,
                                   f"joint {j} is {err[j]:.4f} rad from the goal after the goal time "
                                   f"tolerance (tolerance {self.goal_tol[j]:.4f} rad)")
        return None
