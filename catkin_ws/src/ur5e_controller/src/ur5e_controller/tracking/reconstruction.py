"""Pixels -> 3D points on the plane of the bottle lips (ROS-free).

A detection is the pixel of a lip's top centre. Its 3D position is where the pixel's viewing ray
meets the lip plane (all lips are at the same height above the belt):

    pixel (u, v) --cv2.undistortPointsIter(K, D)--> normalised (x, y) in the optical frame
    ray d_cam = (x, y, 1)              optical frame: z forward, x right, y down (REP-103)
    d = R d_cam, o = t                 (R, t) = T_frame_cam, the optical frame's pose in the
                                       output frame at the image's stamp (TF at the stamp)
    lambda = (h - n.o) / (n.d)          plane n.p = h (default n = z of the frame: p_z = h)
    p = o + lambda d                   valid iff n.d is not ~0 (parallel) and lambda > 0

Nothing assumes the camera looks straight down: any pose for which the plane is in front of
the camera works. Distortion is OpenCV's model (plumb_bob k1 k2 p1 p2 [k3], or the 8/12/14
coefficient rational models cv2 takes), inverted iteratively to 1e-10.

Pixel convention: OpenCV's (pixel centres at integer coordinates), as the simulated camera and
sensor_msgs/CameraInfo use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Optional

import cv2
import numpy as np

# reconstruction status per point
OK, PARALLEL, BEHIND, TOO_FAR, INVALID_PIXEL = 0, 1, 2, 3, 4
STATUS_NAMES = ("ok", "ray parallel to the plane", "plane behind the camera", "too far", "non-finite pixel")

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
_I3 = np.eye(3)


@dataclass
class Reconstruction:
    """points: (N, 3) on the plane in the output frame (NaN where not valid); status: (N,) int
    (OK, PARALLEL, BEHIND, TOO_FAR, INVALID_PIXEL); ranges: (N,) distance camera -> point (m)."""

    points: np.ndarray
    status: np.ndarray
    ranges: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.status == OK

    def valid_points(self) -> np.ndarray:
        """(M, 3) the points that are valid, in input order."""
        return self.points[self.valid]


def _as_pixels(pixels) -> np.ndarray:
    """(N, 2) float array from (N, 2), (N, 1, 2) (OpenCV's layout) or one (2,) pixel."""
    px = np.asarray(pixels, dtype=np.float64)
    if px.size == 0:
        return np.zeros((0, 2))
    if px.shape[-1] != 2 or px.ndim > 3 or (px.ndim == 3 and px.shape[1] != 1):
        raise ValueError(f"pixels must have shape (N, 2), got {np.shape(pixels)}")
    return px.reshape(-1, 2)


def _check_K(K) -> np.ndarray:
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ValueError(f"K must be a finite 3x3 camera matrix with fx, fy > 0, got {K.tolist()}")
    return K


def fold_radius(D) -> float:
    """The normalised radius r = |(x, y)| / z up to which plumb_bob's radial distortion
    r (1 + k1 r^2 + k2 r^4 + k3 r^6) still grows. Past it the model folds back: cv2.projectPoints
    puts a point far off the axis inside the image, where no lens shows it. inf if it grows
    everywhere up to r = 10 (84 degrees off the axis), and for the rational models (8 or more
    coefficients), which this does not analyse."""
    d = np.asarray(D, float).reshape(-1)
    if d.size > 5:
        return math.inf
    d = np.concatenate([d, np.zeros(5 - d.size)])
    return _fold_radius(float(d[0]), float(d[1]), float(d[4]))


@lru_cache(maxsize=64)
def _fold_radius(k1: float, k2: float, k3: float) -> float:
    r = np.linspace(0.0, 10.0, 20001)[1:]
    r2 = r * r
    slope = 1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + r2 * 7.0 * k3))
    bad = np.nonzero(slope <= 0.0)[0]
    return float(r[bad[0]]) if len(bad) else math.inf


def _check_D(D) -> np.ndarray:
    D = np.zeros(5) if D is None else np.asarray(D, dtype=np.float64).reshape(-1)
    if D.size not in (0, 4, 5, 8, 12, 14) or not np.all(np.isfinite(D)):
        raise ValueError(f"D must hold 4, 5, 8, 12 or 14 finite distortion coefficients, got {D.tolist()}")
    return D


