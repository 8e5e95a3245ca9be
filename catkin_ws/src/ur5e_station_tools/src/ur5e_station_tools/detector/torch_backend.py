"""The PyTorch inference backend (the .pt weights) and the export of both networks to ONNX
(training tools only: the station's runtime runs the ONNX files, ur5e_controller.detection.backends).

make_detector here knows every backend: torch (this module) and the runtime's onnx and ultralytics.
"""
from __future__ import annotations

import os
from typing import Optional

import numpy as np
import torch

from ur5e_controller.detection import backends as B
from ur5e_controller.detection.backends import DetectorError, _Base
from ur5e_controller.detection.decode import DOWNSCALE
from ur5e_controller.detection.refine import CROP, MAX_PROPOSALS, SECOND_LOOK_MAX, Refiner
from ur5e_motion.share import share

from .refine_net import torch_runner
from .train import load_model, load_refiner


def default_weights() -> str:
    """LipNet's PyTorch weights: this package's models/lip_detector.pt."""
    return share("ur5e_station_tools", "models", "lip_detector.pt")


def default_refiner_weights() -> str:
    return share("ur5e_station_tools", "models", "lip_refiner.pt")


class TorchDetector(_Base):
    def __init__(self, weights: Optional[str] = None, threads: int = 1, score_threshold: float = 0.3,
                 iou_threshold: float = 0.5, refiner: Optional[str] = None):
        super().__init__(score_threshold, iou_threshold)
        weights = weights or default_weights()
        if not os.path.exists(weights):
            raise DetectorError(f"no weights at {weights}")
        torch.set_num_threads(threads)
        self.torch = torch
        self.model, self.state = load_model(weights)
        if refiner:
            if not os.path.exists(refiner):
                raise DetectorError(f"no refiner weights at {refiner} (refiner 'none' runs the detector alone)")
            try:
                model, _ = load_refiner(refiner)
            except (ValueError, KeyError, RuntimeError) as e:
                raise DetectorError(f"cannot load the refiner {refiner}: {e}") from e
            self.refiner = Refiner(torch_runner(model), MAX_PROPOSALS, iou_threshold)

    def _run(self, x: np.ndarray) -> np.ndarray:
        with self.torch.inference_mode():
            return self.model(self.torch.from_numpy(x))[0].numpy()


def make_detector(backend: str = "onnx", path: Optional[str] = None, threads: int = 1, score_threshold: float = 0.3,
                  iou_threshold: float = 0.5, refiner: Optional[str] = "default", second_look: int = SECOND_LOOK_MAX):
    """The runtime's make_detector (same arguments), with backend "torch" added (refiner
    "default": models/lip_refiner.pt, or a .pt path)."""
    if backend.lower() != "torch":
        return B.make_detector(backend, path, threads, score_threshold, iou_threshold, refiner, second_look)
    if isinstance(second_look, bool) or not isinstance(second_look, int) or second_look < 0:
        raise DetectorError(f"second_look must be a whole number of cells, 0 or more; got {second_look!r}")
    refiner = (refiner or "none").strip()
    ref = None if refiner.lower() == "none" else default_refiner_weights() if refiner.lower() == "default" else refiner
    det = TorchDetector(path, threads, score_threshold, iou_threshold, ref)
    if det.refiner is not None:
        det.refiner.second_look = second_look
    return det


def export_onnx(weights: str, out: str, frame_size=(640, 480)) -> str:
    """Export .pt weights to ONNX (input 1x3xHxW at half the frame size; H and W dynamic)."""
    model, _ = load_model(weights)
    x = torch.zeros(1, 3, frame_size[1] // DOWNSCALE, frame_size[0] // DOWNSCALE)
    torch.onnx.export(model, x, out, input_names=["image"], output_names=["grid"], opset_version=17,
                      dynamic_axes={"image": {2: "h", 3: "w"}, "grid": {2: "gh", 3: "gw"}}, dynamo=False)
    return out


def export_refiner_onnx(weights: str, out: str) -> str:
    """Export refiner .pt weights to ONNX (input Nx3xCROPxCROP, N dynamic)."""
    model, _ = load_refiner(weights)
    x = torch.zeros(4, 3, CROP, CROP)
    torch.onnx.export(model, x, out, input_names=["crops"], output_names=["refined"], opset_version=17,
                      dynamic_axes={"crops": {0: "n"}, "refined": {0: "n"}}, dynamo=False)
    return out
