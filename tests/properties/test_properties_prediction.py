"""Property tests of the predictors (constant velocity, trajectory analog, arc, belt motion).

For exactly linear motion the constant-velocity predictor is exact at any horizon (with or
without an agreeing belt estimate); the belt-motion predictor is exact for a bottle riding the belt's
twist, the arc predictor for bottles on concentric circles; the predicted stamp is the last
detection's stamp plus the horizon (or the absolute stamp asked for); one detection without a belt
estimate is "not enough data" (NaN, ok False), with one it is the belt velocity; a prediction is
either ok and finite or not ok and NaN; non-finite horizons and stamps raise ValueError."""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ur5e_controller.tracking import (
    ArcPredictor,
    BeltMotionPredictor,
    BeltVelocity,
    ConstantVelocityPredictor,
    PlanarMotion,
    Track,
    TrajectoryAnalogPredictor,
)
from ur5e_controller.tracking import prediction as pr
from ur5e_controller.tracking import tracks as T

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True, database=None)
EPS = np.finfo(float).eps
PREDICTORS = [ConstantVelocityPredictor, TrajectoryAnalogPredictor, ArcPredictor, BeltMotionPredictor]


def make_track(stamps, positions, id=0):
    tr = Track(id, stamps[0], positions[0])
    for t, p in zip(stamps[1:], positions[1:]):
        tr.add(t, p)
    tr.status = T.CONFIRMED
    return tr


def belt(v, omega=0.0, ref=(0.0, 0.5), stamp=0.0, std=0.001):
    mo = PlanarMotion(np.asarray(v, float), omega, np.asarray(ref, float))
    return BeltVelocity(stamp, True, "ok", velocity=np.array([*mo.v_ref, 0.0]), speed=float(np.hypot(*mo.v_ref)),
                        speed_std=std, omega=omega, omega_std=1e-4, reference=np.array([*ref, 0.9]),
                        velocity_cov=np.eye(2) * std ** 2, motion=mo)


@st.composite
def stamp_lists(draw, min_size=2, max_size=40):
    """Strictly increasing stamps (intervals 1 ms .. 0.3 s), starting anywhere up to ROS-time values."""
    t0 = draw(st.one_of(st.floats(0.0, 100.0), st.floats(1.0e9, 2.0e9)))
    steps = draw(st.lists(st.floats(1e-3, 0.3), min_size=min_size - 1, max_size=max_size - 1))
    out = [t0]
    for s in steps:
        out.append(out[-1] + s)
    return [t for i, t in enumerate(out) if i == 0 or t > out[i - 1]]


velocities = st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5))
positions = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.0, 1.5))
horizons = st.floats(0.0, 60.0)


def linear(stamps, p0, v):
    t0 = stamps[0]
    return [np.array([p0[0] + v[0] * (t - t0), p0[1] + v[1] * (t - t0), p0[2]]) for t in stamps]


def tolerance(p0, v, stamps, horizon):
    # rounding of the stamps' mean (relative eps, times the speed) and of the positions, over the horizon
    sp = math.hypot(*v)
    return 1e-9 * (1.0 + sp * horizon) + 64 * EPS * sp * (abs(stamps[-1]) + horizon) + 64 * EPS * (1 + np.abs(p0).max())


@SETTINGS
@given(stamps=stamp_lists(), p0=positions, v=velocities, horizon=horizons, with_belt=st.booleans())
def test_constant_velocity_is_exact_for_linear_motion_at_any_horizon(stamps, p0, v, horizon, with_belt):
    tr = make_track(stamps, linear(stamps, p0, v))
    cv = ConstantVelocityPredictor()
    # an agreeing belt estimate (the same velocity) must not spoil an exact fit
    cv.update([tr], belt(v) if with_belt else None, stamps[-1])
    t_end = stamps[-1] + horizon
    want = np.array([p0[0] + v[0] * (t_end - stamps[0]), p0[1] + v[1] * (t_end - stamps[0]), p0[2]])
    tol = tolerance(p0, v, stamps, horizon)
    for p in (cv.predict(tr, horizon=horizon), cv.predict_many([tr], horizon=horizon)[0]):
        assert p.ok and p.status == (pr.OK if with_belt else "own history only")
        err = np.abs(p.position - want).max()
        assert err <= tol, (err, tol)
        assert p.stamp == stamps[-1] + horizon and p.horizon == p.stamp - stamps[-1]


