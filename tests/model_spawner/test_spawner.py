"""The bottle model and the spawn planner (seeded, spacing, jitter, colours)."""
import numpy as np
import pybullet as pb
import pytest

from model_spawner.bottle import BottleSpec, bottle_urdf
from model_spawner.spawner import NAMED_COLORS, SpawnConfig, SpawnPlanner, parse_color
from ur5e_pybullet.belt import BeltPath
from ur5e_pybullet.world import LoadedBody

PATH = BeltPath("straight", 2.0, 0.3, 0.6, np.array([0.0, 0.5, 0.75]))


def test_bottle_urdf_has_the_lip_frame_at_the_top():
    spec = BottleSpec(lip_radius=0.011, body_height=0.12)
    cid = pb.connect(pb.DIRECT)
    try:
        b = LoadedBody(cid, bottle_urdf(spec), fixed_base=True)
        lip = b.link_pose(b.link("lip_top"))[0]
        assert lip[2] == pytest.approx(spec.height)
        assert spec.lip_diameter == pytest.approx(0.022)
        assert spec.height == pytest.approx(0.12 + 0.015 + 0.03 + 0.005)
    finally:
        pb.disconnect(cid)


def test_default_lip_is_20mm():
    assert BottleSpec().lip_diameter == pytest.approx(0.020)


@pytest.mark.parametrize("bad", [dict(lip_radius=-0.01), dict(neck_radius=0.05), dict(height=0.2)])
def test_bad_bottle_sizes_are_refused(bad):
    with pytest.raises((ValueError, TypeError)):
        BottleSpec.from_dict(bad) if "height" in bad else BottleSpec(**bad)


def test_spawns_keep_the_minimum_spacing_and_jitter():
    cfg = SpawnConfig(spacing=0.08, spacing_jitter=0.04, lateral_jitter=0.03, seed=5)
    pl = SpawnPlanner(cfg, PATH)
    bottles = []
    gaps = []
    for _ in range(200):  # belt moving: advance existing bottles 5 mm per tick
        bottles = [p + np.array([0.005, 0, 0]) for p in bottles]
        s = pl.due(bottles)
        if s is not None:
            p, q, c = pl.make(s)
            if bottles:
                gaps.append(PATH.locate(bottles[-1])[0] - PATH.locate(p)[0])
            bottles.append(p)
            assert abs(PATH.locate(p)[1]) <= 0.03 + 1e-12
    assert len(gaps) > 5
    assert min(gaps) >= 0.08 - 1e-9 and max(gaps) <= 0.12 + 1e-9


def test_the_same_seed_gives_the_same_bottles():
    a = SpawnPlanner(SpawnConfig(seed=3), PATH)
    b = SpawnPlanner(SpawnConfig(seed=3), PATH)
    for _ in range(5):
        pa, qa, ca = a.make()
        pb_, qb, cb = b.make()
        np.testing.assert_allclose(pa, pb_)
        assert ca == cb


def test_colours():
    assert parse_color("red") == NAMED_COLORS["red"]
    assert parse_color([0.1, 0.2, 0.3]) == (0.1, 0.2, 0.3, 1.0)
    with pytest.raises(ValueError):
        parse_color("octarine")
    pl = SpawnPlanner(SpawnConfig(colors=["red", "blue"], seed=1), PATH)
    assert {pl.make()[2] for _ in range(20)} == {NAMED_COLORS["red"], NAMED_COLORS["blue"]}
    with pytest.raises(ValueError):
        SpawnConfig(colors="octarine")


def test_max_bottles():
    pl = SpawnPlanner(SpawnConfig(max_bottles=2), PATH)
    pl.make(), pl.make()
    assert pl.due([]) is None
