"""Prediction: constant velocity (fused with the belt estimate), the original's trajectory
analog, the circular arc, the belt's own motion; what each does with scarce data."""
import numpy as np
import pytest

from ur5e_controller.tracking import (
    ArcPredictor,
    BeltMotionPredictor,
    ConstantVelocityPredictor,
    MotionTracker,
    Track,
    TrajectoryAnalogPredictor,
)
from ur5e_controller.tracking import config as tcfg
from ur5e_station_tools.evaluation.synthetic import Scene, frames, window_checker

WINDOW = (-0.39, -0.05, 0.37, 0.63)


def tracked(scene, seconds=8.0, fps=15.0, noise=0.0003):
    frs = frames(scene, fps, seconds, WINDOW, noise=noise, seed=4)
    tr = MotionTracker()
    predictors = [ConstantVelocityPredictor(), TrajectoryAnalogPredictor(), ArcPredictor(), BeltMotionPredictor()]
    lab = {}
    for t, P, L in frs:
        tracks = tr.update(t, P, window_checker(WINDOW))
        belt = tr.belt_velocity(t)
        for p in predictors:
            p.update(tracks, belt, t)
        for p, lb in zip(P, L):
            lab[(t, p[0], p[1])] = lb
    return tr, predictors, lab, frs[-1][0]


def truth(scene, track, lab, t):
    o = track.last_measurement
    b = lab[(o.stamp, o.position[0], o.position[1])]
    s = scene.s0[b] + scene.travel(t)
    return scene.point(s, scene.lat[b])


def errors(scene, tr, pred, lab, now, horizon=2.0):
    out = []
    for t in tr.tracks:
        if t.confirmed and t.last_seen == now and t.hits >= 2:
            p = pred.predict(t, horizon=horizon)
            assert p.ok and p.stamp == pytest.approx(t.last_seen + horizon)
            out.append(np.linalg.norm(p.position - truth(scene, t, lab, p.stamp)))
    assert out
    return np.array(out)


def test_straight_belt_predictions_within_a_millimetre_at_two_seconds():
    sc = Scene(speed=0.1, spacing=0.1, seed=1)
    tr, preds, lab, now = tracked(sc)
    for p in preds:
        e = errors(sc, tr, p, lab, now)
        assert e.max() < 0.002, f"{p.name}: {e}"


def test_arc_fit_beats_constant_velocity_on_a_curved_belt():
    sc = Scene(speed=0.1, spacing=0.1, shape="arc", radius=0.6, seed=2)
    tr, (cv, analog, arc, belt), lab, now = tracked(sc, seconds=10.0)
    assert arc.model is not None and arc.model.radius == pytest.approx(0.6, abs=0.02)
    assert arc.model.omega == pytest.approx(-0.1 / 0.6, rel=0.01)
    e_arc, e_cv, e_belt = (errors(sc, tr, p, lab, now) for p in (arc, cv, belt))
    assert e_arc.max() < 0.003 and e_belt.max() < 0.003
    assert e_cv.min() > 0.01, "a straight line cannot follow a 0.6 m arc for 0.2 m"


def test_absolute_stamps_and_the_stamp_returned():
    sc = Scene(speed=0.1, spacing=0.1, seed=1)
    tr, (cv, *_), lab, now = tracked(sc, seconds=3.0)
    t = tr.confirmed_tracks()[0]
    a = cv.predict(t, stamp=now + 1.5)
    b = cv.predict(t, horizon=now + 1.5 - t.last_seen)
    assert a.stamp == pytest.approx(now + 1.5) and np.allclose(a.position, b.position)
    with pytest.raises(ValueError):
        cv.predict(t)
    with pytest.raises(ValueError):
        cv.predict(t, horizon=1.0, stamp=2.0)


