"""Running the controller-side pipeline on a sequence and scoring it against ground truth.

:func:`run` feeds each frame through exactly what the controller does (reconstruct the pixels on
the lip plane from the camera pose, update the tracker with the camera's view, optionally ask
the predictors) and remembers, outside the pipeline, which true bottle each detection came from.

Scoring (:func:`mot_metrics`, py-motmetrics): the hypotheses are the trackers' final track
histories, every entry (measured, or predicted while coasting) of every confirmed track, at the
frame stamps; the ground truth of a frame is every bottle whose lip projects into the image,
detected or not. A hypothesis matches a true lip within `max_dist` (3D). IDF1, ID switches and
MOTA are motmetrics' own. For the motion tracker a track's entries from before its confirmation
count (its history has them; tracks that are never confirmed are not output), so a bottle seen
only once can never be tracked: :func:`ceiling_idf1` says how much IDF1 that (and misses) leaves
to any tracker with the same confirmation and coasting rules.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import numpy as np

from ur5e_controller.tracking.belt_velocity import BeltVelocity
from ur5e_controller.tracking.prediction import Predictor
from ur5e_controller.tracking.reconstruction import CameraModel
from ur5e_controller.tracking.tracks import Tracker

from .detections import Frame
from .sequences import GroundTruth


@dataclass
class RunResult:
    tracker: Tracker
    labels: Dict[int, List[int]] = field(default_factory=dict)   # id(track) -> true ids of its detections
    predictions: list = field(default_factory=list)   # (stamp, horizon, method, label, position, ok, status, track_id)
    belt: List[BeltVelocity] = field(default_factory=list)
    frame_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reconstruct_failures: int = 0


def run(frames: Sequence[Frame], camera: CameraModel, plane_z: float, tracker: Tracker,
        predictors: Sequence[Predictor] = (), horizons: Sequence[float] = (), predict_from: float = -math.inf,
        belt: bool = True, view_margin: float = 0.0) -> RunResult:
    """Reconstruct + track (+ predict every confirmed track measured in a frame, for each horizon,
    from stamp predict_from on) over the frames; per-frame wall time of that work in frame_ms."""
    res = RunResult(tracker)
    times = []
    for f in frames:
        t0 = time.perf_counter()
        rec = camera.reconstruct(f.pixels, f.T_world_cam, plane_z)
        ok = rec.valid
        pts = rec.points[ok]
        tracks = tracker.update(f.stamp, pts, camera.view_checker(f.T_world_cam, view_margin))
        est = tracker.belt_velocity(f.stamp) if belt and hasattr(tracker, "belt_velocity") else None
        preds = []
        if predictors and f.stamp >= predict_from:
            measured = [t for t in tracks if t.confirmed and t.last_seen == f.stamp]
            for p in predictors:
                p.update(tracks, est, f.stamp)
                for t in measured:
                    for h in horizons:
                        preds.append((t, p.predict(t, horizon=h)))
        times.append(time.perf_counter() - t0)
        res.reconstruct_failures += int((~ok).sum())
        if est is not None:
            res.belt.append(est)
        # bookkeeping (not timed): which true bottle each measured entry came from
        lab = {(float(p[0]), float(p[1])): int(lb) for p, lb in zip(pts, f.labels[ok])}
        for t in tracks:
            o = t.history[-1]
            if o.measured and o.stamp == f.stamp:
                res.labels.setdefault(id(t), []).append(lab.get((float(o.position[0]), float(o.position[1])), -2))
        for t, p in preds:
            res.predictions.append((f.stamp, p.horizon, p.method, res.labels[id(t)][-1], p.position, p.ok, p.status, t.id))
    res.frame_ms = np.array(times) * 1e3
    return res


def hypotheses(tracker: Tracker) -> Dict[float, list]:
    """stamp -> [(track id, position (3,))] from the confirmed tracks' histories."""
    out: Dict[float, list] = {}
    for t in tracker.all_tracks():
        if not t.confirmed or t.id < 0:
            continue
        for o in t.history:
            out.setdefault(o.stamp, []).append((t.id, o.position))
    return out


