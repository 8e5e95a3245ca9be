"""The bottle model and the spawn planner (seeded, spacing, jitter, colours)."""
import os

import numpy as np
import pybullet as pb
import pytest

from conftest import find_package
from conveyor_belt_description.path import BeltPath
from model_spawner.bottle import BottleSpec, bottle_urdf, cylinder_obj
from model_spawner.spawner import NAMED_COLORS, SpawnConfig, SpawnPlanner, TruthGate, parse_color
from ur5e_motion.pybullet_model import LoadedBody, ModelError

PATH = BeltPath("straight", 2.0, 0.3, 0.6, np.array([0.0, 0.5, 0.75]))


def test_bottle_urdf_has_the_lip_frame_at_the_top():
    spec = BottleSpec(lip_radius=0.011, body_height=0.12)
    cid = pb.connect(pb.DIRECT)
    try:
        b = LoadedBody(cid, bottle_urdf(spec), fixed_base=True, find_package=find_package)
        lip = b.link_pose(b.link("lip_top"))[0]
        assert lip[2] == pytest.approx(spec.height)
        assert spec.lip_diameter == pytest.approx(0.022)
        assert spec.height == pytest.approx(0.12 + 0.015 + 0.03 + 0.005)
    finally:
        pb.disconnect(cid)


def _ray_down(cid, x, y):
    hit = pb.rayTest((x, y, 1.0), (x, y, -1.0), physicsClientId=cid)[0]
    return hit[3][2] if hit[0] >= 0 else None


def test_the_shoulder_is_a_dome_from_the_body_to_the_neck():
    """Collision geometry seen from above: the lip's flat top, then a dome (a sphere of the body's
    radius that meets the neck at shoulder height) falling outward to the body's top at about its
    full width; the flat-topped cylinder shoulder before was one height everywhere."""
    spec = BottleSpec()
    cid = pb.connect(pb.DIRECT)
    try:
        LoadedBody(cid, bottle_urdf(spec), fixed_base=True, find_package=find_package)
        top_of = lambda r: _ray_down(cid, r, 0.0)  # noqa: E731
        assert top_of(0.0) == pytest.approx(spec.height, abs=0.0012)  # Bullet keeps a 1 mm margin
        assert top_of(0.9 * spec.lip_radius) == pytest.approx(top_of(0.0), abs=1e-4)
        br, nr = spec.body_radius, spec.neck_radius
        centre = spec.body_height + spec.shoulder_height - np.sqrt(br ** 2 - nr ** 2)
        rs = np.linspace(spec.lip_radius + 0.002, br - 0.0015, 6)
        z = [top_of(r) for r in rs]
        dome = centre + np.sqrt(br ** 2 - rs ** 2)  # the sphere that meets the neck at shoulder height
        # (Bullet pads collision shapes by a 1 mm margin, along the normal: up to 2 mm in height here)
        assert np.allclose(z, dome, atol=0.002), f"shoulder heights {z}, a dome gives {dome}"
        assert all(a > b + 1e-4 for a, b in zip(z, z[1:])), f"the shoulder does not fall outward: {z}"
        assert spec.body_height <= z[-1] < spec.body_height + 0.006  # reaches the body's edge
    finally:
        pb.disconnect(cid)