def test_scarce_data_one_detection_two_detections_the_first_bottle():
    cv = ConstantVelocityPredictor()
    t = Track(0, 1.0, [0.0, 0.5, 0.9])
    p = cv.predict(t, horizon=1.0)
    assert not p.ok and p.status == "not enough data" and np.isnan(p.position).all()
    t.add(1.1, [0.01, 0.5, 0.9])
    p = cv.predict(t, horizon=1.0)
    assert p.ok and p.status == "own history only" and p.position[0] == pytest.approx(0.11, abs=1e-9)
    # with a belt estimate, one detection is enough
    sc = Scene(speed=0.1, spacing=0.1, seed=1)
    tr, _, _, now = tracked(sc, seconds=3.0)
    cv.update(tr.tracks, tr.belt_velocity(now), now)
    one = Track(99, now, [-0.3, 0.5, 0.9])
    p = cv.predict(one, horizon=2.0)
    assert p.ok and p.status == "belt velocity only" and p.position[0] == pytest.approx(-0.1, abs=0.002)
    # the trajectory analog with no earlier bottle, and the arc without a fit, fall back and say so
    analog = TrajectoryAnalogPredictor()
    analog.update([t], None, 1.1)
    p = analog.predict(t, horizon=1.0)
    assert p.ok and p.status.startswith("fallback: constant velocity")
    arc = ArcPredictor()
    arc.update([t], None, 1.1)
    p = arc.predict(t, horizon=1.0)
    assert p.ok and "fallback" in p.status and arc.model is None


def test_the_arc_fit_calls_a_straight_belt_straight():
    sc = Scene(speed=0.1, spacing=0.1, seed=1)
    tr, (_, _, arc, _), lab, now = tracked(sc, seconds=8.0)
    assert arc.model is None and ("straight" in arc.reason or "curvature" in arc.reason)


def test_the_analog_translates_an_earlier_bottles_path():
    sc = Scene(speed=0.1, spacing=0.1, seed=1)
    tr, (_, analog, _, _), lab, now = tracked(sc, seconds=8.0)
    newest = max(tr.confirmed_tracks(), key=lambda t: t.created)
    p = analog.predict(newest, horizon=1.0)
    assert p.ok and p.status == "ok" and p.info["reference"] != newest.id
    assert np.linalg.norm(p.position - truth(sc, newest, lab, p.stamp)) < 0.002


def test_config_builds_every_predictor_and_tracker():
    cfg = tcfg.load()
    for m in ("constant_velocity", "trajectory_analog", "arc", "belt_motion"):
        assert tcfg.make_predictor(cfg, m).name == m
    assert type(tcfg.make_tracker(cfg)).__name__ == "MotionTracker"
    assert type(tcfg.make_tracker(cfg, "original")).__name__ == "OriginalTracker"
    with pytest.raises(ValueError):
        tcfg.make_predictor(cfg, "kalman")


def test_predict_many_gives_the_same_numbers_as_predict():
    sc = Scene(speed=0.1, spacing=0.1, seed=1)
    tr, (cv, *_), lab, now = tracked(sc, seconds=4.0)
    tracks = tr.tracks + [Track(77, now, [-0.3, 0.5, 0.9])]
    many = cv.predict_many(tracks, horizon=1.5)
    for t, p in zip(tracks, many):
        q = cv.predict(t, horizon=1.5)
        assert p.status == q.status and p.ok == q.ok and p.stamp == pytest.approx(q.stamp)
        if p.ok:
            assert np.allclose(p.position, q.position, atol=1e-9)
    cv.update(tr.tracks, None, now)
    assert [p.status for p in cv.predict_many(tracks[-1:], stamp=now + 1)] == ["not enough data"]


