"""Both trackers on synthetic detections: noise, misses, false positives, close and crossing
bottles, out-of-order stamps, empty frames, the first bottle, aliasing speeds."""
import collections

import numpy as np
import pytest

from ur5e_controller.tracking import MotionTracker, Object, OriginalTracker
from ur5e_controller.tracking import tracks as T
from ur5e_station_tools.evaluation.synthetic import Scene, frames, window_checker

WINDOW = (-0.39, -0.05, 0.37, 0.63)      # what the station's camera sees of the lip plane (world, m)


def run(tracker, frs, in_view=True):
    chk = window_checker(WINDOW) if in_view else None
    for t, P, _ in frs:
        tracker.update(t, P, chk)
    return tracker


def purity(tracker, frs):
    """(tracks with detections of more than one bottle, bottles split over several tracks,
    bottles seen >= 3 times but never confirmed) over the confirmed tracks."""
    lab = {}
    seen = collections.Counter()
    for t, P, labels in frs:
        for p, lb in zip(P, labels):
            lab[(t, p[0], p[1])] = int(lb)
            if lb >= 0:
                seen[int(lb)] += 1
    owners = collections.defaultdict(set)
    impure = 0
    for tr in tracker.all_tracks():
        if not tr.confirmed:
            continue
        ls = {lab.get((o.stamp, o.position[0], o.position[1])) for o in tr.history if o.measured}
        ls.discard(None)
        if len({x for x in ls if x >= 0}) > 1:
            impure += 1
        for x in ls:
            if x >= 0:
                owners[x].add(tr.id)
    split = sum(1 for s in owners.values() if len(s) > 1)
    lost = sum(1 for b, n in seen.items() if n >= 3 and b not in owners)
    return impure, split, lost


def scene_frames(k, fps=5.0, spacing=0.05, seconds=12.0, shape="straight", miss=0.03, fp=0.05, seed=2, **kw):
    sc = Scene(speed=k * fps * spacing, spacing=spacing, shape=shape, seed=seed, **kw)
    return frames(sc, fps, seconds, WINDOW, noise=0.0003, miss=miss, fp_rate=fp, seed=seed + 10)


@pytest.mark.parametrize("k", [0.5, 1.0, 2.0, 3.0])
def test_motion_tracker_keeps_every_bottle_at_up_to_three_times_the_original_limit(k):
    frs = scene_frames(k)
    tr = run(MotionTracker(), frs)
    impure, split, lost = purity(tr, frs)
    assert (impure, split, lost) == (0, 0, 0), dict(tr.stats)
    assert tr.motion_state == "valid" and tr.stats["bootstraps"] == 1


@pytest.mark.parametrize("k", [0.5, 2.0])
def test_motion_tracker_on_an_arc(k):
    frs = scene_frames(k, fps=2.0, spacing=0.1, seconds=20.0, shape="arc")
    tr = run(MotionTracker(), frs)
    assert purity(tr, frs) == (0, 0, 0), dict(tr.stats)
    assert tr.motion.omega == pytest.approx(-k * 2.0 * 0.1 / 0.6, rel=0.05)


def test_original_tracker_works_slowly_and_fails_beyond_half_a_spacing_per_frame():
    frs = scene_frames(0.25, miss=0.0, fp=0.0)
    tr = run(OriginalTracker(), frs)
    assert purity(tr, frs)[:2] == (0, 0)
    assert all(isinstance(o, Object) for o in tr.all_tracks())
    o = tr.all_tracks()[0]
    assert [s for _, s in o.positions_and_stamps] == [h.stamp for h in o.history]
    frs = scene_frames(1.0, miss=0.0, fp=0.0)
    impure, split, _ = purity(run(OriginalTracker(), frs), frs)
    assert impure + split > 20, "at one spacing per frame nearest neighbours swap identities"


