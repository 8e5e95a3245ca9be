"""The evaluation grid: belt speed x bottle spacing x processing rate (FPS), straight and arc
belts, both trackers; prediction error vs horizon; belt speed error.

Speeds are given as multiples k of the original's limit (its equation 4.3, v_max = FPS x
spacing): v = k x FPS x spacing. Each (shape, spacing, speed) is simulated once (cached) and
seen at every FPS that needs it. Grid points faster than a shape's `max_speed` are skipped: on
the 0.6 m arc the simulated bottles stop moving as one rigid body above ~0.3 m/s (they slip: the
median deviation from a rigid motion over 0.5 s grows from 0.2 mm at 0.1 m/s to 1.2 mm at 0.3 m/s
and 4-5 mm at 0.4 m/s, with jerks of 10-30 mm; beyond ~0.5 m/s they slide off and tip), and
3 m/s is the top of what the straight belt is run at.
"""
from __future__ import annotations

import csv
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from ur5e_controller.tracking.config import heights, load, make_tracker
from ur5e_controller.tracking.prediction import (
    ArcPredictor,
    BeltMotionPredictor,
    ConstantVelocityPredictor,
    TrajectoryAnalogPredictor,
)
from ur5e_controller.tracking.tracker import MotionTracker

from . import scoring
from .detections import DetectorSpec, eval_camera, make_frames
from .sequences import GroundTruth, SequenceSpec, load_or_record, observation_joints

TRACKERS = ("motion", "original")
# visible stretch of belt along the path at the station's observation pose (m; for durations)
FOV_LENGTH = {"straight": 0.346, "arc": 0.30}


@dataclass
class ShapeGrid:
    fps: Sequence[float]
    spacings: Sequence[float]
    ks: Sequence[float]
    max_speed: float


@dataclass
class GridSpec:
    shapes: Dict[str, ShapeGrid] = field(default_factory=lambda: {
        "straight": ShapeGrid((2, 5, 15), (0.05, 0.10, 0.15), (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0), 3.0),
        "arc": ShapeGrid((2, 5), (0.05, 0.10), (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0), 0.30),
    })
    presences: int = 400          # ground-truth presences aimed at per grid point (sets the duration)
    min_duration: float = 4.0
    max_duration: float = 25.0
    detector: DetectorSpec = field(default_factory=DetectorSpec)
    # the same frames without misses and false positives (pixel noise only): the kinematic limit
    clean_detector: Optional[DetectorSpec] = field(default_factory=lambda: DetectorSpec(miss_rate=0.0, fp_rate=0.0))
    max_dist: float = 0.015       # m, motmetrics match distance (3D)
    seed: int = 1
    skip_head: int = 5            # frames processed but not scored at the start (the tracker's bootstrap) ...
    skip_tail: int = 3            # ... and at the end (bottles that entered the view in the last frames)

    def duration(self, shape: str, fps: float, spacing: float) -> float:
        """s of sequence at this FPS: enough for `presences` scored presences, plus the head and tail."""
        d = self.presences * spacing / (fps * FOV_LENGTH[shape])
        return float(min(self.max_duration, max(self.min_duration, d))) + (self.skip_head + self.skip_tail) / fps


QUICK = GridSpec(shapes={
    "straight": ShapeGrid((5,), (0.05, 0.10), (1.0, 3.0), 3.0),
    "arc": ShapeGrid((2,), (0.10,), (1.0, 1.5), 0.30),
}, presences=250, max_duration=15.0)


def lip_plane_world(cfg: Optional[dict] = None) -> float:
    return heights(cfg or load()).lip_plane_z("world")


def _speed_key(v: float) -> float:
    return round(v, 6)


