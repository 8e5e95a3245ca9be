"""The conveyor's path: its centre line as pure geometry (ROS-free, numpy only).

The path is the one this package's macro (urdf/conveyor_belt_macro.xacro) builds, parametrised
by arc length s in [-L/2, L/2] in the frame of ``conveyor_link`` (on the belt's top surface, x
along travel at the path's middle):

    straight: p(s) = (s, 0)
    arc:      p(s) = (R sin(s/R), -R (1 - cos(s/R)))    centre (0, -R)

The arc's radius R is signed: positive turns right (centre on the right of travel: in the
station, towards the robot), negative turns left (away from it).

The simulator drives the belt's surface along it (its BeltDrive), the spawner puts bottles
on it (model_spawner) and the evaluation tools measure against it; the controller side learns the
belt from the camera and does not use it.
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
        radius: arc radius R (m), arc only; signed: > 0 turns right, < 0 turns left.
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
        if self.shape == "arc" and (abs(self.radius) <= self.width / 2
                                    or self.length / abs(self.radius) > 2 * math.pi):
            raise ValueError("an arc belt needs |radius| > width/2 and length <= 2 pi |radius|")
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
            r = self.radius + lateral  # signed: left of a right-hand turn is away from the centre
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
        # centre at (0, -R); (x, y + R) = r (sin phi, cos phi) with phi = s / R and r = R + lateral,
        # both signed: divided by sign(R) it is |r| times a unit vector
        sg = 1.0 if self.radius > 0 else -1.0
        dx, dy = sg * x, sg * (y + self.radius)
        phi = math.atan2(dx, dy)
        r = sg * math.hypot(dx, dy)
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
        omega = -speed / self.radius  # clockwise for a right-hand turn (R > 0) at positive speed
        # v = omega x r about the centre (0, -R)
        rx, ry = x, y + self.radius
        v = self._R @ np.array([-omega * ry, omega * rx])
        return np.array([v[0], v[1], 0.0])

    def path_speed_of(self, p_world, v_world) -> float:
        """Component (m/s) of a velocity along the path's direction at the point's projection."""
        s, _ = self.locate(p_world)
        return float(np.dot(self.tangent(s)[:2], np.asarray(v_world, float)[:2]))
