"""scripts/bench detection: the lip detector on a held-out rendered set, per backend.

The held-out split (`test` of scripts/make_dataset) has conditions absent from training: bottle
colours from a hue band never trained on, darker and lower lighting, the camera tilted 10 to 15
degrees. It is generated (seeded) if the data set is missing.

  ap50, precision, recall        at IoU 0.5 (precision/recall at the node's score threshold 0.3)
  center_error_px_p50/p95        distance of the detected centre to the true lip centre (px)
  latency_ms_p50/p99             per 640x480 frame, pre-processing and NMS included, 1 thread
Top-level keys are the default backend's (onnx, both stages); every backend's are under
"backends", and "onnx_one_stage" is the first stage alone (refiner none), for comparison.
"by_renderer": the default backend's ap50 and centre errors on the images each renderer drew
(meta's `renderer`: tiny, TinyRenderer; egl, OpenGL through PyBullet's eglRenderer plugin), for a
set made with `scripts/make_dataset --renderer mix` (`--renderer` here makes a missing set so).
"cross_renderer" (with --cross tiny=PT egl=PT): how a model carries over to a camera it never saw;
each PT is a first stage trained on one renderer's half of the mixed set only
(`scripts/train_detector --renderer R`), measured alone (refiner none, torch) on the held-out images
of the other renderer ("tiny_to_egl": trained on TinyRenderer's, tested on EGL's) and, for
comparison, of its own ("same_ap50").
"""
import argparse
import glob
import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def _test_set(root: str, n: int, seed: int, renderer: str = "tiny"):
    from ur5e_controller.detection.labels import read_yolo

    files = sorted(glob.glob(os.path.join(root, "images", "test", "*.jpg")))
    if len(files) < n:
        subprocess.run([sys.executable, os.path.join(HERE, "make_dataset"), "--out", root, "--train", "0", "--val", "0",
                        "--test", str(n), "--seed", str(seed), "--renderer", renderer], check=True,
                       stdout=sys.stderr)  # stdout is the JSON only
        files = sorted(glob.glob(os.path.join(root, "images", "test", "*.jpg")))
    import cv2

    imgs, boxes, centres, ignore, renderers = [], [], [], [], []
    for f in files[:n]:
        name = os.path.splitext(os.path.basename(f))[0]
        bgr = cv2.imread(f)
        imgs.append(np.ascontiguousarray(bgr[..., ::-1]))
        h, w = bgr.shape[:2]
        boxes.append(read_yolo(os.path.join(root, "labels", "test", name + ".txt"), w, h))
        with open(os.path.join(root, "meta", "test", name + ".json")) as fh:
            m = json.load(fh)
        centres.append(np.array([[c["u"], c["v"]] for c in m["centres"]], float).reshape(-1, 2))
        ignore.append(np.array(m.get("ignore", []), float).reshape(-1, 4))
        renderers.append(m.get("renderer", "tiny"))  # sets from before the EGL renderer: TinyRenderer's
    return imgs, boxes, centres, ignore, renderers


def _for_backend(path, backend: str):
    """A weights file for the backend: the .onnx given, or for torch the .pt beside it."""
    if path is None or path in ("default", "none") or backend != "torch":
        return path
    return os.path.splitext(path)[0] + ".pt"


def on_renderer(r: str, dets, boxes, centres, ignore, renderers):
    """(metrics, images) of detections on the images renderer r drew."""
    from ur5e_station_tools.detector.metrics import evaluate

    idx = [i for i, x in enumerate(renderers) if x == r]
    if not idx:
        raise SystemExit(f"bench detection: the test set has no {r} images (make it with --renderer mix)")
    return evaluate([dets[i] for i in idx], [boxes[i] for i in idx], [centres[i] for i in idx],
                    score_threshold=0.3, ignore=[ignore[i] for i in idx]), len(idx)


def run_backend(name: str, imgs, boxes, centres, ignore, threads: int = 1, refiner: str = "default",
                renderers=None, weights=None) -> dict:
    from ur5e_station_tools.detector.metrics import evaluate
    from ur5e_station_tools.detector.torch_backend import make_detector  # onnx (the runtime's) and torch

    det = make_detector(name, _for_backend(weights, name), threads=threads, score_threshold=0.05,
                        refiner=_for_backend(refiner, name))  # all scores, for the AP
    for img in imgs[:5]:  # warm-up
        det.detect(img)
    dets, lat = [], []
    for img in imgs:
        dets.append(det.detect(img))
        lat.append(det.last_latency)
    m = evaluate(dets, boxes, centres, score_threshold=0.3, ignore=ignore)
    m["latency_ms_p50"] = 1000 * float(np.percentile(lat, 50))
    m["latency_ms_p99"] = 1000 * float(np.percentile(lat, 99))
    out = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in m.items()}
    if renderers is not None:
        out["by_renderer"] = {}
        for r in sorted(set(renderers)):
            mr, n = on_renderer(r, dets, boxes, centres, ignore, renderers)
            out["by_renderer"][r] = {k: round(float(mr[k]), 4) for k in ("ap50", "center_error_px_p50",
                                                                          "center_error_px_p95")}
            out["by_renderer"][r]["images"] = n
    return out