def run_grid(spec: GridSpec, cache_dir: Optional[str], progress: Callable[[str], None] = print,
             cfg: Optional[dict] = None) -> List[dict]:
    """Rows (dicts) of every grid point x tracker (see the module docstring)."""
    cfg = cfg or load()
    camera = eval_camera()
    rows: List[dict] = []
    for shape, sg in spec.shapes.items():
        path = None
        # which sequences are needed, and for how long
        need: Dict[tuple, float] = {}
        points = []
        for s in sg.spacings:
            for fps in sg.fps:
                for k in sg.ks:
                    v = k * fps * s
                    if v > sg.max_speed + 1e-9:
                        for tr in TRACKERS:
                            rows.append({"shape": shape, "fps": fps, "spacing": s, "k": k, "speed": round(v, 6), "tracker": tr,
                                         "detector": "realistic",
                                         "skipped": f"above the {shape} belt's max speed {sg.max_speed} m/s"})
                        continue
                    key = (s, _speed_key(v))
                    need[key] = max(need.get(key, 0.0), spec.duration(shape, fps, s))
                    points.append((s, fps, k, v))
        gts: Dict[tuple, GroundTruth] = {}
        for (s, v), dur in sorted(need.items()):
            seq = SequenceSpec(shape=shape, speed=v, spacing=s, duration=round(dur, 3), seed=spec.seed)
            t0 = time.perf_counter()
            gts[(s, v)] = load_or_record(seq, cache_dir, progress)
            progress(f"{shape} spacing {s:.2f} m, {v:.3f} m/s: {len(gts[(s, v)].times) / seq.record_hz:.1f} s of sim "
                     f"({time.perf_counter() - t0:.1f} s)")
        for s, fps, k, v in points:
            gt = gts[(s, _speed_key(v))]
            if path is None:
                path = scoring.belt_path(gt.spec)
            rows += evaluate_point(gt, shape, fps, s, k, spec, spec.duration(shape, fps, s), cfg, camera, path, progress)
    return rows


def evaluate_point(gt: GroundTruth, shape: str, fps: float, s: float, k: float, spec: GridSpec, dur: float,
                   cfg: dict, camera, path, progress: Callable[[str], None] = print, label: str = "") -> List[dict]:
    """Rows for one grid point: both trackers on both detector variants of the same sequence."""
    plane = heights(cfg).lip_plane_z("world")
    v = gt.spec.speed
    rows = []
    for dname, det in (("realistic", spec.detector), ("clean", spec.clean_detector)):
        if det is None:
            continue
        frames = make_frames(gt, camera, fps, det, duration=dur)
        scored = np.zeros(len(frames), bool)
        scored[spec.skip_head:max(spec.skip_head, len(frames) - spec.skip_tail)] = True
        sframes = [f for f, sc in zip(frames, scored) if sc]
        ceiling = scoring.ceiling_idf1(frames, cfg["tracker"]["motion"].get("min_hits", 2),
                                       cfg["tracker"]["motion"].get("max_coast", 3), scored)
        for tname in TRACKERS:
            tracker = make_tracker(cfg, tname)
            t0 = time.perf_counter()
            res = scoring.run(frames, camera, plane, tracker)
            m = scoring.mot_metrics(sframes, tracker, spec.max_dist)
            row = {"shape": shape, "fps": fps, "spacing": s, "k": k, "speed": round(v, 6), "tracker": tname,
                   "detector": dname, "duration_s": dur, "frames": len(frames), "scored_frames": len(sframes),
                   "ceiling_idf1": ceiling, "ms_per_frame": float(np.median(res.frame_ms)) if len(res.frame_ms) else math.nan,
                   "wall_s": time.perf_counter() - t0, "skipped": ""}
            row.update({"idf1": m["idf1"], "id_switches": m["num_switches"], "mota": m["mota"],
                        "precision": m["precision"], "recall": m["recall"], "false_positives": m["num_false_positives"],
                        "misses": m["num_misses"], "fragmentations": m["num_fragmentations"],
                        "gt_presences": m["gt_presences"], "bottles": m["num_unique_objects"]})
            if isinstance(tracker, MotionTracker):
                be = scoring.belt_errors(res, gt, path, after=sframes[0].stamp if sframes else 0.0)
                rel = be["rel_err"]
                row["belt_speed_err_pct"] = float(np.median(np.abs(rel)) * 100) if len(rel) else math.nan
                row["bootstraps"] = int(tracker.stats.get("bootstraps", 0))
                row["motion_lost"] = int(tracker.stats.get("motion_lost", 0) + tracker.stats.get("motion_stale", 0)
                                         + tracker.stats.get("motion_inconsistent", 0))
            rows.append(row)
            progress(f"  {label}{shape} fps {fps:g} spacing {s:.2f} k {k:g} ({v:.3f} m/s) {tname:8s} {dname:9s}: "
                     f"IDF1 {m['idf1']:.4f} switches {m['num_switches']} MOTA {m['mota']:.4f} (ceiling {ceiling:.4f})")
    return rows


