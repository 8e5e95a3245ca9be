"""The detector's second stage: each proposal re-scored and its centre and box re-measured at full
resolution (ROS-free, numpy and OpenCV: the network itself runs in an inference backend,
backends.py; it is trained in ur5e_station_tools.detector.refine_net).

LipNet (decode.py) sees the frame at half resolution, on a stride-8 grid. Its proposals are good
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
from typing import Optional

import cv2
import numpy as np

from .decode import Detections, nms

CROP = 32          # refiner input side (px)
CONTEXT = 2.0      # crop side / proposal box side
MIN_SIDE = 20.0    # smallest crop side (full-frame px)
OUTPUTS = 7
PROPOSAL_THRESHOLD = 0.02   # the stage-1 score a proposal needs
MAX_PROPOSALS = 16          # proposals refined per frame, best first
PASSES = 2                  # refiner passes (each later one around what the one before found)
KEEP = 0.05                 # the score a detection needs to go on to the next pass and out
SECOND_LOOK_THRESHOLD = 0.05  # the stage-1 score a secondary cell (not a peak) needs for a second look
SECOND_LOOK_MAX = 8           # secondary cells refined per frame, best first
CONFIDENT = 0.5               # a first-pass detection this sure explains the cells around it ...
EXPLAINED = 1.5               # ... within this many of its sizes (its own neck and shoulder; the next
                              # bottle's lip is 2 or more away)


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
