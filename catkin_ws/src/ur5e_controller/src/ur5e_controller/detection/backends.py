"""Inference backends behind one interface: `detector.detect(rgb) -> Detections` (ROS-free).

  onnx         the network exported to ONNX, run by onnxruntime (the station's default)
  ultralytics  real YOLOv8 weights (.pt) for users who have them; only if the optional
               `ultralytics` package is installed (it is not a dependency of the station)
The PyTorch weights themselves (.pt) are the training tools' (ur5e_station_tools.detector:
its torch backend, for benchmarks that compare the two, and the export to ONNX); a cell runs
the exported .onnx files with onnxruntime and never imports torch.
The onnx backend runs two stages: LipNet's proposals (down to a score of
refine.PROPOSAL_THRESHOLD, the best refine.MAX_PROPOSALS), then the refiner (refine.py) on a
full-resolution crop of each, and on the secondary cells that no confident detection explains
(its second look), in the same backend (lip_refiner.onnx).
`refiner="none"` runs LipNet alone.
Each runs on a set number of CPU threads (1 by default: the station has other work for the rest).
"""
from __future__ import annotations

import os
import time
from typing import Optional

import numpy as np

from ur5e_motion.share import share

from .decode import DOWNSCALE, Detections, decode, preprocess, secondary
from .refine import MAX_PROPOSALS, PROPOSAL_THRESHOLD, SECOND_LOOK_MAX, SECOND_LOOK_THRESHOLD, Refiner


def default_onnx() -> str:
    """The shipped LipNet weights: the package's models/lip_detector.onnx (share directory)."""
    return share("ur5e_controller", "models", "lip_detector.onnx")


def default_refiner(backend: str) -> Optional[str]:
    """The shipped refiner of a backend (models/lip_refiner.onnx for onnx; None for one without)."""
    return share("ur5e_controller", "models", "lip_refiner.onnx") if backend == "onnx" else None


class DetectorError(Exception):
    """The detector could not be built or could not run."""


def _onnx_session(path: str, threads: int):
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


def _in_frame(d: Detections, size) -> Detections:
    """The detections whose centre is in the frame, not in the input's padding."""
    keep = (d.centres[:, 0] < size[0]) & (d.centres[:, 1] < size[1])
    return Detections(d.centres[keep], d.boxes[keep], d.scores[keep])