def high_camera_point(cache_dir: Optional[str], height: float = 0.40, fps: float = 5.0, spacing: float = 0.05, k: float = 3.0,
                      spec: Optional[GridSpec] = None, cfg: Optional[dict] = None,
                      progress: Callable[[str], None] = print) -> List[dict]:
    """The headline point with the camera higher above the lips (a wider view: each bottle stays
    in view longer at the same speed). The arm's joints for it come from ur5e_motion's IK."""
    spec = spec or GridSpec()
    cfg = cfg or load()
    joints = observation_joints(height)
    v = k * fps * spacing
    fov = 2.0 * height * math.tan(math.radians(30.0))
    dur = float(min(spec.max_duration, max(spec.min_duration, spec.presences * spacing / (fps * fov)))) \
        + (spec.skip_head + spec.skip_tail) / fps
    seq = SequenceSpec(shape="straight", speed=v, spacing=spacing, duration=round(dur, 3), seed=spec.seed, joints=joints)
    gt = load_or_record(seq, cache_dir, progress)
    rows = evaluate_point(gt, "straight", fps, spacing, k, spec, dur, cfg, eval_camera(), scoring.belt_path(seq), progress,
                          label=f"camera {height:.2f} m above the lips: ")
    for r in rows:
        r["camera_height"] = height
    return rows


def passes(row: dict, idf1: float = 0.99) -> bool:
    return not row.get("skipped") and row.get("idf1", 0.0) >= idf1 and row.get("id_switches", 1) == 0


def boundaries(rows: List[dict], idf1: float = 0.99) -> Dict[str, Dict]:
    """shape -> fps -> spacing -> tracker ("motion", "original"; "_clean" appended for the frames
    without misses and false positives) -> {k, speed, all_passed, none_passed}: the highest speed
    up to which every grid speed passes (IDF1 >= idf1 and no ID switch)."""
    out: Dict[str, Dict] = {}
    groups: Dict[tuple, List[dict]] = {}
    for r in rows:
        if r.get("skipped"):
            continue
        name = r["tracker"] + ("" if r.get("detector", "realistic") == "realistic" else "_" + r["detector"])
        groups.setdefault((r["shape"], r["fps"], r["spacing"], name), []).append(r)
    for (shape, fps, s, tr), rs in groups.items():
        rs = sorted(rs, key=lambda r: r["k"])
        best = None
        for r in rs:
            if not passes(r, idf1):
                break
            best = r
        out.setdefault(shape, {}).setdefault(str(fps), {}).setdefault(str(s), {})[tr] = {
            "k": best["k"] if best else 0.0, "speed": best["speed"] if best else 0.0,
            "all_passed": best is rs[-1], "none_passed": best is None, "max_k_tested": rs[-1]["k"]}
    return out


