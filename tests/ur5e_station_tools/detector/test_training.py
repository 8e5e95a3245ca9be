"""The real data generator and training code on a tiny set: labels written, loss falls."""
import json
import os

import numpy as np

from conftest import find_package
from ur5e_station_tools.detector.dataset import TRAIN, DatasetGenerator
from ur5e_station_tools.detector.train import RefinerConfig, TrainConfig, load_refiner, load_split, train, train_refiner


def test_generate_a_tiny_set_and_train_a_few_steps(tmp_path, station_urdf):
    gen = DatasetGenerator(station_urdf, find_package, width=320, height=240, seed=5, workdir=str(tmp_path / "tex"))
    try:
        summary = gen.write(str(tmp_path / "set"), {"train": 10, "val": 3})
        img, labels, meta = gen.sample(TRAIN)
    finally:
        gen.close()
    assert img.shape == (240, 320, 3)
    assert summary["train"]["lips"] >= 8, summary
    root = str(tmp_path / "set")
    assert os.path.exists(os.path.join(root, "data.yaml"))
    imgs, boxes, centres, size, names, _ = load_split(root, "train")
    assert size == (320, 240) and imgs.shape == (10, 120, 160, 3)
    with open(os.path.join(root, "meta", "train", names[0] + ".json")) as f:
        assert len(json.load(f)["centres"]) == len(boxes[0])
    hist_dir = str(tmp_path / "run")
    train(root, hist_dir, TrainConfig(epochs=12, batch=5, lr=5e-3, seed=1, threads=2), log=lambda *_: None, progress=False)
    with open(os.path.join(hist_dir, "history.json")) as f:
        losses = [h["loss"] for h in json.load(f)]
    assert np.mean(losses[-2:]) < 0.7 * losses[0], f"loss did not fall: {losses}"
    assert os.path.exists(os.path.join(hist_dir, "best.pt"))

    # the second stage on the same tiny set, learning from this stage 1's proposals
    train_refiner(root, hist_dir, os.path.join(hist_dir, "best.pt"),
                  RefinerConfig(epochs=10, batch=64, lr=3e-3, seed=1, threads=2), log=lambda *_: None, progress=False)
    with open(os.path.join(hist_dir, "refiner_history.json")) as f:
        hist = json.load(f)
    losses = [h["loss"] for h in hist]
    assert np.mean(losses[-2:]) < 0.7 * losses[0], f"the refiner's loss did not fall: {losses}"
    assert all(h["lips"] > 0 and h["crops"] > h["lips"] for h in hist)
    model, state = load_refiner(os.path.join(hist_dir, "refiner_last.pt"))
    assert state["detector"] == "best.pt"


def test_load_split_takes_one_renderers_half_of_a_mixed_set(tmp_path):
    import cv2
    import pytest

    root = tmp_path / "mix"
    for d in ("images", "labels", "meta"):
        (root / d / "train").mkdir(parents=True)
    for i, r in enumerate(["tiny", "egl", "tiny", "egl", None]):  # None: a set from before the renderers
        name = f"train_{i:05d}"
        cv2.imwrite(str(root / "images" / "train" / f"{name}.jpg"), np.full((48, 64, 3), 40 * i, np.uint8))
        (root / "labels" / "train" / f"{name}.txt").write_text("0 0.5 0.5 0.1 0.1\n")
        meta = {"centres": [{"u": 31.5, "v": 23.5}]}
        if r:
            meta["renderer"] = r
        (root / "meta" / "train" / f"{name}.json").write_text(json.dumps(meta))
    *_, names, _ = load_split(str(root), "train")
    assert len(names) == 5
    *_, names, _ = load_split(str(root), "train", renderer="egl")
    assert names == ["train_00001", "train_00003"]
    *_, names, _ = load_split(str(root), "train", renderer="tiny")  # meta without one: TinyRenderer's
    assert names == ["train_00000", "train_00002", "train_00004"]
    *_, names, _ = load_split(str(root), "train", max_images=1, renderer="egl")
    assert names == ["train_00001"]
    with pytest.raises(FileNotFoundError, match="drawn by 'egl'"):
        (root / "meta" / "train" / "train_00001.json").write_text(json.dumps({"centres": [], "renderer": "tiny"}))
        (root / "meta" / "train" / "train_00003.json").write_text(json.dumps({"centres": [], "renderer": "tiny"}))
        load_split(str(root), "train", renderer="egl")
