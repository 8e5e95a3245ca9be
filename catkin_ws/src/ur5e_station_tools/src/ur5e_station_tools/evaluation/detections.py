"""Synthetic detections from ground truth: the stand-in for the learned detector.

Each frame (taken at the processing rate) projects the true lip tops of the bottles on the belt
through the camera model (K and lens distortion) from the true camera pose; a bottle is
*visible* when its lip projects into the image. Each visible lip is detected with probability
1 - miss_rate, at its projection plus Gaussian pixel noise (noise_px per axis); a Poisson number
(mean fp_rate) of false positives lands uniformly in the image; detections come in random order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

import numpy as np

from ur5e_controller.tracking.reconstruction import CameraModel

from .sequences import GroundTruth

# the evaluation's lens: the simulator's nominal 60 deg 640x480 camera with a mild barrel
# distortion (plumb_bob k1 k2 p1 p2 k3), so that reconstruction's undistortion is exercised
EVAL_DISTORTION = (-0.10, 0.05, 0.0005, -0.0005, 0.0)


def eval_camera(distortion=EVAL_DISTORTION, width: int = 640, height: int = 480, hfov_deg: float = 60.0) -> CameraModel:
    f = (width / 2.0) / np.tan(np.radians(hfov_deg) / 2.0)
    K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
    return CameraModel(width, height, K, np.asarray(distortion, float))


@dataclass(frozen=True)
class DetectorSpec:
    noise_px: float = 0.4
    miss_rate: float = 0.03
    fp_rate: float = 0.05       # false positives per frame (mean)
    seed: int = 0


@dataclass
class Frame:
    """stamp (s); pixels (N, 2) detections; labels (N,) true bottle id (-1: false positive);
    T_world_cam (4, 4) the camera pose the caller passes on (here the true one);
    visible_ids (V,), visible_lips (V, 3): the ground truth the frame is scored against."""

    stamp: float
    pixels: np.ndarray
    labels: np.ndarray
    T_world_cam: np.ndarray
    visible_ids: np.ndarray
    visible_lips: np.ndarray


def make_frames(gt: GroundTruth, camera: CameraModel, fps: float, detector: DetectorSpec = DetectorSpec(),
                t_start: float = 0.0, duration: float = 0.0) -> List[Frame]:
    """Frames every 1/fps s of a sequence (fps must divide its record rate)."""
    step = gt.spec.record_hz / fps
    if abs(step - round(step)) > 1e-9 or step < 1:
        raise ValueError(f"fps {fps} must divide the sequence's record rate {gt.spec.record_hz}")
    step = int(round(step))
    rng = np.random.default_rng(detector.seed)
    i0 = max(0, gt.index(gt.times[0] + t_start)) if t_start else 0
    i1 = len(gt.times) if not duration else min(len(gt.times), i0 + int(round(duration * gt.spec.record_hz)))
    out = []
    for i in range(i0, i1, step):
        T = gt.cam_pose[i]
        ids, lips = gt.at(i)
        vis = camera.in_view(lips, T) if len(lips) else np.zeros(0, bool)
        ids, lips = ids[vis], lips[vis]
        uv, _ = camera.project(lips, T)
        keep = rng.random(len(uv)) >= detector.miss_rate
        px = uv[keep] + rng.normal(0.0, detector.noise_px, (int(keep.sum()), 2))
        lab = ids[keep]
        nf = int(rng.poisson(detector.fp_rate)) if detector.fp_rate > 0 else 0
        if nf:
            F = np.stack([rng.uniform(0, camera.width - 1, nf), rng.uniform(0, camera.height - 1, nf)], axis=1)
            px = np.concatenate([px, F])
            lab = np.concatenate([lab, -np.ones(nf, dtype=np.int64)])
        o = rng.permutation(len(px))
        out.append(Frame(float(gt.times[i]), px[o], lab[o], T, ids, lips))
    return out
