"""The simulated wrist camera: intrinsics, lens distortion, sensor noise, rendering (ROS-free).

The camera renders a pinhole image with one of PyBullet's renderers (`renderer`: "tiny", its
CPU TinyRenderer; or "egl", OpenGL through its eglRenderer plugin, on Mesa's llvmpipe where there
is no GPU; :func:`load_egl`) from the *true* pose of the optical frame, with the *true*
intrinsics (both simulator parameters that calibration has to find), then applies the true lens
distortion (OpenCV's plumb_bob model: k1, k2, p1, p2, k3) by resampling and adds Gaussian sensor
noise. For a barrel-distorted lens the pinhole image is rendered on a canvas large enough to cover
what the distorted image sees.

Pixel convention: OpenCV's, pixel centres at integer coordinates, (0, 0) the centre of the
top-left pixel; optical frame z forward, x right, y down (REP-103).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import cv2
import numpy as np
import yaml


@dataclass
class CameraIntrinsics:
    """Image size (px), focal lengths and principal point (px), distortion (5,) plumb_bob."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    D: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self):
        self.width, self.height = int(self.width), int(self.height)
        self.D = np.asarray(self.D, float).reshape(-1)
        if self.D.size < 5:
            self.D = np.concatenate([self.D, np.zeros(5 - self.D.size)])
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"bad camera intrinsics: {self}")

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def distorted(self) -> bool:
        return bool(np.any(np.abs(self.D) > 0.0))

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> "CameraIntrinsics":
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def from_calibration_yaml(cls, path: str) -> "CameraIntrinsics":
        """Read a camera_calibration_parsers yaml (what camera_info_manager reads)."""
        with open(path) as f:
            data = yaml.safe_load(f)
        return cls.from_calibration_dict(data, source=path)

    @classmethod
    def from_calibration_dict(cls, data: dict, source: str = "camera info") -> "CameraIntrinsics":
        try:
            k = data["camera_matrix"]["data"]
            d = data.get("distortion_coefficients", {}).get("data", [0.0] * 5)
            return cls(data["image_width"], data["image_height"], k[0], k[4], k[2], k[5], d)
        except (KeyError, TypeError, IndexError) as e:
            raise ValueError(f"{source}: not a camera_calibration_parsers yaml ({e})") from e

    def to_calibration_dict(self, camera_name: str = "wrist_camera") -> dict:
        K = self.K.reshape(-1).tolist()
        P = [self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        return {
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": camera_name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": K},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": self.D.tolist()},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [1, 0, 0, 0, 1, 0, 0, 0, 1]},
            "projection_matrix": {"rows": 3, "cols": 4, "data": P},
        }

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) of optical-frame points (N, 3) with z > 0, distortion included."""
        pts = np.asarray(points_cam, float).reshape(-1, 3)
        uv, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.D)
        return uv.reshape(-1, 2)


def gl_projection(fx, fy, cx, cy, width, height, near=0.01, far=10.0):
    """OpenGL projection matrix (column-major list of 16) for a pinhole with principal point
    (cx, cy) in OpenCV's pixel convention, rendering a width x height image.

    PyBullet's TinyRenderer samples pixel (i, j of its bottom-up framebuffer) at NDC
    (2i/w - 1, 2j/h - 1), not at pixel centres; with image row r = h - 1 - j that means
    x_ndc = 2u/w - 1 and y_ndc = 1 - 2(v + 1)/h for OpenCV pixel coordinates (u, v). The matrix
    below is built for exactly that, so a point lands on the pixel K projects it to (checked in
    tests/ur5e_pybullet/test_camera.py to a small fraction of a pixel)."""
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * fx / width
    P[0, 2] = 1.0 - 2.0 * cx / width
    P[1, 1] = 2.0 * fy / height
    P[1, 2] = 2.0 * (cy + 1.0) / height - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P.T.reshape(-1).tolist()


def gl_view(position, quat_xyzw):
    """OpenGL view matrix (column-major list of 16) of an optical frame pose in the world."""
    R = np.array(_quat_to_matrix(quat_xyzw))
    R_gl = R @ np.diag([1.0, -1.0, -1.0])  # GL camera: x right, y up, z backwards
    V = np.eye(4)
    V[:3, :3] = R_gl.T
    V[:3, 3] = -R_gl.T @ np.asarray(position, float)
    return V.T.reshape(-1).tolist()


def _quat_to_matrix(q):
    x, y, z, w = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


RENDERERS = ("tiny", "egl")


_EGL_PROBE: Optional[tuple] = None   # (why not, or None) once a child process has tried


def egl_probe(timeout: float = 60.0) -> Optional[str]:
    """None when the EGL renderer draws on this machine, else why not: tried once per process in
    a child process, because PyBullet's plugin ends the whole process (exit) when EGL fails."""
    global _EGL_PROBE
    if _EGL_PROBE is None:
        import subprocess
        import sys

        code = ("import pybullet as pb\nfrom ur5e_pybullet.camera import load_egl\n"
                "r = load_egl(pb, pb.connect(pb.DIRECT), probe=False)\nprint('EGL-OK' if r is None else 'EGL-NO ' + r)")
        try:
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)
            lines = [ln for ln in out.stdout.splitlines() if ln.startswith("EGL-")]
            if lines and lines[-1] == "EGL-OK":
                why = None
            elif lines:
                why = lines[-1][len("EGL-NO "):]
            else:
                tail = " ".join((out.stdout + out.stderr).split()[-12:])
                why = f"the EGL plugin ended its process (exit code {out.returncode}): {tail}"
        except (OSError, subprocess.TimeoutExpired) as e:
            why = f"the EGL probe did not run: {e}"
        _EGL_PROBE = (why,)
    return _EGL_PROBE[0]