class _Base:
    def __init__(self, score_threshold: float, iou_threshold: float):
        self.score_threshold, self.iou_threshold = score_threshold, iou_threshold
        self.last_latency = 0.0
        self.refiner: Optional[Refiner] = None

    def detect(self, rgb: np.ndarray) -> Detections:
        """Lips in a full-frame RGB uint8 image (H, W, 3); pre-processing and NMS included."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8 or min(rgb.shape[:2]) < 16:
            raise DetectorError(f"expected an RGB uint8 image of at least 16x16, got {rgb.dtype} {rgb.shape}")
        t0 = time.perf_counter()
        out = self._run(preprocess(rgb))
        threshold = min(self.score_threshold, PROPOSAL_THRESHOLD) if self.refiner else self.score_threshold
        size = (rgb.shape[1], rgb.shape[0])
        dets = _in_frame(decode(out, threshold, self.iou_threshold, DOWNSCALE, image_size=size), size)
        if self.refiner:
            more = _in_frame(secondary(out, SECOND_LOOK_THRESHOLD, DOWNSCALE, image_size=size), size) \
                if self.refiner.second_look else None
            dets = self.refiner.refine(rgb, dets, self.score_threshold, more)
        self.last_latency = time.perf_counter() - t0
        return dets


class OnnxDetector(_Base):
    def __init__(self, path: Optional[str] = None, threads: int = 1, score_threshold: float = 0.3,
                 iou_threshold: float = 0.5, refiner: Optional[str] = None):
        super().__init__(score_threshold, iou_threshold)
        path = path or default_onnx()
        if not os.path.exists(path):
            raise DetectorError(f"no ONNX model at {path} (make it with scripts/train_detector --export-onnx)")
        self.session = _onnx_session(path, threads)
        self.input = self.session.get_inputs()[0].name
        if refiner:
            if not os.path.exists(refiner):
                raise DetectorError(f"no ONNX refiner at {refiner} (refiner 'none' runs the detector alone)")
            rs = _onnx_session(refiner, threads)
            name = rs.get_inputs()[0].name
            self.refiner = Refiner(lambda x: rs.run(None, {name: x})[0], MAX_PROPOSALS, iou_threshold)

    def _run(self, x: np.ndarray) -> np.ndarray:
        return self.session.run(None, {self.input: x})[0][0]


class UltralyticsDetector(_Base):
    """Real YOLOv8 weights (class 0 = lip) through the optional ultralytics package."""

    def __init__(self, weights: str, threads: int = 1, score_threshold: float = 0.3, iou_threshold: float = 0.5):
        super().__init__(score_threshold, iou_threshold)
        try:
            from ultralytics import YOLO  # optional, not installed by the station
        except ImportError as e:
            raise DetectorError("backend 'ultralytics' needs the ultralytics package (pip install ultralytics)") from e
        self.model = YOLO(weights)  # ultralytics brings its own torch: the user's choice, not a dependency

    def detect(self, rgb: np.ndarray) -> Detections:
        t0 = time.perf_counter()
        r = self.model.predict(rgb[..., ::-1], conf=self.score_threshold, iou=self.iou_threshold, verbose=False)[0]
        b = r.boxes.xyxy.cpu().numpy().reshape(-1, 4)
        s = r.boxes.conf.cpu().numpy().reshape(-1)
        c = np.stack([(b[:, 0] + b[:, 2]) / 2 - 0.5, (b[:, 1] + b[:, 3]) / 2 - 0.5], 1) if len(b) else np.zeros((0, 2))
        self.last_latency = time.perf_counter() - t0
        return Detections(c, b, s)


def make_detector(backend: str = "onnx", path: Optional[str] = None, threads: int = 1, score_threshold: float = 0.3,
                  iou_threshold: float = 0.5, refiner: Optional[str] = "default", second_look: int = SECOND_LOOK_MAX):
    """A detector. backend: onnx or ultralytics (torch: the training tools', see the module doc).
    refiner: "default" (the package's lip_refiner for the backend), "none" (LipNet alone) or a
    path (.onnx); the ultralytics backend has none.
    second_look: how many secondary cells the refiner looks at per frame (0: none; refine.Refiner)."""
    if isinstance(second_look, bool) or not isinstance(second_look, int) or second_look < 0:
        raise DetectorError(f"second_look must be a whole number of cells, 0 or more; got {second_look!r}")
    det = _make(backend, path, threads, score_threshold, iou_threshold, refiner)
    if det.refiner is not None:
        det.refiner.second_look = second_look
    return det


def _make(backend, path, threads, score_threshold, iou_threshold, refiner):
    backend = backend.lower()
    refiner = (refiner or "none").strip()
    if refiner.lower() == "none":
        refiner = None
    elif refiner.lower() == "default":
        refiner = default_refiner(backend)
    if backend == "torch":
        raise DetectorError("backend 'torch' runs the PyTorch weights and is part of the training tools "
                            "(ur5e_station_tools.detector.torch_backend), not of the station's runtime: use backend "
                            "'onnx' (the same weights, exported by scripts/train_detector)")
    if backend == "onnx":
        return OnnxDetector(path, threads, score_threshold, iou_threshold, refiner)
    if backend == "ultralytics":
        if not path:
            raise DetectorError("backend 'ultralytics' needs the path of YOLOv8 weights")
        return UltralyticsDetector(path, threads, score_threshold, iou_threshold)
    raise DetectorError(f"unknown detection backend '{backend}': onnx or ultralytics")
