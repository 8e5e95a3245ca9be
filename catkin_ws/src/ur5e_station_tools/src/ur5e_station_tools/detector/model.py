"""LipNet: a small single-stage, anchor-free detector in plain PyTorch (no ultralytics, no
torchvision), with its training target encoding and loss. Its decoding, NMS and input
pre-processing are numpy and ship with the runtime (ur5e_controller.detection.decode); the
station runs the network exported to ONNX (backends.py there), never this module.

The camera frame (640x480) is halved to 320x240 (the net's input) and a six-layer convolutional
backbone brings it to stride 8 (a 40x30 grid); what each cell predicts is decode.py's docstring.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np
import torch
import torch.nn as nn

from ur5e_controller.detection.decode import STRIDE


def conv_bn(cin, cout, stride=1, dilation=1):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
                         nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class LipNet(nn.Module):
    """Input: (B, 3, H, W) float in [0, 1] (H, W multiples of 8). Output: (B, 5, H/8, W/8)."""

    def __init__(self, width: int = 24):
        super().__init__()
        w = width
        self.backbone = nn.Sequential(
            conv_bn(3, 16, 2),            # /2
            conv_bn(16, w, 2),            # /4
            conv_bn(w, w),
            conv_bn(w, 2 * w, 2),         # /8
            conv_bn(2 * w, 2 * w, dilation=2),
            conv_bn(2 * w, 2 * w),
        )
        self.head = nn.Conv2d(2 * w, 5, 1)
        nn.init.constant_(self.head.bias, 0.0)
        with torch.no_grad():
            self.head.bias[0] = -2.19  # prior score 0.1: stable start for the focal loss

    def forward(self, x):
        return self.head(self.backbone(x))


# ------------------------------------------------------------------------ targets and loss
def gaussian_radius(w: float, h: float) -> float:
    """Heat-map radius (cells) for a box of w x h input pixels (CenterNet-like, smaller is sharper)."""
    return max(0.6, 0.15 * math.sqrt(w * h) / STRIDE)


def encode_targets(boxes: np.ndarray, centres: np.ndarray, grid: Tuple[int, int], ignore=None):
    """Training targets for one image.

    Args:
        boxes: (N, 4) x0 y0 x1 y1 in *input* image-edge coordinates; centres: (N, 2) in input
            OpenCV pixel coordinates; grid: (gw, gh); ignore: (M, 4) input-edge boxes of lips
            that are neither targets nor background.
    Returns: heat (gh, gw), reg (4, gh, gw) [dx, dy, log w, log h], mask (gh, gw) 1 at centres,
    and the heat map's -1 cells are ignored by the loss.
    """
    gw, gh = grid
    heat = np.zeros((gh, gw), np.float32)
    for x0, y0, x1, y1 in (ignore if ignore is not None else []):
        i0, j0 = int(max(math.floor(x0 / STRIDE), 0)), int(max(math.floor(y0 / STRIDE), 0))
        i1, j1 = int(min(math.ceil(x1 / STRIDE), gw)), int(min(math.ceil(y1 / STRIDE), gh))
        heat[j0:j1, i0:i1] = -1.0
    reg = np.zeros((4, gh, gw), np.float32)
    mask = np.zeros((gh, gw), np.float32)
    ys, xs = np.mgrid[0:gh, 0:gw]
    for (x0, y0, x1, y1), (u, v) in zip(boxes, centres):
        w, h = max(x1 - x0, 1.0), max(y1 - y0, 1.0)
        # cell coordinates of the centre: a cell i spans input pixel edges [8i, 8i + 8)
        cx, cy = (u + 0.5) / STRIDE, (v + 0.5) / STRIDE
        ix, iy = int(min(max(math.floor(cx), 0), gw - 1)), int(min(max(math.floor(cy), 0), gh - 1))
        r = gaussian_radius(w, h)
        g = np.exp(-((xs + 0.5 - cx) ** 2 + (ys + 0.5 - cy) ** 2) / (2 * r * r))
        heat = np.where(heat < 0, np.where(g > 0.05, g, heat), np.maximum(heat, g))
        heat[iy, ix] = 1.0
        mask[iy, ix] = 1.0
        reg[:, iy, ix] = (cx - ix, cy - iy, math.log(w), math.log(h))
    return heat, reg, mask


def loss_fn(out: torch.Tensor, heat: torch.Tensor, reg: torch.Tensor, mask: torch.Tensor):
    """CenterNet focal loss on the score + L1 on offsets and log sizes at the centres.
    Returns (total, parts dict)."""
    logit = out[:, 0]
    p = torch.sigmoid(logit).clamp(1e-4, 1 - 1e-4)
    pos = (heat >= 1.0).float()
    neg = ((heat >= 0) & (heat < 1.0)).float()  # -1: ignored (a lip partly in view, unlabelled)
    pos_loss = -torch.log(p) * (1 - p) ** 2 * pos
    neg_loss = -torch.log(1 - p) * p ** 2 * (1 - heat.clamp(min=0)) ** 4 * neg
    n = pos.sum().clamp(min=1.0)
    focal = (pos_loss.sum() + neg_loss.sum()) / n
    m = mask.unsqueeze(1)
    off = torch.sigmoid(out[:, 1:3])
    off_loss = (torch.abs(off - reg[:, 0:2]) * m).sum() / n
    size_loss = (torch.abs(out[:, 3:5] - reg[:, 2:4]) * m).sum() / n
    total = focal + 2.0 * off_loss + 1.0 * size_loss
    return total, {"score": float(focal.detach()), "offset": float(off_loss.detach()), "size": float(size_loss.detach())}
