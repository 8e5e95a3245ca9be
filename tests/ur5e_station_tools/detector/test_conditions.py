"""The data set's split conditions: what the held-out split keeps out of training."""
import colorsys
import json
from dataclasses import fields

import numpy as np
import pytest

from conftest import find_package
from ur5e_station_tools.detector.dataset import (
    HELD_OUT_FACTORS,
    HELD_OUT_HUES,
    TEST,
    TRAIN,
    DatasetGenerator,
    _colour,
    held_out_conditions,
    uniform_bands,
)


def _overlap(a, b):
    return any(min(hi1, hi2) > max(lo1, lo2) for lo1, hi1 in a for lo2, hi2 in b)


def test_uniform_bands_stays_in_the_bands_and_covers_each_by_its_length():
    rng = np.random.default_rng(0)
    x = np.array([uniform_bands(rng, ((5.0, 15.0), (35.0, 90.0))) for _ in range(20000)])
    assert np.all(((x >= 5) & (x <= 15)) | ((x >= 35) & (x <= 90))), "a draw fell outside the bands"
    share = np.mean(x <= 15)
    assert abs(share - 10 / 65) < 0.01, f"the first band got {share:.3f} of the draws, not 10/65"
    assert x.min() < 5.5 and x.max() > 89.5 and np.any((x > 14.5) & (x <= 15)) and np.any((x >= 35) & (x < 35.5))


def test_uniform_bands_takes_one_draw_and_equals_uniform_for_one_band():
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    got = [uniform_bands(a, ((15.0, 35.0),)) for _ in range(100)]
    want = [b.uniform(15.0, 35.0) for _ in range(100)]
    assert got == want, "one band must draw exactly as rng.uniform(lo, hi) (the held-out split is unchanged)"
    a, b = np.random.default_rng(4), np.random.default_rng(4)
    uniform_bands(a, ((0.0, 1.0), (2.0, 3.0), (7.0, 9.0)))
    b.uniform()
    assert a.uniform() == b.uniform(), "uniform_bands must use exactly one draw"


@pytest.mark.parametrize("bands", [(), ((1.0, 1.0),), ((3.0, 2.0),)])
def test_uniform_bands_refuses_empty_or_inverted_bands(bands):
    with pytest.raises(ValueError, match="bands"):
        uniform_bands(np.random.default_rng(0), bands)


def test_held_out_light_and_tilt_are_absent_from_training():
    assert not _overlap(TRAIN.light_elevation_deg, TEST.light_elevation_deg), "held-out light elevations are trained on"
    for name in ("ambient", "tilt_deg"):
        (lo1, hi1), (lo2, hi2) = getattr(TRAIN, name), getattr(TEST, name)
        assert min(hi1, hi2) <= max(lo1, lo2), f"{name}: held-out range {lo2}-{hi2} overlaps training's {lo1}-{hi1}"
    # the diffuse share overlaps a little (0.55-0.60); with the ambient share it is still unseen
    assert TEST.diffuse[1] > TRAIN.diffuse[1] and TEST.ambient[1] <= TRAIN.ambient[0]


def test_held_out_hues_are_never_drawn_for_training():
    rng = np.random.default_rng(1)
    for _ in range(3000):
        r, g, b, _a = _colour(rng, held_out=False)
        h, s, _v = colorsys.rgb_to_hsv(r, g, b)
        assert s < 0.16 or not HELD_OUT_HUES[0] + 1e-6 < h < HELD_OUT_HUES[1] - 1e-6, f"training drew held-out hue {h}"


@pytest.mark.parametrize("factor", sorted(HELD_OUT_FACTORS))
def test_held_out_conditions_put_back_only_the_named_factor(factor):
    cond = held_out_conditions([factor])
    for f in fields(TEST):
        want = getattr(TRAIN if f.name in HELD_OUT_FACTORS[factor] else TEST, f.name)
        assert getattr(cond, f.name) == want, f"{factor}: {f.name} is {getattr(cond, f.name)!r}, not {want!r}"
    assert held_out_conditions() == TEST


def test_held_out_conditions_refuses_unknown_factors():
    with pytest.raises(ValueError, match="unknown held-out factors.*known"):
        held_out_conditions(["elevation", "shadows"])


def _elevation(meta):
    x, y, z = meta["lighting"]["direction"]
    return np.degrees(np.arcsin(z / np.linalg.norm([x, y, z])))


def test_the_test_split_is_drawn_with_the_conditions_given(tmp_path, station_urdf):
    els = {}
    for name, cond in (("held_out", None), ("elevation", held_out_conditions(["elevation"]))):
        gen = DatasetGenerator(station_urdf, find_package, width=160, height=120, seed=2, workdir=str(tmp_path / "tex"))
        try:
            gen.write(str(tmp_path / name), {"test": 4}, test=cond)
        finally:
            gen.close()
        metas = [json.load(open(p)) for p in sorted((tmp_path / name / "meta" / "test").glob("*.json"))]
        els[name] = [_elevation(m) for m in metas]
        amb = [m["lighting"]["ambient"] for m in metas]
        assert all(TEST.ambient[0] <= a <= TEST.ambient[1] for a in amb), f"{name}: the ambient share must stay held out: {amb}"
    assert all(15.0 <= e <= 35.0 for e in els["held_out"]), els
    assert all(e <= 15.0 or e >= 35.0 for e in els["elevation"]), els


def test_a_mixed_set_alternates_the_renderers_on_the_same_labels(tmp_path, station_urdf):
    """--renderer mix: every other image drawn by EGL; an EGL image of a scene labels its lips
    where TinyRenderer's image of the same scene (same seed) does, and looks different."""
    from ur5e_pybullet.camera import egl_probe

    if egl_probe():
        pytest.skip(f"EGL does not draw here: {egl_probe()}")
    tiny = DatasetGenerator(station_urdf, find_package, width=160, height=120, seed=5, workdir=str(tmp_path / "t"))
    egl = DatasetGenerator(station_urdf, find_package, width=160, height=120, seed=5, workdir=str(tmp_path / "e"),
                           renderer="egl")
    try:
        assert (tiny.renderer, egl.renderer) == ("tiny", "egl")
        a, la, ma = tiny.sample(TRAIN)
        b, lb, mb = egl.sample(TRAIN)
        assert (ma["renderer"], mb["renderer"]) == ("tiny", "egl")
        assert [x.center for x in la] == [x.center for x in lb], "the same seed draws the same scene"
        assert np.abs(a.astype(float) - b.astype(float)).mean() > 1.0, "two renderers, two looks"
        tiny.write(str(tmp_path / "mix"), {"train": 4}, mix_with=egl)
    finally:
        tiny.close()
        egl.close()
    metas = [json.load(open(p)) for p in sorted((tmp_path / "mix" / "meta" / "train").glob("*.json"))]
    assert [m["renderer"] for m in metas] == ["tiny", "egl", "tiny", "egl"]
