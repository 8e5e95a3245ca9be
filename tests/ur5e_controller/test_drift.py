"""The drift monitor (drift.py): a camera knocked on its mount is seen in the lips' frame-to-frame
jump or in the belt's heading; a still camera, a noisy one and a belt that changes speed while
the arm is away raise nothing."""
import math

import numpy as np
import pytest

from ur5e_controller.drift import DriftConfig, DriftMonitor

V = np.array([0.10, 0.0, 0.0])   # the belt along +x at 0.10 m/s


X0 = -0.40 + 0.05 * np.arange(2500)                       # the bottles' x at t = 0: one every 5 cm upstream
LAT = np.random.default_rng(0).uniform(-0.02, 0.02, 2500)  # and where they stand across the belt


def lips(t, shift=(0.0, 0.0), ids=False):
    """The lips in view (x in [-0.4, 0]) at time t, the belt moving at V, seen off by `shift` (m)
    (and with `ids`, each bottle's index: its track id)."""
    x = X0 - V[0] * t
    ok = (x > -0.40) & (x < 0.0)
    P = np.stack([x[ok] + shift[0], 0.5 + LAT[ok] + shift[1], np.full(ok.sum(), 0.25)], 1)
    return (P, np.flatnonzero(ok)) if ids else P


def feed(m, t0, t1, rate=15.0, shift=(0.0, 0.0), v=None, noise=0.0005, seed=1, straight=True, watch=None):
    """Frames from t0 to t1; `watch` (period, seen): the arm at the observation pose only the
    first `seen` s of every `period` s (a station picking back to back)."""
    rng = np.random.default_rng(seed)
    v = -V if v is None else v
    alarms = []
    for t in np.arange(t0, t1, 1.0 / rate):
        if watch is not None and (t % watch[0]) >= watch[1]:
            continue
        P, ids = lips(t, shift=shift, ids=True)
        P[:, :2] += rng.normal(0, noise, (len(P), 2))
        why = m.update(t, P, v(t) if callable(v) else v, settled=True, straight=straight, bottles=list(zip(ids, P)))
        if why:
            alarms.append((t, why))
    return alarms


def test_a_still_camera_with_noisy_detections_raises_nothing():
    m = DriftMonitor()
    assert feed(m, 0.0, 60.0, noise=0.001) == []
    assert m.reference_ready and abs(m.last_heading_deg) < 0.3


@pytest.mark.parametrize("shift, words", [((0.0, 0.010), "across the belt"), ((0.010, 0.0), "along")])
def test_a_knock_moves_every_lip_at_once_and_is_caught_within_frames(shift, words):
    m = DriftMonitor()
    assert feed(m, 0.0, 10.0) == []
    alarms = feed(m, 10.0, 12.0, shift=shift)
    assert alarms and alarms[0][0] < 10.0 + 3 / 15 + 1e-9, alarms  # the jump and two frames confirming it
    assert words in alarms[0][1] and "may have moved" in alarms[0][1]


def test_across_a_gap_only_the_offset_across_the_belt_counts():
    m = DriftMonitor()
    assert feed(m, 0.0, 10.0) == []
    # the camera away for 1.5 s while the belt slowed: the lips come back 'behind' where the old
    # velocity puts them, which is not a moved camera
    assert feed(m, 11.5, 13.0, shift=(0.02, 0.0)) == []
    m2 = DriftMonitor()
    feed(m2, 0.0, 10.0)
    assert feed(m2, 11.5, 13.0, shift=(0.0, 0.012)), "a knock during the gap moves them across the belt"


def test_a_knock_during_a_long_pick_moves_the_belts_centre_line():
    m = DriftMonitor()
    assert feed(m, 0.0, 35.0) == [], "the reference: heading (10 s), then the centre line (50 bottles)"
    assert "and its centre line" in m.describe(), m.describe()
    # the arm away 7 s (no bottle seen before is in view after it), the camera tilted meanwhile:
    # 15 mm across, over the alarm's floor for this belt's +-2 cm jitter (4 standard errors)
    assert 9.0 < m.lateral_limit_mm < 11.0, m.lateral_limit_mm
    alarms = feed(m, 42.0, 80.0, shift=(0.0, 0.015))
    assert alarms and "centre line moved" in alarms[0][1] and "last 40 bottles" in alarms[0][1], alarms
    assert alarms[0][0] < 42.0 + 25.0, "within the 40 bottles after it (2 a second)"
    m2 = DriftMonitor()
    assert feed(m2, 0.0, 35.0) == [] and feed(m2, 42.0, 200.0, noise=0.002) == [], "no false alarm when nothing moved"