def _check_pose(T) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError("the camera pose must be a finite 4x4 homogeneous transform (optical frame in the output frame)")
    R = T[:3, :3]
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if np.abs(R.T @ R - _I3).max() > 1e-6 or abs(det - 1.0) > 1e-6:
        raise ValueError("the camera pose's rotation is not orthonormal")
    return T


def undistort_normalized(pixels, K, D=None) -> np.ndarray:
    """Normalised image coordinates (N, 2) (x = X/Z, y = Y/Z in the optical frame) of pixels
    (N, 2), lens distortion removed. Non-finite pixels give NaN."""
    return _undistort(_as_pixels(pixels), _check_K(K), _check_D(D))


#: camera_info distortion models the reconstruction supports (sensor_msgs/distortion_models.h)
DISTORTION_MODELS = ("plumb_bob", "rational_polynomial", "equidistant")


def check_distortion_model(model: str, D) -> str:
    """The model a CameraInfo names, checked against its D; ValueError (saying what is supported)
    for one the reconstruction cannot undistort. An empty name with no distortion is plumb_bob."""
    d = np.asarray(D, float).reshape(-1)
    model = (model or "").strip()
    if not model:
        if d.size and np.any(d):
            raise ValueError("camera_info has distortion coefficients but no distortion_model: name it "
                             f"({', '.join(DISTORTION_MODELS)})")
        return "plumb_bob"
    if model not in DISTORTION_MODELS:
        raise ValueError(f"camera_info's distortion_model {model!r} is not supported: {', '.join(DISTORTION_MODELS)} "
                         "(recalibrate with one of them)")
    need = {"plumb_bob": (0, 4, 5), "rational_polynomial": (8, 12, 14), "equidistant": (4,)}[model]
    if d.size not in need:
        raise ValueError(f"distortion_model {model} needs {' or '.join(map(str, need))} coefficients in D, got {d.size}")
    return model


def _undistort(px: np.ndarray, K: np.ndarray, D: np.ndarray, model: str = "plumb_bob") -> np.ndarray:
    out = np.full(px.shape, np.nan)
    ok = np.all(np.isfinite(px), axis=1)
    if not np.any(ok):
        return out
    if model == "equidistant":
        und = cv2.fisheye.undistortPoints(px[ok].reshape(-1, 1, 2), K, D.reshape(4, 1))
        out[ok] = und.reshape(-1, 2)
        return out
    if D.size == 0 or not np.any(D):
        out[ok, 0] = (px[ok, 0] - K[0, 2] - K[0, 1] * (px[ok, 1] - K[1, 2]) / K[1, 1]) / K[0, 0]
        out[ok, 1] = (px[ok, 1] - K[1, 2]) / K[1, 1]
        return out
    und = cv2.undistortPointsIter(px[ok].reshape(-1, 1, 2), K, D, None, None, _UNDISTORT_CRITERIA)
    out[ok] = und.reshape(-1, 2)
    return out


def pixel_rays(pixels, K, D=None) -> np.ndarray:
    """Unit viewing rays (N, 3) in the optical frame of pixels (N, 2) (NaN for non-finite pixels)."""
    return _rays(undistort_normalized(pixels, K, D))


def _rays(xy: np.ndarray) -> np.ndarray:
    d = np.empty((len(xy), 3))
    d[:, :2] = xy
    d[:, 2] = 1.0
    return d / np.sqrt((d * d).sum(axis=1))[:, None]