def load_egl(pb, client, probe: bool = True) -> Optional[str]:
    """Load PyBullet's eglRenderer plugin into `client`; None when it renders, else why not.

    It must be loaded right after connecting, before any body is created (a plugin loaded later
    renders nothing). Where EGL cannot start, the plugin ends the process, so by default
    :func:`egl_probe` tries it in a child process first (`probe=False` skips that: for a process
    whose parent handles its death, as the render processes). A probe image (a sphere in front
    of a camera, then removed) checks that it draws; on failure the caller falls back to
    TinyRenderer with the reason. Mesa's llvmpipe renders on as many threads as there are cores
    unless LP_NUM_THREADS says otherwise (the render processes set 1: each has its core)."""
    import importlib.util

    if probe:
        why = egl_probe()
        if why:
            return why

    spec = importlib.util.find_spec("eglRenderer")
    if spec is None or not spec.origin:
        return "PyBullet's eglRenderer module is not installed"
    try:
        plugin = pb.loadPlugin(spec.origin, "_eglRendererPlugin", physicsClientId=client)
    except Exception as e:  # pybullet.error
        return f"loading the eglRenderer plugin failed: {e}"
    if plugin < 0:
        return "loading the eglRenderer plugin failed (no EGL display?)"
    vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=0.05, rgbaColor=[1, 0, 0, 1], physicsClientId=client)
    body = pb.createMultiBody(0, -1, vis, basePosition=[0, 0, -100.5], physicsClientId=client)
    view = pb.computeViewMatrix([0, 0, -100], [0, 0, -101], [0, 1, 0], physicsClientId=client)
    proj = pb.computeProjectionMatrixFOV(60, 1.0, 0.01, 10, physicsClientId=client)
    _, _, rgba, _, _ = pb.getCameraImage(16, 16, view, proj, renderer=pb.ER_BULLET_HARDWARE_OPENGL,
                                         flags=pb.ER_NO_SEGMENTATION_MASK, physicsClientId=client)
    pb.removeBody(body, physicsClientId=client)
    px = np.asarray(rgba, np.uint8).reshape(16, 16, 4)[8, 8]
    if not (px[0] > 100 and px[1] < 60):
        pb.unloadPlugin(plugin, physicsClientId=client)
        return f"the eglRenderer plugin loaded but draws nothing (centre pixel {px[:3].tolist()})"
    return None


@dataclass
class Lighting:
    """Renderer lighting (PyBullet TinyRenderer's directional light). The EGL renderer takes only
    `direction`: its ambient, diffuse and specular parts and the colour are its own."""

    direction: tuple = (0.3, 0.2, 1.0)
    color: tuple = (1.0, 1.0, 1.0)
    ambient: float = 0.55
    diffuse: float = 0.45
    specular: float = 0.05

    def differs_beyond_direction(self, other: "Lighting") -> bool:
        """Does `other` change more than the light's direction (what the EGL renderer cannot show)?"""
        return (tuple(self.color) != tuple(other.color) or self.ambient != other.ambient
                or self.diffuse != other.diffuse or self.specular != other.specular)


