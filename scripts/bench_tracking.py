"""scripts/bench tracking: 3D reconstruction, tracking, belt velocity and prediction, measured on
sequences from the simulator core (ground truth only to make and score them).

  idf1, id_switches, mota      the motion tracker at belt speed 3 x FPS x spacing (3x the
                               original's limit, its eq. 4.3) on the straight belt: FPS 5,
                               spacing 0.05 m (0.75 m/s), the station's observation pose (camera
                               0.30 m above the lips); idf1_ceiling: what any tracker with its
                               confirmation/coasting rules can reach given visibility + misses;
                               _clean: detections without misses/false positives;
                               _camera_0.40m: the same with the camera 0.40 m above the lips
  baseline_idf1, baseline_id_switches   the original's tracker, same frames
  pred_err_mm_p50, pred_err_mm_p95      constant-velocity prediction (fused with the virtual
                               encoder), 2 s horizon, 0.10 m/s, straight belt, 3D error
  arc_pred_err_mm_p50/_p95     circular-arc prediction, 2 s, 0.10 m/s, arc belt of radius 0.6 m
  belt_speed_err_pct           virtual encoder: median |speed error| over the valid estimates
                               (straight, 0.10 m/s); _p95, and arc_belt_speed_err_pct
  per_frame_ms                 reconstruct + track + belt velocity + predict every confirmed
                               track, ~20 bottles in view: median wall time per frame, best of
                               3 passes (per_frame_ms_passes: each pass; per_frame_cpu_ms;
                               load_average_1min: how busy the shared machine was)
  boundaries                   per shape / FPS / spacing / tracker: the highest grid speed up to
                               which IDF1 >= 0.99 and no ID switch (the Figure 4.11 points)

Options: --quick (a reduced grid and shorter sequences, ~1-2 min), --out DIR (plots, grid.csv,
grid.json, prediction.json, summary.json; default reports/tracking), --cache DIR (simulated
sequences, default OUT/cache), --no-cache.
"""
import argparse
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

HEADLINE = {"shape": "straight", "fps": 5, "spacing": 0.05, "k": 3.0}
HIGH_CAMERA = 0.40      # m above the lips (the station's observation pose: 0.30; 0.40 is about the arm's reach)


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def _find(rows, tracker, shape, fps, spacing, k, detector="realistic"):
    for r in rows:
        if (r["shape"] == shape and r["tracker"] == tracker and float(r["fps"]) == float(fps)
                and r.get("detector", "realistic") == detector
                and abs(r["spacing"] - spacing) < 1e-9 and abs(r["k"] - k) < 1e-9 and not r.get("skipped")):
            return r
    return None


def _r(x, n=4):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), n)


