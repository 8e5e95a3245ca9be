"""The simulated camera's truth, for tests and benchmarks ONLY (never for the routines): the
simulator's true intrinsics (its parameters) and true mount (the URDF's nominal optical frame
times the simulator's mount offset)."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def true_intrinsics(params: dict):
    """(K (3, 3), D (5,)) from the simulator's camera parameters (/ur5e_sim/camera)."""
    K = np.array([[params["fx"], 0, params["cx"]], [0, params["fy"], params["cy"]], [0, 0, 1.0]])
    return K, np.array(params.get("distortion", [0.0] * 5), float)


def true_mount(T_flange_nominal: np.ndarray, params: dict) -> np.ndarray:
    """The true optical frame in the flange frame (4, 4)."""
    off = np.eye(4)
    off[:3, :3] = Rotation.from_euler("xyz", params.get("mount_offset_rpy", [0, 0, 0])).as_matrix()
    off[:3, 3] = params.get("mount_offset_xyz", [0, 0, 0])
    return T_flange_nominal @ off


def pose_error(T_true: np.ndarray, T_est: np.ndarray):
    """(translation error mm, rotation error degrees)."""
    d = np.linalg.inv(T_true) @ T_est
    return float(np.linalg.norm(d[:3, 3]) * 1000), float(np.degrees(np.linalg.norm(Rotation.from_matrix(d[:3, :3]).as_rotvec())))


def read_mount(path: str) -> np.ndarray:
    import yaml

    with open(path) as f:
        m = yaml.safe_load(f)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([m["rotation"][k] for k in "xyzw"]).as_matrix()
    T[:3, 3] = [m["translation"][k] for k in "xyz"]
    return T


def read_intrinsics(path: str):
    import yaml

    with open(path) as f:
        c = yaml.safe_load(f)
    return np.array(c["camera_matrix"]["data"], float).reshape(3, 3), np.array(c["distortion_coefficients"]["data"], float)