class SimCamera:
    """Renders images of a PyBullet world as the true camera sees them.

    Args:
        pb, client: pybullet module and physics client id.
        true: the true intrinsics (and distortion) of the simulated lens.
        noise_sigma: standard deviation of additive Gaussian pixel noise (0-255 scale).
        seed: noise generator seed.
        near, far: clipping planes (m).
        renderer: "tiny" (TinyRenderer) or "egl" (the client has the eglRenderer plugin loaded:
            :func:`load_egl`). The two sample pixels half a pixel apart; the projection matrix
            is built for the one in use, so a point lands where the camera model puts it with either.
    """

    def __init__(self, pb, client, true: CameraIntrinsics, noise_sigma: float = 0.0,
                 seed: int = 0, near: float = 0.02, far: float = 6.0, lighting: Optional[Lighting] = None,
                 renderer: str = "tiny"):
        if renderer not in RENDERERS:
            raise ValueError(f"unknown renderer {renderer!r} (one of {', '.join(RENDERERS)})")
        self.pb, self.client = pb, client
        self.renderer = renderer
        self.true = true
        self.noise_sigma = float(noise_sigma)
        self.lighting = lighting or Lighting()
        self._noise = np.empty((true.height, true.width, 3), np.int16)
        cv2.setRNGSeed(int(seed))
        self.near, self.far = near, far
        self._plan()

    def _plan(self):
        """Decide the pinhole canvas to render and, if distorted, the resampling maps."""
        t = self.true
        if not t.distorted:
            self.canvas = (t.width, t.height)
            self.offset = (0.0, 0.0)
            self.maps = None
        else:
            # for every output (distorted) pixel, where it comes from in the pinhole image
            u, v = np.meshgrid(np.arange(t.width, dtype=np.float64), np.arange(t.height, dtype=np.float64))
            pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
            ideal = cv2.undistortPointsIter(
                pts, t.K, t.D, None, t.K,
                (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-9),
            ).reshape(t.height, t.width, 2)
            umin = math.floor(min(0.0, ideal[..., 0].min())) - 2
            vmin = math.floor(min(0.0, ideal[..., 1].min())) - 2
            umax = math.ceil(max(t.width - 1.0, ideal[..., 0].max())) + 2
            vmax = math.ceil(max(t.height - 1.0, ideal[..., 1].max())) + 2
            self.offset = (-umin, -vmin)
            self.canvas = (umax - umin + 1, vmax - vmin + 1)
            mx = (ideal[..., 0] - umin).astype(np.float32)
            my = (ideal[..., 1] - vmin).astype(np.float32)
            self.maps = cv2.convertMaps(mx, my, cv2.CV_16SC2)
        W, H = self.canvas
        # OpenGL samples pixel centres, (2u + 1) / w - 1 and 1 - (2v + 1) / h: half a pixel right
        # and up of TinyRenderer's sampling (gl_projection)
        du, dv = (0.5, -0.5) if self.renderer == "egl" else (0.0, 0.0)
        self.projection = gl_projection(t.fx, t.fy, t.cx + self.offset[0] + du, t.cy + self.offset[1] + dv,
                                        W, H, self.near, self.far)

    def render(self, position, quat_xyzw) -> np.ndarray:
        """RGB image (height, width, 3) uint8 seen from the optical frame pose (world)."""
        pb = self.pb
        W, H = self.canvas
        L = self.lighting
        _, _, rgba, _, _ = pb.getCameraImage(
            W, H, gl_view(position, quat_xyzw), self.projection,
            lightDirection=list(L.direction), lightColor=list(L.color),
            lightAmbientCoeff=L.ambient, lightDiffuseCoeff=L.diffuse, lightSpecularCoeff=L.specular,
            shadow=0, renderer=pb.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        img = np.asarray(rgba, np.uint8).reshape(H, W, 4)[:, :, :3]
        if self.maps is not None:
            img = cv2.remap(img, self.maps[0], self.maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        else:
            img = np.ascontiguousarray(img)
        if self.noise_sigma > 0:
            s = self.noise_sigma
            cv2.randn(self._noise, (0.0, 0.0, 0.0), (s, s, s))
            img = cv2.add(img, self._noise, dtype=cv2.CV_8U)
        return img
