"""Per-frame cost of the controller-side pipeline: reconstruct + track + belt velocity + predict
every confirmed track, with ~20 bottles in view (a synthetic straight belt seen from a camera
high enough for 20 bottles at 50 mm spacing; pixels through the evaluation's distorted lens)."""
from __future__ import annotations

import math
import time

import numpy as np

from ur5e_controller.tracking.prediction import PREDICTORS
from ur5e_controller.tracking.tracker import MotionTracker

from .detections import eval_camera
from .synthetic import Scene, look_down_pose, pixel_frames


def per_frame_cost(n_bottles: int = 20, spacing: float = 0.05, speed: float = 0.10, fps: float = 15.0,
                   seconds: float = 20.0, method: str = "constant_velocity", horizon: float = 2.0, seed: int = 3,
                   skip: int = 15, repeats: int = 3) -> dict:
    """Median per-frame cost of each of `repeats` identical passes; the best pass is reported (the
    machines are shared: other work only ever adds time), with every pass's median alongside."""
    runs = [_one_pass(n_bottles, spacing, speed, fps, seconds, method, horizon, seed, skip) for _ in range(max(1, repeats))]
    best = min(runs, key=lambda r: r["per_frame_ms"])
    best["per_frame_ms_passes"] = [round(r["per_frame_ms"], 4) for r in runs]
    return best


def _one_pass(n_bottles, spacing, speed, fps, seconds, method, horizon, seed, skip) -> dict:
    camera = eval_camera()
    height = n_bottles * spacing / (2.0 * math.tan(math.radians(30.0)))   # lip plane to camera
    z = 0.90
    T = look_down_pose(-0.2, 0.5, z + height)
    frames = pixel_frames(Scene(speed=speed, spacing=spacing, seed=seed, z=z), camera, T, fps, seconds,
                          noise_px=0.4, miss=0.03, fp_rate=0.05, seed=seed)
    tracker = MotionTracker()
    predictor = PREDICTORS[method]()
    view = camera.view_checker(T)
    wall, cpu, n_pred = [], [], []
    for t, px, _lab, _nv in frames:
        w0, c0 = time.perf_counter(), time.thread_time()
        rec = camera.reconstruct(px, T, z)
        tracks = tracker.update(t, rec.valid_points(), view)
        belt = tracker.belt_velocity(t)
        predictor.update(tracks, belt, t)
        live = [tr for tr in tracks if tr.confirmed and tr.last_seen == t]
        predictor.predict_many(live, horizon=horizon)
        k = len(live)
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
        n_pred.append(k)
    wall = np.array(wall[skip:]) * 1e3
    cpu = np.array(cpu[skip:]) * 1e3
    return {"per_frame_ms": float(np.median(wall)), "per_frame_ms_p95": float(np.percentile(wall, 95)),
            "per_frame_cpu_ms": float(np.median(cpu)), "bottles_in_view": float(np.mean([f[3] for f in frames])),
            "predictions_per_frame": float(np.mean(n_pred[skip:])), "frames": len(wall), "method": method}
