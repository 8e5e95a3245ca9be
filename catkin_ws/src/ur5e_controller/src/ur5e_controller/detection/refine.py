"""The detector's second stage: each proposal re-scored and its centre and box re-measured at full
resolution (ROS-free).

LipNet (model.py) sees the frame at half resolution, on a stride-8 grid. Its proposals are good
to a pixel or two, and its score mixes up lips with the rounded far ends of bottle bodies under
light it has not seen. The refiner looks again at each proposal in the full-resolution frame: a
square crop around the proposal, `CONTEXT` times its box (at least `MIN_SIDE` pixels), resampled
to CROP x CROP pixels, so that every lip is seen at about the same scale whether the camera is
near or far (R-CNN's second stage, as RoIAlign does it). A small CNN reads the crop and gives:
  0: a lip score (logit): is there a lip at the crop's centre;
  1-2: the lip centre's offset from the crop's centre, in crop sides;
  3-6: the box edges x0, y0, x1, y1 from the crop's centre, in crop sides.
Detections are then the refined centres and boxes, scored by the refiner, after NMS.

Crops: crop pixel p' = k (p - c) + (CROP - 1) / 2 with k = CROP / side, p in full-frame OpenCV
pixel coordinates; c is the crop's centre. A centre offset t maps back as c + t * side.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import cv2
import numpy as np
import torch
import torch.nn as nn

from .model import Detections, conv_bn, nms

CROP = 32          # refiner input side (px)
CONTEXT = 2.0      # crop side / proposal box side
MIN_SIDE = 20.0    # smallest crop side (full-frame px)
OUTPUTS = 7
POSITIVE = 0.75   # training: a crop within this many lip sizes of a lip is that lip's
NEGATIVE = 1.0    # ... and one farther than this from every lip is background
PROPOSAL_THRESHOLD = 0.02   # the stage-1 score a proposal needs
MAX_PROPOSALS = 16          # proposals refined per frame, best first
PASSES = 2                  # refiner passes (each later one around what the one before found)
KEEP = 0.05                 # the score a detection needs to go on to the next pass and out
SECOND_LOOK_THRESHOLD = 0.05  # the stage-1 score a secondary cell (not a peak) needs for a second look
SECOND_LOOK_MAX = 8           # secondary cells refined per frame, best first
CONFIDENT = 0.5               # a first-pass detection this sure explains the cells around it ...
EXPLAINED = 1.5               # ... within this many of its sizes (its own neck and shoulder; the next
                              # bottle's lip is 2 or more away)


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


def crop_sides(boxes: np.ndarray) -> np.ndarray:
    """Crop side (full-frame px) for proposals' boxes (N, 4)."""
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    size = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    return np.maximum(CONTEXT * size, MIN_SIDE)


def crop_matrix(cx: float, cy: float, side: float, quarter_turns: int = 0, flip: bool = False) -> np.ndarray:
    """2x3 affine map from full-frame pixel coordinates to crop pixel coordinates (turned by
    quarter_turns x 90 degrees and mirrored in x when asked: exact for boxes)."""
    k = CROP / side
    a = quarter_turns * math.pi / 2
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]).round(12)
    if flip:
        R = np.array([[-1.0, 0.0], [0.0, 1.0]]) @ R
    A = k * R
    m = (CROP - 1) / 2.0
    return np.concatenate([A, (np.array([m, m]) - A @ [cx, cy])[:, None]], 1)


def extract(rgb: np.ndarray, centres: np.ndarray, sides: np.ndarray, mats=None) -> np.ndarray:
    """Crops (N, CROP, CROP, 3) uint8 of a full-frame image around centres (N, 2); outside the
    image is black (as the detector's padding)."""
    out = np.zeros((len(centres), CROP, CROP, 3), np.uint8)
    if mats is None:  # crop_matrix without a turn, for all crops at once (it is most of the cost per crop)
        c = np.asarray(centres, float).reshape(-1, 2)
        k = CROP / np.asarray(sides, float).reshape(-1)
        mats = np.zeros((len(c), 2, 3))
        mats[:, 0, 0] = mats[:, 1, 1] = k
        mats[:, :, 2] = (CROP - 1) / 2.0 - k[:, None] * c
    for i in range(len(out)):
        out[i] = cv2.warpAffine(rgb, mats[i], (CROP, CROP), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                borderValue=0)
    return out