def cross_renderer(pairs, imgs, boxes, centres, ignore, renderers) -> dict:
    """{"<trained>_to_<tested>": ap50 and centre errors on the other renderer's images, same_ap50 on
    its own} for each "renderer=weights.pt" of pairs (first stages, refiner none)."""
    from ur5e_station_tools.detector.torch_backend import make_detector

    out = {}
    for pair in pairs:
        trained, _, pt = pair.partition("=")
        if trained not in ("tiny", "egl") or not pt:
            raise SystemExit(f"bench detection: --cross takes renderer=weights.pt (tiny or egl), not {pair!r}")
        if not os.path.exists(pt):
            raise SystemExit(f"bench detection: no weights at {pt} (scripts/train_detector --renderer {trained})")
        det = make_detector("torch", pt, threads=1, score_threshold=0.05, refiner="none")
        dets = [det.detect(img) for img in imgs]
        other = "egl" if trained == "tiny" else "tiny"
        m, n = on_renderer(other, dets, boxes, centres, ignore, renderers)
        same, _ = on_renderer(trained, dets, boxes, centres, ignore, renderers)
        out[f"{trained}_to_{other}"] = {"ap50": round(float(m["ap50"]), 4),
                                        "center_error_px_p50": round(float(m["center_error_px_p50"]), 4),
                                        "images": n, "same_ap50": round(float(same["ap50"]), 4),
                                        "weights": os.path.relpath(pt, ROOT) if pt.startswith(ROOT) else pt}
    return out


def main(argv):
    ap = argparse.ArgumentParser(prog="bench detection", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(ROOT, "datasets", "lips"))
    ap.add_argument("--images", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--backends", nargs="+", default=["onnx", "torch"])
    ap.add_argument("--renderer", choices=("tiny", "egl", "mix"), default="tiny",
                    help="what draws a test set that has to be made (scripts/make_dataset --renderer)")
    ap.add_argument("--weights", help="stage-1 weights to measure instead of the shipped ones (.onnx; the torch "
                    "backend takes the .pt beside it), e.g. scripts/train_detector's OUT/best.onnx")
    ap.add_argument("--refiner-weights", help="the refiner's instead of the shipped one (.onnx, .pt beside it), "
                    "e.g. OUT/refiner_last.onnx")
    ap.add_argument("--cross", nargs="+", default=[], metavar="RENDERER=PT",
                    help="first stages trained on one renderer only (tiny=PT egl=PT): each tested on the other's images")
    ap.add_argument("--save-as", default="detection",
                    help="results/<this>.json (detection: the README's rows; detection_renderers: the mixed set's)")
    a = ap.parse_args(argv)
    sys.path.insert(0, HERE)
    from stationlib import progress

    imgs, boxes, centres, ignore, renderers = _test_set(a.data, a.images, a.seed, a.renderer)
    progress(f"bench detection: {len(imgs)} held-out images, {sum(len(b) for b in boxes)} lips")
    out = {"backends": {}}
    backends = list(a.backends)
    try:
        import ultralytics  # noqa: F401  (optional)
    except ImportError:
        progress("  (ultralytics not installed: no YOLOv8 backend measured)")
    for w in (a.weights, a.refiner_weights):
        if w is not None and not os.path.exists(w):
            raise SystemExit(f"bench detection: no weights at {w}")
    ref = a.refiner_weights or "default"
    runs = [(b, b, ref) for b in backends]
    if "onnx" in backends:
        runs.append(("onnx_one_stage", "onnx", "none"))
    for key, b, refiner in runs:
        r = run_backend(b, imgs, boxes, centres, ignore, refiner=refiner, weights=a.weights,
                        renderers=renderers if key == "onnx" or (key == b and "onnx" not in backends) else None)
        progress(f"  {key}: {json.dumps(r)}")
        out["backends"][key] = r
    main_b = "onnx" if "onnx" in out["backends"] else backends[0]  # both stages
    out.update(out["backends"][main_b])
    out["default_backend"] = main_b
    if a.cross:
        out["cross_renderer"] = cross_renderer(a.cross, imgs, boxes, centres, ignore, renderers)
        progress(f"  cross_renderer: {json.dumps(out['cross_renderer'])}")
    out["threads"] = 1
    out["images"] = len(imgs)
    out["_save_name"] = a.save_as
    out["weights"] = {"detector": a.weights or "shipped", "refiner": a.refiner_weights or "shipped"}
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
