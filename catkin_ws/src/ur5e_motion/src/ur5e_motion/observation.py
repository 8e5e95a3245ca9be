"""The observation pose ("home"): where the wrist camera watches the belt between picks (ROS-free).

motion.yaml's home_joints look straight down at the belt. A launch or scenario may name another
observation pose (like a named state of a MoveIt SRDF: joint positions); `parse_home_joints`
checks one. `tilted_view_joints` computes one: the camera kept where it is at a given pose and
turned about a world axis through its centre (scripts/observation_pose prints them for the
station's camera mount, with the stretch of belt the camera then sees). A camera turned towards
the belt's upstream end sees the bottles earlier: at fast belts a follow pick must be planned
while the bottle is still upstream of the straight-down view.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
import yaml

from .config import PlanningLimits
from .errors import MotionError, UnreachableError
from .kinematics import UR5eKinematics


def parse_home_joints(value, limits: Optional[PlanningLimits] = None) -> Optional[np.ndarray]:
    """An observation pose from a parameter: None, "", "auto" (or an empty list) -> None (use
    motion.yaml's; with "auto" the controller then chooses one for the belt it measures:
    ur5e_controller.adapt.plan_view); else 6 finite joint positions (rad), a list or its yaml
    text, inside `limits` if given. MotionError saying what is wrong otherwise."""
    if value is None or (isinstance(value, str) and value.strip() in ("", "auto")):
        return None
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError as e:
            raise MotionError(f"home_joints is not valid yaml: {e}") from e
        if value is None:
            return None
    try:
        q = np.array(value, float)
    except (TypeError, ValueError) as e:
        raise MotionError(f"home_joints must be 6 numbers (rad), got {value!r}") from e
    if q.size == 0:
        return None
    if q.shape != (6,) or not np.isfinite(q).all():
        raise MotionError(f"home_joints must be 6 finite numbers (rad), got {value!r}")
    if limits is not None:
        bad = np.flatnonzero((q < limits.lower - 1e-9) | (q > limits.upper + 1e-9))
        if bad.size:
            j = int(bad[0])
            raise MotionError(f"home_joints: joint {j + 1} at {q[j]:.4f} rad is outside the planning limits "
                              f"[{limits.lower[j]:.4f}, {limits.upper[j]:.4f}]")
    return q


def rotation_about(axis: Sequence[float], angle: float) -> np.ndarray:
    """Rotation matrix of `angle` rad about the unit vector along `axis` (Rodrigues)."""
    a = np.asarray(axis, float)
    n = float(np.linalg.norm(a))
    if not n > 0:
        raise MotionError(f"rotation axis must be non-zero, got {list(axis)}")
    x, y, z = a / n
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def tilted_view_joints(kin_flange: UR5eKinematics, q_home: Sequence[float], T_flange_cam: np.ndarray,
                       T_world_base: np.ndarray, tilt_deg: float, axis_world: Sequence[float] = (0.0, 1.0, 0.0),
                       limits: Optional[PlanningLimits] = None) -> np.ndarray:
    """Joints that put the camera where it is at q_home, turned by tilt_deg about axis_world
    (a world direction through the camera's centre; right-handed). kin_flange: the arm's
    kinematics to the flange (tool0); T_flange_cam: the camera's mount on it; T_world_base: the
    kinematics' base in world. The IK solution nearest q_home; MotionError if out of reach."""
    q_home = np.asarray(q_home, float)
    T_w_cam = T_world_base @ kin_flange.fk(q_home) @ T_flange_cam
    T = T_w_cam.copy()
    T[:3, :3] = rotation_about(axis_world, math.radians(tilt_deg)) @ T_w_cam[:3, :3]
    T_base_flange = np.linalg.inv(T_world_base) @ T @ np.linalg.inv(T_flange_cam)
    try:
        return kin_flange.ik_best(T_base_flange, q_home, limits)
    except UnreachableError as e:
        raise MotionError(f"the camera turned {tilt_deg} deg at the home pose is out of reach: {e}") from e
