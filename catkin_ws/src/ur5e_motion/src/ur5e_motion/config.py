"""The motion configuration: planning limits, motion.yaml, collision.yaml (ROS-free).

Everything the planner needs, read once from the package's yaml files (paths are arguments, so
tests and the ROS adapter can point elsewhere)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Sequence, Tuple

import numpy as np
import yaml

from .errors import MotionError
from .kinematics import JOINT_NAMES
from .share import share


def default_paths() -> dict:
    """The shipped configuration files (share directories, found by rospkg: share.py)."""
    return {
        "kinematics": share("ur5e_description", "config", "ur5e", "default_kinematics.yaml"),
        "hardware_limits": share("ur5e_description", "config", "ur5e", "joint_limits.yaml"),
        "gripper": share("robotiq_2f85_description", "config", "robotiq_2f85.yaml"),
        "planning_limits": share("ur5e_motion", "config", "planning_limits.yaml"),
        "motion": share("ur5e_motion", "config", "motion.yaml"),
        "collision": share("ur5e_motion", "config", "collision.yaml"),
    }


def _load(path: str) -> dict:
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except OSError as e:
        raise MotionError(f"cannot read {path}: {e}") from e


@dataclass
class PlanningLimits:
    """Per-joint planning limits, arrays of shape (6,): rad, rad/s, rad/s^2, rad/s^3."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def from_yaml(cls, planning: str, hardware: str) -> "PlanningLimits":
        p, h = _load(planning)["joint_limits"], _load(hardware)["joint_limits"]
        try:
            rows = [(p[n], h[n]) for n in JOINT_NAMES]
        except KeyError as e:
            raise MotionError(f"no limits for joint {e}") from e
        lower = np.array([max(a["min_position"], b["min_position"]) for a, b in rows])
        upper = np.array([min(a["max_position"], b["max_position"]) for a, b in rows])
        vel = np.array([min(a.get("max_velocity", math.inf), b["max_velocity"]) for a, b in rows])
        return cls(lower, upper, vel, np.array([a["max_acceleration"] for a, _ in rows], float),
                   np.array([a["max_jerk"] for a, _ in rows], float))

    def contains(self, q, tol: float = 1e-9) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


@dataclass
class CartesianLimits:
    max_velocity: float = 0.5
    max_acceleration: float = 2.0
    max_jerk: float = 20.0


