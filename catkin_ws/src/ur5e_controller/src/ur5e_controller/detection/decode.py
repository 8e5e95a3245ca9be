"""LipNet's output decoded to detections, in numpy (ROS-free, no torch): what every inference
backend shares (backends.py), and the network's input made from a camera frame.

The network (ur5e_station_tools.detector.model, trained in PyTorch and exported to ONNX) sees the
camera frame halved (640x480 -> 320x240, `preprocess`) and answers on a stride-8 grid; each cell
predicts, YOLO/CenterNet style:
  0: a lip-centre score (logit),
  1-2: the centre's offset within the cell (0..1 each, sigmoid),
  3-4: the box's log width and log height (in input pixels).
Decoding keeps cells that are a local maximum of the score (3x3) above a threshold, reads the
centre from the offsets (sub-pixel) and the box from the sizes, maps them back to the full frame,
and removes overlapping boxes by IoU NMS.

Coordinates: centres in OpenCV pixel coordinates of the full frame ((0,0) is the centre of the
top-left pixel); boxes (x0, y0, x1, y1) in image-edge coordinates (the image spans [0, W]).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List

import numpy as np

STRIDE = 8
DOWNSCALE = 2          # full frame -> network input
INPUT_SIZE = (320, 240)  # (w, h) of the network input for a 640x480 frame


@dataclass
class Detections:
    """centres (N, 2) full-frame pixels, boxes (N, 4) image-edge coordinates, scores (N,)."""

    centres: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray

    def __len__(self):
        return len(self.scores)


def _maxpool3(a: np.ndarray) -> np.ndarray:
    """3x3 max filter of a 2-D array (edges padded)."""
    p = np.pad(a, 1, mode="constant", constant_values=-np.inf)
    h, w = a.shape
    out = p[0:h, 0:w]
    for dy in range(3):
        for dx in range(3):
            out = np.maximum(out, p[dy:dy + h, dx:dx + w])
    return out


def _cells(out: np.ndarray, iy: np.ndarray, ix: np.ndarray, scale: float, image_size) -> Detections:
    """Detections of the grid cells (iy, ix) of one raw output (5, gh, gw), mapped to the full
    frame by `scale`, in the order given; boxes clipped to image_size (w, h) when given."""
    score = 1.0 / (1.0 + np.exp(-out[0, iy, ix]))
    off = 1.0 / (1.0 + np.exp(-out[1:3, iy, ix]))
    u_in = (ix + off[0]) * STRIDE - 0.5
    v_in = (iy + off[1]) * STRIDE - 0.5
    w_in, h_in = np.exp(np.clip(out[3, iy, ix], -3, 7)), np.exp(np.clip(out[4, iy, ix], -3, 7))
    # input pixel u_in covers full-frame pixels scale*u_in .. ; centre: scale*(u_in + 0.5) - 0.5
    u, v = scale * (u_in + 0.5) - 0.5, scale * (v_in + 0.5) - 0.5
    xe, ye = u + 0.5, v + 0.5
    boxes = np.stack([xe - scale * w_in / 2, ye - scale * h_in / 2, xe + scale * w_in / 2, ye + scale * h_in / 2], 1)
    if image_size is not None:
        boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0.0, image_size[0])
        boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0.0, image_size[1])
    return Detections(np.stack([u, v], 1).reshape(-1, 2), boxes.reshape(-1, 4), score)


def _logit(p: float) -> float:
    return math.log(p / (1 - p))


def decode(out: np.ndarray, score_threshold: float = 0.3, iou_threshold: float = 0.5, scale: float = DOWNSCALE,
           max_detections: int = 100, image_size=None) -> Detections:
    """Detections from one raw output (5, gh, gw) (numpy), mapped to the full frame by `scale`;
    boxes clipped to image_size (w, h) when given (as the labels are)."""
    logit = out[0]
    iy, ix = np.nonzero((logit == _maxpool3(logit)) & (logit > _logit(score_threshold)))
    if len(iy) == 0:
        return Detections(np.zeros((0, 2)), np.zeros((0, 4)), np.zeros(0))
    d = _cells(out, iy, ix, scale, image_size)
    keep = nms(d.boxes, d.scores, iou_threshold)[:max_detections]
    return Detections(d.centres[keep], d.boxes[keep], d.scores[keep])


def secondary(out: np.ndarray, score_threshold: float, scale: float = DOWNSCALE, max_cells: int = 64,
              image_size=None) -> Detections:
    """The cells that `decode` passes over: above score_threshold but not a 3x3 local maximum,
    best first (at most max_cells), each as a detection of its own (centre, box, score), without
    NMS. A lip beside a stronger peak (the bottle's neck, under light unlike the training's) is
    one of these; the refiner's second look (refine.Refiner) reads them."""
    logit = out[0]
    iy, ix = np.nonzero((logit < _maxpool3(logit)) & (logit > _logit(score_threshold)))
    order = np.argsort(-logit[iy, ix], kind="stable")[:max_cells]
    return _cells(out, iy[order], ix[order], scale, image_size)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU matrix (len(a), len(b)) of boxes x0 y0 x1 y1."""
    a, b = np.asarray(a, float).reshape(-1, 4), np.asarray(b, float).reshape(-1, 4)
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 2], b[None, :, 2])
    y1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-12)


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float = 0.5) -> List[int]:
    """Indices of the boxes kept by greedy non-maximum suppression, best first."""
    scores = np.asarray(scores)
    order = np.argsort(-scores, kind="stable")
    if len(order) == 0:
        return []
    ious = box_iou(boxes[order], boxes[order])
    gone = np.zeros(len(order), bool)
    keep: List[int] = []
    for k in range(len(order)):
        if gone[k]:
            continue
        keep.append(int(order[k]))
        gone |= ious[k] > iou_threshold
    return keep


def preprocess(rgb: np.ndarray) -> np.ndarray:
    """Full-frame RGB uint8 (H, W, 3) -> network input float32 (1, 3, H/2, W/2) in [0, 1]
    (H/2, W/2 padded up to multiples of 8)."""
    import cv2

    h, w = rgb.shape[:2]
    small = cv2.resize(rgb, (w // DOWNSCALE, h // DOWNSCALE), interpolation=cv2.INTER_AREA)
    sh, sw = small.shape[:2]
    ph, pw = (-sh) % STRIDE, (-sw) % STRIDE
    if ph or pw:
        small = cv2.copyMakeBorder(small, 0, ph, 0, pw, cv2.BORDER_CONSTANT, value=0)
    x = small.astype(np.float32) * (1.0 / 255.0)
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None])