def test_auto_prediction_uses_the_arc_on_a_curve_and_constant_velocity_on_a_straight_belt():
    from ur5e_controller.tracking.prediction import AutoPredictor

    for shape, want in (("arc", "arc"), ("straight", "constant_velocity")):
        kw = {"shape": "arc", "radius": 0.6} if shape == "arc" else {}
        sc = Scene(speed=0.1, spacing=0.08, seed=2, **kw)
        frs = frames(sc, 15.0, 10.0, WINDOW, noise=0.0003, seed=4)
        tr, auto = MotionTracker(), tcfg.make_predictor(tcfg.load(), "auto")
        assert isinstance(auto, AutoPredictor) and not auto.settled
        lab = {}
        for t, P, L in frs:
            tracks = tr.update(t, P, window_checker(WINDOW))
            auto.update(tracks, tr.belt_velocity(t), t)
            for p, lb in zip(P, L):
                lab[(t, p[0], p[1])] = lb
        assert auto.choice == want and auto.settled, (shape, auto.reason)
        e = errors(sc, tr, auto, lab, frs[-1][0])
        assert e.max() < 0.003, (shape, e)


def test_auto_prediction_keeps_the_arc_with_hysteresis_and_votes_only_over_enough_belt(monkeypatch):
    """Chosen at 0.5 x the lines' rms, kept up to 0.8 x (a fit after a pick gave 0.52 on the 0.6 m
    arc); and no vote while the tracks cover under min_length of the belt."""
    import numpy as np

    from ur5e_controller.tracking.prediction import ArcModel, AutoPredictor

    auto = AutoPredictor(confirm=2)
    state = {"rms": 0.0003, "lines": 0.002, "length": 0.30}
    monkeypatch.setattr(auto.arc, "update", lambda *a, **k: True)
    monkeypatch.setattr(auto, "_line_rms", lambda tracks, stamp: state["lines"])
    monkeypatch.setattr(auto, "_length", lambda tracks, stamp: state["length"])

    def fit(t):
        auto.arc.fitted = ArcModel(np.zeros(2), 0.6, 0.17, state["rms"], 100, 5, 0.5, t)
        auto.update([], None, t)

    state["length"] = 0.10
    fit(1.0)
    fit(1.5)
    assert not auto.settled and auto.choice == "constant_velocity", "no vote over 0.10 m of belt"
    state["length"] = 0.30
    fit(2.0)
    fit(2.5)
    assert auto.settled and auto.choice == "arc"
    state["rms"] = 0.0014  # 1.4 mm against the lines' 2.7: 0.52, kept
    state["lines"] = 0.0027
    fit(3.0)
    fit(3.5)
    assert auto.choice == "arc", auto.reason
    state["rms"] = 0.0025  # 0.93 of the lines: a straight belt's
    fit(4.0)
    fit(4.5)
    assert auto.choice == "constant_velocity", auto.reason
    state["rms"] = 0.0014  # 0.52 is not enough to choose the arc again
    fit(5.0)
    fit(5.5)
    assert auto.choice == "constant_velocity", auto.reason


@pytest.mark.parametrize("keep, kept", [(30.0, True), (0.0, False)])
def test_the_arc_outlasts_a_gap_of_the_camera(keep, kept):
    """The arm away picking for 6.5 s: the first refit after it has a frame or two, too few to fit.
    The fitted arc is kept (keep_model); with keep_model 0 the first predictions after the gap
    fall back to constant velocity, whose tangent runs off the arc."""
    from ur5e_controller.tracking.prediction import ArcPredictor

    sc = Scene(speed=0.1, spacing=0.08, seed=2, shape="arc", radius=0.6)
    frs = frames(sc, 15.0, 20.0, WINDOW, noise=0.0003, seed=4)
    tr, arc = MotionTracker(), ArcPredictor(keep_model=keep)
    before = [f for f in frs if f[0] < 10.0]
    after = [f for f in frs if f[0] >= 16.5][:3]
    for t, P, _L in before + after:
        tracks = tr.update(t, P, window_checker(WINDOW))
        arc.update(tracks, tr.belt_velocity(t), t)
    assert (arc.model is not None) == kept, arc.reason
    p = arc.predict(max(tr.tracks, key=lambda x: x.last_seen), horizon=2.0)
    assert (p.status == "ok") == kept, p.status