@SETTINGS
@given(stamps=stamp_lists(max_size=30), p0=positions, v=velocities, omega=st.floats(-1.0, 1.0),
       horizon=horizons)
def test_belt_motion_is_exact_for_a_bottle_riding_the_belt(stamps, p0, v, omega, horizon):
    b = belt(v, omega, ref=(0.1, 0.4))
    t0 = stamps[0]
    xy = b.motion.displace(np.array([p0[:2]] * len(stamps)), np.array(stamps) - t0)
    tr = make_track(stamps, [np.array([x, y, p0[2]]) for x, y in xy])
    pred = BeltMotionPredictor()
    pred.update([tr], b, stamps[-1])
    p = pred.predict(tr, horizon=horizon)
    want = b.motion.displace(np.array([p0[:2]]), stamps[-1] + horizon - t0)[0]
    assert p.ok and p.status == pr.OK
    scale = (math.hypot(*v) + abs(omega) * 2.0) * (stamps[-1] - t0 + horizon) + 1.0
    assert np.abs(p.position[:2] - want).max() <= 1e-9 * scale
    assert p.position[2] == pytest.approx(p0[2], abs=1e-12)


@SETTINGS
@given(centre=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), omega=st.floats(0.1, 1.0),
       sign=st.sampled_from([-1.0, 1.0]), radii=st.lists(st.floats(0.3, 2.0), min_size=1, max_size=4),
       phases=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
       fps=st.floats(5.0, 30.0), horizon=st.floats(0.0, 5.0))
def test_arc_prediction_is_exact_on_concentric_circles(centre, omega, sign, radii, phases, fps, horizon):
    w = sign * omega
    n = max(12, int(2.0 * fps))             # 2 s of detections (0.2 rad of arc or more), min_points 12
    ts = np.arange(n) / fps
    tracks = []
    for k, (r, ph) in enumerate(zip(radii, phases)):
        a = ph + w * ts
        P = [np.array([centre[0] + r * math.cos(x), centre[1] + r * math.sin(x), 0.9]) for x in a]
        tracks.append(make_track(list(ts), P, id=k))
    arc = ArcPredictor()
    arc.update(tracks, None, ts[-1])
    assert arc.model is not None, arc.reason
    assert np.abs(arc.model.centre - centre).max() < 1e-6 and arc.model.omega == pytest.approx(w, rel=1e-6)
    for tr, r, ph in zip(tracks, radii, phases):
        p = arc.predict(tr, horizon=horizon)
        a = ph + w * (ts[-1] + horizon)
        want = [centre[0] + r * math.cos(a), centre[1] + r * math.sin(a)]
        assert p.ok and p.status == pr.OK
        assert np.abs(p.position[:2] - want).max() < 1e-6 * (1 + horizon)


@st.composite
def any_tracks(draw):
    """Tracks of 1..12 detections anywhere, stamps non-decreasing (repeats allowed)."""
    n = draw(st.integers(1, 12))
    t = draw(st.floats(0.0, 1e4))
    stamps = [t]
    for _ in range(n - 1):
        stamps.append(stamps[-1] + draw(st.sampled_from([0.0, 0.001, 0.05, 0.3, 1.5])))
    pos = [np.array(draw(positions), float) for _ in range(n)]
    return make_track(stamps, pos)


@SETTINGS
@given(tracks=st.lists(any_tracks(), min_size=1, max_size=4), horizon=st.floats(-1.0, 30.0),
       with_belt=st.booleans(), absolute=st.booleans(), v=velocities, omega=st.floats(-0.5, 0.5))
