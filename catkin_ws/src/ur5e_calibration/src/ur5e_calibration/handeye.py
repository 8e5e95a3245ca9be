"""Eye-in-hand calibration from ChArUco views (ROS-free): board poses, cv2.calibrateHandEye with
every method, the choice between them, checks, output.

For each view: the board's pose in the camera (ChArUco corners, solvePnP with the calibrated
intrinsics) and the flange's (tool0's) pose in the robot base at the image's stamp (TF). All of
OpenCV's methods solve AX = XB for X = camera -> flange (Tsai, Park, Horaud, Andreff,
Daniilidis). They are compared on the data by what X should make true: the board is fixed, so
base -> flange -> camera -> board must give the same board pose from every view; the method with
the smallest spread of that pose (translation and rotation, robust) wins. Written only if enough
views, diverse enough rotations and a small enough spread, so a bad run keeps the last result.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np

from .errors import CalibrationError
from .intrinsics import atomic_yaml

METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


def rot_angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def T_from(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, np.asarray(t, float).reshape(3)
    return T


@dataclass
class BoardView:
    name: str
    T_base_flange: np.ndarray   # (4, 4)
    T_cam_board: np.ndarray     # (4, 4)
    reproj_px: float            # RMS reprojection of the board's corners in this view
    corners: int
    object_points: Optional[np.ndarray] = None  # (N, 3) board frame: the corners seen, for the refinement
    image_points: Optional[np.ndarray] = None   # (N, 2) px


def board_observation(gray: np.ndarray, board, K: np.ndarray, D: np.ndarray, min_corners: int = 8):
    """(T_cam_board (4, 4), RMS reprojection px, object points (N, 3), image points (N, 2)) of a
    ChArUco board, or None."""
    det = cv2.aruco.CharucoDetector(board)
    cc, ci, _mc, _mi = det.detectBoard(gray)
    if cc is None or ci is None or len(cc) < min_corners:
        return None
    obj, img = board.matchImagePoints(cc, ci)
    if obj is None or len(obj) < min_corners:
        return None
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, D, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img.reshape(-1, 2)) ** 2, axis=1))))
    return (T_from(cv2.Rodrigues(rvec)[0], tvec), err, obj.reshape(-1, 3).astype(np.float64),
            img.reshape(-1, 2).astype(np.float64))


def board_pose(gray: np.ndarray, board, K: np.ndarray, D: np.ndarray, min_corners: int = 8):
    """(T_cam_board (4, 4), RMS reprojection px, corner count) of a ChArUco board, or None."""
    got = board_observation(gray, board, K, D, min_corners)
    return None if got is None else (got[0], got[1], len(got[2]))


@dataclass
class HandEyeResult:
    T_flange_cam: np.ndarray                    # (4, 4): camera (optical) in the flange frame
    method: str
    spread_mm: float                            # board position spread over the views (robust)
    spread_deg: float
    per_method: Dict[str, Dict[str, float]] = field(default_factory=dict)
    per_view: Dict[str, Dict[str, float]] = field(default_factory=dict)
    T_base_board: Optional[np.ndarray] = None   # (4, 4): where the board is, through the result (health check's reference)


def _board_in_base(views: Sequence[BoardView], X: np.ndarray):
    return [v.T_base_flange @ X @ v.T_cam_board for v in views]


def board_reference(views: Sequence[BoardView], X: np.ndarray) -> np.ndarray:
    """The board's pose in the base through mount X (4, 4): the median position of the views'
    and the rotation of the view closest to all the others (as _spread's median)."""
    Ts = _board_in_base(views, X)
    p = np.median(np.array([T[:3, 3] for T in Ts]), axis=0)
    R = [T[:3, :3] for T in Ts]
    best = min(range(len(R)), key=lambda i: np.median([rot_angle_deg(R[i].T @ Rj) for Rj in R]))
    return T_from(R[best], p)


def _spread(Ts: List[np.ndarray]) -> Tuple[float, float, np.ndarray, np.ndarray]:
    """(median translation distance mm, median rotation deg) to the median pose; residuals."""
    p = np.array([T[:3, 3] for T in Ts])
    med = np.median(p, axis=0)
    d = np.linalg.norm(p - med, axis=1) * 1000
    # rotation: distance to the view closest to all others (a robust "median" rotation)
    R = [T[:3, :3] for T in Ts]
    best = min(range(len(R)), key=lambda i: np.median([rot_angle_deg(R[i].T @ Rj) for Rj in R]))
    a = np.array([rot_angle_deg(R[best].T @ Rj) for Rj in R])
    return float(np.median(d)), float(np.median(a)), d, a


@dataclass
class Refinement:
    T_flange_cam: np.ndarray
    T_base_board: np.ndarray
    rms_px: float                     # over every corner of every view
    per_view_rms: Dict[str, float]
    start_rms_px: float               # the same with the AX = XB solution it started from


def _pose_vec(T: np.ndarray) -> np.ndarray:
    return np.r_[cv2.Rodrigues(T[:3, :3])[0].reshape(3), T[:3, 3]]


def _vec_pose(p: np.ndarray) -> np.ndarray:
    return T_from(cv2.Rodrigues(np.asarray(p[:3], float))[0], p[3:6])


def refine(views: Sequence[BoardView], K: np.ndarray, D: np.ndarray, X0: np.ndarray) -> Refinement:
    """Bundle adjustment of the mount X (flange -> camera) and the fixed board's pose in the base:
    minimises the reprojection error of every ChArUco corner of every view, through the chain
    camera <- flange <- base <- board (the robot's flange poses taken as exact), starting from an
    AX = XB solution. AX = XB treats each view's board pose as one noisy measurement and weighs a
    far, oblique view like a near, square one; here each corner counts as what it is, a pixel
    measurement, so the depth (least observable from a single view) is constrained by all views
    at once. Robust (soft L1, 1 px scale) against a few bad corners."""
    from scipy.optimize import least_squares

    vs = [v for v in views if v.object_points is not None and len(v.object_points)]
    if len(vs) < 3:
        raise CalibrationError("the refinement needs the corners of at least 3 views")
    inv_bf = [np.linalg.inv(v.T_base_flange) for v in vs]
    # board in the base: the median of what X0 says of it over the views
    Bs = _board_in_base(vs, X0)
    _, _, d, a = _spread(Bs)
    B0 = Bs[int(np.argmin(d + 10.0 * a))]

    def residuals(p):
        X, Bp = _vec_pose(p[:6]), _vec_pose(p[6:12])
        Xi = np.linalg.inv(X)
        out = []
        for v, ib in zip(vs, inv_bf):
            T = Xi @ ib @ Bp
            uv, _ = cv2.projectPoints(v.object_points, cv2.Rodrigues(T[:3, :3])[0], T[:3, 3], K, D)
            out.append((uv.reshape(-1, 2) - v.image_points).ravel())
        return np.concatenate(out)

    p0 = np.r_[_pose_vec(X0), _pose_vec(B0)]
    r0 = residuals(p0)
    sol = least_squares(residuals, p0, loss="soft_l1", f_scale=1.0, x_scale="jac", method="trf",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    r = sol.fun.reshape(-1, 2)
    per, k = {}, 0
    for v in vs:
        n = len(v.object_points)
        per[v.name] = float(np.sqrt(np.mean(np.sum(r[k:k + n] ** 2, axis=1))))
        k += n
    return Refinement(_vec_pose(sol.x[:6]), _vec_pose(sol.x[6:12]),
                      float(np.sqrt(np.mean(np.sum(r ** 2, axis=1)))), per,
                      float(np.sqrt(np.mean(np.sum(r0.reshape(-1, 2) ** 2, axis=1)))))


def solve(views: Sequence[BoardView], K: Optional[np.ndarray] = None, D: Optional[np.ndarray] = None) -> HandEyeResult:
    """The best of OpenCV's AX = XB methods on the data; with the intrinsics (K, D) and the views'
    corners, refined by reprojection (:func:`refine`), kept unless its reprojection RMS is worse than the
    start's."""
    if len(views) < 3:
        raise CalibrationError(f"{len(views)} usable views: at least 3 are needed to solve")
    Rg = [v.T_base_flange[:3, :3] for v in views]
    tg = [v.T_base_flange[:3, 3] for v in views]
    Rt = [v.T_cam_board[:3, :3] for v in views]
    tt = [v.T_cam_board[:3, 3] for v in views]
    per, best = {}, None
    for name, m in METHODS.items():
        try:
            R, t = cv2.calibrateHandEye(Rg, tg, Rt, tt, method=m)
        except cv2.error as e:
            per[name] = {"error": str(e)}
            continue
        X = T_from(R, t)
        if not np.all(np.isfinite(X)):
            per[name] = {"error": "no finite solution"}
            continue
        mm, deg, _, _ = _spread(_board_in_base(views, X))
        t = np.asarray(t, float).reshape(3)
        per[name] = {"spread_mm": mm, "spread_deg": deg, "x": float(t[0]), "y": float(t[1]), "z": float(t[2])}
        key = mm + 10.0 * deg  # 0.1 degree ~ 1 mm
        if best is None or key < best[0]:
            best = (key, name, X)
    if best is None:
        raise CalibrationError(f"no hand-eye method found a solution: {per}")
    _, name, X = best
    ref = None
    if K is not None and D is not None and sum(v.object_points is not None for v in views) >= 3:
        ref = refine(views, np.asarray(K, float), np.asarray(D, float), X)
        mm_r, deg_r, _, _ = _spread(_board_in_base(views, ref.T_flange_cam))
        t = ref.T_flange_cam[:3, 3]
        per["reprojection"] = {"spread_mm": mm_r, "spread_deg": deg_r, "x": float(t[0]), "y": float(t[1]),
                               "z": float(t[2]), "rms_px": ref.rms_px, "start_rms_px": ref.start_rms_px,
                               "from": name}
        if ref.rms_px <= ref.start_rms_px:
            name, X = f"{name}+reprojection", ref.T_flange_cam
        else:
            ref = None
    mm, deg, d, a = _spread(_board_in_base(views, X))
    pv = {v.name: {"board_offset_mm": float(di), "board_rot_deg": float(ai), "reproj_px": v.reproj_px}
          for v, di, ai in zip(views, d, a)}
    if ref is not None:
        for n_, e in ref.per_view_rms.items():
            pv[n_]["chain_reproj_px"] = e
    board = ref.T_base_board if ref is not None else board_reference(views, X)
    return HandEyeResult(X, name, mm, deg, per, pv, board)


def check(result: HandEyeResult, views: Sequence[BoardView], min_views: int = 10, max_spread_mm: float = 2.0,
          max_spread_deg: float = 0.3, min_rotation_deg: float = 15.0) -> None:
    """Raise CalibrationError with the reason if the result must not be used."""
    if len(views) < min_views:
        raise CalibrationError(f"only {len(views)} views with the board found (at least {min_views} needed)")
    # degenerate motion: the flange must turn about at least two different axes
    R0 = views[0].T_base_flange[:3, :3]
    axes = []
    for v in views[1:]:
        rv = cv2.Rodrigues(R0.T @ v.T_base_flange[:3, :3])[0].reshape(3)
        if np.linalg.norm(rv) > math.radians(min_rotation_deg) / 2:
            axes.append(rv / np.linalg.norm(rv))
    if len(axes) < 2 or np.linalg.svd(np.array(axes), compute_uv=False)[1] < 0.2:
        raise CalibrationError("the flange's rotations between the views are too small or about one axis only: "
                               "hand-eye is not observable (use views turned about different axes)")
    if result.spread_mm > max_spread_mm or result.spread_deg > max_spread_deg:
        raise CalibrationError(f"the board moves by {result.spread_mm:.2f} mm / {result.spread_deg:.3f} degrees between "
                               f"views through the result (thresholds {max_spread_mm} mm, {max_spread_deg} degrees)")


def write_mount_yaml(path: str, result: HandEyeResult, parent: str, child: str, extra: Optional[dict] = None) -> None:
    """The camera's mount: the child (optical) frame in the parent (flange) frame."""
    from scipy.spatial.transform import Rotation

    T = result.T_flange_cam
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    data = {
        "parent_frame": parent,
        "child_frame": child,
        "translation": {"x": float(T[0, 3]), "y": float(T[1, 3]), "z": float(T[2, 3])},
        "rotation": {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])},
        "rpy": [float(v) for v in Rotation.from_matrix(T[:3, :3]).as_euler("xyz")],
        "method": result.method,
        "board_spread_mm": result.spread_mm,
        "board_spread_deg": result.spread_deg,
    }
    if result.T_base_board is not None:  # the calibration health check's reference (health.py)
        B = result.T_base_board
        qb = Rotation.from_matrix(B[:3, :3]).as_quat()
        data["board_in_base"] = {"frame": "base", "translation": {k: float(v) for k, v in zip("xyz", B[:3, 3])},
                                 "rotation": {k: float(v) for k, v in zip("xyzw", qb)}}
    if extra:
        data.update(extra)
    atomic_yaml(path, data, header="# Hand-eye calibration of the wrist camera (ur5e_calibration); "
                                   "published by station.launch as the camera's TF.\n")
