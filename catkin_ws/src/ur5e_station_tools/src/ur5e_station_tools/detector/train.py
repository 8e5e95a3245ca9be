"""Training LipNet on a YOLO-layout data set (ROS-free). CLI: scripts/train_detector.

Images are loaded once into memory at the network's input size. Augmentation: flips, a small
zoom/rotation/shift, channel swaps, hue turns and desaturation, brightness, gamma, contrast and
per-channel gain, Gaussian noise. AdamW with a cosine learning rate; a checkpoint
after every epoch (last.pt) and the best by validation AP50 then centre error (best.pt);
validation metrics printed each epoch. Deterministic for a given seed on one thread.
"""
from __future__ import annotations

import glob
import json
import math
import os
import time
from dataclasses import asdict, dataclass
from typing import Dict, List, Optional, Tuple

import cv2
import numpy as np
import torch

from ur5e_controller.detection.decode import DOWNSCALE, STRIDE, Detections, decode, secondary
from ur5e_controller.detection.labels import read_yolo
from ur5e_controller.detection.refine import MAX_PROPOSALS, PROPOSAL_THRESHOLD, SECOND_LOOK_THRESHOLD

from .metrics import evaluate
from .model import LipNet, encode_targets, loss_fn


@dataclass
class TrainConfig:
    epochs: int = 40
    batch: int = 16
    lr: float = 3e-3
    weight_decay: float = 1e-4
    width: int = 32
    seed: int = 0
    threads: int = 2
    max_images: int = 0          # 0: all
    score_threshold: float = 0.3
    renderer: str = ""           # "": every image; "tiny"/"egl": only those meta's `renderer` names


def image_renderer(root: str, split: str, name: str) -> str:
    """What drew an image of a generated set (meta's `renderer`; "tiny" in sets from before the EGL
    renderer), or "" for an image without meta (a camera's own, hand-labelled)."""
    meta = os.path.join(root, "meta", split, name + ".json")
    if not os.path.exists(meta):
        return ""
    with open(meta) as fh:
        return json.load(fh).get("renderer", "tiny")