def main(argv):
    ap = argparse.ArgumentParser(prog="scripts/bench tracking", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="reduced grid and shorter sequences")
    ap.add_argument("--out", default=os.path.join(ROOT, "reports", "tracking"))
    ap.add_argument("--cache", default=None, help="directory of cached simulated sequences (default OUT/cache)")
    ap.add_argument("--no-cache", action="store_true", help="simulate every sequence afresh")
    ap.add_argument("--pred-seconds", type=float, default=None, help="length of the prediction sequences (s)")
    args = ap.parse_args(argv)

    from ur5e_station_tools.evaluation import grid as G
    from ur5e_station_tools.evaluation import plots
    from ur5e_station_tools.evaluation.timing import per_frame_cost

    t_start = time.perf_counter()
    os.makedirs(args.out, exist_ok=True)
    cache = None if args.no_cache else (args.cache or os.path.join(args.out, "cache"))
    spec = G.QUICK if args.quick else G.GridSpec()
    _log(f"tracking bench: {'quick' if args.quick else 'full'} grid, output {args.out}")
    rows = G.run_grid(spec, cache, _log)
    bounds = G.boundaries(rows)
    high = G.high_camera_point(cache, height=HIGH_CAMERA, spec=spec, progress=_log)
    G.write_rows(rows + high, args.out)

    pred_s = args.pred_seconds or (12.0 if args.quick else 30.0)
    pred = {shape: G.prediction_eval(shape, cache, duration=pred_s, progress=_log) for shape in ("straight", "arc")}
    with open(os.path.join(args.out, "prediction.json"), "w") as f:
        json.dump(pred, f, indent=1, default=float)
    timing = per_frame_cost(seconds=10.0 if args.quick else 20.0)
    figs = plots.all_plots(rows, bounds, pred, args.out, G.FOV_LENGTH)

    m = _find(rows, "motion", **HEADLINE)
    o = _find(rows, "original", **HEADLINE)
    mc = _find(rows, "motion", **HEADLINE, detector="clean")
    hm = _find(high, "motion", **HEADLINE)
    ho = _find(high, "original", **HEADLINE)
    h2 = "2.0"
    st, arc = pred["straight"]["errors"], pred["arc"]["errors"]
    cv, ac = st["constant_velocity"][h2], arc["arc"][h2]
    result = {
        "idf1": _r(m["idf1"]), "id_switches": m["id_switches"], "mota": _r(m["mota"]),
        "idf1_ceiling": _r(m["ceiling_idf1"]),
        "baseline_idf1": _r(o["idf1"]), "baseline_id_switches": o["id_switches"],
        "tracking_run": {**HEADLINE, "speed_mps": m["speed"], "scored_frames": m["scored_frames"],
                         "gt_presences": m["gt_presences"], "bottles": m["bottles"], "camera_above_lips_m": 0.30},
        "idf1_clean": _r(mc["idf1"]) if mc else None, "id_switches_clean": mc["id_switches"] if mc else None,
        "idf1_camera_0.40m": _r(hm["idf1"]), "id_switches_camera_0.40m": hm["id_switches"],
        "idf1_ceiling_camera_0.40m": _r(hm["ceiling_idf1"]), "baseline_idf1_camera_0.40m": _r(ho["idf1"]),
        "pred_err_mm_p50": _r(cv["p50_mm"], 3), "pred_err_mm_p95": _r(cv["p95_mm"], 3),
        "pred_xy_err_mm_p50": _r(cv["xy_p50_mm"], 3), "pred_n": cv["n"],
        "arc_pred_err_mm_p50": _r(ac["p50_mm"], 3), "arc_pred_err_mm_p95": _r(ac["p95_mm"], 3), "arc_pred_n": ac["n"],
        "pred_err_mm_p50_by_method": {k: _r(v[h2]["p50_mm"], 3) for k, v in st.items()},
        "arc_pred_err_mm_p50_by_method": {k: _r(v[h2]["p50_mm"], 3) for k, v in arc.items()},
        "belt_speed_err_pct": _r(pred["straight"]["belt_speed_err_pct_p50"], 3),
        "belt_speed_err_pct_p95": _r(pred["straight"]["belt_speed_err_pct_p95"], 3),
        "arc_belt_speed_err_pct": _r(pred["arc"]["belt_speed_err_pct_p50"], 3),
        "lip_plane_bias_mm": _r(pred["straight"]["lip_plane_bias_mm"], 3),
        "per_frame_ms": _r(timing["per_frame_ms"], 3), "per_frame_ms_p95": _r(timing["per_frame_ms_p95"], 3),
        "per_frame_cpu_ms": _r(timing["per_frame_cpu_ms"], 3), "per_frame_bottles": _r(timing["bottles_in_view"], 1),
        "per_frame_ms_passes": timing["per_frame_ms_passes"],
        "load_average_1min": _r(os.getloadavg()[0], 2),
        "boundaries": bounds,
    }
    result["goals"] = {
        "zero_id_switches_at_3x": result["id_switches"] == 0,
        "idf1_ge_0.99_at_3x": (result["idf1"] or 0) >= 0.99,
        "idf1_ge_0.99_and_0_switches_at_3x_camera_0.40m": (result["idf1_camera_0.40m"] or 0) >= 0.99
        and result["id_switches_camera_0.40m"] == 0,
        "pred_p50_le_3mm": (result["pred_err_mm_p50"] or 1e9) <= 3.0,
        "pred_p95_le_6mm": (result["pred_err_mm_p95"] or 1e9) <= 6.0,
        "arc_pred_p50_le_5mm": (result["arc_pred_err_mm_p50"] or 1e9) <= 5.0,
        "belt_speed_within_1pct": (result["belt_speed_err_pct"] or 1e9) <= 1.0,
        "per_frame_le_2ms": (result["per_frame_ms"] or 1e9) <= 2.0,
    }
    result["grid_points"] = sum(1 for r in rows if not r.get("skipped") and r["tracker"] == "motion"
                                and r.get("detector") == "realistic")
    result["quick"] = bool(args.quick)
    result["outputs"] = [os.path.basename(p) for p in figs] + ["grid.csv", "grid.json", "prediction.json", "summary.json"]
    result["out_dir"] = os.path.relpath(args.out, ROOT) if args.out.startswith(ROOT) else args.out
    result["wall_s"] = round(time.perf_counter() - t_start, 1)
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
