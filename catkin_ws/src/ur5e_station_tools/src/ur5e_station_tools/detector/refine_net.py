"""The refiner's network (RefineNet, PyTorch), its training samples, augmentation and loss.
The crops, the mapping back and the passes are the runtime's (ur5e_controller.detection.refine),
which runs the exported network with onnxruntime; this module is for training only.
"""
from __future__ import annotations

import math
from typing import Tuple

import cv2
import numpy as np
import torch
import torch.nn as nn

from ur5e_controller.detection.refine import CONTEXT, CROP, MIN_SIDE, OUTPUTS, crop_matrix

from .model import conv_bn

POSITIVE = 0.75   # training: a crop within this many lip sizes of a lip is that lip's
NEGATIVE = 1.0    # ... and one farther than this from every lip is background


class RefineNet(nn.Module):
    """Input (N, 3, CROP, CROP) float in [0, 1]; output (N, 7) (see the module doc)."""

    def __init__(self, width: int = 12):
        super().__init__()
        w = width
        self.features = nn.Sequential(
            conv_bn(3, w),                 # 32
            conv_bn(w, 2 * w, 2),          # 16
            conv_bn(2 * w, 2 * w),
            conv_bn(2 * w, 4 * w, 2),      # 8
            conv_bn(4 * w, 4 * w),
            conv_bn(4 * w, 4 * w, 2),      # 4
        )
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(4 * w * (CROP // 8) ** 2, 64), nn.ReLU(inplace=True),
                                  nn.Linear(64, OUTPUTS))

    def forward(self, x):
        return self.head(self.features(x))


def torch_runner(model: RefineNet):
    def run(x: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return model(torch.from_numpy(x)).numpy()
    return run


# ------------------------------------------------------------------------ training samples
def targets(M: np.ndarray, centre: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Regression targets (6,) for a crop made with matrix M: the true centre's offset and the
    box edges (of the box turned with the crop), in crop sides."""
    m = (CROP - 1) / 2.0
    cc = (M[:, :2] @ centre + M[:, 2] - m) / CROP
    corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[0], box[3]], [box[2], box[3]]]) - 0.5
    cp = (corners @ M[:, :2].T + M[:, 2] - m) / CROP
    # an edge coordinate e is the pixel coordinate e - 0.5, in the frame as in the crop: offsets
    # from the crop centre's edge coordinate m + 0.5 are M (e - 0.5) + t - m
    return np.concatenate([cc, cp.min(0), cp.max(0)])


def loss_fn(out: torch.Tensor, label: torch.Tensor, reg: torch.Tensor, box_weight: float = 0.25):
    """BCE on the score; L1 (in crop pixels) on the centre and the box edges of the lips."""
    bce = nn.functional.binary_cross_entropy_with_logits(out[:, 0], label)
    pos = label > 0.5
    n = pos.sum().clamp(min=1)
    d = torch.abs(out[:, 1:] - reg) * CROP
    centre = d[:, :2].sum(1)[pos].sum() / n
    box = d[:, 2:].sum(1)[pos].sum() / n
    total = bce + 0.1 * centre + 0.1 * box_weight * box
    return total, {"score": float(bce.detach()), "centre_px": float(centre.detach()) / 2,
                   "box_px": float(box.detach()) / 4}


def sample_crops(rng: np.random.Generator, rgb: np.ndarray, boxes: np.ndarray, centres: np.ndarray,
                 ignore: np.ndarray, proposals: Tuple[np.ndarray, np.ndarray], augment: bool = True):
    """Training crops of one full-frame image: (crops (N, CROP, CROP, 3) uint8, labels (N,),
    targets (N, 6)).

    Lips: two crops each around a jittered proposal (the centre mostly within 0.3 of the lip's
    size, a third of them 0.3-0.75 off: stage 1 on unseen views often fires on the neck beside the
    lip; the size off by up to 35 %), plus the stage-1 proposals within 0.75 of a lip. Background:
    the stage-1 proposals farther than a lip from every lip (hard negatives), two crops per lip
    displaced by 1-5 lip sizes (the bottle's neck, shoulder, body and base, the next bottle), and
    two at random. Crops 0.75-1 lip sizes from a lip, and crops on ignored (partly visible)
    lips, are not used."""
    H, W = rgb.shape[:2]
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    centres = np.asarray(centres, float).reshape(-1, 2)
    ignore = np.asarray(ignore, float).reshape(-1, 4)
    size = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    items = []  # (cx, cy, box side, label, lip index)

    def near(p, f):  # index of a lip within f of its size, else -1
        if not len(centres):
            return -1
        d = np.linalg.norm(centres - p, axis=1) / np.maximum(size, 1.0)
        j = int(np.argmin(d))
        return j if d[j] < f else -1

    def ignored(p):
        return bool(len(ignore)) and bool(np.any((ignore[:, 0] <= p[0] + 0.5) & (p[0] + 0.5 <= ignore[:, 2]) &
                                                 (ignore[:, 1] <= p[1] + 0.5) & (p[1] + 0.5 <= ignore[:, 3])))

    for j, (c, s) in enumerate(zip(centres, size)):
        for _ in range(2):
            if rng.uniform() < 1 / 3:
                a = rng.uniform(0, 2 * math.pi)
                p = c + rng.uniform(0.3, POSITIVE) * s * np.array([math.cos(a), math.sin(a)])
            else:
                p = c + np.clip(rng.normal(0, 0.1 * s, 2), -0.3 * s, 0.3 * s)
            items.append((p, s * math.exp(rng.uniform(-0.35, 0.35)), 1.0, j))
        for _ in range(2):
            a = rng.uniform(0, 2 * math.pi)
            p = c + rng.uniform(NEGATIVE, 5.0) * s * np.array([math.cos(a), math.sin(a)])
            if near(p, NEGATIVE) < 0 and not ignored(p):
                items.append((p, s * math.exp(rng.uniform(-0.35, 0.35)), 0.0, -1))
    pc, pb = proposals
    for p, b in zip(np.asarray(pc).reshape(-1, 2), np.asarray(pb).reshape(-1, 4)):
        bs = max(b[2] - b[0], b[3] - b[1])
        j = near(p, POSITIVE)
        if j >= 0:
            items.append((p, bs, 1.0, j))
        elif near(p, NEGATIVE) < 0 and not ignored(p):
            items.append((p, bs, 0.0, -1))
    for _ in range(2):
        p = rng.uniform([0, 0], [W - 1, H - 1])
        if near(p, NEGATIVE) < 0 and not ignored(p):
            items.append((p, rng.uniform(12, 80), 0.0, -1))
    n = len(items)
    crops = np.zeros((n, CROP, CROP, 3), np.uint8)
    labels = np.zeros(n, np.float32)
    regs = np.zeros((n, 6), np.float32)
    for i, (p, bs, lab, j) in enumerate(items):
        side = max(CONTEXT * bs, MIN_SIDE)
        M = crop_matrix(p[0], p[1], side, int(rng.integers(4)) if augment else 0, bool(rng.integers(2)) and augment)
        crops[i] = cv2.warpAffine(rgb, M, (CROP, CROP), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                  borderValue=0)
        labels[i] = lab
        if j >= 0:
            regs[i] = targets(M, centres[j], boxes[j])
    return crops, labels, regs


def photometric(rng: np.random.Generator, crops: np.ndarray) -> np.ndarray:
    """Colour and light augmentation of a batch of crops (N, h, w, 3) uint8 -> float [0, 1]:
    channel swaps, hue turns, desaturation, gain, contrast, gamma, a light gradient across the
    crop (light from one side), noise. Each crop draws its own."""
    n, h, w, _ = crops.shape
    x = crops.astype(np.float32)
    perm = np.stack([rng.permutation(3) for _ in range(n)])
    swap = rng.uniform(size=n) < 0.5
    x[swap] = np.take_along_axis(x[swap], perm[swap][:, None, None, :], axis=3)
    for i in np.nonzero(rng.uniform(size=n) < 0.3)[0]:
        hsv = cv2.cvtColor(np.clip(x[i], 0, 255).astype(np.uint8), cv2.COLOR_RGB2HSV)
        hsv[..., 0] = (hsv[..., 0].astype(np.int32) + int(rng.integers(0, 180))) % 180
        x[i] = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    grey = x.mean(3, keepdims=True)
    desat = np.where(rng.uniform(size=n) < 0.2, rng.uniform(0, 0.6, n), 1.0)[:, None, None, None]
    x = grey + (x - grey) * desat
    mean = x.mean((1, 2, 3), keepdims=True)
    x = (x - mean) * rng.uniform(0.7, 1.25, (n, 1, 1, 1)) + mean
    x = x * (rng.uniform(0.45, 1.25, (n, 1, 1, 1)) * rng.uniform(0.9, 1.1, (n, 1, 1, 3))) + rng.uniform(-15, 15, (n, 1, 1, 1))
    a = rng.uniform(0, 2 * math.pi, n)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    ramp = (np.cos(a)[:, None, None] * (xs - w / 2) + np.sin(a)[:, None, None] * (ys - h / 2)) / w
    grad = np.where(rng.uniform(size=n) < 0.5, rng.uniform(0, 0.8, n), 0.0)[:, None, None]
    x = x * np.clip(1.0 + grad * ramp, 0.2, 2.0)[..., None]
    x = np.clip(x, 0, 255) / 255.0
    gam = np.where(rng.uniform(size=n) < 0.3, rng.uniform(0.7, 1.5, n), 1.0)[:, None, None, None]
    x = x ** gam
    noisy = (rng.uniform(size=n) < 0.3)[:, None, None, None]
    x = x + noisy * rng.normal(0, 1, x.shape) * rng.uniform(1, 6, (n, 1, 1, 1)) / 255.0
    return np.clip(x, 0, 1).astype(np.float32)