def test_bottles_side_by_side_and_one_crossing_the_belt_keep_their_ids():
    # two lanes 30 mm apart, bottles 45 mm apart along the belt, every lane's bottles at the same x
    fps, v = 15.0, 0.2
    rng = np.random.default_rng(5)
    out = []
    for k in range(int(8 * fps)):
        t = k / fps
        P, L = [], []
        for i in range(40):
            x = -0.6 + v * t - 0.045 * (i // 2) + rng.normal(0, 0.0003)
            y = 0.5 + (0.015 if i % 2 else -0.015) + rng.normal(0, 0.0003)
            P.append([x, y, 0.9])
            L.append(i)
        # bottle 100 crosses the belt sideways (pushed by a guide) at 0.06 m/s, right through the lanes
        P.append([-0.6 + v * t - 0.0225 - 0.045 * 5, 0.44 + 0.06 * t, 0.9])
        L.append(100)
        P, L = np.array(P), np.array(L)
        sel = (P[:, 0] >= WINDOW[0]) & (P[:, 0] <= WINDOW[1])
        out.append((t, P[sel], L[sel]))
    tr = run(MotionTracker(), out)
    assert purity(tr, out) == (0, 0, 0), dict(tr.stats)


def test_out_of_order_and_duplicate_stamps_are_dropped_and_counted():
    frs = scene_frames(0.5, seconds=4.0)
    tr = MotionTracker()
    for t, P, _ in frs[:10]:
        tr.update(t, P)
    before = [(t.id, len(t.history)) for t in tr.tracks]
    tr.update(frs[5][0], frs[5][1])           # older
    tr.update(frs[9][0], frs[9][1])           # same stamp again
    assert tr.stats["dropped_out_of_order"] == 2
    assert [(t.id, len(t.history)) for t in tr.tracks] == before
    base = OriginalTracker()
    base.update(1.0, frs[0][1])
    base.update(0.5, frs[1][1])
    assert base.stats["dropped_out_of_order"] == 1


def test_empty_frames_are_coasted_through():
    frs = scene_frames(0.25, fps=15.0, spacing=0.1, seconds=6.0, miss=0.0, fp=0.0)
    frs = [(t, P[:0] if 30 <= i < 32 else P, lab[:0] if 30 <= i < 32 else lab) for i, (t, P, lab) in enumerate(frs)]
    tr = MotionTracker()
    for i, (t, P, _) in enumerate(frs):
        tr.update(t, P, window_checker(WINDOW))
        if i == 31:
            coasting = [x for x in tr.tracks if x.status == T.COASTING]
            assert coasting and all(not x.history[-1].measured for x in coasting)
    assert purity(tr, frs) == (0, 0, 0)
    assert tr.update(100.0, np.zeros((0, 3))) is not None    # an empty frame long after: fine


def test_nan_points_are_dropped_and_every_point_is_assigned():
    for tr in (MotionTracker(), OriginalTracker()):
        tr.update(0.0, np.array([[0.0, 0.5, 0.9], [np.nan, 0.5, 0.9]]))
        assert tr.stats["dropped_nonfinite_points"] == 1 and len(tr.tracks) == 1
        assert tr.last_assignment[0] is tr.tracks[0] and tr.last_assignment[1] is None
    tr = MotionTracker()
    frs = scene_frames(0.5, fps=15.0, spacing=0.1, seconds=2.0, miss=0.0, fp=0.0)
    for t, P, _ in frs:
        tracks = tr.update(t, P)
        assert len(tr.last_assignment) == len(P)
        for p, a in zip(P, tr.last_assignment):
            assert a is not None and a in tracks and np.array_equal(a.position, p)
    with pytest.raises(ValueError):
        MotionTracker().update(1.0, np.zeros((3, 2)))


def test_the_first_bottle_alone_is_found_and_confirmed():
    fps, v = 15.0, 0.3
    out = [(k / fps, np.array([[-0.39 + v * k / fps, 0.51, 0.9]]), np.array([0])) for k in range(15)]
    tr = run(MotionTracker(), out)
    conf = tr.confirmed_tracks()
    assert len(conf) == 1 and conf[0].id == 0 and conf[0].hits == 15
    assert conf[0].velocity[:2] == pytest.approx([v, 0.0], abs=1e-6)
    b = tr.belt_velocity(out[-1][0])
    assert b.valid and b.speed == pytest.approx(v, rel=1e-6)


def test_an_exactly_regular_row_needs_jitter_or_a_slow_start():
    # no lateral offsets, no random gaps, one spacing per frame: the picture does not change from
    # frame to frame; the simplest explanation (a belt at rest) wins, and it is wrong
    frs = scene_frames(1.0, spacing=0.1, lateral=0.0, miss=0.0, fp=0.0, seconds=6.0)
    tr = run(MotionTracker(), frs)
    assert tr.motion is not None and np.hypot(*tr.motion.v_ref) < 0.05
    # random gaps break the symmetry ...
    frs = scene_frames(1.0, spacing=0.1, lateral=0.0, spacing_jitter=0.03, miss=0.0, fp=0.0, seconds=6.0)
    tr = run(MotionTracker(), frs)
    assert tr.motion_state == "valid" and purity(tr, frs) == (0, 0, 0)
    assert tr.motion.v_ref[0] == pytest.approx(0.5, rel=0.01)
    # ... and so does a belt that starts from rest (the simulator's 0.5 m/s^2; at the camera's
    # 15 FPS): the tracker follows it up to 1.5 m/s, one spacing per frame
    frs = scene_frames(1.0, fps=15.0, spacing=0.1, lateral=0.0, miss=0.0, fp=0.0, seconds=5.0, accel=0.5)
    tr = run(MotionTracker(), frs)
    assert purity(tr, frs)[:2] == (0, 0)
    assert tr.motion.v_ref[0] == pytest.approx(1.5, rel=0.01)


def test_tracks_leaving_the_view_are_kept_for_picking_then_dropped():
    frs = scene_frames(0.5, fps=15.0, spacing=0.1, seconds=6.0, miss=0.0, fp=0.0)
    tr = MotionTracker(keep_out_of_view=2.0)
    run(tr, frs)
    out = [t for t in tr.tracks if t.status == T.OUT_OF_VIEW]
    assert out, "bottles that left the camera's view are still tracked"
    assert all(t.last_seen >= frs[-1][0] - 2.0 for t in out)
    assert any(t.status == T.DELETED and t.confirmed for t in tr.finished)
    # without a view, a bottle that left is deleted after max_coast misses instead
    tr2 = MotionTracker()
    run(tr2, frs, in_view=False)
    assert not [t for t in tr2.tracks if t.status == T.OUT_OF_VIEW]


def test_ids_are_given_at_confirmation_and_false_positives_do_not_become_tracks():
    # one false positive per frame on average: with min_hits 3 none is confirmed
    frs = scene_frames(0.5, fps=15.0, spacing=0.1, seconds=6.0, miss=0.0, fp=1.0)
    tr = run(MotionTracker(min_hits=3), frs)
    ids = sorted(t.id for t in tr.all_tracks() if t.confirmed)
    assert ids == list(range(len(ids)))
    impure, split, lost = purity(tr, frs)
    assert (impure, split) == (0, 0) and lost <= 1     # (a bottle seen 3 times while the tracker started)
    lab = {(t, p[0], p[1]): lb for t, P, L in frs for p, lb in zip(P, L)}
    fp_tracks = [t for t in tr.all_tracks() if t.confirmed and all(lab.get((o.stamp, *o.position[:2])) == -1
                                                                       for o in t.history if o.measured)]
    assert not fp_tracks


def _with_a_second_detection_of_one_lip(frs, first, last, offset=(0.006, 0.005)):
    """frs with, in frames first..last, a second detection 8 mm off one bottle's lip, placed before
    the lip's own in the frame's order (a box around the bottle's whole top beside the lip's box)."""
    target = int(frs[first][2][len(frs[first][2]) // 2])
    out = []
    for i, (t, P, lab) in enumerate(frs):
        if first <= i <= last and target in lab:
            k = int(np.nonzero(lab == target)[0][0])
            dup = P[k] + [offset[0], offset[1], 0.0]
            P, lab = np.insert(P, k, dup, axis=0), np.insert(lab, k, target)
        out.append((t, P, lab))
    return out, target


def test_a_second_detection_of_a_tracked_lip_starts_no_second_track():
    # 0.10 m/s, 15 Hz, 5 cm apart: the station's default belt; one bottle detected twice, 8 mm
    # apart, for 20 frames in a row
    frs = scene_frames(0.1 / (15.0 * 0.05), fps=15.0, spacing=0.05, seconds=6.0, miss=0.0, fp=0.0)
    frs, target = _with_a_second_detection_of_one_lip(frs, 40, 60)
    tr = run(MotionTracker(), frs)
    assert purity(tr, frs) == (0, 0, 0), dict(tr.stats)
    assert tr.stats["duplicates_dropped"] == 21, dict(tr.stats)
    ids = {t.id for t in tr.all_tracks() if t.confirmed
           and any(abs(o.stamp - frs[50][0]) < 1e-9 for o in t.history if o.measured)}
    assert len(ids) == len(frs[50][1]) - 1        # one track per bottle in view, not per detection
    # without the rule the second detection becomes a second track of the same bottle
    off = run(MotionTracker(min_separation=0.0), frs)
    assert purity(off, frs)[1] == 1 and off.stats["duplicates_dropped"] == 0


def test_bottles_closer_than_a_spacing_but_farther_than_min_separation_each_get_a_track():
    # two bottles touching side by side (40 mm bodies) enter together: both are tracked
    fps, v = 15.0, 0.1
    out = [(k / fps, np.array([[-0.39 + v * k / fps, 0.50, 0.9], [-0.39 + v * k / fps, 0.54, 0.9]]),
            np.array([0, 1])) for k in range(30)]
    tr = run(MotionTracker(), out)
    assert purity(tr, out) == (0, 0, 0) and len(tr.confirmed_tracks()) == 2
    assert tr.stats["duplicates_dropped"] == 0
    with pytest.raises(ValueError):
        MotionTracker(min_separation=-0.01)


def test_a_lip_the_border_cuts_keeps_its_track_through_a_missed_frame():
    # tracking.test in CI gave two bottles a second ID near the image's edge: a lip the border
    # cuts is detected inward of its centre; missed one frame, its track is then predicted past
    # the edge, and the next detection started a second track (confirmed a frame later).
    # 0.10 m/s, 15 Hz, 5 cm apart; each bottle missed in its last frame before the edge.
    x0, x1, y0, y1 = WINDOW
    sc = Scene(speed=0.1, spacing=0.05, seed=2)
    frs = frames(sc, 15.0, 8.0, (x0, x1 + 0.012, y0, y1), noise=0.0003, seed=12)
    edge = []
    for t, P, lab in frs:
        P = P.copy()
        beyond = P[:, 0] > x1
        P[beyond, 0] = x1 - 0.002 + 0.3 * (P[beyond, 0] - x1)     # the cut box's centre
        x_now = sc.point(sc.s0[lab.clip(0)] + sc.travel(t), sc.lat[lab.clip(0)])[:, 0]
        x_next = sc.point(sc.s0[lab.clip(0)] + sc.travel(t + 1 / 15.0), sc.lat[lab.clip(0)])[:, 0]
        keep = ~((lab >= 0) & (x_now <= x1) & (x_next > x1))      # the last frame before the edge
        edge.append((t, P[keep], lab[keep]))
    assert sum(len(f[1]) for f in edge) < sum(len(f[1]) for f in frs)   # frames were missed
    tr = run(MotionTracker(), edge)
    assert purity(tr, edge) == (0, 0, 0), dict(tr.stats)
