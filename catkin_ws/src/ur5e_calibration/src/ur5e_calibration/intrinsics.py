"""Intrinsic calibration from checkerboard views (ROS-free): corners, solve, checks, output.

Corners: cv2.findChessboardCorners (cv2.findChessboardCornersSB where it fails), refined by
cv2.cornerSubPix. Solve: cv2.calibrateCameraExtended
with the plumb_bob model (k1, k2, p1, p2; k3 fixed at 0 unless asked: with a few tens of views
it only fits noise). Output: the camera_calibration_parsers yaml that camera_info_manager and
image_proc read, written only when every check passes (too few views, corners not spread over
the image, views too alike, a fit worse than the threshold), so a bad run keeps the last good
calibration.
"""
from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import cv2
import numpy as np
import yaml

from .errors import CalibrationError


@dataclass
class View:
    name: str
    image_points: np.ndarray    # (N, 2) pixels
    object_points: np.ndarray   # (N, 3) board frame, m


@dataclass
class IntrinsicResult:
    K: np.ndarray
    D: np.ndarray               # (5,) k1 k2 p1 p2 k3
    image_size: Tuple[int, int]
    rms: float                  # px, over all corners
    per_view_rms: List[float]
    std_intrinsics: np.ndarray  # (fx, fy, cx, cy, k1, k2, p1, p2, k3, ...) standard deviations
    names: List[str] = field(default_factory=list)
    rvecs: List[np.ndarray] = field(default_factory=list)
    tvecs: List[np.ndarray] = field(default_factory=list)
    method: str = "calibrateCamera"
    free_rms: float = math.nan  # with method "robot": the free-pose fit's RMS it started from
    dropped_views: List[str] = field(default_factory=list)   # "robot": views the chain could not fit, left out

    def summary(self) -> dict:
        s = self.std_intrinsics
        out = {
            "method": self.method,
            "fx": float(self.K[0, 0]), "fy": float(self.K[1, 1]), "cx": float(self.K[0, 2]), "cy": float(self.K[1, 2]),
            "distortion": [float(x) for x in self.D], "rms_px": self.rms,
            "std": {"fx": float(s[0]), "fy": float(s[1]), "cx": float(s[2]), "cy": float(s[3])},
            "views": {n: float(e) for n, e in zip(self.names, self.per_view_rms)},
        }
        if math.isfinite(self.free_rms):
            out["free_pose_rms_px"] = self.free_rms
            out["views_left_out"] = list(self.dropped_views)
        return out