def to_input(crops: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(crops.transpose(0, 3, 1, 2)).astype(np.float32) * (1.0 / 255.0)


def apply(out: np.ndarray, centres: np.ndarray, sides: np.ndarray, image_size=None):
    """Refined (centres (N, 2), boxes (N, 4), scores (N,)) from the refiner's raw output (N, 7)
    for crops around `centres` of side `sides` (no turn)."""
    out = np.asarray(out, float).reshape(-1, OUTPUTS)
    s = np.asarray(sides, float)[:, None]
    c = np.asarray(centres, float).reshape(-1, 2)
    score = 1.0 / (1.0 + np.exp(-out[:, 0]))
    centre = c + out[:, 1:3] * s
    e = c + 0.5  # edge coordinates of the crop's centre
    boxes = np.concatenate([e + out[:, 3:5] * s, e + out[:, 5:7] * s], 1)
    boxes[:, 2:] = np.maximum(boxes[:, 2:], boxes[:, :2] + 1e-3)
    if image_size is not None:
        boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0.0, image_size[0])
        boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0.0, image_size[1])
    return centre, boxes, score


class Refiner:
    """Runs a refiner (`run(x) -> (N, 7)` on to_input crops) over a detector's proposals.

    Pass 1 crops the best `max_proposals` stage-1 proposals (the peaks of LipNet's score). Then a
    second look: the best `second_look` secondary cells (stage-1 cells that are not peaks, see
    model.secondary) that no confident first-pass detection explains (none scoring CONFIDENT
    within EXPLAINED of its size) are cropped too. Under light unlike the training's, LipNet's
    peak often sits on the bottle's neck with the lip in the cell beside it, where no peak is;
    the refiner answers the neck crop with no lip and the lip's cell with one. Each later pass
    crops again around what the pass before found (scoring at least KEEP, after NMS), now nearly
    centred on the lip, where the refiner measures best. A detection's score is the mean of its
    passes' scores. The passes do not depend on score_threshold, which only filters the answer: a
    detection above it is the same whatever threshold asked for it."""

    def __init__(self, run, max_proposals: int = MAX_PROPOSALS, iou_threshold: float = 0.5, passes: int = PASSES,
                 second_look: int = SECOND_LOOK_MAX):
        self.run, self.max_proposals, self.iou_threshold, self.passes = run, max_proposals, iou_threshold, passes
        self.second_look = second_look

    def _pass(self, rgb, centres, boxes):
        sides = crop_sides(boxes)
        return apply(self.run(to_input(extract(rgb, centres, sides))), centres, sides, (rgb.shape[1], rgb.shape[0]))

    def _unexplained(self, secondary: Detections, c, b, s) -> np.ndarray:
        """Indices of the secondary cells that no confident detection (c, b, s) explains, best first."""
        sure = s >= CONFIDENT
        ok = np.ones(len(secondary), bool)
        if sure.any() and len(secondary):
            size = np.maximum(b[sure, 2] - b[sure, 0], b[sure, 3] - b[sure, 1])
            d = np.linalg.norm(secondary.centres[:, None] - c[None, sure], axis=2) / np.maximum(size, 1.0)[None]
            ok = d.min(1) > EXPLAINED
        idx = np.nonzero(ok)[0]
        return idx[np.argsort(-secondary.scores[idx], kind="stable")][:self.second_look]

    def refine(self, rgb: np.ndarray, proposals: Detections, score_threshold: float,
               secondary: Optional[Detections] = None) -> Detections:
        order = np.argsort(-proposals.scores)[:self.max_proposals]
        c, b = proposals.centres[order].reshape(-1, 2), proposals.boxes[order].reshape(-1, 4)
        total, n = np.zeros(len(c)), 0
        for k in range(self.passes):
            s = np.zeros(0)
            if len(c):
                c, b, s = self._pass(rgb, c, b)
            if k == 0 and secondary is not None and self.second_look > 0:
                more = self._unexplained(secondary, c, b, s)
                if len(more):
                    c2, b2, s2 = self._pass(rgb, secondary.centres[more], secondary.boxes[more])
                    c, b, s = np.concatenate([c, c2]), np.concatenate([b, b2]), np.concatenate([s, s2])
                    total = np.concatenate([total, np.zeros(len(more))])
            if not len(c):
                break
            total, n = total + s, n + 1
            score = total / n
            keep = np.asarray(nms(b, score, self.iou_threshold), int)
            keep = keep[score[keep] >= KEEP]
            c, b, total = c[keep], b[keep], total[keep]
        score = total / max(n, 1)
        ok = score >= score_threshold
        return Detections(c[ok].reshape(-1, 2), b[ok].reshape(-1, 4), score[ok])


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
