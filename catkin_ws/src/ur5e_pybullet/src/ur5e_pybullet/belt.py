"""The conveyor belt: its path (pure geometry) and the drive that moves what stands on it.

The path is the one conveyor_belt_description's macro builds, parametrised by arc length
s in [-L/2, L/2] in the frame of ``conveyor_link`` (on the belt's top surface, x along travel at
the path's middle):

    straight: p(s) = (s, 0)
    arc:      p(s) = (R sin(s/R), -R (1 - cos(s/R)))    centre (0, -R)

How bottles are moved: the belt's collision surface has zero friction in PyBullet and
:class:`BeltDrive` applies, at every contact point between a body and the belt, the friction
force of a moving surface: it opposes the slip between the body's contact point and the belt's
surface velocity there, bounded by mu times the contact's normal force (Coulomb). That is the
surface-velocity contact model of physics engines' conveyor belts (ODE's fdir/motion1, which
Gazebo's conveyor plugins use). A body is carried only while it touches the belt and is pushed
as hard as friction allows, so it can be stopped by a finger, tipped over or knocked off.
A curved belt's surface turns as a rigid body about the arc's centre (speed v at the centre line).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class BeltPath:
    """Belt centre line in the world.

    Args:
        shape: "straight" or "arc".
        length: path length L (m).
        width: belt width (m).
        radius: arc radius R (m), arc only.
        origin: conveyor_link position in the world, shape (3,) (z = belt top surface).
        yaw: conveyor_link heading in the world (rad).
    """

    shape: str
    length: float
    width: float
    radius: float
    origin: np.ndarray
    yaw: float = 0.0

    def __post_init__(self):
        if self.shape not in ("straight", "arc"):
            raise ValueError(f"belt shape must be 'straight' or 'arc', got {self.shape!r}")
        if self.length <= 0 or self.width <= 0:
            raise ValueError("belt length and width must be positive")
        if self.shape == "arc" and (self.radius <= self.width / 2 or self.length / self.radius > 2 * math.pi):
            raise ValueError("an arc belt needs radius > width/2 and length <= 2 pi radius")
        self.origin = np.asarray(self.origin, float).reshape(3)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self._R = np.array([[c, -s], [s, c]])

    @property
    def top_z(self) -> float:
        return float(self.origin[2])

    def _to_local(self, p_world):
        d = np.asarray(p_world, float)[:2] - self.origin[:2]
        return self._R.T @ d

    def _to_world_xy(self, xy):
        return self.origin[:2] + self._R @ xy

    def point(self, s: float, lateral: float = 0.0) -> np.ndarray:
        """World point (3,) at path position s, `lateral` m to the left of the centre line."""
        if self.shape == "straight":
            xy = np.array([s, lateral])
        else:
            phi = s / self.radius
            r = self.radius + lateral  # left of a right-hand turn is away from the centre
            xy = np.array([r * math.sin(phi), -self.radius + r * math.cos(phi)])
        w = self._to_world_xy(xy)
        return np.array([w[0], w[1], self.top_z])

    def tangent(self, s: float) -> np.ndarray:
        """Unit direction of travel (3,) in the world at path position s."""
        if self.shape == "straight":
            t = np.array([1.0, 0.0])
        else:
            phi = s / self.radius
            t = np.array([math.cos(phi), -math.sin(phi)])
        t = self._R @ t
        return np.array([t[0], t[1], 0.0])

    def heading(self, s: float) -> float:
        """World yaw (rad) of the direction of travel at s."""
        t = self.tangent(s)
        return math.atan2(t[1], t[0])

    def locate(self, p_world):
        """(s, lateral) of a world point: path position and signed offset to the left (m)."""
        x, y = self._to_local(p_world)
        if self.shape == "straight":
            return float(x), float(y)
        # centre at (0, -R); angle measured from the +y axis, clockwise positive
        dx, dy = x, y + self.radius
        phi = math.atan2(dx, dy)
        r = math.hypot(dx, dy)
        return float(phi * self.radius), float(r - self.radius)

    def on_footprint(self, p_world, margin: float = 0.0) -> bool:
        """True if the point's projection lies on the belt surface (within margin)."""
        s, lat = self.locate(p_world)
        return abs(s) <= self.length / 2 + margin and abs(lat) <= self.width / 2 + margin

    def surface_velocity(self, p_world, speed: float) -> np.ndarray:
        """Velocity (3,) of the belt surface at a world point for centre-line speed `speed`."""
        if self.shape == "straight":
            return self.tangent(0.0) * speed
        x, y = self._to_local(p_world)
        omega = -speed / self.radius  # clockwise (right-hand turn) for positive speed
        # v = omega x r about the centre (0, -R)
        rx, ry = x, y + self.radius
        v = self._R @ np.array([-omega * ry, omega * rx])
        return np.array([v[0], v[1], 0.0])

    def path_speed_of(self, p_world, v_world) -> float:
        """Component (m/s) of a velocity along the path's direction at the point's projection."""
        s, _ = self.locate(p_world)
        return float(np.dot(self.tangent(s)[:2], np.asarray(v_world, float)[:2]))


class BeltDrive:
    """Moves bodies that touch the belt (see module docstring). One per simulation.

    Args:
        pb: the pybullet module; client: physics client id.
        path: the belt path; belt_body / belt_link: the body and link index of the belt surface.
        friction: Coulomb coefficient between belt and bodies.
        acceleration: how fast the belt speed ramps to a new setpoint (m/s^2).
    """

    def __init__(self, pb, client, path: BeltPath, belt_body: int, belt_link: int,
                 friction: float = 0.8, acceleration: float = 0.5, gain: float = 0.5):
        self.pb, self.client = pb, client
        self.path = path
        self.body, self.link = belt_body, belt_link
        self.mu = float(friction)
        self.accel = float(acceleration)
        self.gain = float(gain)
        self.speed = 0.0
        self.setpoint = 0.0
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