def test_stamps_and_ok_flags_are_consistent_for_every_predictor(tracks, horizon, with_belt, absolute, v, omega):
    now = max(t.last_seen for t in tracks)
    b = belt(v, omega, stamp=now) if with_belt else None
    for cls in PREDICTORS:
        pred = cls()
        pred.update(tracks, b, now)
        for tr in tracks:
            if absolute:
                p = pred.predict(tr, stamp=now + horizon)
                assert p.stamp == now + horizon
            else:
                p = pred.predict(tr, horizon=horizon)
                assert p.stamp == tr.last_seen + horizon
            assert p.horizon == p.stamp - tr.last_seen and p.method == cls.name
            if p.ok:
                assert np.isfinite(p.position).all(), (cls.name, p)
            else:
                assert np.isnan(p.position).all() and p.status == pr.NOT_ENOUGH_DATA, (cls.name, p)
        many = pred.predict_many(tracks, stamp=now + horizon) if absolute else pred.predict_many(tracks, horizon=horizon)
        one = [pred.predict(tr, stamp=now + horizon) if absolute else pred.predict(tr, horizon=horizon) for tr in tracks]
        assert len(many) == len(tracks)
        for a, c in zip(many, one):
            assert (a.ok, a.status, a.stamp) == (c.ok, c.status, c.stamp)
            np.testing.assert_allclose(a.position, c.position, rtol=1e-9, atol=1e-9)
        assert pred.predict_many([], horizon=horizon) == []


@SETTINGS
@given(p=positions, t0=st.floats(0.0, 2e9), horizon=horizons, v=velocities,
       jitter=st.lists(st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01)), max_size=3))
# found by this test: three detections at this stamp have a mean stamp one ulp off, which passed for a
# time span: 1 mm of noise between them made a velocity of 0.67 m/s
@example(p=(0.0, 0.5, 0.9), t0=0.4456608134932648, horizon=1.0, v=(0.2, 0.0), jitter=[(0.001, 0.0), (0.0, -0.001)])
def test_scarce_data_without_and_with_a_belt_estimate(p, t0, horizon, v, jitter):
    # one detection, or several at one stamp (no time span, whatever the rounding of their mean
    # stamp): nothing to predict from without a belt estimate
    P = [np.array(p, float)] + [np.array([p[0] + dx, p[1] + dy, p[2]]) for dx, dy in jitter]
    tr = make_track([t0] * len(P), P)
    for cls in PREDICTORS:
        pred = cls()
        pred.update([tr], None, t0)
        for q in (pred.predict(tr, horizon=horizon), pred.predict_many([tr], horizon=horizon)[0]):
            assert not q.ok and q.status == pr.NOT_ENOUGH_DATA and np.isnan(q.position).all(), (cls.name, q)
            assert q.stamp == t0 + horizon
    # with a belt estimate, the belt's velocity carries the detections' mean
    cv = ConstantVelocityPredictor()
    cv.update([tr], belt(v, stamp=t0), t0)
    want = np.mean(P, axis=0) + np.array([v[0], v[1], 0.0]) * ((t0 + horizon) - t0)     # the stamp's rounding
    for q in (cv.predict(tr, horizon=horizon), cv.predict_many([tr], horizon=horizon)[0]):
        assert q.ok and q.status == "belt velocity only"
        assert np.abs(q.position - want).max() <= 1e-9 * (1 + math.hypot(*v) * horizon)


@SETTINGS
@given(cls=st.sampled_from(PREDICTORS), bad=st.sampled_from([math.nan, math.inf, -math.inf]),
       as_stamp=st.booleans(), with_belt=st.booleans())
def test_non_finite_horizons_and_stamps_raise(cls, bad, as_stamp, with_belt):
    tr = make_track([1.0, 1.1, 1.2], [np.array([0.0, 0.5, 0.9]), np.array([0.01, 0.5, 0.9]), np.array([0.02, 0.5, 0.9])])
    pred = cls()
    pred.update([tr], belt((0.1, 0.0)) if with_belt else None, 1.2)
    kw = {"stamp": bad} if as_stamp else {"horizon": bad}
    with pytest.raises(ValueError):
        pred.predict(tr, **kw)
    with pytest.raises(ValueError):
        pred.predict_many([tr], **kw)
    with pytest.raises(ValueError):
        pred.predict(tr)
    with pytest.raises(ValueError):
        pred.predict(tr, horizon=1.0, stamp=2.0)