def load_split(root: str, split: str, max_images: int = 0, downscale: int = DOWNSCALE, renderer: str = ""):
    """(images (N, h, w, 3) uint8 at input size (the full frame with downscale=1), boxes list
    (full-frame edge coords), centres list (full-frame pixels), full-frame size (W, H), names,
    ignore-box list). renderer "tiny" or "egl": only the images that renderer drew (a mixed set's
    half, for a model trained on one renderer)."""
    files = sorted(glob.glob(os.path.join(root, "images", split, "*.jpg")) +
                   glob.glob(os.path.join(root, "images", split, "*.png")))
    if renderer:
        files = [f for f in files
                 if image_renderer(root, split, os.path.splitext(os.path.basename(f))[0]) == renderer]
        if not files:
            raise FileNotFoundError(f"no images of {os.path.join(root, 'images', split)} drawn by {renderer!r} "
                                    f"(meta/{split}/*.json's renderer)")
    if max_images:
        files = files[:max_images]
    if not files:
        raise FileNotFoundError(f"no images in {os.path.join(root, 'images', split)}")
    imgs, boxes, centres, names, ignores = [], [], [], [], []
    size = None
    for f in files:
        name = os.path.splitext(os.path.basename(f))[0]
        bgr = cv2.imread(f, cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError(f"cannot read {f}")
        H, W = bgr.shape[:2]
        size = size or (W, H)
        if (W, H) != size:
            raise ValueError(f"{f} is {W}x{H}; every image of a set must have one size ({size})")
        rgb = (np.ascontiguousarray(bgr[..., ::-1]) if downscale == 1 else
               cv2.resize(bgr[..., ::-1], (W // downscale, H // downscale), interpolation=cv2.INTER_AREA))
        lab = os.path.join(root, "labels", split, name + ".txt")
        b = read_yolo(lab, W, H) if os.path.exists(lab) else np.zeros((0, 4))
        meta = os.path.join(root, "meta", split, name + ".json")
        ign = np.zeros((0, 4))
        if os.path.exists(meta):  # exact centres from the generator
            with open(meta) as fh:
                m = json.load(fh)
            cs = np.array([[c["u"], c["v"]] for c in m["centres"]], float).reshape(-1, 2)
            ign = np.array(m.get("ignore", []), float).reshape(-1, 4)
            if len(cs) != len(b):
                raise ValueError(f"{meta}: {len(cs)} centres for {len(b)} labels")
        else:  # hand-labelled: the box centre
            cs = np.stack([(b[:, 0] + b[:, 2]) / 2 - 0.5, (b[:, 1] + b[:, 3]) / 2 - 0.5], 1) if len(b) else np.zeros((0, 2))
        ignores.append(ign)
        imgs.append(rgb)
        boxes.append(b)
        centres.append(cs)
        names.append(name)
    return np.stack(imgs), boxes, centres, size, names, ignores


def _to_input(boxes: np.ndarray, centres: np.ndarray):
    return boxes / DOWNSCALE, (centres - 0.5) / DOWNSCALE  # edge coords scale; pixel centres shift


def _affine(rng, h, w):
    """A small random zoom, rotation and shift about the image centre (2x3): the camera a little
    nearer, farther, turned or tilted than in the renders."""
    scale = rng.uniform(0.85, 1.2)
    angle = rng.uniform(-12.0, 12.0)
    M = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), angle, scale)
    M[:, 2] += rng.uniform(-0.06, 0.06, 2) * (w, h)
    return M


def _warp_points(M, pts):
    return pts @ M[:, :2].T + M[:, 2]


def _warp_boxes(M, b):
    """Axis-aligned boxes around the warped corners of boxes (N, 4: x0 y0 x1 y1, edge coords)."""
    if not len(b):
        return b
    corners = np.stack([b[:, [0, 1]], b[:, [2, 1]], b[:, [0, 3]], b[:, [2, 3]]], 1)  # N, 4, 2
    wc = _warp_points(M, corners.reshape(-1, 2)).reshape(-1, 4, 2)
    # a rotated square's bounding box grows; a lip stays round: shrink back towards the centre
    c, half = wc.mean(1), (wc.max(1) - wc.min(1)) / 2
    a = math.atan2(M[1, 0], M[0, 0])
    half = half / (abs(math.cos(a)) + abs(math.sin(a)))
    return np.concatenate([c - half, c + half], 1)


def _augment(rng, img, boxes, centres, ign):
    h, w = img.shape[:2]
    img = img.astype(np.float32)
    boxes, centres, ign = boxes.copy(), centres.copy(), ign.copy()
    if rng.uniform() < 0.5:
        img = img[:, ::-1]
        boxes[:, [0, 2]] = w - boxes[:, [2, 0]]
        ign[:, [0, 2]] = w - ign[:, [2, 0]]
        centres[:, 0] = w - 1 - centres[:, 0]
    if rng.uniform() < 0.5:
        img = img[::-1]
        boxes[:, [1, 3]] = h - boxes[:, [3, 1]]
        ign[:, [1, 3]] = h - ign[:, [3, 1]]
        centres[:, 1] = h - 1 - centres[:, 1]
    if rng.uniform() < 0.5:
        # geometry: centres are pixel coordinates (pixel i at i), boxes edge coordinates
        M = _affine(rng, h, w)
        img = cv2.warpAffine(np.ascontiguousarray(img), M, (w, h), flags=cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT_101)
        # cv2 maps pixel coordinates (pixel i at i): centres as they are; edges e = pixel + 0.5
        Me = M.copy()
        Me[:, 2] += [0.5, 0.5] - M[:, :2] @ [0.5, 0.5]
        centres = _warp_points(M, centres) if len(centres) else centres
        boxes, ign = _warp_boxes(Me, boxes), _warp_boxes(Me, ign)
        inside = ((centres[:, 0] >= 0) & (centres[:, 0] <= w - 1) & (centres[:, 1] >= 0) & (centres[:, 1] <= h - 1)
                  if len(centres) else np.zeros(0, bool))
        # a lip pushed over the border: not a target, and not a false positive either
        ign = np.concatenate([ign, boxes[~inside]]) if len(boxes) else ign
        boxes, centres = boxes[inside], centres[inside]
    # colour: bottles of hues never rendered (channels swapped, hue turned, washed out)
    if rng.uniform() < 0.5:
        img = img[..., rng.permutation(3)]
    if rng.uniform() < 0.3:
        hsv = cv2.cvtColor(np.clip(img, 0, 255).astype(np.uint8), cv2.COLOR_RGB2HSV)
        hsv[..., 0] = (hsv[..., 0].astype(np.int32) + int(rng.integers(0, 180))) % 180
        img = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB).astype(np.float32)
    if rng.uniform() < 0.2:
        grey = img.mean(2, keepdims=True)
        img = grey + (img - grey) * rng.uniform(0.0, 0.6)
    # light: darker and brighter scenes, gamma, contrast, per-channel gain, noise
    gain = rng.uniform(0.55, 1.25) * rng.uniform(0.9, 1.1, 3)
    mean = img.mean()
    img = (img - mean) * rng.uniform(0.7, 1.25) + mean
    img = img * gain + rng.uniform(-15, 15)
    if rng.uniform() < 0.3:
        img = 255.0 * (np.clip(img, 0, 255) / 255.0) ** rng.uniform(0.7, 1.5)
    if rng.uniform() < 0.3:
        img = img + rng.normal(0, rng.uniform(1, 6), img.shape)
    return np.clip(img, 0, 255) / 255.0, boxes, centres, ign


def _batch(rng, imgs, boxes, centres, ignores, idx, augment=True):
    X, HT, RG, MK = [], [], [], []
    for i in idx:
        b, c = _to_input(boxes[i], centres[i])
        ign = ignores[i] / DOWNSCALE
        if augment:
            x, b, c, ign = _augment(rng, imgs[i], b, c, ign)
        else:
            x = imgs[i].astype(np.float32) / 255.0
        h, w = x.shape[:2]
        ht, rg, mk = encode_targets(b, c, (w // STRIDE, h // STRIDE), ign)
        X.append(np.ascontiguousarray(x.transpose(2, 0, 1)))
        HT.append(ht)
        RG.append(rg)
        MK.append(mk)
    t = lambda a: torch.from_numpy(np.stack(a).astype(np.float32))  # noqa: E731
    return t(X), t(HT), t(RG), t(MK)


def _raw_batch(model, imgs: np.ndarray):
    """The network's raw outputs (5, gh, gw), one per input-size image (N, h, w, 3) uint8."""
    model.eval()
    for k in range(0, len(imgs), 32):
        x = torch.from_numpy(np.ascontiguousarray(imgs[k:k + 32].transpose(0, 3, 1, 2)).astype(np.float32) / 255.0)
        with torch.no_grad():  # not across the yield: the caller's grad mode stays its own
            out = model(x).numpy()
        yield from out


def predict_batch(model, imgs: np.ndarray, frame_size, score_threshold=0.05):
    """Detections (full frame) for input-size images (N, h, w, 3) uint8."""
    return [decode(o, score_threshold=score_threshold, image_size=frame_size) for o in _raw_batch(model, imgs)]


def train(root: str, out_dir: str, cfg: TrainConfig, log=print, progress: bool = True) -> Dict[str, float]:
    """Train on <root>/images/train, validate on <root>/images/val each epoch. Returns the best
    validation metrics; writes out_dir/best.pt, last.pt, history.json."""
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    os.makedirs(out_dir, exist_ok=True)
    imgs, boxes, centres, size, _, ignores = load_split(root, "train", cfg.max_images, renderer=cfg.renderer)
    v_imgs, v_boxes, v_centres, _, _, v_ignores = load_split(root, "val", cfg.max_images, renderer=cfg.renderer)
    log(f"train: {len(imgs)} images, {sum(len(b) for b in boxes)} lips; val: {len(v_imgs)} images; "
        f"frame {size[0]}x{size[1]}, input {imgs.shape[2]}x{imgs.shape[1]}")
    model = LipNet(cfg.width)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = math.ceil(len(imgs) / cfg.batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=cfg.epochs * steps_per_epoch,
                                                pct_start=0.1)
    best: Optional[Dict[str, float]] = None
    history: List[dict] = []
    try:
        from tqdm import tqdm
    except ImportError:  # a progress bar is a nicety
        tqdm = None
    for epoch in range(1, cfg.epochs + 1):
        model.train()
        order = rng.permutation(len(imgs))
        it = range(steps_per_epoch)
        bar = tqdm(it, desc=f"epoch {epoch}/{cfg.epochs}", leave=False, disable=not progress) if tqdm else it
        t0, losses = time.time(), []
        for s in bar:
            idx = order[s * cfg.batch:(s + 1) * cfg.batch]
            X, HT, RG, MK = _batch(rng, imgs, boxes, centres, ignores, idx)
            loss, parts = loss_fn(model(X), HT, RG, MK)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            losses.append(float(loss.detach()))
            if tqdm and progress:
                bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
        val = evaluate(predict_batch(model, v_imgs, size), v_boxes, v_centres, cfg.score_threshold, ignore=v_ignores)
        rec = {"epoch": epoch, "loss": float(np.mean(losses)), "seconds": time.time() - t0, **val}
        history.append(rec)
        log(f"epoch {epoch:3d}  loss {rec['loss']:.4f}  val AP50 {val['ap50']:.4f}  P {val['precision']:.4f}  "
            f"R {val['recall']:.4f}  centre err p50 {val['center_error_px_p50']:.3f} px  ({rec['seconds']:.0f} s)")
        state = {"model": model.state_dict(), "width": cfg.width, "config": _plain(asdict(cfg)), "epoch": epoch,
                 "val": _plain(val), "frame_size": _plain(size)}
        torch.save(state, os.path.join(out_dir, "last.pt"))
        key = (val["ap50"], -val["center_error_px_p50"])
        if best is None or key > (best["ap50"], -best["center_error_px_p50"]):
            best = dict(val, epoch=epoch)
            torch.save(state, os.path.join(out_dir, "best.pt"))
        with open(os.path.join(out_dir, "history.json"), "w") as f:
            json.dump(history, f, indent=1)
    return best


def _plain(v):
    """`v` with numpy scalars and arrays as Python numbers and lists: a checkpoint must hold only
    what torch.load(weights_only=True) accepts (tensors, containers, numbers, strings)."""
    return json.loads(json.dumps(v, default=lambda x: x.tolist() if hasattr(x, "tolist") else float(x)))


def load_checkpoint(path: str) -> dict:
    """A checkpoint's dict, loaded with weights_only=True: a .pt file is a pickle, and a path a
    parameter names must not be able to run code (issue 25); one saved before the checkpoints
    held only plain values is refused with what to do."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001  (torch raises UnpicklingError or RuntimeError by version)
        raise ValueError(f"{path}: not loadable as weights only ({type(e).__name__}: {str(e).splitlines()[0]}); "
                         "retrain, or re-save it with plain values") from e


def load_model(path: str) -> Tuple[LipNet, dict]:
    state = load_checkpoint(path)
    model = LipNet(state.get("width", 24))
    model.load_state_dict(state["model"])
    model.eval()
    return model, state


# ------------------------------------------------------------------------ the refiner (stage 2)
@dataclass
class RefinerConfig(TrainConfig):
    """TrainConfig's fields (batch in crops) with the refiner's defaults, and its proposals."""

    epochs: int = 14
    batch: int = 256
    width: int = 12
    proposal_threshold: float = PROPOSAL_THRESHOLD
    max_proposals: int = 24     # proposals per image it is trained on (inference refines refine.MAX_PROPOSALS)


def _small(full_imgs) -> np.ndarray:
    return np.stack([cv2.resize(im, (im.shape[1] // DOWNSCALE, im.shape[0] // DOWNSCALE),
                                interpolation=cv2.INTER_AREA) for im in full_imgs])


def propose(model, full_imgs, threshold: float, frame_size) -> list:
    """Stage-1 detections (full frame) of full-frame RGB images, down to `threshold`."""
    return predict_batch(model, _small(full_imgs), frame_size, score_threshold=threshold)


def propose_with_cells(model, full_imgs, threshold: float, frame_size):
    """propose's detections and each image's secondary cells (model.secondary, down to
    refine.SECOND_LOOK_THRESHOLD), as the detector gives them to the refiner: (peaks, cells)."""
    peaks, cells = [], []
    for o in _raw_batch(model, _small(full_imgs)):
        peaks.append(decode(o, score_threshold=threshold, image_size=frame_size))
        cells.append(secondary(o, SECOND_LOOK_THRESHOLD, image_size=frame_size))
    return peaks, cells


def _top(d: Detections, n: int) -> Detections:
    o = np.argsort(-d.scores)[:n]
    return Detections(d.centres[o], d.boxes[o], d.scores[o])


def refine_all(refiner_model, full_imgs, proposals, cells, cfg: RefinerConfig) -> list:
    from ur5e_controller.detection.refine import Refiner

    from .refine_net import torch_runner

    refiner_model.eval()
    r = Refiner(torch_runner(refiner_model), MAX_PROPOSALS)  # as the detector runs it
    return [r.refine(im, p, 0.05, c) for im, p, c in zip(full_imgs, proposals, cells)]


def train_refiner(root: str, out_dir: str, detector: str, cfg: RefinerConfig, log=print,
                  progress: bool = True) -> Dict[str, float]:
    """Train the refiner on crops of <root>/images/train around lips, stage-1 proposals of the
    `detector` weights and background; validate the two stages together on <root>/images/val
    each epoch. Writes out_dir/refiner_last.pt (after every epoch) and refiner_history.json. The
    last epoch is the one kept: the one-cycle schedule is near its lowest rate there, and the
    validation split, drawn like the training split, has too few lips left to tell epochs apart
    by (in the shipped run, AP50 0.99 from the third epoch on). Returns its validation metrics."""
    from .refine_net import RefineNet, photometric, sample_crops
    from .refine_net import loss_fn as refine_loss

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    os.makedirs(out_dir, exist_ok=True)
    imgs, boxes, centres, size, _, ignores = load_split(root, "train", cfg.max_images, downscale=1)
    v_imgs, v_boxes, v_centres, _, _, v_ignores = load_split(root, "val", cfg.max_images, downscale=1)
    stage1, _ = load_model(detector)
    # the proposals the refiner will see: the best max_proposals (decode gives them best first)
    props = [_top(p, cfg.max_proposals) for p in propose(stage1, imgs, cfg.proposal_threshold, size)]
    v_all, v_cells = propose_with_cells(stage1, v_imgs, cfg.proposal_threshold, size)
    v_props = [_top(p, MAX_PROPOSALS) for p in v_all]
    # stage 1 alone, scored as the bench scores it (down to 0.05; greedy NMS keeps the same boxes)
    v_one = [Detections(p.centres[p.scores >= 0.05], p.boxes[p.scores >= 0.05], p.scores[p.scores >= 0.05]) for p in v_all]
    base = evaluate(v_one, v_boxes, v_centres, cfg.score_threshold, ignore=v_ignores)
    log(f"refiner: train {len(imgs)} images, {sum(len(p) for p in props)} stage-1 proposals; stage 1 alone on val: "
        f"AP50 {base['ap50']:.4f}, centre err p50 {base['center_error_px_p50']:.3f} px")
    model = RefineNet(cfg.width)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    history: List[dict] = []
    sched = None
    try:
        from tqdm import tqdm
    except ImportError:
        tqdm = None
    for epoch in range(1, cfg.epochs + 1):
        t0 = time.time()
        parts = [sample_crops(rng, im, b, c, ig, (p.centres, p.boxes))
                 for im, b, c, ig, p in zip(imgs, boxes, centres, ignores, props)]
        X = np.concatenate([p[0] for p in parts])
        L = np.concatenate([p[1] for p in parts])
        R = np.concatenate([p[2] for p in parts])
        steps = math.ceil(len(X) / cfg.batch)
        if sched is None:  # the sample count varies a little per epoch: sized on the first
            sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=int(cfg.epochs * steps * 1.1),
                                                        pct_start=0.1)
        order = rng.permutation(len(X))
        model.train()
        losses = []
        it = range(steps)
        bar = tqdm(it, desc=f"epoch {epoch}/{cfg.epochs}", leave=False, disable=not progress) if tqdm else it
        for s in bar:
            idx = order[s * cfg.batch:(s + 1) * cfg.batch]
            x = torch.from_numpy(np.ascontiguousarray(photometric(rng, X[idx]).transpose(0, 3, 1, 2)))
            loss, _ = refine_loss(model(x), torch.from_numpy(L[idx]), torch.from_numpy(R[idx]))
            opt.zero_grad()
            loss.backward()
            opt.step()
            if sched.last_epoch + 1 < sched.total_steps:
                sched.step()
            losses.append(float(loss.detach()))
            if tqdm and progress:
                bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
        val = evaluate(refine_all(model, v_imgs, v_props, v_cells, cfg), v_boxes, v_centres, cfg.score_threshold,
                       ignore=v_ignores)
        rec = {"epoch": epoch, "loss": float(np.mean(losses)), "crops": int(len(X)), "lips": int(L.sum()),
               "seconds": time.time() - t0, **val}
        history.append(rec)
        log(f"epoch {epoch:3d}  loss {rec['loss']:.4f}  crops {len(X)}  val AP50 {val['ap50']:.4f}  "
            f"P {val['precision']:.4f}  R {val['recall']:.4f}  centre err p50 {val['center_error_px_p50']:.3f} px  "
            f"({rec['seconds']:.0f} s)")
        state = {"model": model.state_dict(), "width": cfg.width, "config": _plain(asdict(cfg)), "epoch": epoch,
                 "val": _plain(val), "frame_size": _plain(size), "kind": "refiner", "detector": os.path.basename(detector),
                 "stage1_val": _plain(base)}
        torch.save(state, os.path.join(out_dir, "refiner_last.pt"))
        with open(os.path.join(out_dir, "refiner_history.json"), "w") as f:
            json.dump(history, f, indent=1)
    return dict(val, epoch=cfg.epochs)


def load_refiner(path: str):
    from .refine_net import RefineNet

    state = load_checkpoint(path)
    if state.get("kind") != "refiner":
        raise ValueError(f"{path} holds no refiner weights")
    model = RefineNet(state.get("width", 12))
    model.load_state_dict(state["model"])
    model.eval()
    return model, state
