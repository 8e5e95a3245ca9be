"""Belt path geometry (the same path the xacro macro builds)."""

import numpy as np
import pytest

from conveyor_belt_description.path import BeltPath


def straight():
    return BeltPath("straight", 2.0, 0.3, 0.6, np.array([0.0, 0.5, 0.75]), 0.0)


def arc(yaw=0.0, radius=0.6, length=1.6):
    return BeltPath("arc", length, 0.3, radius, np.array([0.1, 0.5, 0.75]), yaw)


def left_arc(yaw=0.0):
    return arc(yaw, radius=-0.6, length=2.0)


@pytest.mark.parametrize("make", [straight, arc, lambda: arc(0.7), left_arc, lambda: left_arc(-0.9)])
def test_locate_inverts_point(make):
    path = make()
    for s in np.linspace(-0.7, 0.7, 9):
        for lat in (-0.1, 0.0, 0.12):
            p = path.point(s, lat)
            s2, lat2 = path.locate(p)
            assert s2 == pytest.approx(s, abs=1e-9)
            assert lat2 == pytest.approx(lat, abs=1e-9)
            assert p[2] == pytest.approx(0.75)


def test_arc_turns_right_towards_its_centre():
    path = arc()
    t0, t1 = path.tangent(0.0), path.tangent(0.6)
    assert np.cross(t0[:2], t1[:2]) < 0  # clockwise: a right-hand turn
    # centre at conveyor (0, -R): every centre-line point is R from it
    c = np.array([0.1, 0.5 - 0.6])
    for s in np.linspace(-0.8, 0.8, 7):
        assert np.linalg.norm(path.point(s)[:2] - c) == pytest.approx(0.6)


def test_a_negative_radius_turns_left_away_from_its_centre_on_the_left():
    path = left_arc()
    t0, t1 = path.tangent(0.0), path.tangent(0.6)
    assert np.cross(t0[:2], t1[:2]) > 0  # counter-clockwise: a left-hand turn
    c = np.array([0.1, 0.5 + 0.6])  # centre at conveyor (0, -R) = (0, +0.6)
    for s in np.linspace(-1.0, 1.0, 7):
        assert np.linalg.norm(path.point(s)[:2] - c) == pytest.approx(0.6)
    assert path.point(0.0, 0.1)[1] == pytest.approx(0.6)  # lateral > 0 is left, towards the centre
    inner = np.linalg.norm(path.surface_velocity(path.point(0.0, 0.1), 0.1))
    assert inner == pytest.approx(0.1 * 0.5 / 0.6)  # the inner edge is the slower


@pytest.mark.parametrize("make", [straight, arc, lambda: arc(-1.2), left_arc, lambda: left_arc(2.0)])
def test_surface_velocity_on_centre_line_is_the_tangent_times_speed(make):
    path = make()
    for s in (-0.5, 0.0, 0.4):
        v = path.surface_velocity(path.point(s), 0.2)
        np.testing.assert_allclose(v, path.tangent(s) * 0.2, atol=1e-12)


def test_arc_surface_speed_grows_with_radius():
    path = arc()
    inner = np.linalg.norm(path.surface_velocity(path.point(0.0, -0.1), 0.1))
    outer = np.linalg.norm(path.surface_velocity(path.point(0.0, 0.1), 0.1))
    assert inner == pytest.approx(0.1 * 0.5 / 0.6)
    assert outer == pytest.approx(0.1 * 0.7 / 0.6)


def test_footprint():
    path = straight()
    assert path.on_footprint(path.point(0.9, 0.14))
    assert not path.on_footprint(path.point(1.1, 0.0))
    assert not path.on_footprint(path.point(0.0, 0.2))


@pytest.mark.parametrize("args", [("curved", 2.0, 0.3, 0.6), ("straight", -1.0, 0.3, 0.6),
                                  ("arc", 1.0, 0.3, 0.1), ("arc", 5.0, 0.3, 0.6), ("arc", 1.0, 0.3, -0.1),
                                  ("arc", 5.0, 0.3, -0.6)])
def test_bad_paths_are_refused(args):
    with pytest.raises(ValueError):
        BeltPath(*args, np.zeros(3))
