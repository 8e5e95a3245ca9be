"""The evaluation harness: sequences from the simulator core, synthetic detections, scoring with
py-motmetrics, the grid's boundaries and the plots (short runs only)."""
import math

import numpy as np
import pytest

from ur5e_controller.tracking import ConstantVelocityPredictor, MotionTracker, OriginalTracker
from ur5e_station_tools.evaluation import detections as D
from ur5e_station_tools.evaluation import grid as G
from ur5e_station_tools.evaluation import plots
from ur5e_station_tools.evaluation import scoring as S
from ur5e_station_tools.evaluation import station_report as sr
from ur5e_station_tools.evaluation.sequences import GroundTruth, SequenceSpec, load_or_record


@pytest.fixture(scope="module")
def gt(tmp_path_factory):
    spec = SequenceSpec(shape="straight", speed=0.3, spacing=0.1, duration=2.5, remove_s=0.5)
    cache = str(tmp_path_factory.mktemp("seq"))
    g = load_or_record(spec, cache)
    assert load_or_record(spec, cache).times.tolist() == g.times.tolist(), "the second call reads the cache"
    return g


def test_a_recorded_sequence_has_the_bottles_on_the_belt_at_their_speed(gt, tmp_path):
    assert len(gt.times) == 150 and np.allclose(np.diff(gt.times), 1 / 60)
    ids, lips = gt.at(0)
    assert len(ids) >= 10, "the belt is filled from the start"
    assert np.all(np.abs(lips[:, 2] - 0.90) < 0.002) and np.all(np.abs(lips[:, 1] - 0.5) <= 0.021)
    b = int(ids[np.argmin(lips[:, 0])])      # the most upstream bottle
    p0, p1 = gt.position(b, gt.times[0]), gt.position(b, gt.times[0] + 1.0)
    assert (p1 - p0)[0] == pytest.approx(0.3, rel=0.02)
    mid = gt.position(b, gt.times[0] + 0.5 / 60)
    assert np.allclose(mid, 0.5 * (gt.at(0)[1][list(ids).index(b)] + gt.at(1)[1][list(gt.at(1)[0]).index(b)]))
    assert gt.position(b, gt.times[-1] + 5.0) is None and gt.position(10 ** 6, gt.times[0]) is None
    gt.save(str(tmp_path / "g.npz"))
    g2 = GroundTruth.load(str(tmp_path / "g.npz"))
    assert g2.spec == gt.spec and np.array_equal(g2.lip, gt.lip)


def test_frames_see_what_the_camera_sees(gt):
    cam = D.eval_camera()
    fr = D.make_frames(gt, cam, 15, D.DetectorSpec(miss_rate=0.0, fp_rate=0.0, noise_px=0.0))
    assert len(fr) == 38
    f = fr[10]
    assert 2 <= len(f.visible_ids) <= 5
    assert sorted(f.labels.tolist()) == sorted(f.visible_ids.tolist())
    rec = cam.reconstruct(f.pixels, f.T_world_cam, 0.90)
    # the lips sit ~1 mm above the heights scheme's plane: the error that leaves is small
    truth = {int(i): p for i, p in zip(f.visible_ids, f.visible_lips)}
    err = [np.linalg.norm(p - truth[int(lb)]) for p, lb in zip(rec.points, f.labels)]
    assert max(err) < 0.002
    with pytest.raises(ValueError):
        D.make_frames(gt, cam, 7)


def test_trackers_are_scored_with_motmetrics(gt):
    cam = D.eval_camera()
    fr = D.make_frames(gt, cam, 15, D.DetectorSpec())
    res = S.run(fr, cam, 0.90, MotionTracker(), [ConstantVelocityPredictor()], [0.5])
    m = S.mot_metrics(fr[5:-3], res.tracker)
    assert m["num_switches"] == 0 and m["idf1"] > 0.97 and m["gt_presences"] > 80
    assert len(res.frame_ms) == len(fr) and res.belt
    pe = S.prediction_errors(res, gt)[("constant_velocity", 0.5)]
    assert len(pe["err3d"]) > 20 and np.median(pe["err3d"]) < 0.003
    base = S.run(fr, cam, 0.90, OriginalTracker())
    mb = S.mot_metrics(fr[5:-3], base.tracker)
    assert 0.0 <= mb["idf1"] <= 1.0 and mb["num_switches"] >= 0
    be = S.belt_errors(res, gt, S.belt_path(gt.spec))
    assert len(be["rel_err"]) and np.median(np.abs(be["rel_err"])) < 0.01


def test_ceiling_counts_what_confirmation_and_misses_leave():
    def frame(t, vis, det):
        return D.Frame(t, np.zeros((len(det), 2)), np.array(det, dtype=np.int64), np.eye(4),
                       np.array(vis, dtype=np.int64), np.zeros((len(vis), 3)))
    # bottle 1 seen 4 times, missed once in the middle; bottle 2 seen once (never confirmable)
    fr = [frame(0, [1], [1]), frame(1, [1, 2], [2]), frame(2, [1], [1]), frame(3, [1], [1])]
    assert S.ceiling_idf1(fr, min_hits=2, max_coast=3) == pytest.approx(2 * 4 / (2 * 4 + 1))
    assert S.ceiling_idf1(fr, min_hits=2, max_coast=0) == pytest.approx(2 * 3 / (2 * 3 + 2))