def find_corners(gray: np.ndarray, pattern: Tuple[int, int]) -> Optional[np.ndarray]:
    """Sub-pixel inner corners (N, 2) of a checkerboard of `pattern` (cols, rows), or None."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    ok, corners = cv2.findChessboardCorners(gray, pattern, flags=flags)
    if not ok:
        # the sector-based detector copes better with steep views and strong distortion
        ok, corners = cv2.findChessboardCornersSB(gray, pattern, flags=cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY)
        if not ok:
            return None
    # the refinement window: about a third of a square, from the corners' own spacing
    c = corners.reshape(-1, 2)
    spacing = float(np.median(np.linalg.norm(np.diff(c.reshape(pattern[1], pattern[0], 2), axis=1), axis=2)))
    win = int(max(3, min(11, spacing / 3)))
    corners = cv2.cornerSubPix(gray, corners, (win, win), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4))
    return corners.reshape(-1, 2).astype(np.float64)


def coverage(views: Sequence[View], image_size: Tuple[int, int], grid: int = 4) -> float:
    """Share of the cells of a grid x grid division of the image that some corner falls into."""
    w, h = image_size
    hit = np.zeros((grid, grid), bool)
    for v in views:
        ix = np.clip((v.image_points[:, 0] / w * grid).astype(int), 0, grid - 1)
        iy = np.clip((v.image_points[:, 1] / h * grid).astype(int), 0, grid - 1)
        hit[iy, ix] = True
    return float(hit.mean())


def calibrate(views: Sequence[View], image_size: Tuple[int, int], fix_k3: bool = True,
              K_guess: Optional[np.ndarray] = None) -> IntrinsicResult:
    if len(views) < 3:
        raise CalibrationError(f"{len(views)} usable views: at least 3 are needed to solve, more to be any good")
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    K0 = None
    if K_guess is not None:
        K0, flags = np.array(K_guess, float), flags | cv2.CALIB_USE_INTRINSIC_GUESS
    obj = [v.object_points.astype(np.float32) for v in views]
    img = [v.image_points.astype(np.float32).reshape(-1, 1, 2) for v in views]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    rms, K, D, rvecs, tvecs, std_in, _std_ex, per_view = cv2.calibrateCameraExtended(
        obj, img, image_size, K0, np.zeros(5) if K0 is not None else None, flags=flags, criteria=crit)
    return IntrinsicResult(K=K, D=D.reshape(-1)[:5], image_size=tuple(image_size), rms=float(rms),
                           per_view_rms=[float(e) for e in per_view.reshape(-1)], std_intrinsics=std_in.reshape(-1),
                           names=[v.name for v in views], rvecs=list(rvecs), tvecs=list(tvecs))


def _T(rvec, tvec) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cv2.Rodrigues(np.asarray(rvec, float).reshape(3))[0], np.asarray(tvec, float).reshape(3)
    return T


def _vec(T: np.ndarray) -> np.ndarray:
    return np.r_[cv2.Rodrigues(T[:3, :3])[0].reshape(3), T[:3, 3]]


def refine_with_flange_poses(result: IntrinsicResult, views: Sequence[View], T_base_flange: Sequence[np.ndarray],
                             fix_k3: bool = True, gross_px: float = 2.0, max_dropped: float = 0.2) -> IntrinsicResult:
    """Robot-aided refinement (see _refine_once), robust to a few bad views: a view that the chain
    cannot fit (RMS above `gross_px` and 5 times the median view's: its corners indexed one
    square off, say, which a free pose absorbs) is left out and the fit repeated, up to
    `max_dropped` of the views; the left-out views are named in `dropped_views`."""
    if len(views) != len(T_base_flange) or len(views) < 3:
        raise CalibrationError("the robot-aided refinement needs a flange pose for each of at least 3 views")
    keep = list(range(len(views)))
    dropped: List[str] = []
    while True:
        ref = _refine_once(result, [views[i] for i in keep], [T_base_flange[i] for i in keep], fix_k3)
        e = np.asarray(ref.per_view_rms)
        bad = int(np.argmax(e))
        if e[bad] <= max(gross_px, 5.0 * float(np.median(e))) or len(dropped) + 1 > max_dropped * len(views):
            break
        dropped.append(views[keep[bad]].name)
        keep.pop(bad)
    ref.dropped_views = dropped
    ref.names = [views[i].name for i in keep]
    return ref


def _refine_once(result: IntrinsicResult, views: Sequence[View], T_base_flange: Sequence[np.ndarray],
                 fix_k3: bool = True) -> IntrinsicResult:
    """Robot-aided refinement (eye-in-hand, the board fixed): every view's board pose is
    camera <- flange <- base <- board, with the flange poses from the robot (TF) and two unknown
    poses shared by all views, the camera's mount X and the board's place B. The intrinsics,
    distortion, X and B are fitted to every corner's pixel (scipy least_squares, soft L1 at
    1 px) from `result` (calibrateCamera) and an AX = XB start for X.

    calibrateCamera gives each view its own free pose: 6 unknowns per view, and a view's distance
    trades against the focal length, so the focal length is only as good as the spread of tilts
    lets it be. Here 12 unknowns serve all views, and the robot's known motion between them fixes
    the scale: the focal length and principal point come out several times closer to the truth
    (docs/calibration.md). It needs the board not to move and the flange poses to belong to the
    images; the caller compares the fit with the free one's."""
    from scipy.optimize import least_squares

    by_name = dict(zip(result.names, zip(result.rvecs, result.tvecs)))
    T_cb = [_T(*by_name[v.name]) for v in views]
    Rx, tx = cv2.calibrateHandEye([T[:3, :3] for T in T_base_flange], [T[:3, 3] for T in T_base_flange],
                                  [T[:3, :3] for T in T_cb], [T[:3, 3] for T in T_cb], method=cv2.CALIB_HAND_EYE_PARK)
    X0 = np.eye(4)
    X0[:3, :3], X0[:3, 3] = Rx, np.asarray(tx, float).reshape(3)
    Bs = [Tbf @ X0 @ Tcb for Tbf, Tcb in zip(T_base_flange, T_cb)]
    p_med = np.median([B[:3, 3] for B in Bs], axis=0)
    B0 = Bs[int(np.argmin([np.linalg.norm(B[:3, 3] - p_med) for B in Bs]))]
    inv_bf = [np.linalg.inv(T) for T in T_base_flange]
    nd = 5 if not fix_k3 else 4

    def unpack(p):
        K = np.array([[p[0], 0.0, p[2]], [0.0, p[1], p[3]], [0.0, 0.0, 1.0]])
        D = np.zeros(5)
        D[:nd] = p[4:4 + nd]
        return K, D, _vec_T(p[4 + nd:10 + nd]), _vec_T(p[10 + nd:16 + nd])

    def poses(X, B):
        Xi = np.linalg.inv(X)
        return [Xi @ ib @ B for ib in inv_bf]

    def residuals(p):
        K, D, X, B = unpack(p)
        out = []
        for v, T in zip(views, poses(X, B)):
            uv, _ = cv2.projectPoints(v.object_points, cv2.Rodrigues(T[:3, :3])[0], T[:3, 3], K, D)
            out.append((uv.reshape(-1, 2) - v.image_points).ravel())
        return np.concatenate(out)

    K0, D0 = result.K, result.D
    p0 = np.r_[K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2], D0[:nd], _vec(X0), _vec(B0)]
    sol = least_squares(residuals, p0, loss="soft_l1", f_scale=1.0, x_scale="jac", method="trf",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=300)
    K, D, X, B = unpack(sol.x)
    r = sol.fun.reshape(-1, 2)
    per, k = [], 0
    for v in views:
        n = len(v.object_points)
        per.append(float(np.sqrt(np.mean(np.sum(r[k:k + n] ** 2, axis=1)))))
        k += n
    # standard deviations from the Jacobian at the solution (the residuals' own scale)
    J = sol.jac
    dof = max(len(sol.fun) - len(sol.x), 1)
    try:
        cov = np.linalg.inv(J.T @ J) * float(np.sum(sol.fun ** 2)) / dof
        std = np.sqrt(np.clip(np.diag(cov), 0, None))
    except np.linalg.LinAlgError:
        std = np.full(len(sol.x), np.nan)
    std_in = np.full(len(result.std_intrinsics), np.nan)
    std_in[:4 + nd] = std[:4 + nd]
    Ts = poses(X, B)
    return IntrinsicResult(K=K, D=D, image_size=result.image_size, rms=float(np.sqrt(np.mean(np.sum(r ** 2, axis=1)))),
                           per_view_rms=per, std_intrinsics=std_in, names=[v.name for v in views],
                           rvecs=[cv2.Rodrigues(T[:3, :3])[0] for T in Ts], tvecs=[T[:3, 3].reshape(3, 1) for T in Ts],
                           method="robot", free_rms=result.rms)