def test_auto_prediction_tells_short_arc_tracks_from_parallel_lines():
    """Tracks seen over a few centimetres each, spread over 0.2 m of a 0.6 m arc: each is straight
    to within the noise, so a line per track fits as well as the circles (arc_auto_2.0.yaml,
    2026-12-18: "radius 1.38 m, rms 0.4 mm, lines 0.4 mm" and back to constant velocity). Parallel
    lines cannot follow the tracks' turning directions; on a straight belt they fit as well as the
    circles (no arc chosen)."""
    from ur5e_controller.tracking.prediction import AutoPredictor

    rng = np.random.default_rng(3)

    def tracks(curved):
        out = []
        for k, s0 in enumerate(np.linspace(0.0, 0.15, 6)):      # where each track starts along the belt
            s = s0 + np.linspace(0.0, 0.05, 8)                    # 5 cm of belt each
            if curved:
                a = s / 0.6
                xy = np.c_[0.6 * np.sin(a), 0.6 * (1 - np.cos(a))]
            else:
                xy = np.c_[s, np.full_like(s, 0.01 * (k % 3))]
            xy = xy + rng.normal(0.0, 0.0003, xy.shape)
            tr = Track(k, 0.0, [xy[0, 0], xy[0, 1], 0.9])
            tr.status = "confirmed"
            for i, (x, y) in enumerate(xy[1:], 1):
                tr.add(0.1 * i, [x, y, 0.9])
            out.append(tr)
        return out

    arc_tracks, straight = tracks(True), tracks(False)
    auto = AutoPredictor()
    assert all(t.confirmed for t in arc_tracks)
    lines, fit = auto._line_rms(arc_tracks, 1.0), auto.arc.fit(arc_tracks, 1.0)
    assert fit is not None and abs(fit.radius - 0.6) < 0.1, auto.arc.reason
    assert fit.rms < 0.5 * lines, (fit.rms, lines)
    # the free line per track the old test used fits the short segments about as well as the arc
    free = np.sqrt(np.mean(np.concatenate([
        (lambda q: q @ np.linalg.svd(q, full_matrices=False)[2][1])(t.measured_arrays()[1][:, :2]
                                                                    - t.measured_arrays()[1][:, :2].mean(axis=0))
        for t in arc_tracks]) ** 2))
    assert fit.rms > 0.5 * free, (fit.rms, free)
    assert auto._line_rms(straight, 1.0) < 0.0005


def test_auto_prediction_adopts_only_arcs_that_beat_the_lines(monkeypatch):
    """Under auto the arc predictor's model is a fit that passed the line test; a refit that did
    not (or found no curve) votes, but the model stays until `confirm` votes switch."""
    from ur5e_controller.tracking.prediction import ArcModel, AutoPredictor

    auto = AutoPredictor(confirm=2)
    state = {"fit": None, "lines": 0.002}
    monkeypatch.setattr(auto.arc, "update", lambda *a, **k: True)
    monkeypatch.setattr(auto, "_line_rms", lambda tracks, stamp: state["lines"])
    monkeypatch.setattr(auto, "_length", lambda tracks, stamp: 0.30)

    def fit(t, radius, rms):
        auto.arc.fitted = None if radius is None else ArcModel(np.zeros(2), radius, 0.17, rms, 100, 5, 0.5, t)
        if radius is None:
            auto.arc.reason = "no curvature (straight belt)"
        auto.update([], None, t)

    fit(1.0, 0.6, 0.0003)
    fit(1.5, 0.6, 0.0003)
    good = auto.arc.model
    assert auto.choice == "arc" and good is not None and good.stamp == 1.5
    fit(2.0, 1.38, 0.0019)           # 0.95 of the lines: not adopted, one vote for a line
    assert auto.arc.model is good and auto.choice == "arc"
    fit(2.5, None, None)             # no curve found: the model is kept, the second vote switches
    assert auto.arc.model is good and auto.choice == "constant_velocity", auto.reason