def test_the_bottle_is_drawn_with_flat_capped_meshes():
    """Every cylinder of the bottle is drawn with the flat-capped mesh (PyBullet's cylinder
    primitive shades its caps as if domed), scaled to the part's size; the collision shapes stay
    exact primitives, and the mesh needs a package resolver."""
    urdf = bottle_urdf(BottleSpec())
    assert urdf.count("package://model_spawner/meshes/cylinder.obj") == 3
    assert urdf.count("<cylinder") == 3 and urdf.count("<sphere") == 2
    cid = pb.connect(pb.DIRECT)
    try:
        with pytest.raises(ModelError):
            LoadedBody(cid, urdf, fixed_base=True)
    finally:
        pb.disconnect(cid)
    with open(os.path.join(find_package("model_spawner"), "meshes", "cylinder.obj")) as f:
        text = f.read()
    assert text == cylinder_obj(), "meshes/cylinder.obj is not what cylinder_obj() makes: regenerate it"
    lines = text.splitlines()
    v = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("v ")])
    vn = np.array([[float(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("vn ")])
    assert np.allclose(np.hypot(v[:, 0], v[:, 1])[np.abs(v[:, 2]) < 0.6].max(), 1.0)
    assert set(np.round(v[:, 2], 6)) == {-0.5, 0.5}
    caps = [ln for ln in lines if ln.startswith("f ")]
    up = next(i for i, n in enumerate(vn, 1) if np.allclose(n, (0, 0, 1)))
    cap_faces = [f for f in caps if all(t.endswith(f"//{up}") for t in f.split()[1:])]
    assert cap_faces and all(abs(v[int(t.split("//")[0]) - 1][2] - 0.5) < 1e-9 for f in cap_faces for t in f.split()[1:])


def test_the_cylinder_mesh_is_closed_and_faces_outward():
    """Every edge of the mesh is shared by exactly two triangles, in opposite directions (a closed,
    consistently wound surface), and each triangle's winding agrees with its normals."""
    text = cylinder_obj(12)
    v = np.array([[float(x) for x in ln.split()[1:]] for ln in text.splitlines() if ln.startswith("v ")])
    vn = np.array([[float(x) for x in ln.split()[1:]] for ln in text.splitlines() if ln.startswith("vn ")])
    faces = [[tuple(int(i) - 1 for i in t.split("//")) for t in ln.split()[1:]]
             for ln in text.splitlines() if ln.startswith("f ")]
    edges = {}
    for f in faces:
        p = v[[a for a, _ in f]]
        area_normal = np.cross(p[1] - p[0], p[2] - p[0])
        assert np.dot(area_normal, vn[[b for _, b in f]].mean(axis=0)) > 0, f"triangle {f} faces inward"
        for k in range(3):
            a, b = tuple(np.round(v[f[k][0]], 6)), tuple(np.round(v[f[(k + 1) % 3][0]], 6))
            edges[(a, b)] = edges.get((a, b), 0) + 1
    assert all(c == 1 and edges.get((b, a)) == 1 for (a, b), c in edges.items())
    with pytest.raises(ValueError):
        cylinder_obj(2)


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


def test_truth_gate_skips_truth_from_before_the_last_spawn_and_stale_or_future_truth():
    g = TruthGate(max_age=5.0)
    assert g.check(10.0, 10.02) == (True, "")
    g.spawned(10.05)
    assert g.check(10.04, 10.06) == (False, "")      # taken before the spawn: no bottle in it yet
    assert g.check(10.05, 10.06) == (False, "")
    assert g.check(10.07, 10.08) == (True, "")
    use, why = g.check(3.0, 10.1)                    # older than max_age
    assert not use and "stamped 3.000 s with the clock at 10.100 s" in why
    use, why = g.check(12.0, 10.1)                   # ahead of the clock
    assert not use and "12.000" in why
    with pytest.raises(ValueError):
        TruthGate(max_age=0.0)


def test_truth_gate_spawns_on_after_a_spawn_stamped_by_a_clock_from_the_future():
    # clock.test: one /clock message 1e6 s ahead; the spawn call returned just then
    g = TruthGate(max_age=5.0)
    g.spawned(20.0 + 1e6)
    use, why = g.check(20.1, 20.12)                  # the simulator's next truth, the clock back
    assert use, "one spawn stamped in the future would stop the bottles for good"
    assert "jumped ahead" in why and g.jumps == 1
    assert g.check(20.2, 20.22) == (True, "")        # and on as normal
    g.spawned(20.25)
    assert g.check(20.22, 20.26) == (False, "")      # a clock 60 s behind does no harm either
    g.spawned(20.3 - 60.0)
    assert g.check(20.3, 20.32) == (True, "")