def mot_metrics(frames: Sequence[Frame], tracker: Tracker, max_dist: float = 0.015) -> dict:
    """py-motmetrics over the frames (see the module docstring)."""
    import motmetrics as mm

    hyp = hypotheses(tracker)
    acc = mm.MOTAccumulator(auto_id=True)
    presences = 0
    for f in frames:
        g_ids = [int(i) for i in f.visible_ids]
        g = f.visible_lips.reshape(-1, 3)
        h = hyp.get(f.stamp, [])
        h_ids = [i for i, _ in h]
        H = np.array([p for _, p in h]).reshape(-1, 3)
        D = mm.distances.norm2squared_matrix(g, H, max_d2=max_dist ** 2) if len(g) and len(H) else np.empty((len(g), len(H)))
        acc.update(g_ids, h_ids, np.sqrt(D))
        presences += len(g_ids)
    mh = mm.metrics.create()
    names = ["idf1", "idp", "idr", "num_switches", "mota", "motp", "num_false_positives", "num_misses",
             "num_fragmentations", "precision", "recall", "num_unique_objects", "mostly_tracked"]
    s = mh.compute(acc, metrics=names, name="run")
    out = {k: float(s[k].iloc[0]) for k in names}
    for k in ("num_switches", "num_false_positives", "num_misses", "num_fragmentations", "num_unique_objects", "mostly_tracked"):
        out[k] = int(out[k])
    out["gt_presences"] = presences
    out["motp_mm"] = out.pop("motp") * 1e3 if not math.isnan(out["motp"]) else math.nan
    return out


def ceiling_idf1(frames: Sequence[Frame], min_hits: int = 2, max_coast: int = 3,
                 scored: Optional[Sequence[bool]] = None) -> float:
    """IDF1 of an oracle that associates every detection correctly, outputs a bottle once it has
    min_hits detections (from its first detection on) and coasts through up to max_coast missed
    frames: what visibility and misses leave to a tracker with those rules. `scored` (per frame)
    restricts the presences counted (the oracle still sees every frame)."""
    pres: Dict[int, List[tuple]] = {}
    for k, f in enumerate(frames):
        det = set(int(x) for x in f.labels if x >= 0)
        sc = True if scored is None else bool(scored[k])
        for b in f.visible_ids:
            pres.setdefault(int(b), []).append((int(b) in det, sc))
    tp = total = 0
    for seq in pres.values():
        total += sum(1 for _, sc in seq if sc)
        if sum(1 for d, _ in seq if d) < min_hits:
            continue
        first = [d for d, _ in seq].index(True)
        gap = 0
        for d, sc in seq[first:]:
            if d:
                gap = 0
                tp += sc
            else:
                gap += 1
                if gap <= max_coast:
                    tp += sc
    fn = total - tp
    return 2 * tp / (2 * tp + fn) if total else math.nan


def prediction_errors(res: RunResult, gt: GroundTruth) -> Dict[tuple, dict]:
    """(method, horizon) -> {err3d (n,) m, errxy (n,) m, n_failed, statuses: {status: count}}."""
    out: Dict[tuple, dict] = {}
    for stamp, h, method, label, pos, ok, status, _tid in res.predictions:
        key = (method, round(float(h), 6))
        d = out.setdefault(key, {"err3d": [], "errxy": [], "n_failed": 0, "n_no_truth": 0, "statuses": {}})
        d["statuses"][status] = d["statuses"].get(status, 0) + 1
        if not ok:
            d["n_failed"] += 1
            continue
        if label < 0:
            d["n_no_truth"] += 1        # a track on a false positive (or unknown)
            continue
        truth = gt.position(label, stamp + h)
        if truth is None:
            d["n_no_truth"] += 1        # the bottle is no longer on the belt / recorded then
            continue
        e = np.asarray(pos) - truth
        d["err3d"].append(float(np.linalg.norm(e)))
        d["errxy"].append(float(np.hypot(e[0], e[1])))
    for d in out.values():
        d["err3d"] = np.array(d["err3d"])
        d["errxy"] = np.array(d["errxy"])
    return out


def belt_errors(res: RunResult, gt: GroundTruth, path=None, after: float = 0.0) -> dict:
    """Speed error of the valid belt velocity estimates vs the true belt surface speed at the
    estimate's reference point (the belt's speed on a straight belt)."""
    errs, stds, t = [], [], []
    for b in res.belt:
        if not b.valid or b.stamp < after:
            continue
        i = gt.index(b.stamp)
        if i < 0 or i >= len(gt.times):
            continue
        v = float(gt.belt_speed[i])
        if path is not None:
            v = float(np.linalg.norm(path.surface_velocity(b.reference, v)[:2]))
        if v <= 0:
            continue
        errs.append((b.speed - v) / v)
        stds.append(b.speed_std / v)
        t.append(b.stamp)
    return {"rel_err": np.array(errs), "rel_std": np.array(stds), "stamps": np.array(t),
            "n_invalid": sum(1 for b in res.belt if not b.valid)}


def belt_path(spec, layout_path: Optional[str] = None):
    """The BeltPath of a sequence (conveyor pose from the station's layout.yaml)."""
    import yaml

    from conveyor_belt_description.path import BeltPath
    from ur5e_motion.share import share

    layout_path = layout_path or share("ur5e_station_description", "config", "layout.yaml")
    with open(layout_path) as f:
        cv = yaml.safe_load(f)["conveyor"]
    return BeltPath(spec.shape, spec.length, float(cv["width"]), spec.belt_radius,
                    np.array([cv["x"], cv["y"], cv["height"]], float), float(cv.get("yaw", 0.0)))
