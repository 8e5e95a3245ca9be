"""Label geometry: a bottle's lip projected through the camera model, as a YOLO box (ROS-free).

A lip is the circle of radius r at the top of the bottle (its centre `c`, axis `n`, both in the
camera's optical frame). Its label is the bounding box of the projected rim (ellipse, distortion
included), clipped to the image, written in YOLO txt form `class x_center y_center width height`
normalized by the image size. The lip's own centre (the point the station needs) is the
projection of `c`; for a fully visible lip it lies within a small fraction of a pixel of the box
centre.

A lens with strong barrel distortion folds: past some angle off the axis the distortion model
r (1 + k1 r^2 + k2 r^4 + k3 r^6) shrinks again, and cv2.projectPoints puts a point far outside
the field of view back inside the image (a bottle behind the camera's shoulder "seen" at the
image centre). No lens and no renderer shows it there, so points past the fold are out of view
(tracking.reconstruction.fold_radius, which the station's camera model uses too).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import yaml

from ..tracking.reconstruction import fold_radius

LIP_CLASS = 0


@dataclass
class LipLabel:
    """One lip in one image.

    box: (x0, y0, x1, y1) clipped to the image, in image-edge coordinates (the image spans
        [0, width] x [0, height]: YOLO's convention, OpenCV's pixel coordinate + 0.5);
    center: (u, v) the projection of the lip's centre in OpenCV pixel coordinates;
    visible: share of the rim inside the image and not occluded; truncated: clipped by the border."""

    box: Tuple[float, float, float, float]
    center: Tuple[float, float]
    visible: float
    truncated: bool

    def yolo(self, width: int, height: int, cls: int = LIP_CLASS) -> str:
        u0, v0, u1, v1 = self.box
        return (f"{cls} {((u0 + u1) / 2) / width:.6f} {((v0 + v1) / 2) / height:.6f} "
                f"{(u1 - u0) / width:.6f} {(v1 - v0) / height:.6f}")


def rim_points(center: np.ndarray, axis: np.ndarray, radius: float, n: int = 48) -> np.ndarray:
    """n points (n, 3) on the circle of `radius` around `center` perpendicular to `axis`."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(a) < 1e-6:
        a = np.cross(axis, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.asarray(center, float) + radius * (np.outer(np.cos(t), a) + np.outer(np.sin(t), b))


def in_lens(points_cam: np.ndarray, D) -> np.ndarray:
    """(N,) bool: optical-frame points in front of the camera and inside the distortion's fold."""
    pts = np.asarray(points_cam, float).reshape(-1, 3)
    front = pts[:, 2] > 1e-9
    r = np.full(len(pts), np.inf)
    r[front] = np.hypot(pts[front, 0], pts[front, 1]) / pts[front, 2]
    return front & (r < fold_radius(D))


def project(points_cam: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of optical-frame points (N, 3) (all must be in front of the camera)."""
    pts = np.asarray(points_cam, float).reshape(-1, 3)
    uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), np.asarray(K, float), np.asarray(D, float))
    return uv.reshape(-1, 2)


def lip_label(center_cam: np.ndarray, axis_cam: np.ndarray, radius: float, K: np.ndarray, D: np.ndarray,
              width: int, height: int, occluded: Optional[np.ndarray] = None,
              min_visible: float = 0.5) -> Optional[LipLabel]:
    """The label of one lip, or None if it is behind the camera, its centre is outside the
    image (or past the lens's fold, see the module doc) or occluded, or less than `min_visible`
    of its rim is visible.

    Args:
        center_cam, axis_cam: lip centre (3,) and axis (3,) in the optical frame (m).
        radius: lip radius (m). K (3, 3), D (5,): the camera model. width, height: image size.
        occluded: optional boolean per rim point (48) + 1 for the centre (last), from ray tests.
    """
    rim = rim_points(center_cam, axis_cam, radius)
    pts = np.vstack([rim, np.asarray(center_cam, float)[None]])
    if np.any(pts[:, 2] <= 0.01):
        return None
    uv = project(pts, K, D)
    inside = (uv[:, 0] >= -0.5) & (uv[:, 0] <= width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= height - 0.5)
    inside &= in_lens(pts, D)
    seen = inside if occluded is None else inside & ~np.asarray(occluded, bool)
    if not seen[-1]:
        return None
    visible = float(seen[:-1].mean())
    if visible < min_visible:
        return None
    r = uv[:-1]
    u0, v0 = r.min(axis=0)
    u1, v1 = r.max(axis=0)
    # box edges are pixel edges: the box of pixel centres [a, b] spans [a - 0.5, b + 0.5]
    cu0, cv0 = max(u0, -0.5), max(v0, -0.5)
    cu1, cv1 = min(u1, width - 0.5), min(v1, height - 0.5)
    truncated = bool(cu0 > u0 or cv0 > v0 or cu1 < u1 or cv1 < v1)
    return LipLabel(box=(cu0 + 0.5, cv0 + 0.5, cu1 + 0.5, cv1 + 0.5), center=(float(uv[-1, 0]), float(uv[-1, 1])),
                    visible=visible, truncated=truncated)


def write_yolo(path: str, labels: Iterable[LipLabel], width: int, height: int) -> None:
    with open(path, "w") as f:
        for lab in labels:
            f.write(lab.yolo(width, height) + "\n")


def read_yolo(path: str, width: int, height: int) -> np.ndarray:
    """Boxes (N, 4) u0 v0 u1 v1 in pixel-edge coordinates (0..width) from a YOLO txt file."""
    rows: List[Sequence[float]] = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if len(parts) != 5:
                raise ValueError(f"{path}: a YOLO line has 5 fields, got {line!r}")
            _, xc, yc, w, h = map(float, parts)
            rows.append((xc * width - w * width / 2, yc * height - h * height / 2,
                         xc * width + w * width / 2, yc * height + h * height / 2))
    return np.array(rows, float).reshape(-1, 4)


def write_data_yaml(root: str) -> str:
    """The YOLO data set's data.yaml in `root` (images/{train,val,test}, one class: lip)."""
    path = os.path.join(root, "data.yaml")
    data = {"path": os.path.abspath(root), "train": "images/train", "val": "images/val", "test": "images/test",
            "nc": 1, "names": {0: "lip"}}
    with open(path, "w") as f:
        yaml.safe_dump(data, f, sort_keys=False)
    return path
