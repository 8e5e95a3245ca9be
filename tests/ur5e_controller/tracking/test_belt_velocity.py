"""The belt's rigid motion, registration of point sets, and the virtual encoder."""
import math

import numpy as np
import pytest

from ur5e_controller.tracking import BeltVelocityEstimator, PlanarMotion, register
from ur5e_controller.tracking.motion import kabsch2d, rot2
from ur5e_station_tools.evaluation.synthetic import Scene


def test_a_twist_integrates_to_the_rigid_transform_it_came_from():
    rng = np.random.default_rng(0)
    A = rng.uniform(-0.3, 0.3, (6, 2))
    for phi, t in [(0.0, [0.2, -0.05]), (-0.3, [0.05, 0.1]), (1e-7, [0.0, 0.01])]:
        R = rot2(phi)
        m = PlanarMotion.from_transform(R, t, 0.25, ref=[0.4, 0.1])
        assert np.abs(m.displace(A, 0.25) - (A @ R.T + t)).max() < 1e-12
        R2, t2 = m.transform(0.25)
        assert np.allclose(R2, R) and np.allclose(t2, t)
        # the same motion seen from another reference point
        m2 = m.rebase([-1.0, 2.0])
        assert np.allclose(m2.displace(A, 0.1), m.displace(A, 0.1))


def test_an_arc_twist_is_a_rotation_about_the_centre():
    c, w = np.array([0.0, -0.1]), -0.5
    ref = np.array([0.0, 0.5])
    m = PlanarMotion(w * np.array([-(ref[1] - c[1]), ref[0] - c[0]]), w, ref)
    # velocity at a point = w J (p - c)
    p = np.array([[0.3, 0.2]])
    assert np.allclose(m.velocity_at(p), w * np.array([[-(p[0, 1] - c[1]), p[0, 0] - c[0]]]))
    q = m.displace(p, 2.0)
    assert np.linalg.norm(q - c) == pytest.approx(np.linalg.norm(p - c))


def test_kabsch_recovers_a_rigid_transform():
    rng = np.random.default_rng(1)
    P = rng.uniform(-1, 1, (10, 2))
    R, t = rot2(0.4), np.array([0.3, -0.2])
    R2, t2 = kabsch2d(P, P @ R.T + t)
    assert np.allclose(R2, R) and np.allclose(t2, t)


def test_registration_finds_a_translation_and_a_rotation_among_outliers():
    rng = np.random.default_rng(2)
    A = np.stack([np.linspace(-0.35, -0.05, 7), 0.5 + rng.uniform(-0.02, 0.02, 7)], axis=1)
    for R, t in [(np.eye(2), np.array([0.15, 0.0])), (rot2(-0.25), np.array([0.2, -0.05]))]:
        B = A @ R.T + t + rng.normal(0, 0.0003, A.shape)
        B = np.concatenate([B[2:], rng.uniform([-0.4, 0.37], [0.0, 0.63], (2, 2))])   # some left, false positives
        hs = register(A, B, tol=0.004)
        assert hs and hs[0].inliers == 5
        assert np.allclose(hs[0].R, R, atol=2e-3) and np.allclose(hs[0].t, t, atol=2e-3)
        assert len(hs) < 2 or hs[1].inliers < hs[0].inliers


def test_an_exactly_regular_row_of_bottles_is_ambiguous():
    A = np.stack([np.linspace(-0.35, -0.05, 7), np.full(7, 0.5)], axis=1)
    B = A + [0.1, 0.0]      # moved by two spacings: looks like one spacing, or none
    hs = register(A, B, tol=0.004)
    assert len(hs) >= 2 and hs[0].inliers - hs[1].inliers <= 1, "shifts by whole spacings fit (nearly) as well"