def test_boundaries_and_plots(tmp_path):
    rows = []
    for tr, ok_upto in (("motion", 3.0), ("original", 0.5)):
        for k in (0.5, 1.0, 3.0):
            rows.append({"shape": "straight", "fps": 5, "spacing": 0.05, "k": k, "speed": k * 0.25, "tracker": tr,
                         "idf1": 0.995 if k <= ok_upto else 0.5, "id_switches": 0 if k <= ok_upto else 7,
                         "ceiling_idf1": 0.996, "skipped": ""})
    rows.append({"shape": "straight", "fps": 5, "spacing": 0.05, "k": 4.0, "speed": 1.0, "tracker": "motion", "skipped": "x"})
    b = G.boundaries(rows)
    assert b["straight"]["5"]["0.05"]["motion"]["k"] == 3.0 and b["straight"]["5"]["0.05"]["motion"]["all_passed"]
    assert b["straight"]["5"]["0.05"]["original"]["speed"] == pytest.approx(0.125)
    errs = {"constant_velocity": {"1.0": {"p50_mm": 1.0, "p95_mm": 2.0}, "2.0": {"p50_mm": 1.2, "p95_mm": 2.5}}}
    pred = {"straight": {"speed": 0.1, "spacing": 0.1, "fps": 15, "errors": errs,
                         "belt_series": {"t": [1.0, 2.0], "rel_err": [0.002, 0.001], "rel_std": [0.001, 0.001]}}}
    G.write_rows(rows, str(tmp_path))
    files = plots.all_plots(rows, b, pred, str(tmp_path))
    assert len(files) == 4 and all((tmp_path / f.split("/")[-1]).stat().st_size > 1000 for f in files)
    assert (tmp_path / "grid.csv").read_text().count("\n") == len(rows) + 1


def test_grid_durations_and_the_quick_grid_cover_the_headline_point():
    spec = G.GridSpec()
    assert spec.duration("straight", 5, 0.05) > 5.0
    q = G.QUICK.shapes["straight"]
    assert 5 in q.fps and 0.05 in q.spacings and 3.0 in q.ks
    assert not math.isnan(spec.duration("arc", 2, 0.1))


def test_perception_stages_from_the_nodes_wall_clocks_at_half_real_time():
    # the simulator at half real time: wall = 1000 + 2 sim; a frame published 0.1 sim-s after its
    # stamp, then 3 ms to the detector, 12 ms in it, 1 ms to the controller, 4 ms in it
    rtf, lat = 0.5, 0.1
    wall_of = lambda sim: 1000.0 + sim / rtf  # noqa: E731
    samples = []
    for k in range(60):
        stamp = 1.0 + k / 15.0
        pub = wall_of(stamp + lat)
        got, sent_d, got_c, sent = pub + 0.003, pub + 0.015, pub + 0.016, pub + 0.020 + 0.001 * (k % 3)
        recv_sim = stamp + lat + 0.025 * rtf          # the recorder hears the tracks 25 ms later
        samples.append((stamp, recv_sim, wall_of(recv_sim), got, sent_d, got_c, sent))
    samples.append((9.0, 9.2, wall_of(9.2), 0.0, 0.0, 0.0, 0.0))   # a detector that measured nothing
    st = sr.perception_stages(samples, lat)
    assert st["frames"] == 60
    assert st["image_transport"]["p50"] == pytest.approx(3.0, abs=0.01)
    assert st["detector"]["p50"] == pytest.approx(12.0, abs=0.01)
    assert st["detections_transport"]["p50"] == pytest.approx(1.0, abs=0.01)
    assert st["tracking"]["p50"] == pytest.approx(5.0, abs=0.01) and st["tracking"]["p99"] == pytest.approx(6.0, abs=0.05)
    assert st["total"]["p99"] == pytest.approx(22.0, abs=0.05)
    assert st["published_measured"] == 0
    # the simulator's measured publication times win over the estimate: a recorder whose clock
    # lags by 40 ms (its (sim, wall) pairs 40 ms late) reads the transport 40 ms short without them
    lagged = [(s[0], s[1], s[2] + 0.040) + tuple(s[3:]) for s in samples]
    assert sr.perception_stages(lagged, lat)["image_transport"]["p50"] == pytest.approx(-37.0, abs=0.05)
    pub = {sr.stamp_key(1.0 + k / 15.0): wall_of(1.0 + k / 15.0 + lat) for k in range(60)}
    st2 = sr.perception_stages(lagged, lat, published=pub)
    assert st2["published_measured"] == 60 and st2["image_transport"]["p50"] == pytest.approx(3.0, abs=0.01)
    assert st2["total"]["p99"] == pytest.approx(22.0, abs=0.05)
    # nothing measured: no figures, not zeros
    none = sr.perception_stages([s[:3] + (0.0, 0.0, 0.0, 0.0) for s in samples], lat)
    assert none["frames"] == 0 and none["total"]["p99"] is None
