"""Collision checks of planned paths against the station and the arm itself (ROS-free).

A separate PyBullet client in DIRECT mode holds the same URDF as the simulator and rviz (the
station's robot_description); no physics runs in it. For a configuration the arm's joints are set
and every (robot link, environment link) and (robot link, robot link) pair not allowed to touch
(collision.yaml, the role of an SRDF) is tested: pairs whose bounding boxes, grown by the margin,
do not overlap are skipped; the rest get PyBullet's exact closest-point query. A path is checked
at its samples, densified so that no joint moves more than `resolution` rad between checks.
"""
from __future__ import annotations

import itertools
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as pb

from .config import CollisionConfig
from .errors import MotionError
from .kinematics import JOINT_NAMES
from .pybullet_model import LoadedBody  # the simulator loads the station with it too


class CollisionChecker:
    """Args:
        urdf: the station's URDF (package:// already resolvable by `find_package`).
        cfg: which links to test and which pairs may touch.
        find_package: package resolver for mesh URIs (rospkg.RosPack().get_path).
        prefix: the description's name prefix.
        margin: m; closer than this counts as a collision.
    """

    def __init__(self, urdf: str, cfg: CollisionConfig, find_package=None, prefix: str = "", margin: float = 0.005):
        self.cid = pb.connect(pb.DIRECT)
        self.body = LoadedBody(self.cid, urdf, fixed_base=True, find_package=find_package)
        self.margin = float(margin)
        try:
            self.joints = [self.body.joint(prefix + n) for n in JOINT_NAMES]
            self.fingers = [self.body.joint(prefix + n) for n in ("left_finger_joint", "right_finger_joint")]
            robot = {n: self.body.link(prefix + n) for n in cfg.robot_links}
            # the station's fixed parts: those the description has (e.g. no calibration table)
            env = {n: self.body.links[prefix + n] for n in cfg.environment_links if prefix + n in self.body.links}
        except Exception as e:
            pb.disconnect(self.cid)
            raise MotionError(f"collision model: {e}") from e
        allowed = {frozenset(p) for p in cfg.allowed_pairs}
        self.names: Dict[int, str] = {v: k for k, v in {**robot, **env}.items()}
        self.robot_links = list(robot.values())
        self.pairs: List[Tuple[int, int]] = []
        for a, b in itertools.product(robot, env):
            if frozenset((a, b)) not in allowed:
                self.pairs.append((robot[a], env[b]))
        for a, b in itertools.combinations(robot, 2):
            if frozenset((a, b)) not in allowed:
                self.pairs.append((robot[a], robot[b]))
        # bounding boxes of all tested links as rows of one array, pairs as index arrays, so the
        # overlap test of every pair is a few numpy operations per configuration
        self._links = self.robot_links + [l for l in env.values()]
        row = {l: i for i, l in enumerate(self._links)}
        self._pa = np.array([row[a] for a, _ in self.pairs], int)
        self._pb = np.array([row[b] for _, b in self.pairs], int)
        self._boxes = np.array([self._aabb(l) for l in self._links])  # (n, 2, 3)

    def close(self):
        try:
            pb.disconnect(self.cid)
        except pb.error:
            pass

    def _aabb(self, link):
        lo, hi = pb.getAABB(self.body.id, link, physicsClientId=self.cid)
        m = self.margin
        return [[lo[0] - m, lo[1] - m, lo[2] - m], [hi[0] + m, hi[1] + m, hi[2] + m]]

    def set_state(self, q: Sequence[float], gap: Optional[float] = None) -> None:
        for j, v in zip(self.joints, q):
            pb.resetJointState(self.body.id, j, float(v), physicsClientId=self.cid)
        if gap is not None:
            for j in self.fingers:
                pb.resetJointState(self.body.id, j, float(gap) / 2, physicsClientId=self.cid)

    def collision(self, q: Sequence[float], gap: Optional[float] = None) -> Optional[str]:
        """None if configuration q (finger gap `gap`) is free, else which links collide."""
        self.set_state(q, gap)
        boxes = self._boxes
        for i, l in enumerate(self.robot_links):  # the environment's boxes never move
            boxes[i] = self._aabb(l)
        A, B = boxes[self._pa], boxes[self._pb]
        overlap = np.all(A[:, 0] <= B[:, 1], axis=1) & np.all(B[:, 0] <= A[:, 1], axis=1)
        for k in np.flatnonzero(overlap):
            a, b = self.pairs[k]
            pts = pb.getClosestPoints(self.body.id, self.body.id, self.margin, a, b, physicsClientId=self.cid)
            if pts:
                d = min(p[8] for p in pts)
                return f"{self.names[a]} would touch {self.names[b]} (distance {d * 1000:.1f} mm)"
        return None

    def check_path(self, qs: np.ndarray, gap: Optional[float] = None, resolution: float = 0.05,
                   ts: Optional[np.ndarray] = None) -> Optional[str]:
        """None if every configuration along the path qs (N, 6) is free, else the reason (with the
        time of the first collision when the sample times ts are given)."""
        qs = np.asarray(qs, float)
        last = None
        for i, q in enumerate(qs):
            if last is not None and i < len(qs) - 1 and np.abs(q - last).max() < resolution:
                continue
            if last is not None:
                n = int(np.ceil(np.abs(q - last).max() / resolution))
                for k in range(1, n):  # densify long steps
                    r = self.collision(last + (q - last) * (k / n), gap)
                    if r:
                        return r + (f" at t = {ts[i]:.2f} s" if ts is not None else "")
            r = self.collision(q, gap)
            if r:
                return r + (f" at t = {ts[i]:.2f} s" if ts is not None else "")
            last = q
        return None
