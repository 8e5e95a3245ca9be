"""Property tests of both trackers (MotionTracker, OriginalTracker) on random detection sequences:
empty frames, duplicated detections, NaN rows, repeated and out-of-order stamps.

The contract (tracks.Tracker): a frame whose stamp is not newer than the last processed one is
dropped and counted; non-finite points are dropped and counted; every other point is assigned to
exactly one track (last_assignment), but for a MotionTracker's second detection of one lip (within
min_separation of a point assigned in the same frame), which is dropped and counted; no track
takes two points of one frame; ids are given once and never reused; bad stamps and shapes raise
ValueError."""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ur5e_controller.tracking import MotionTracker, OriginalTracker
from ur5e_station_tools.evaluation.synthetic import window_checker

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None)
WINDOW = (-0.39, -0.05, 0.37, 0.63)      # what the station's camera sees of the lip plane (world, m)
TRACKERS = {"motion": MotionTracker, "original": OriginalTracker}

coord = st.floats(-0.45, 0.0, allow_nan=False)
point = st.tuples(coord, st.floats(0.3, 0.7), st.just(0.9))


@st.composite
def frame_sequences(draw):
    """[(stamp, points (N, 3))]: stamps mostly increasing (15 FPS-ish), sometimes repeated or going
    back; frames empty or with up to 6 points, some duplicated, some with NaN/inf entries."""
    out, t = [], draw(st.floats(0.0, 1e5))
    for _ in range(draw(st.integers(1, 14))):
        step = draw(st.sampled_from(["next", "next", "next", "next", "same", "back", "gap"]))
        if step == "next":
            t += draw(st.floats(0.02, 0.2))
        elif step == "gap":
            t += draw(st.floats(0.2, 3.0))
        elif step == "back":
            t -= draw(st.floats(0.001, 0.5))
        pts = draw(st.lists(point, max_size=6))
        P = np.array(pts, float).reshape(-1, 3)
        if len(P) and draw(st.booleans()):
            P = np.vstack([P, P[draw(st.integers(0, len(P) - 1))]])          # a duplicate detection
        if len(P) and draw(st.integers(0, 3)) == 0:
            P[draw(st.integers(0, len(P) - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        out.append((t, P))
    return out


def check_invariants(trk, frames, in_view):
    ids_of = {}              # id(track) -> its id once confirmed
    keep = []                # hold the track objects, so that id() is never recycled
    given_ids = set()
    newest = None
    for stamp, P in frames:
        before = [(t, t.id, len(t.history)) for t in trk.tracks]
        n_drop = trk.stats["dropped_out_of_order"]
        n_nonfinite = trk.stats["dropped_nonfinite_points"]
        n_dup = trk.stats["duplicates_dropped"]
        live = trk.update(stamp, P, in_view)
        assert len(trk.last_assignment) == len(P)
        finite = np.all(np.isfinite(P), axis=1)
        if newest is not None and stamp <= newest:
            # dropped as a whole, nothing changes
            assert trk.stats["dropped_out_of_order"] == n_drop + 1
            assert all(a is None for a in trk.last_assignment)
            assert [(t, t.id, len(t.history)) for t in trk.tracks] == before
            continue
        newest = stamp
        assert trk.stats["dropped_nonfinite_points"] == n_nonfinite + int((~finite).sum())
        owners = trk.last_assignment
        sep = getattr(trk, "min_separation", 0.0)
        dups = 0
        for j, a in enumerate(owners):
            if not finite[j]:
                assert a is None, "a non-finite point was assigned"
                continue
            if a is None:
                near = [k for k, b in enumerate(owners)
                        if b is not None and np.hypot(*(P[k, :2] - P[j, :2])) < sep]
                assert near, "every finite point goes to a track, unless a second detection of a tracked lip"
                dups += 1
                continue
            assert any(a is t for t in live)
            got = a.position_at(stamp)
            assert got is not None and np.array_equal(got, P[j])
        assert trk.stats["duplicates_dropped"] - n_dup == dups
        taken = [id(a) for a in owners if a is not None]
        assert len(taken) == len(set(taken)), "a track took two detections of one frame"
        for t in trk.all_tracks():
            stamps = [o.stamp for o in t.history]
            assert all(b > a for a, b in zip(stamps, stamps[1:])), "history stamps strictly increase"
            assert all(np.isfinite(o.position).all() for o in t.history)
            if not t.confirmed:
                continue
            if id(t) in ids_of:
                assert t.id == ids_of[id(t)], "a track's id changed"
            else:
                assert t.id >= 0 and t.id not in given_ids, f"id {t.id} given twice"
                ids_of[id(t)] = t.id
                given_ids.add(t.id)
                keep.append(t)
        confirmed = [t.id for t in trk.all_tracks() if t.confirmed]
        assert len(confirmed) == len(set(confirmed))


# found by this test: a bottle (here at rest) tracked until the motion is valid, then outside the view
# and missed for a frame: with no candidate track left, the association crashed with a TypeError
LEFT_THE_VIEW = [(0.125 * k, np.array([[0.0, 0.5, 0.9]]) if k in (1, 2, 4, 7) else np.zeros((0, 3))) for k in range(1, 10)]


@SETTINGS
@given(kind=st.sampled_from(sorted(TRACKERS)), frames=frame_sequences(), with_view=st.booleans())
@example(kind="motion", frames=LEFT_THE_VIEW, with_view=True)
def test_random_sequences_keep_the_tracker_contract(kind, frames, with_view):
    check_invariants(TRACKERS[kind](), frames, window_checker(WINDOW) if with_view else None)


@st.composite
def one_bottle(draw):
    """A bottle at constant velocity (any direction, up to 1 m/s) seen at every frame, frame
    intervals 1/30 .. 1/5 s (not necessarily regular), for 8..25 frames."""
    speed = draw(st.floats(0.0, 1.0))
    heading = draw(st.floats(-math.pi, math.pi))
    v = speed * np.array([math.cos(heading), math.sin(heading)])
    p0 = np.array([draw(st.floats(-0.4, 0.4)), draw(st.floats(0.2, 0.8))])
    t0 = draw(st.floats(0.0, 1e4))
    regular = draw(st.booleans())
    dt0 = draw(st.floats(1 / 30, 1 / 5))
    ts = [t0]
    for _ in range(draw(st.integers(8, 25)) - 1):
        ts.append(ts[-1] + (dt0 if regular else draw(st.floats(1 / 30, 1 / 5))))
    return [(t, np.array([[*(p0 + v * (t - t0)), 0.9]])) for t in ts], v


@SETTINGS
@given(kind=st.sampled_from(sorted(TRACKERS)), bottle=one_bottle())
def test_a_bottle_at_constant_velocity_seen_every_frame_keeps_one_id(kind, bottle):
    frames, v = bottle
    trk = TRACKERS[kind]()
    for t, P in frames:
        trk.update(t, P)
    tracks = [t for t in trk.all_tracks() if t.confirmed]
    assert len(tracks) == 1, (tracks, dict(trk.stats))
    assert tracks[0].id == 0 and tracks[0].hits == len(frames)
    assert trk.all_tracks() == tracks, "no other track (tentative or finished) was ever left"
    if kind == "motion":
        # the virtual encoder: the belt's velocity from that one bottle, exact for exact detections
        b = trk.belt_velocity(frames[-1][0])
        if frames[-1][0] - frames[0][0] >= 0.3:
            assert b.valid, b.status
            np.testing.assert_allclose(b.velocity[:2], v, rtol=0, atol=1e-6)
            assert b.speed == pytest.approx(math.hypot(*v), abs=1e-6)


@SETTINGS
@given(kind=st.sampled_from(sorted(TRACKERS)), bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_a_non_finite_stamp_raises(kind, bad):
    trk = TRACKERS[kind]()
    trk.update(1.0, [[0.0, 0.5, 0.9]])
    with pytest.raises(ValueError):
        trk.update(bad, [[0.0, 0.5, 0.9]])
    assert trk.last_stamp == 1.0 and len(trk.tracks) == 1


@SETTINGS
@given(kind=st.sampled_from(sorted(TRACKERS)),
       shape=st.sampled_from([(3,), (2, 2), (1, 4), (2, 3, 1), (4, 1)]))
def test_points_of_the_wrong_shape_raise(kind, shape):
    trk = TRACKERS[kind]()
    with pytest.raises(ValueError):
        trk.update(1.0, np.zeros(shape))
    assert trk.last_stamp is None and trk.stats["frames"] == 0