@dataclass
class MotionConfig:
    """motion.yaml, with the gripper's TCP offset from the gripper's own yaml."""

    home_joints: np.ndarray
    tool_rpy_world: Tuple[float, float, float]
    tcp_offset: float
    approach_height: float
    grasp_depth: float
    lift_height: float
    grip_effort: float
    hold_min_gap: float
    place_frame: str
    place_xyz: Tuple[float, float, float]
    cartesian: CartesianLimits
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0
    trajectory_dt: float = 0.02
    collision_margin: float = 0.005
    gripper_open_gap: float = 0.085
    release_gap: float = 0.060
    hold_max_gap: float = 0.045
    planning_frame: str = "base"
    tcp_link: str = "gripper_tcp"
    # the cycle after the close and after the release (motion.yaml grasp.home_after_pick, place.*)
    home_after_pick: bool = False
    close_overlap: float = 0.0     # s the waiting grasp's close may start before the arm reaches the grasp pose
    close_clearance: float = 0.010  # m each side of the lip the closing fingers leave on arrival (close_overlap)
    place_lift_height: float = 0.0
    release_radius: float = 0.0
    release_free_delay: float = 0.08
    release_fall_time: float = 0.30
    release_max_lead: float = 0.40

    @classmethod
    def from_yaml(cls, motion: str, gripper: str) -> "MotionConfig":
        m, g = _load(motion), _load(gripper)
        try:
            cfg = cls(
                home_joints=np.array(m["home_joints"], float),
                tool_rpy_world=tuple(m["tool_rpy_world"]),
                tcp_offset=float(g["tcp_offset"]),
                approach_height=float(m["grasp"]["approach_height"]),
                grasp_depth=float(m["grasp"]["depth"]),
                lift_height=float(m["grasp"]["lift_height"]),
                grip_effort=float(m["grasp"]["effort"]),
                hold_min_gap=float(m["grasp"]["hold_min_gap"]),
                place_frame=m["place"]["frame_id"],
                place_xyz=tuple(float(v) for v in m["place"]["xyz"]),
                cartesian=CartesianLimits(**m["cartesian_limits"]),
                velocity_scaling=float(m.get("velocity_scaling", 1.0)),
                acceleration_scaling=float(m.get("acceleration_scaling", 1.0)),
                trajectory_dt=float(m.get("trajectory_dt", 0.02)),
                collision_margin=float(m.get("collision_margin", 0.005)),
                gripper_open_gap=float(m.get("gripper_open_gap", g["stroke"])),
                release_gap=float(m.get("release_gap", g["stroke"])),
                hold_max_gap=float(m["grasp"].get("hold_max_gap", 0.045)),
                planning_frame=m.get("planning_frame", "base"),
                tcp_link=m.get("tcp_link", "gripper_tcp"),
                home_after_pick=bool(m["grasp"].get("home_after_pick", False)),
                close_overlap=float(m["grasp"].get("close_overlap", 0.0)),
                close_clearance=float(m["grasp"].get("close_clearance", 0.010)),
                place_lift_height=float(m["place"].get("lift_height", 0.0)),
                release_radius=float(m["place"].get("release_radius", 0.0)),
                release_free_delay=float(m["place"].get("release_free_delay", 0.08)),
                release_fall_time=float(m["place"].get("release_fall_time", 0.30)),
                release_max_lead=float(m["place"].get("release_max_lead", 0.40)),
            )
        except (KeyError, TypeError) as e:
            raise MotionError(f"{motion}: missing or bad entry {e}") from e
        if len(cfg.home_joints) != 6:
            raise MotionError(f"{motion}: home_joints needs 6 values")
        for name in ("velocity_scaling", "acceleration_scaling"):
            v = getattr(cfg, name)
            if not 0.0 < v <= 1.0:
                raise MotionError(f"{motion}: {name} must be in (0, 1], got {v}")
        for name in ("place_lift_height", "release_radius", "release_free_delay", "release_fall_time",
                     "release_max_lead"):
            v = getattr(cfg, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise MotionError(f"{motion}: place.{name.replace('place_', '')} must be finite and >= 0, got {v}")
        for name in ("close_overlap", "close_clearance"):
            v = getattr(cfg, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise MotionError(f"{motion}: grasp.{name} must be finite and >= 0, got {v}")
        return cfg

    def wait_close_overlap(self, stroke: float, closing_time: float, lip_diameter: float) -> float:
        """s the waiting grasp's close may start before the arm arrives: close_overlap, at most
        what leaves the lip close_clearance each side on arrival (gripper_timing.close_overlap_limit)."""
        from .gripper_timing import close_overlap_limit
        return min(self.close_overlap, close_overlap_limit(self.gripper_open_gap, stroke, closing_time, lip_diameter,
                                                           self.close_clearance))

    def tool_transform(self) -> np.ndarray:
        """tool0 -> TCP, shape (4, 4)."""
        T = np.eye(4)
        T[2, 3] = self.tcp_offset
        return T


@dataclass
class CollisionConfig:
    robot_links: List[str]
    environment_links: List[str]
    allowed_pairs: List[Tuple[str, str]] = field(default_factory=list)

    @classmethod
    def from_yaml(cls, path: str) -> "CollisionConfig":
        c = _load(path)
        try:
            return cls(list(c["robot_links"]), list(c["environment_links"]),
                       [tuple(p) for p in c.get("allowed_pairs", [])])
        except (KeyError, TypeError) as e:
            raise MotionError(f"{path}: missing or bad entry {e}") from e


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """Rotation (3, 3) of URDF roll-pitch-yaw (fixed axes x, y, z)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])