def intersect_plane(origin, directions, height: float, normal=(0.0, 0.0, 1.0), max_range: float = 20.0,
                    min_cos: float = 1e-6) -> Reconstruction:
    """Points where rays origin + lambda d (lambda > 0) meet the plane normal . p = height.

    Args:
        origin: (3,) ray origin (the camera centre) in the output frame.
        directions: (N, 3) ray directions in the output frame (need not be unit).
        height: plane offset along `normal` (m); with the default normal, the plane z = height.
        normal: (3,) plane normal in the output frame.
        max_range: points farther than this from the origin (grazing rays) are TOO_FAR.
        min_cos: |cos| of the angle between a unit ray and the normal below which the ray is
            PARALLEL to the plane.
    """
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normal, dtype=np.float64).reshape(3)
    nn = np.linalg.norm(n)
    if not nn > 0 or not np.all(np.isfinite(n)) or not np.isfinite(height):
        raise ValueError("plane normal must be finite and non-zero, and height finite")
    if np.isnan(max_range):
        raise ValueError("max_range must be a number (m; inf for no limit)")
    n = n / nn
    N = len(d)
    status = np.zeros(N, dtype=np.int64)
    pts = np.full((N, 3), np.nan)
    ranges = np.full(N, np.nan)
    if N == 0:
        return Reconstruction(pts, status, ranges)
    with np.errstate(invalid="ignore", divide="ignore"):
        du = d / np.sqrt((d * d).sum(axis=1))[:, None]
        c = du @ n
        lam = (height - float(n @ o)) / c
        finite = np.isfinite(c)
        par = finite & (np.abs(c) < min_cos)
        behind = finite & ~par & ~(lam > 0)
        far = finite & ~par & ~behind & (lam > max_range)
    status[~finite] = INVALID_PIXEL
    status[par] = PARALLEL
    status[behind] = BEHIND
    status[far] = TOO_FAR
    ok = status == OK
    if ok.all():
        pts = o + lam[:, None] * du
        pts += (height - pts @ n)[:, None] * n     # exactly on the plane (rounding)
        return Reconstruction(pts, status, lam)
    if np.any(ok):
        q = o + lam[ok, None] * du[ok]
        pts[ok] = q + (height - q @ n)[:, None] * n
        ranges[ok] = lam[ok]
    return Reconstruction(pts, status, ranges)


def reconstruct(pixels, K, D, T_frame_cam, height: float, normal=(0.0, 0.0, 1.0), max_range: float = 20.0) -> Reconstruction:
    """3D points (in the frame of T_frame_cam) of pixel detections on the lip plane.

    Args:
        pixels: (N, 2) detections, OpenCV pixel convention.
        K: (3, 3) camera matrix; D: distortion coefficients (plumb_bob k1 k2 p1 p2 k3), or None.
        T_frame_cam: (4, 4) pose of the optical frame in the output frame at the image's stamp.
        height: the lip plane: normal . p = height in the output frame (default normal: its z).
    Returns a :class:`Reconstruction` (never raises for rays that miss the plane: NaN + status).
    """
    T = _check_pose(T_frame_cam)
    rays_cam = _rays(_undistort(_as_pixels(pixels), _check_K(K), _check_D(D)))
    return intersect_plane(T[:3, 3], rays_cam @ T[:3, :3].T, height, normal, max_range)


