"""Is the belt's geometry compatible with the station? (simulation side, ROS-free)

A scenario or launch may give any belt shape, length and radius; some of them put the belt where
the station is. The simulator refuses them at start, with what is in the way, rather than run a
station that cannot work (issue 24: on the arc of radius 0.6 m and 2.0 m length the belt's end
passes over the drop-off bin, and the bottles released there fell onto the belt):

- the robot's platform: no part of the belt's footprint within `platform_radius` of the robot's
  base axis (the platform is 0.50 x 0.50 m; the arm's base and shoulder stand on it);
- the drop-off bin: the bin's centre (where the place releases the bottle) at least `bin_margin`
  off the belt's footprint (the belt runs 0.11 m above the bin's rim: a bottle released over it
  lands on the belt);

and warns (`belt_hides`) when the belt passes over what the camera must see from above: the
calibration boards, which the health check and the recalibration look at (the belt runs 0.20 m
above the table; the station still picks, but cannot check or mend its calibration).

An arc's radius is signed (conveyor_belt_description.path). With the station's layout an arc of
radius 0.6 m turning right (towards the robot: its centre 0.1 m from the base axis) hides part of
the ChArUco board from 1.2 m on and passes over the bin's centre from about 1.8 m on (the default
2.0 m is refused); turning left (away from the robot) it is clear of everything at any length.
"""
from __future__ import annotations

from typing import Dict, List, Sequence

import numpy as np


def _footprint(path, step: float) -> np.ndarray:
    s = np.arange(-path.length / 2, path.length / 2 + 1e-9, step)
    lat = np.arange(-path.width / 2, path.width / 2 + 1e-9, step)
    return np.array([path.point(a, b)[:2] for a in s for b in lat])


def belt_conflicts(path, base_xy: Sequence[float], bin_xy: Sequence[float], platform_radius: float = 0.25,
                   bin_margin: float = 0.02, step: float = 0.01) -> list:
    """What in the station the belt `path` (conveyor_belt_description BeltPath) is in the way of:
    a list of sentences, empty if nothing."""
    out = []
    base = np.asarray(base_xy, float)[:2]
    pts = _footprint(path, step)
    d = np.linalg.norm(pts - base, axis=1)
    if d.min() < platform_radius:
        p = pts[int(np.argmin(d))]
        out.append(f"the belt passes {d.min():.3f} m from the robot's base axis at ({p[0]:.3f}, {p[1]:.3f}), over "
                   f"its platform (at least {platform_radius} m)")
    b = np.array([bin_xy[0], bin_xy[1], path.top_z])
    if path.on_footprint(b, bin_margin):
        out.append(f"the belt passes over the drop-off bin's centre ({b[0]:.3f}, {b[1]:.3f}): bottles released there "
                   "would land on the belt")
    return out


def belt_hides(path, keep_clear: Dict[str, Sequence[float]], step: float = 0.01) -> List[str]:
    """What the belt `path` hides from a camera above: for each {what: (x_min, y_min, x_max,
    y_max)} (world, m) it passes over, a sentence; empty if none."""
    pts = _footprint(path, step)
    out = []
    for what, (x0, y0, x1, y1) in keep_clear.items():
        over = (pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)
        if over.any():
            lo, hi = pts[over].min(axis=0), pts[over].max(axis=0)
            out.append(f"the belt passes over {what} (x {lo[0]:.2f} to {hi[0]:.2f}, y {lo[1]:.2f} to {hi[1]:.2f} m): "
                       "the camera cannot see all of it, so the calibration check and the recalibration may fail")
    return out
