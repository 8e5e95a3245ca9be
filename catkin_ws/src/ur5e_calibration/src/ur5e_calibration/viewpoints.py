"""Camera viewpoints around a board for a calibration run (ROS-free).

Views are spread so the calibration is well conditioned: distances of 0.25 to 0.45 m, tilts
from straight above to 35 degrees in every direction, rolls of +-30 degrees, and the optical axis
aimed off the board's centre so that the board lands in every part of the image (its edges and
corners too, where the distortion shows). Deterministic for a seed.
"""
from __future__ import annotations

import math
from typing import List

import numpy as np


def look_at(cam: np.ndarray, target: np.ndarray, up_hint: np.ndarray, roll: float = 0.0) -> np.ndarray:
    """Pose (4, 4) of an optical frame at cam looking at target; image x close to up_hint x z,
    turned by roll about the optical axis."""
    z = target - cam
    z /= np.linalg.norm(z)
    x = np.cross(up_hint, z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = math.cos(roll), math.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, cam
    return T


def board_viewpoints(T_world_board: np.ndarray, board_size, n: int, seed: int = 0,
                     distance=(0.25, 0.45), max_tilt_deg: float = 35.0, aim_offset: float = 0.5,
                     up_hint=(1.0, 0.0, 0.0)) -> List[np.ndarray]:
    """n optical-frame poses (4, 4) in the world looking at a board.

    Args:
        T_world_board: the board frame's pose (OpenCV board frame, z into the board).
        board_size: (w, h) of the pattern (m). aim_offset: how far off the centre the optical axis
            may point, as a fraction of the board's half-size (more: the board nearer the edges).
    """
    rng = np.random.default_rng(seed)
    w, h = board_size
    centre = T_world_board @ np.array([w / 2, h / 2, 0.0, 1.0])
    normal = -T_world_board[:3, 2]  # out of the board, towards the viewer
    tx, ty = T_world_board[:3, 0], T_world_board[:3, 1]
    out = []
    golden = math.pi * (3 - math.sqrt(5))
    for k in range(n):
        tilt = math.radians(max_tilt_deg) * math.sqrt((k + 0.5) / n)  # spread evenly over the cap
        az = k * golden + rng.uniform(-0.3, 0.3)
        d = rng.uniform(*distance)
        direction = math.cos(tilt) * normal + math.sin(tilt) * (math.cos(az) * tx + math.sin(az) * ty)
        cam = centre[:3] + d * direction
        target = centre[:3] + aim_offset * (rng.uniform(-1, 1) * w / 2 * tx + rng.uniform(-1, 1) * h / 2 * ty)
        out.append(look_at(cam, target, np.asarray(up_hint, float), math.radians(rng.uniform(-30, 30))))
    return out
