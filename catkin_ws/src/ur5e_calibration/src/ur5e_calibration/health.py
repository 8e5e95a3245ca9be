"""The calibration's health check (ROS-free): does the calibrated chain still describe the camera?

From a check pose the camera sees the ChArUco board, a fixed reference of the station (where the
hand-eye calibration found it, `T_base_board`). Each view gives two poses of the camera in the
robot's base: the one the calibrated chain predicts (the flange's pose from the arm's joints,
times the calibrated mount `T_flange_cam`) and the one the board implies (the board's reference
pose times the inverse of the board's pose measured in the image). Their difference, expressed
in the flange's frame, is the mount's error as the camera sees it now: its translation (mm) and
rotation (deg) are the residuals. The board's corners reprojected with the calibrated intrinsics
give the reprojection error: a lens refocused or changed shows there, a moved camera does not.

A check passes when the median residuals and the reprojection error are within their thresholds
(`Thresholds`; the defaults separate the shipped calibration, whose views agree to about
0.2 mm / 0.12 degree, from a 0.5 degree or 2 mm change of the mount). Its verdict says what to
do: nothing, a hand-eye calibration (the mount moved), or an intrinsic one first (the lens).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np

from .handeye import rot_angle_deg


@dataclass(frozen=True)
class Thresholds:
    """max_mm, max_deg: the mount's residual (median over the check's views); max_reproj_px: the
    board's RMS reprojection with the calibrated intrinsics; min_views: views with the board found
    that a verdict needs."""

    max_mm: float = 1.0
    max_deg: float = 0.25
    max_reproj_px: float = 1.0
    min_views: int = 2

    def __post_init__(self):
        for k in ("max_mm", "max_deg", "max_reproj_px"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"calibration check threshold {k} must be a positive number, got {v!r}")
        if int(self.min_views) < 1:
            raise ValueError(f"calibration check min_views must be at least 1, got {self.min_views!r}")


@dataclass
class CheckView:
    """One view of the check: the flange's pose (base frame, from the arm's joints and its
    kinematics), and the board's pose measured in the camera (None: not found) with the RMS
    reprojection of its corners (px) and how many it found."""

    name: str
    T_base_flange: np.ndarray
    T_cam_board: Optional[np.ndarray]
    reproj_px: float = math.nan
    corners: int = 0


@dataclass
class ViewResidual:
    name: str
    mm: float
    deg: float
    reproj_px: float
    corners: int


@dataclass
class HealthResult:
    """The check's outcome. verdict: ok | handeye (the mount moved) | intrinsics (the lens changed;
    then a hand-eye too) | no_board (too few views with the board found)."""

    ok: bool
    verdict: str
    translation_mm: float
    rotation_deg: float
    reproj_px: float
    views: List[ViewResidual] = field(default_factory=list)
    thresholds: Thresholds = field(default_factory=Thresholds)
    T_flange_cam_seen: Optional[np.ndarray] = None   # the mount the board implies (median view)

    @property
    def reason(self) -> str:
        t = self.thresholds
        if self.verdict == "no_board":
            return (f"the board was found in {len(self.views)} view(s), {t.min_views} needed: the check says nothing "
                    "(is the calibration board in place and lit?)")
        what = (f"mount residual {self.translation_mm:.2f} mm / {self.rotation_deg:.3f} deg (at most {t.max_mm:g} mm / "
                f"{t.max_deg:g} deg), reprojection {self.reproj_px:.2f} px (at most {t.max_reproj_px:g})")
        if self.verdict == "ok":
            return f"calibration ok: {what}"
        if self.verdict == "intrinsics":
            return f"the lens changed (reprojection too high): recalibrate the intrinsics, then the mount: {what}"
        return f"the camera moved on its mount: recalibrate the hand-eye: {what}"

    def as_dict(self) -> dict:
        return {"ok": self.ok, "verdict": self.verdict, "translation_mm": round(self.translation_mm, 3),
                "rotation_deg": round(self.rotation_deg, 4), "reproj_px": round(self.reproj_px, 3),
                "views": [{"name": v.name, "mm": round(v.mm, 3), "deg": round(v.deg, 4), "reproj_px": round(v.reproj_px, 3),
                           "corners": v.corners} for v in self.views], "reason": self.reason}


def _inv(T: np.ndarray) -> np.ndarray:
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R.T, -R.T @ t
    return out


def mount_seen(view: CheckView, T_base_board: np.ndarray) -> np.ndarray:
    """The mount (flange -> camera, (4, 4)) that the board's measured pose implies in this view."""
    T_base_cam = np.asarray(T_base_board, float) @ _inv(np.asarray(view.T_cam_board, float))
    return _inv(np.asarray(view.T_base_flange, float)) @ T_base_cam


