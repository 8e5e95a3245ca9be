"""tracking.yaml -> plain values and objects (ROS-free; the ROS adapter reads the same keys
from its private parameters)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import yaml

from ur5e_motion.share import share

from .baseline import OriginalTracker
from .prediction import PREDICTORS, Predictor
from .tracker import MotionTracker
from .tracks import Tracker


@dataclass(frozen=True)
class Heights:
    """The original's heights scheme (m): belt top above the floor, belt to the lip's top,
    robot base_link above the floor, and a measured correction of the lip plane."""

    conveyor_height: float = 0.75
    bottle_height: float = 0.15
    platform_height: float = 0.65
    lip_offset: float = 0.0

    def lip_plane_z(self, frame: str = "world") -> float:
        """Height of the lip plane in `frame`: world (floor), or the robot's base_link / base."""
        z = self.conveyor_height + self.bottle_height + self.lip_offset
        if frame.lstrip("/").split("/")[-1] in ("base_link", "base"):
            return z - self.platform_height
        if frame.lstrip("/").split("/")[-1] == "world":
            return z
        raise ValueError(f"no lip plane height for frame {frame!r}: use world, base_link or base")


def default_path() -> str:
    """The shipped tracking.yaml (the package's config/, share directory)."""
    return share("ur5e_controller", "config", "tracking.yaml")


def load(path: Optional[str] = None) -> dict:
    """tracking.yaml as a dict (path: a yaml; None or empty: default_path())."""
    with open(path or default_path()) as f:
        return yaml.safe_load(f)


def heights(cfg: dict) -> Heights:
    return Heights(**{k: float(v) for k, v in cfg.get("heights", {}).items()})


def make_tracker(cfg: dict, kind: Optional[str] = None, **overrides) -> Tracker:
    """The tracker tracking.yaml describes (kind: "motion" or "original", default its tracker.type)."""
    t = cfg.get("tracker", {})
    kind = kind or t.get("type", "motion")
    params = dict(t.get(kind, {}) or {})
    params.update(overrides)
    if kind == "motion":
        return MotionTracker(**params)
    if kind == "original":
        return OriginalTracker(**params)
    raise ValueError(f"unknown tracker type {kind!r}: use motion or original")


def make_predictor(cfg: dict, method: Optional[str] = None) -> Predictor:
    p = cfg.get("prediction", {})
    method = method or p.get("method", "constant_velocity")
    if method not in PREDICTORS:
        raise ValueError(f"unknown prediction method {method!r}; known: {sorted(PREDICTORS)}")
    if method == "auto":  # the shape decides between these two, each with its own section's parameters
        return PREDICTORS["auto"](constant_velocity=p.get("constant_velocity"), arc=p.get("arc"), **(p.get("auto", {}) or {}))
    return PREDICTORS[method](**(p.get(method, {}) or {}))