def test_the_centre_line_counts_bottles_not_seconds():
    """A station picking back to back watches about 1 s in 5: the centre line's mean is over the
    same number of distinct bottles however little of each second the camera sees, so a still
    camera raises nothing in 15 minutes (10 s windows held 8-10 bottles there and raised three
    false alarms in 556 s), and a tilt is still caught."""
    m = DriftMonitor()
    assert feed(m, 0.0, 900.0, watch=(5.0, 1.0), noise=0.001) == []
    assert m.describe().endswith("and its centre line"), m.describe()
    assert feed(m, 900.0, 1200.0, watch=(5.0, 1.0), shift=(0.0, 0.015)), "a tilt while the arm was away, caught"


def test_without_track_ids_the_centre_line_is_not_watched():
    m = DriftMonitor(DriftConfig(step_mm=100.0))  # the jumps out of the way
    for t in np.arange(0.0, 80.0, 1 / 15):
        assert m.update(t, lips(t, shift=(0.0, 0.02 * (t > 50))), -V, settled=True) is None, t
    assert m.describe().endswith("(the centre line needs the bottles' track ids)"), m.describe()


def test_a_camera_turned_about_its_axis_turns_the_belts_heading():
    m = DriftMonitor(DriftConfig(step_mm=100.0))  # only the heading here
    assert feed(m, 0.0, 10.0) == []
    a = math.radians(2.0)
    v = -np.array([V[0] * math.cos(a), V[0] * math.sin(a), 0.0])
    alarms = feed(m, 10.0, 12.0, v=v)
    assert alarms and "heading is +2.00 deg" in alarms[0][1]


def test_on_a_curved_belt_the_heading_and_centre_line_are_not_watched():
    """On an arc the belt-velocity estimate's heading follows where the bottles are: 5 degrees
    over a few seconds with nothing moved. Said curved, the monitor leaves the heading out (the
    same wander on a belt said straight raises the alarm)."""
    def wander(t):  # the estimate's heading turning 1 degree a second
        a = math.radians(1.0 * t)
        return -np.array([V[0] * math.cos(a), V[0] * math.sin(a), 0.0])

    assert feed(DriftMonitor(DriftConfig(step_mm=100.0)), 0.0, 20.0, v=wander, straight=False) == []
    alarms = feed(DriftMonitor(DriftConfig(step_mm=100.0)), 0.0, 20.0, v=wander)
    assert alarms and "heading" in alarms[0][1]
    m = DriftMonitor()  # a knock is still seen on a curved belt: its jump
    assert feed(m, 0.0, 5.0, straight=False) == []
    alarms = feed(m, 5.0, 6.0, shift=(0.0, 0.006), straight=False)
    assert alarms and "jumped" in alarms[0][1]


def test_reset_starts_a_new_reference_and_the_alarm_is_given_once():
    m = DriftMonitor()
    feed(m, 0.0, 10.0)
    first = feed(m, 10.0, 11.0, shift=(0.0, 0.01))
    assert len(first) == 1 and m.alarm
    assert feed(m, 11.0, 12.0, shift=(0.0, 0.02)) == []
    m.reset()
    assert m.alarm is None and feed(m, 12.0, 30.0, shift=(0.0, 0.02)) == []


def test_a_single_glitched_frame_is_not_a_knock():
    m = DriftMonitor()
    feed(m, 0.0, 10.0)
    assert m.update(10.0, lips(10.0, shift=(0.0, 0.01)), -V, True) is None
    assert feed(m, 10.0 + 1 / 15, 15.0) == []


def test_without_a_settled_belt_estimate_nothing_is_judged():
    m = DriftMonitor()
    for t in np.arange(0, 2, 1 / 15):
        assert m.update(t, lips(t, shift=(0.0, 0.05 * (t > 1))), None, settled=False) is None


@pytest.mark.parametrize("kw", [dict(step_mm=0), dict(confirm=0), dict(confirm=6, window=5), dict(heading_deg=math.inf),
                                dict(lateral_bottles=1), dict(lateral_reference=2.5), dict(lateral_min_frames=0)])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError):
        DriftConfig(**kw)


def test_it_says_what_it_watches_and_only_when_that_changes():
    m = DriftMonitor()
    assert "measuring the belt's heading" in m.describe()
    feed(m, 0.0, 5.0)
    assert "measuring the belt's heading" in m.describe()  # a bump now would become part of the reference
    feed(m, 5.0, 10.5)
    assert m.describe().startswith("watching the lips' jumps, the belt's heading;"), m.describe()
    assert "measuring the centre line over 50 bottles" in m.describe(), m.describe()
    feed(m, 10.5, 36.0)
    assert m.describe() == "watching the lips' jumps, the belt's heading and its centre line"
    feed(m, 36.0, 37.0, straight=False)
    assert "only" in m.describe() and "curves" in m.describe()
    feed(m, 37.0, 40.0)
    feed(m, 40.0, 42.0, shift=(0.0, 0.010))
    assert m.describe().startswith("alarm: the lips jumped"), m.describe()
