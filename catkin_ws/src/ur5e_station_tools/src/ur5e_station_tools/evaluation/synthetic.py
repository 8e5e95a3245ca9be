"""Synthetic belt scenes without physics: bottles on a straight or circular path seen in a
window, as lip points in 3D (for unit tests and timing; the evaluation uses the simulator)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np


@dataclass
class Scene:
    """A kinematic belt: bottles every `spacing` m (+ uniform [0, spacing_jitter]) along a path,
    each at a random lateral offset in [-lateral, lateral], moving at `speed` m/s.

    shape "straight": along +x at y = y0; "arc": a right-hand turn of `radius` about
    (0, y0 - radius) with the apex at (0, y0), as the station's arc belt. Lips at height z."""

    speed: float = 0.1
    spacing: float = 0.1
    lateral: float = 0.02
    spacing_jitter: float = 0.0
    shape: str = "straight"
    radius: float = 0.6
    y0: float = 0.5
    z: float = 0.9
    s_start: float = -1.0
    s_end: float = 1.0
    seed: int = 0
    accel: float = 0.0      # > 0: the belt starts at rest at t = 0 and speeds up at this rate (m/s^2)

    def __post_init__(self):
        rng = np.random.default_rng(self.seed)
        n = int(math.ceil((self.s_end - self.s_start) / self.spacing)) + 2000
        gaps = self.spacing + (rng.uniform(0, self.spacing_jitter, n) if self.spacing_jitter > 0 else np.zeros(n))
        # bottle k's path position at t = 0 (k = 0 furthest downstream)
        self.s0 = self.s_end - np.cumsum(gaps)
        self.lat = rng.uniform(-self.lateral, self.lateral, n) if self.lateral > 0 else np.zeros(n)

    def positions(self, t: float):
        """(ids (B,), points (B, 3)) of the bottles on the belt at time t."""
        s = self.s0 + self.travel(t)
        on = (s >= self.s_start) & (s <= self.s_end)
        ids = np.nonzero(on)[0]
        return ids, self.point(s[on], self.lat[on])

    def travel(self, t: float) -> float:
        """Belt travel (m) from t = 0 to t."""
        if self.accel <= 0 or t <= 0:
            return self.speed * t
        t1 = self.speed / self.accel
        return 0.5 * self.accel * t * t if t < t1 else 0.5 * self.accel * t1 * t1 + self.speed * (t - t1)

    def point(self, s, lat):
        s = np.asarray(s, float)
        lat = np.asarray(lat, float)
        if self.shape == "straight":
            x, y = s, self.y0 + lat
        else:
            phi = s / self.radius
            r = self.radius + lat
            x, y = r * np.sin(phi), self.y0 - self.radius + r * np.cos(phi)
        return np.stack([x, y, np.full_like(x, self.z)], axis=-1)


def frames(scene: Scene, fps: float, duration: float, window=(-0.39, -0.05, 0.37, 0.63), noise: float = 0.0003,
           miss: float = 0.0, fp_rate: float = 0.0, seed: int = 1, t0: float = 0.0, shuffle: bool = True):
    """Detections seen through an axis-aligned window (xmin, xmax, ymin, ymax) of the lip plane:
    list of (stamp, points (N, 3), labels (N,), -1 for false positives)."""
    rng = np.random.default_rng(seed)
    out: List[tuple] = []
    n = int(round(duration * fps))
    x0, x1, y0, y1 = window
    for k in range(n):
        t = t0 + k / fps
        ids, P = scene.positions(t)
        inside = (P[:, 0] >= x0) & (P[:, 0] <= x1) & (P[:, 1] >= y0) & (P[:, 1] <= y1)
        ids, P = ids[inside], P[inside]
        keep = rng.random(len(P)) >= miss
        ids, P = ids[keep], P[keep].copy()
        P[:, :2] += rng.normal(0, noise, (len(P), 2))
        nf = rng.poisson(fp_rate) if fp_rate > 0 else 0
        if nf:
            F = np.stack([rng.uniform(x0, x1, nf), rng.uniform(y0, y1, nf), np.full(nf, scene.z)], axis=1)
            P = np.concatenate([P, F])
            ids = np.concatenate([ids, -np.ones(nf, int)])
        if shuffle and len(P):
            o = rng.permutation(len(P))
            P, ids = P[o], ids[o]
        out.append((t, P, ids))
    return out


def window_checker(window, z: Optional[float] = None):
    """in_view callable for the tracker matching frames()' window."""
    x0, x1, y0, y1 = window
    return lambda P: (P[:, 0] >= x0) & (P[:, 0] <= x1) & (P[:, 1] >= y0) & (P[:, 1] <= y1)


def look_down_pose(x: float, y: float, z: float) -> np.ndarray:
    """Optical frame pose in the world looking straight down, image x along world -x (as the
    station's observation pose)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    T[:3, 3] = [x, y, z]
    return T


def pixel_frames(scene: Scene, camera, T_world_cam, fps: float, duration: float, noise_px: float = 0.4,
                 miss: float = 0.0, fp_rate: float = 0.0, seed: int = 1):
    """Detections as pixels: list of (stamp, pixels (N, 2), labels (N,), visible count)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(int(round(duration * fps))):
        t = k / fps
        ids, P = scene.positions(t)
        vis = camera.in_view(P, T_world_cam)
        ids, P = ids[vis], P[vis]
        uv, _ = camera.project(P, T_world_cam)
        keep = rng.random(len(uv)) >= miss
        px = uv[keep] + rng.normal(0, noise_px, (int(keep.sum()), 2))
        lab = ids[keep]
        nf = rng.poisson(fp_rate) if fp_rate > 0 else 0
        if nf:
            px = np.concatenate([px, np.stack([rng.uniform(0, camera.width - 1, nf), rng.uniform(0, camera.height - 1, nf)], 1)])
            lab = np.concatenate([lab, -np.ones(nf, int)])
        o = rng.permutation(len(px))
        out.append((t, px[o], lab[o], int(vis.sum())))
    return out
