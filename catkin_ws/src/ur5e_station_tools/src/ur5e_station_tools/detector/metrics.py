"""Detection metrics: AP at IoU 0.5, precision/recall at the operating threshold, centre errors."""
from __future__ import annotations

from typing import Dict, List, Sequence

import numpy as np

from ur5e_controller.detection.decode import Detections, box_iou


def evaluate(dets: Sequence[Detections], gt_boxes: Sequence[np.ndarray], gt_centres: Sequence[np.ndarray],
             score_threshold: float = 0.3, iou: float = 0.5, ignore=None) -> Dict[str, float]:
    """Metrics over a set of images.

    Args:
        dets: per image, the detector's output (all scores, for the AP).
        gt_boxes: per image (N, 4) image-edge boxes; gt_centres: per image (N, 2) true lip centres.
        ignore: per image (M, 4) boxes of lips partly in view without a label: detections whose
            centre lies in one, and that match no labelled lip, count neither way.
    Returns: ap50, precision and recall at `score_threshold`, centre error p50/p95 (px) of the true
    positives at the threshold, counts.
    """
    scored: List[tuple] = []   # (score, is_tp)
    n_gt = 0
    tp = fp = 0
    errs: List[float] = []
    ignore = ignore if ignore is not None else [np.zeros((0, 4))] * len(dets)
    for d, gb, gc, ig in zip(dets, gt_boxes, gt_centres, ignore):
        ig = np.asarray(ig, float).reshape(-1, 4)
        gb = np.asarray(gb, float).reshape(-1, 4)
        gc = np.asarray(gc, float).reshape(-1, 2)
        n_gt += len(gb)
        order = np.argsort(-d.scores)
        taken = np.zeros(len(gb), bool)
        ious = box_iou(d.boxes[order], gb) if len(gb) and len(d) else np.zeros((len(d), len(gb)))
        for k, i in enumerate(order):
            j = int(np.argmax(ious[k])) if len(gb) else -1
            hit = j >= 0 and ious[k, j] >= iou and not taken[j]
            if hit:
                taken[j] = True
            elif len(ig):
                u, v = d.centres[i] + 0.5
                if np.any((ig[:, 0] <= u) & (u <= ig[:, 2]) & (ig[:, 1] <= v) & (v <= ig[:, 3])):
                    continue  # on an unlabelled, partly visible lip
            scored.append((float(d.scores[i]), hit))
            if d.scores[i] >= score_threshold:
                if hit:
                    tp += 1
                    errs.append(float(np.linalg.norm(d.centres[i] - gc[j])))
                else:
                    fp += 1
    ap = average_precision(scored, n_gt)
    return {
        "ap50": ap,
        "precision": tp / max(tp + fp, 1),
        "recall": tp / max(n_gt, 1),
        "center_error_px_p50": float(np.percentile(errs, 50)) if errs else float("nan"),  # nan: no true positive
        "center_error_px_p95": float(np.percentile(errs, 95)) if errs else float("nan"),
        "lips": n_gt,
        "true_positives": tp,
        "false_positives": fp,
    }


def average_precision(scored: List[tuple], n_gt: int) -> float:
    """Area under the precision-recall curve (all points, VOC 2010+ style)."""
    if n_gt == 0:
        return float("nan")
    if not scored:
        return 0.0
    scored = sorted(scored, key=lambda x: -x[0])
    hits = np.array([h for _, h in scored], float)
    tp = np.cumsum(hits)
    fp = np.cumsum(1 - hits)
    recall = tp / n_gt
    precision = tp / np.maximum(tp + fp, 1e-12)
    r = np.concatenate([[0.0], recall, [recall[-1]]])
    p = np.concatenate([[1.0], precision, [0.0]])
    for i in range(len(p) - 2, -1, -1):
        p[i] = max(p[i], p[i + 1])
    idx = np.nonzero(r[1:] != r[:-1])[0]
    return float(np.sum((r[idx + 1] - r[idx]) * p[idx + 1]))