def _vec_T(p) -> np.ndarray:
    return _T(p[:3], p[3:6])


def check(result: IntrinsicResult, views: Sequence[View], min_views: int = 10, max_rms: float = 0.5,
          min_coverage: float = 0.6, min_tilt_spread_deg: float = 10.0) -> None:
    """Raise CalibrationError with the reason if the calibration must not be used."""
    if len(views) < min_views:
        raise CalibrationError(f"only {len(views)} views with the board found (at least {min_views} needed)")
    cov = coverage(views, result.image_size)
    if cov < min_coverage:
        raise CalibrationError(f"the corners cover {100 * cov:.0f} % of the image (at least {100 * min_coverage:.0f} % "
                               "needed): add views with the board near the image's edges and corners")
    normals = np.array([cv2.Rodrigues(r)[0][:, 2] for r in result.rvecs])
    tilt = np.degrees(np.arccos(np.clip(np.abs(normals[:, 2]), 0, 1)))
    if np.ptp(tilt) < min_tilt_spread_deg:
        raise CalibrationError(f"the board's tilt varies by {np.ptp(tilt):.1f} degrees only over the views "
                               f"(at least {min_tilt_spread_deg} needed): the focal length is not observable")
    if not np.isfinite(result.rms) or result.rms > max_rms:
        raise CalibrationError(f"reprojection RMS {result.rms:.3f} px is worse than the threshold {max_rms} px")
    fx, fy = result.K[0, 0], result.K[1, 1]
    if not (0 < fx < 10 * result.image_size[0] and 0.5 < fx / fy < 2.0) or np.abs(result.D[:2]).max() > 2.0:
        raise CalibrationError(f"implausible intrinsics (fx {fx:.1f}, fy {fy:.1f}, D {np.round(result.D, 3).tolist()})")


def write_camera_yaml(path: str, result: IntrinsicResult, camera_name: str = "wrist_camera") -> None:
    """camera_calibration_parsers yaml, written atomically (a crash leaves the old file)."""
    K, D = result.K, result.D
    w, h = result.image_size
    data = {
        "image_width": int(w), "image_height": int(h), "camera_name": camera_name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(x) for x in K.reshape(-1)]},
        "distortion_model": "plumb_bob",
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": [float(x) for x in D]},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(K[0, 0]), 0.0, float(K[0, 2]), 0.0, 0.0,
                                                             float(K[1, 1]), float(K[1, 2]), 0.0, 0.0, 0.0, 1.0, 0.0]},
    }
    atomic_yaml(path, data)


def atomic_yaml(path: str, data: dict, header: str = "") -> None:
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp_", suffix=".yaml")
    with os.fdopen(fd, "w") as f:
        if header:
            f.write(header)
        yaml.safe_dump(data, f, sort_keys=False)
    os.replace(tmp, path)


def camera_info_from_yaml(path: str):
    """A sensor_msgs/CameraInfo from a camera_calibration_parsers yaml (as camera_info_manager
    loads it): what a camera driver's set_camera_info takes."""
    from sensor_msgs.msg import CameraInfo

    with open(path) as f:
        d = yaml.safe_load(f)
    try:
        info = CameraInfo(width=int(d["image_width"]), height=int(d["image_height"]),
                          distortion_model=d.get("distortion_model", "plumb_bob"),
                          D=[float(v) for v in d["distortion_coefficients"]["data"]],
                          K=[float(v) for v in d["camera_matrix"]["data"]])
        info.R = [float(v) for v in d.get("rectification_matrix", {}).get("data", [1, 0, 0, 0, 1, 0, 0, 0, 1])]
        P = d.get("projection_matrix", {}).get("data")
        K = info.K
        info.P = [float(v) for v in P] if P else [K[0], 0.0, K[2], 0.0, 0.0, K[4], K[5], 0.0, 0.0, 0.0, 1.0, 0.0]
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: not a camera_calibration_parsers yaml ({e})") from e
    return info