@dataclass
class CameraModel:
    """A calibrated camera: image size (px), K (3, 3), D (plumb_bob). Built from a CameraInfo's
    fields or a camera_calibration_parsers dict; then pure numpy/cv2 (like image_geometry)."""

    width: int
    height: int
    K: np.ndarray
    D: np.ndarray = field(default_factory=lambda: np.zeros(5))
    model: str = ""            # plumb_bob, rational_polynomial, equidistant (fisheye: D = k1..k4); "": by D's length

    def __post_init__(self):
        self.width, self.height = int(self.width), int(self.height)
        self.K = _check_K(self.K)
        self.D = _check_D(self.D)
        if not self.model:
            self.model = "rational_polynomial" if self.D.size >= 8 else "plumb_bob"
        self.model = check_distortion_model(self.model, self.D)
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        self._distorted = bool(self.D.size and np.any(self.D))
        fold = fold_radius(self.D) if self.model != "equidistant" else math.inf
        self._rmax = min(1.5 * self._corner_radius(), fold) if self._distorted else np.inf

    @classmethod
    def from_calibration_dict(cls, data: dict) -> "CameraModel":
        """From a camera_calibration_parsers yaml dict (image_width, camera_matrix, ...)."""
        try:
            K = np.asarray(data["camera_matrix"]["data"], float).reshape(3, 3)
            D = data.get("distortion_coefficients", {}).get("data", [0.0] * 5)
            return cls(int(data["image_width"]), int(data["image_height"]), K, np.asarray(D, float))
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"not a camera calibration dict ({e})") from e

    @classmethod
    def from_camera_info(cls, width, height, K, D, distortion_model: str = "plumb_bob") -> "CameraModel":
        """From sensor_msgs/CameraInfo fields (K row-major 9, D list, distortion_model); a model the
        reconstruction cannot undistort is a ValueError that says which are supported."""
        return cls(int(width), int(height), np.asarray(K, float).reshape(3, 3), np.asarray(D, float),
                   check_distortion_model(distortion_model, D))

    def reconstruct(self, pixels, T_frame_cam, height: float, normal=(0.0, 0.0, 1.0), max_range: float = 20.0) -> Reconstruction:
        """See :func:`reconstruct` (K and D are this camera's)."""
        T = _check_pose(T_frame_cam)
        rays_cam = _rays(_undistort(_as_pixels(pixels), self.K, self.D, self.model))
        return intersect_plane(T[:3, 3], rays_cam @ T[:3, :3].T, height, normal, max_range)

    def project(self, points, T_frame_cam) -> tuple:
        """(pixels (N, 2), in_front (N,) bool) of points (N, 3) given in the output frame."""
        T = _check_pose(T_frame_cam)
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        Pc = (P - T[:3, 3]) @ T[:3, :3]
        front = Pc[:, 2] > 1e-6
        uv = np.full((len(P), 2), np.nan)
        if np.any(front):
            if self.model == "equidistant":
                out, _ = cv2.fisheye.projectPoints(Pc[front].reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K,
                                                   self.D.reshape(4, 1))
                uv[front] = out.reshape(-1, 2)
            elif self.D.size == 0 or not np.any(self.D):
                z = Pc[front, 2]
                x, y = Pc[front, 0] / z, Pc[front, 1] / z
                uv[front, 0] = self.K[0, 0] * x + self.K[0, 1] * y + self.K[0, 2]
                uv[front, 1] = self.K[1, 1] * y + self.K[1, 2]
            else:
                out, _ = cv2.projectPoints(Pc[front].reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K, self.D)
                uv[front] = out.reshape(-1, 2)
        return uv, front

    def in_image(self, pixels, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: pixel centres inside the image, `margin` px from its border."""
        px = _as_pixels(pixels)
        with np.errstate(invalid="ignore"):
            return ((px[:, 0] >= -0.5 + margin) & (px[:, 0] <= self.width - 0.5 - margin)
                    & (px[:, 1] >= -0.5 + margin) & (px[:, 1] <= self.height - 0.5 - margin))

    def in_view(self, points, T_frame_cam, margin: float = 0.0, max_distortion_radius: Optional[float] = None) -> np.ndarray:
        """(N,) bool: points (output frame) the camera sees: in front of it and projecting into
        the image. For a strongly distorted lens, far-off-axis points can fold back into the
        image; `max_distortion_radius` (normalised radius, default 1.5 x the image corners', or
        the lens's fold_radius if that is less) rejects them."""
        T = _check_pose(T_frame_cam)
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        uv, front = self.project(P, T)
        ok = front & self.in_image(uv, margin)
        if self._distorted and np.any(ok):
            Pc = (P[ok] - T[:3, 3]) @ T[:3, :3]
            r = np.hypot(Pc[:, 0] / Pc[:, 2], Pc[:, 1] / Pc[:, 2])
            lim = max_distortion_radius or self._rmax
            sub = ok.copy()
            sub[ok] = r <= lim
            ok = sub
        return ok

    def _corner_radius(self) -> float:
        corners = np.array([[0, 0], [self.width - 1, 0], [0, self.height - 1], [self.width - 1, self.height - 1]], float)
        xy = _undistort(corners, self.K, self.D, self.model)
        return float(np.nanmax(np.hypot(xy[:, 0], xy[:, 1])))

    def view_checker(self, T_frame_cam, margin: float = 0.0):
        """A callable points (M, 3) -> (M,) bool for the tracker's `in_view` argument."""
        T = np.array(T_frame_cam, dtype=np.float64)
        return lambda pts: self.in_view(pts, T, margin)
