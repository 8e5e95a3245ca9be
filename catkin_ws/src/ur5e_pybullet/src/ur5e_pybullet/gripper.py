"""The simulated Robotiq 2F-85: finger motion, stall, and the physical grasp (ROS-free).

Both fingers move at one speed, stroke / (2 * closing_time) each, so that the full stroke takes
the configured closing time; their motors are force-limited at the commanded effort, so a finger
that meets an object stops there (stalls). A body counts as grasped only when both pads touch it
with their inner faces (contact normals along the closing axis, from opposite sides) while the
fingers close or squeeze; it is then fixed to the gripper with a constraint (the role
of Gazebo's link attacher) until the gripper opens. Nothing is attached that the fingers do not
physically enclose; a finger that lands on a bottle pushes it, and may knock it over.

Positions are the gap between the pads (m), as GripperCommand's ``position``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import numpy as np


@dataclass
class GripperStatus:
    gap: float          # m
    effort: float       # N, mean of the two finger motors
    moving: bool
    stalled: bool
    reached: bool
    target: float       # m
    attached: Optional[int]   # body id held, or None


class GripperSim:
    """Args:
        pb, client, body: pybullet module, client, robot body id.
        left_joint, right_joint: finger joint indices (q = pad face to centre line, m).
        left_pad, right_pad: link indices of the pads (contact tests).
        hold_link: link the grasped body is fixed to.
        stroke: full gap (m). closing_time: s for the full stroke.
        max_force, min_force: N.
    """

    REACH_TOL = 0.0015   # m of gap
    STALL_SPEED = 0.15   # fraction of the finger speed below which a blocked finger is stalled
    STALL_TIME = 0.02    # s

    def __init__(self, pb, client, body, left_joint, right_joint, left_pad, right_pad, hold_link,
                 stroke=0.085, closing_time=0.85, max_force=235.0, min_force=20.0):
        self.pb, self.client, self.body = pb, client, body
        self.lj, self.rj = left_joint, right_joint
        self.lpad, self.rpad = left_pad, right_pad
        self.hold_link = hold_link
        self.stroke = float(stroke)
        self.max_force, self.min_force = float(max_force), float(min_force)
        self.set_closing_time(closing_time)
        self.target = self.stroke
        self.force = self.max_force
        self.moving = False
        self.stalled = False
        self._slow_time = 0.0
        self._move_time = 0.0
        self.attached: Optional[int] = None
        self._constraint: Optional[int] = None
        for j in (self.lj, self.rj):
            pb.resetJointState(body, j, self.stroke / 2, 0.0, physicsClientId=client)
            pb.changeDynamics(body, j, lateralFriction=1.0, physicsClientId=client)
        for l in (self.lpad, self.rpad):
            pb.changeDynamics(body, l, lateralFriction=self.PAD_FRICTION, physicsClientId=client)
        self._hold(self.stroke / 2, self.stroke / 2)

    def set_closing_time(self, closing_time: float) -> None:
        if not closing_time > 0:
            raise ValueError(f"closing time must be positive, got {closing_time}")
        self.closing_time = float(closing_time)
        self.finger_speed = self.stroke / 2 / self.closing_time

    # ---------------------------------------------------------------- state
    def finger_positions(self):
        s = self.pb.getJointStates(self.body, [self.lj, self.rj], physicsClientId=self.client)
        return (s[0][0], s[1][0]), (s[0][1], s[1][1]), (s[0][3], s[1][3])

    def status(self) -> GripperStatus:
        (ql, qr), _, (fl, fr) = self.finger_positions()
        gap = ql + qr
        return GripperStatus(gap=gap, effort=0.5 * (abs(fl) + abs(fr)), moving=self.moving,
                             stalled=self.stalled, reached=abs(gap - self.target) <= self.REACH_TOL,
                             target=self.target, attached=self.attached)

    # ---------------------------------------------------------------- commands
    def command(self, gap: float, max_effort: float = 0.0) -> None:
        """Move to `gap` (m, clipped to [0, stroke]) pushing with at most `max_effort` N
        (0 or less: the maximum; clipped to [min_force, max_force])."""
        if not np.isfinite(gap) or not np.isfinite(max_effort):
            raise ValueError("gripper command must be finite")
        self.target = float(np.clip(gap, 0.0, self.stroke))
        self.force = self.max_force if max_effort <= 0 else float(np.clip(max_effort, self.min_force, self.max_force))
        (ql, qr), _, _ = self.finger_positions()
        if self.target > ql + qr + 1e-4:
            self.release()
        self.moving = True
        self.stalled = False
        self._slow_time = 0.0
        self._move_time = 0.0

    def release(self) -> None:
        if self._constraint is not None:
            self.pb.removeConstraint(self._constraint, physicsClientId=self.client)
            self._constraint = None
        if self.attached is not None:
            self._set_finger_collisions(self.attached, True)
        self.attached = None

    def forget(self, body: int) -> None:
        """`body` is leaving the world (deleted): let go of it, and fingers it stopped go on
        towards their target, as they would if it vanished from between them."""
        if self.attached != body:
            return
        self.release()
        if self.stalled:
            self.command(self.target, self.force)

    # ---------------------------------------------------------------- stepping
    def _hold(self, ql, qr):
        self.pb.setJointMotorControlArray(
            self.body, [self.lj, self.rj], self.pb.POSITION_CONTROL,
            targetPositions=[ql, qr], forces=[self.force, self.force], positionGains=[0.3, 0.3],
            physicsClientId=self.client)

    def step(self, dt: float, candidates: Callable[[], Iterable[int]]) -> None:
        """Advance the finger motion one physics step. `candidates()` lists the bodies that
        may be grasped (the bottles)."""
        (ql, qr), (vl, vr), _ = self.finger_positions()
        if self.attached is not None:
            # squeezing a held body: keep the fingers where the body stopped them; a close commanded
            # while it is held (a restarted movement server's probe) stalls on it at once, as the
            # real gripper's re-stall on the object (gOBJ 2) does
            if self.moving:
                self.moving, self.stalled = False, True
            self._hold(ql, qr)
            return
        if not self.moving:
            self._hold(ql, qr) if self.stalled else self._hold(self.target / 2, self.target / 2)
            return
        goal = self.target / 2
        closing = goal < 0.5 * (ql + qr)
        remaining = max(abs(goal - ql), abs(goal - qr))
        if remaining <= self.finger_speed * dt:
            self.moving = False
            self._hold(goal, goal)
        else:
            vel = []
            for q in (ql, qr):
                d = goal - q
                vel.append(0.0 if abs(d) <= self.finger_speed * dt else np.sign(d) * self.finger_speed)
            self.pb.setJointMotorControlArray(
                self.body, [self.lj, self.rj], self.pb.VELOCITY_CONTROL, targetVelocities=vel,
                forces=[self.force, self.force], physicsClientId=self.client)
            self._move_time += dt
            # a finger that should move but does not is blocked
            blocked = [abs(v_cmd) > 0 and abs(v) < self.STALL_SPEED * self.finger_speed
                       for v_cmd, v in zip(vel, (vl, vr))]
            if self._move_time > 2 * self.STALL_TIME and any(blocked):
                self._slow_time += dt
                if self._slow_time >= self.STALL_TIME and all(b or v_cmd == 0 for b, v_cmd in zip(blocked, vel)):
                    self.moving = False
                    self.stalled = True
                    self._hold(ql, qr)
            else:
                self._slow_time = 0.0
        if closing or self.stalled:
            self._try_attach(candidates())

    TOUCH = 0.0005  # m: contact points farther apart than this are not a touch (PyBullet reports
                    # points up to its contact threshold, a few mm away)

    # a pad's push holds what it touches only within its friction cone: the contact normal within
    # atan(mu) of the closing axis (pads mu = 1.2: 50 degrees); a lip grazed by a pad's edge is
    # pushed aside, not gripped
    PAD_FRICTION = 1.2
    FACING = math.cos(math.atan(PAD_FRICTION))

    def _touching(self, link: int, b: int, axis, sign: float) -> bool:
        """Does the pad touch body b with its inner face (contact normal along the closing axis,
        towards the pad)? A lip bumping into a pad's edge is not between the fingers."""
        pts = self.pb.getContactPoints(bodyA=self.body, bodyB=b, linkIndexA=link, physicsClientId=self.client)
        return any(p[8] <= self.TOUCH and sign * (p[7][0] * axis[0] + p[7][1] * axis[1] + p[7][2] * axis[2]) > self.FACING
                   for p in pts)

    def _try_attach(self, bodies: Iterable[int]) -> None:
        pb, cid = self.pb, self.client
        hold = pb.getLinkState(self.body, self.hold_link, computeForwardKinematics=True, physicsClientId=cid)
        x = pb.getMatrixFromQuaternion(hold[5], physicsClientId=cid)[0::3]  # the closing axis (left: +x)
        for b in bodies:
            # the contact normal on the bottle points from it to the pad: +x for the left pad
            if not (self._touching(self.lpad, b, x, 1.0) and self._touching(self.rpad, b, x, -1.0)):
                continue
            # constraint frames are relative to the links' centres of mass
            hp, hq = hold[0], hold[1]
            bp, bq = pb.getBasePositionAndOrientation(b, physicsClientId=cid)
            inv_p, inv_q = pb.invertTransform(hp, hq)
            rel_p, rel_q = pb.multiplyTransforms(inv_p, inv_q, bp, bq)
            self._constraint = pb.createConstraint(
                self.body, self.hold_link, b, -1, pb.JOINT_FIXED, [0, 0, 0],
                parentFramePosition=rel_p, childFramePosition=[0, 0, 0],
                parentFrameOrientation=rel_q, childFrameOrientation=[0, 0, 0, 1], physicsClientId=cid)
            pb.changeConstraint(self._constraint, maxForce=500.0, physicsClientId=cid)
            self.attached = b
            self._set_finger_collisions(b, False)
            (ql, qr), _, _ = self.finger_positions()
            self.moving = False
            self.stalled = True
            self._hold(ql, qr)
            return

    def _set_finger_collisions(self, b: int, enable: bool) -> None:
        """While a body is held the constraint carries it; finger contacts would only fight it."""
        for link in (self.lpad, self.rpad):
            self.pb.setCollisionFilterPair(self.body, b, link, -1, int(enable), physicsClientId=self.client)
