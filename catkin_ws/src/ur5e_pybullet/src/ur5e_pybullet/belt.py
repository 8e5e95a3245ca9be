"""The conveyor belt's drive: what moves the bodies that stand on it. Its path (pure geometry)
is conveyor_belt_description.path.BeltPath, the description package's.

How bottles are moved: the belt's collision surface has zero friction in PyBullet and
:class:`BeltDrive` applies, at every contact point between a body and the belt, the friction
force of a moving surface: it opposes the slip between the body's contact point and the belt's
surface velocity there, bounded by mu times the contact's normal force (Coulomb). That is the
surface-velocity contact model of physics engines' conveyor belts (ODE's fdir/motion1, which
Gazebo's conveyor plugins use). A body is carried only while it touches the belt and is pushed
as hard as friction allows, so it can be stopped by a finger, tipped over or knocked off.
A curved belt's surface turns as a rigid body about the arc's centre (speed v at the centre line).

Rolling resistance is this drive's too: a torque against the body's angular velocity about the
horizontal axes (the belt's surface does not turn about them, straight or curved), at most
`rolling_friction` (m) times the normal force, as a rubber belt resists a cylinder rolling on it.
Without it a bottle lying across the belt, whose contact point alone the friction holds at the
belt's speed, rolled on at whatever speed its fall left it with (from -0.035 to 0.23 m/s on a
0.10 m/s belt); with it, it is carried at the belt's speed. An upright bottle does not turn about
those axes and feels nothing of it (the engine's own rolling friction, also about the vertical
axis, slowed the bottles on an arc belt by 2 %).
"""
from __future__ import annotations

import math

from conveyor_belt_description.path import BeltPath


class BeltDrive:
    """Moves bodies that touch the belt (see module docstring). One per simulation.

    Args:
        pb: the pybullet module; client: physics client id.
        path: the belt path; belt_body / belt_link: the body and link index of the belt surface.
        friction: Coulomb coefficient between belt and bodies; rolling_friction: m (see above).
        acceleration: how fast the belt speed ramps to a new setpoint (m/s^2).
    """

    ROLL_SLOW = 0.05   # rad/s: below it the rolling resistance fades linearly (no chatter at rest)

    def __init__(self, pb, client, path: BeltPath, belt_body: int, belt_link: int,
                 friction: float = 0.8, acceleration: float = 0.5, gain: float = 0.5,
                 rolling_friction: float = 0.002):
        self.pb, self.client = pb, client
        self.path = path
        self.body, self.link = belt_body, belt_link
        self.mu = float(friction)
        self.accel = float(acceleration)
        self.gain = float(gain)
        self.speed = 0.0
        self.setpoint = 0.0
        self.rolling = float(rolling_friction)
        # the engine's own friction on the belt is off; this drive provides it
        pb.changeDynamics(belt_body, belt_link, lateralFriction=0.0, spinningFriction=0.0,
                          rollingFriction=0.0, physicsClientId=client)

    def set_speed(self, speed: float, immediate: bool = False) -> None:
        if not math.isfinite(speed):
            raise ValueError(f"belt speed must be finite, got {speed}")
        self.setpoint = float(speed)
        if immediate:
            self.speed = self.setpoint

    def step(self, dt: float, bodies) -> None:
        """Ramp the speed and apply the belt's friction to each body in `bodies` (ids, masses).

        Scalar arithmetic on purpose: this runs at every physics step for every contact, and
        numpy's per-call overhead on 3-vectors would cost more than the physics step itself."""
        dv = self.setpoint - self.speed
        lim = self.accel * dt
        self.speed += max(-lim, min(lim, dv))
        pb, cid = self.pb, self.client
        masses = dict(bodies)
        by_body = {}
        for c in pb.getContactPoints(bodyA=self.body, linkIndexA=self.link, physicsClientId=cid):
            if c[2] in masses and c[9] > 0.0:
                by_body.setdefault(c[2], []).append(c)
        if not by_body:
            return
        path = self.path
        straight = path.shape == "straight"
        cy, sy = math.cos(path.yaw), math.sin(path.yaw)
        ox, oy = float(path.origin[0]), float(path.origin[1])
        omega = -self.speed / path.radius if not straight else 0.0
        vsx, vsy = cy * self.speed, sy * self.speed   # straight belt surface velocity
        # arc centre in the world: local (0, -R)
        ccx, ccy = ox + sy * path.radius, oy - cy * path.radius
        k = self.gain / dt
        for body, contacts in by_body.items():
            (vx, vy, _), (wx, wy, wz) = pb.getBaseVelocity(body, physicsClientId=cid)
            cx, cy_, cz = pb.getBasePositionAndOrientation(body, physicsClientId=cid)[0]
            m_eff = masses[body] / len(contacts)
            for c in contacts:
                px, py, pz = c[6]  # on body B (the bottle)
                rx, ry, rz = px - cx, py - cy_, pz - cz
                # contact point velocity v + w x r (horizontal part)
                ux = vx + wy * rz - wz * ry
                uy = vy + wz * rx - wx * rz
                if straight:
                    sx_, sy_ = vsx, vsy
                else:
                    sx_, sy_ = -omega * (py - ccy), omega * (px - ccx)
                fx, fy = -k * m_eff * (ux - sx_), -k * m_eff * (uy - sy_)
                fmax = self.mu * c[9]
                fn = math.hypot(fx, fy)
                if fn > fmax:
                    fx, fy = fx * fmax / fn, fy * fmax / fn
                pb.applyExternalForce(body, -1, (fx, fy, 0.0), (px, py, pz), pb.WORLD_FRAME,
                                      physicsClientId=cid)
            if self.rolling > 0.0:  # rolling resistance about the horizontal axes, Coulomb-like
                wh = math.hypot(wx, wy)
                if wh > 1e-6:
                    tau = self.rolling * sum(c[9] for c in contacts) * min(1.0, wh / self.ROLL_SLOW)
                    pb.applyExternalTorque(body, -1, (-tau * wx / wh, -tau * wy / wh, 0.0), pb.WORLD_FRAME,
                                           physicsClientId=cid)