def residual(view: CheckView, T_flange_cam: np.ndarray, T_base_board: np.ndarray):
    """(mm, deg): how far the camera is from where the calibrated mount puts it, in this view."""
    E = _inv(np.asarray(T_flange_cam, float)) @ mount_seen(view, T_base_board)
    return float(np.linalg.norm(E[:3, 3]) * 1000.0), rot_angle_deg(E[:3, :3])


def check(views: Sequence[CheckView], T_flange_cam: np.ndarray, T_base_board: np.ndarray,
          thresholds: Thresholds = Thresholds()) -> HealthResult:
    """The verdict of a check's views against the calibration in use (mount, board reference)."""
    seen = [v for v in views if v.T_cam_board is not None]
    res = []
    for v in seen:
        mm, deg = residual(v, T_flange_cam, T_base_board)
        res.append(ViewResidual(v.name, mm, deg, float(v.reproj_px), int(v.corners)))
    if len(res) < thresholds.min_views:
        return HealthResult(False, "no_board", math.nan, math.nan, math.nan, res, thresholds)
    mm = float(np.median([r.mm for r in res]))
    deg = float(np.median([r.deg for r in res]))
    px = float(np.median([r.reproj_px for r in res]))
    mid = sorted(range(len(res)), key=lambda i: res[i].mm)[len(res) // 2]
    seen_mount = mount_seen(seen[mid], T_base_board)
    if px > thresholds.max_reproj_px:
        verdict = "intrinsics"
    elif mm > thresholds.max_mm or deg > thresholds.max_deg:
        verdict = "handeye"
    else:
        verdict = "ok"
    return HealthResult(verdict == "ok", verdict, mm, deg, px, res, thresholds, seen_mount)


# ---------------------------------------------------------------------------------- the reference
def load_mount(path: str):
    """(T_flange_cam (4, 4), T_base_board (4, 4) or None) from a hand-eye calibration yaml
    (handeye.write_mount_yaml's). The board's reference is its `board_in_base`; a file written
    before that key existed gets it from its report data (<name>_report_data.npz beside it, the
    views the calibration was solved from) when `K`, `D` are given to `board_from_report`."""
    import yaml
    from scipy.spatial.transform import Rotation

    with open(path) as f:
        m = yaml.safe_load(f)

    def pose(d):
        T = np.eye(4)
        r = d["rotation"]
        T[:3, :3] = Rotation.from_quat([r["x"], r["y"], r["z"], r["w"]]).as_matrix()
        t = d["translation"]
        T[:3, 3] = [t["x"], t["y"], t["z"]]
        return T

    try:
        X = pose(m)
        B = pose(m["board_in_base"]) if isinstance(m.get("board_in_base"), dict) else None
    except (KeyError, TypeError) as e:
        raise ValueError(f"{path} is not a hand-eye calibration (translation, rotation): {e}") from e
    return X, B


def board_from_report(npz_path: str, K: np.ndarray, D: np.ndarray, T_flange_cam: np.ndarray) -> np.ndarray:
    """The board's pose in the base (4, 4) through the mount, from a calibration's saved views
    (object points, their pixels and the flange poses: routine_ros's report data)."""
    import cv2

    from .handeye import BoardView, T_from, board_reference

    data = np.load(npz_path)
    names = sorted({k.split("/")[0] for k in data.files})
    views = []
    for n in names:
        obj, img = data[f"{n}/object_points"], data[f"{n}/image_points"]
        if len(obj) < 6:
            continue
        ok, rv, tv = cv2.solvePnP(obj, img, np.asarray(K, float), np.asarray(D, float))
        if ok:
            views.append(BoardView(n, data[f"{n}/T_base_flange"], T_from(cv2.Rodrigues(rv)[0], tv), 0.0, len(obj)))
    if len(views) < 3:
        raise ValueError(f"{npz_path}: {len(views)} usable views, at least 3 needed for the board's reference")
    return board_reference(views, T_flange_cam)