def feed(est, scene, fps, seconds, noise=0.0003, window=(-0.39, -0.05), seed=0, t0=0.0):
    rng = np.random.default_rng(seed)
    for k in range(int(seconds * fps)):
        t = t0 + k / fps
        ids, P = scene.positions(t)
        sel = (P[:, 0] >= window[0]) & (P[:, 0] <= window[1])
        for i, p in zip(ids[sel], P[sel]):
            q = p.copy()
            q[:2] += rng.normal(0, noise, 2)
            est.add(int(i), t, q)
    return t


def test_straight_belt_speed_within_a_few_tenths_of_a_percent_with_an_honest_uncertainty():
    errs, z = [], []
    for seed in range(6):
        est = BeltVelocityEstimator(window=2.0)
        t = feed(est, Scene(speed=0.1, spacing=0.1, seed=seed), 15, 4.0, seed=seed)
        b = est.estimate(t)
        assert b.valid and b.status == "ok"
        errs.append(b.speed / 0.1 - 1)
        z.append((b.speed - 0.1) / b.speed_std)
        assert np.allclose(b.velocity[:2] / b.speed, [1.0, 0.0], atol=0.01)
        assert abs(b.omega) < 3 * b.omega_std + 1e-3
    assert max(abs(e) for e in errs) < 0.005
    assert max(abs(v) for v in z) < 4.0, f"errors should be within a few of its own sigmas: {z}"


def test_arc_belt_turn_rate_and_speed():
    sc = Scene(speed=0.1, spacing=0.1, shape="arc", radius=0.6, seed=3)
    est = BeltVelocityEstimator(window=2.0)
    t = feed(est, sc, 15, 4.0)
    b = est.estimate(t)
    assert b.omega == pytest.approx(-0.1 / 0.6, rel=0.02)
    r = np.linalg.norm(b.reference[:2] - [0.0, 0.5 - 0.6])
    assert b.speed == pytest.approx(0.1 * r / 0.6, rel=0.01)
    # the motion carries a point along its circle
    p = np.array([[0.0, 0.5, 0.9]])
    assert np.linalg.norm(b.displace(p, 1.0)[0, :2] - [0.0, -0.1]) == pytest.approx(0.6, abs=0.002)


def test_estimate_states_no_data_too_short_stale_and_rejects_a_wrong_track():
    est = BeltVelocityEstimator(window=2.0, stale_after=0.5, min_span=0.2)
    assert not est.estimate(0.0).valid and est.estimate(0.0).status == "no data"
    est.add(1, 0.0, [0.0, 0.5, 0.9])
    est.add(1, 0.1, [0.01, 0.5, 0.9])
    b = est.estimate(0.1)
    assert not b.valid and b.status == "too short" and b.speed == pytest.approx(0.1)
    t = feed(est, Scene(speed=0.1, spacing=0.1, seed=1), 15, 2.0, t0=0.2)
    assert est.estimate(t).valid
    assert est.estimate(t + 0.8).status == "stale"
    # a mis-associated track (jumping a spacing back and forth) does not move the estimate
    est2 = BeltVelocityEstimator(window=2.0)
    t = feed(est2, Scene(speed=0.1, spacing=0.1, seed=1), 15, 2.0)
    good = est2.estimate(t).speed
    for k in range(30):
        est2.add(999, k / 15, [-0.3 + 0.1 * (k % 2), 0.5, 0.9])
    assert est2.estimate(t).speed == pytest.approx(good, rel=0.01)
    est2.forget(999)
    est2.reset()
    assert est2.estimate(t).status == "no data"


def test_a_single_bottle_gives_a_speed_but_no_turn_from_a_short_stretch():
    est = BeltVelocityEstimator(window=2.0)
    for k in range(5):
        est.add(7, k / 15, [k * 0.1 / 15, 0.5, 0.9])
    b = est.estimate()
    assert b.speed == pytest.approx(0.1, rel=1e-6) and b.omega == 0.0 and b.n_tracks == 1
    assert math.isfinite(b.speed_std)