def write_rows(rows: List[dict], out_dir: str, name: str = "grid") -> None:
    os.makedirs(out_dir, exist_ok=True)
    keys: List[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(os.path.join(out_dir, f"{name}.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    with open(os.path.join(out_dir, f"{name}.json"), "w") as f:
        json.dump(rows, f, indent=1, default=float)


# ---------------------------------------------------------------------------- prediction

HORIZONS = (0.25, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0)


def prediction_eval(shape: str, cache_dir: Optional[str], duration: float = 30.0, speed: float = 0.10, spacing: float = 0.10,
                    fps: float = 15.0, horizons: Sequence[float] = HORIZONS, detector: Optional[DetectorSpec] = None,
                    cfg: Optional[dict] = None, progress: Callable[[str], None] = print, seed: int = 1) -> dict:
    """Run the motion tracker on one sequence and every predictor at every frame for every
    confirmed track measured in it; prediction errors vs horizon and belt speed errors."""
    cfg = cfg or load()
    plane = heights(cfg).lip_plane_z("world")
    camera = eval_camera()
    seq = SequenceSpec(shape=shape, speed=speed, spacing=spacing, duration=duration, remove_s=0.7, seed=seed)
    t0 = time.perf_counter()
    gt = load_or_record(seq, cache_dir, progress)
    progress(f"{shape} prediction sequence: {duration:.0f} s of sim at {speed} m/s ({time.perf_counter() - t0:.1f} s)")
    frames = make_frames(gt, camera, fps, detector or DetectorSpec(seed=seed))
    tracker = make_tracker(cfg, "motion")
    pcfg = cfg.get("prediction", {})
    predictors = [ConstantVelocityPredictor(**pcfg.get("constant_velocity", {})),
                  TrajectoryAnalogPredictor(**pcfg.get("trajectory_analog", {})),
                  ArcPredictor(**pcfg.get("arc", {})), BeltMotionPredictor(**pcfg.get("belt_motion", {}))]
    res = scoring.run(frames, camera, plane, tracker, predictors, horizons)
    errs = scoring.prediction_errors(res, gt)
    path = scoring.belt_path(seq)
    be = scoring.belt_errors(res, gt, path, after=frames[0].stamp + 1.0)
    mot = scoring.mot_metrics(frames, tracker)
    table = {}
    for (method, h), d in sorted(errs.items()):
        e = d["err3d"]
        table.setdefault(method, {})[str(h)] = {
            "n": int(len(e)), "p50_mm": float(np.median(e) * 1e3) if len(e) else math.nan,
            "p95_mm": float(np.percentile(e, 95) * 1e3) if len(e) else math.nan,
            "xy_p50_mm": float(np.median(d["errxy"]) * 1e3) if len(e) else math.nan,
            "xy_p95_mm": float(np.percentile(d["errxy"], 95) * 1e3) if len(e) else math.nan,
            "failed": d["n_failed"], "no_truth": d["n_no_truth"],
            "fallbacks": int(sum(c for s, c in d["statuses"].items() if s != "ok")),
        }
    rel = be["rel_err"]
    return {
        "shape": shape, "speed": speed, "spacing": spacing, "fps": fps, "duration": duration,
        "errors": table, "mot": mot,
        "belt_speed_err_pct_p50": float(np.median(np.abs(rel)) * 100) if len(rel) else math.nan,
        "belt_speed_err_pct_p95": float(np.percentile(np.abs(rel), 95) * 100) if len(rel) else math.nan,
        "belt_speed_bias_pct": float(np.mean(rel) * 100) if len(rel) else math.nan,
        "belt_speed_std_pct": float(np.median(be["rel_std"]) * 100) if len(rel) else math.nan,
        "belt_invalid_frames": be["n_invalid"],
        "belt_series": {"t": be["stamps"].tolist(), "rel_err": rel.tolist(), "rel_std": be["rel_std"].tolist()},
        "lip_plane_bias_mm": float((np.mean(gt.lip[:, 2]) - plane) * 1e3),
    }


def spec_dict(spec: GridSpec) -> dict:
    return asdict(spec)
