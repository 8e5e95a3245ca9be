"""Learning the gripper's closing time from its strokes (ur5e_controller.closing_time)."""
import numpy as np
import pytest

from ur5e_controller.closing_time import ClosingTimeLearner, stroke_speed

OPEN = 0.085


def close_stroke(closing_time, start=OPEN, end=0.0, rate=125.0, t0=10.0, stall_at=None, touch=None):
    """Joint-state samples of a close at constant speed (stroke OPEN in closing_time), optionally
    stalling at a gap `stall_at`, or slowed to half speed in the gap range `touch` (lo, hi)."""
    v = OPEN / closing_time
    t, g, gap, now = [], [], start, t0
    while gap > end + 1e-9:
        t.append(now)
        g.append(gap)
        speed = v * (0.5 if touch and touch[0] < gap < touch[1] else 1.0)
        gap = max(end, gap - speed / rate)
        if stall_at is not None and gap <= stall_at:
            gap = stall_at
            t.append(now + 1 / rate)
            g.append(gap)
            break
        now += 1 / rate
    t.append(now)
    g.append(gap)
    return np.array(t), np.array(g)


def test_speed_of_a_free_close_and_of_an_opening():
    t, g = close_stroke(0.85)
    v, resid = stroke_speed(t, g, 0.035, 0.080)
    assert v == pytest.approx(0.1, rel=1e-3)
    assert resid < 1e-4
    v2, _ = stroke_speed(t, g[::-1], 0.035, 0.080)  # the same stroke opening
    assert v2 == pytest.approx(0.1, rel=1e-3)


def test_no_speed_from_strokes_that_miss_the_window():
    t, g = close_stroke(0.85, stall_at=0.05)  # stalled on something wider than the window's bottom
    assert stroke_speed(t, g, 0.035, 0.080) is None
    t, g = close_stroke(0.85, start=0.06)  # began part-closed
    assert stroke_speed(t, g, 0.035, 0.080) is None
    assert stroke_speed([], [], 0.035, 0.080) is None
    assert stroke_speed([1.0, 2.0], [0.05], 0.035, 0.08) is None
    assert stroke_speed(np.full(50, 3.0), np.linspace(0.085, 0, 50), 0.035, 0.08) is None  # one stamp


def test_nans_are_skipped():
    t, g = close_stroke(0.85)
    g = g.copy()
    g[5] = np.nan
    v, _ = stroke_speed(t, g, 0.035, 0.080)
    assert v == pytest.approx(0.1, rel=1e-3)


def test_one_clean_stroke_of_a_slower_gripper_is_learned_at_once():
    ref = stroke_speed(*close_stroke(0.85), 0.035, 0.08)
    learner = ClosingTimeLearner(0.85, ref[0])
    assert learner.observe(stroke_speed(*close_stroke(0.85 * 1.5), 0.035, 0.08)) is not None
    assert learner.closing_time == pytest.approx(1.275, rel=0.01)
    # and back, from an opening stroke (one speed both ways)
    t, g = close_stroke(0.85)
    assert learner.observe(stroke_speed(t, g[::-1], 0.03, 0.057)) is not None
    assert learner.closing_time == pytest.approx(0.85, rel=0.01)


def test_small_changes_and_missing_strokes_change_nothing():
    ref = stroke_speed(*close_stroke(0.85), 0.035, 0.08)
    learner = ClosingTimeLearner(0.85, ref[0])
    assert learner.observe(stroke_speed(*close_stroke(0.87), 0.035, 0.08)) is None
    assert learner.observe(None) is None
    assert learner.closing_time == 0.85


def test_a_disturbed_close_needs_a_second_that_agrees():
    ref = stroke_speed(*close_stroke(0.85), 0.035, 0.08)
    learner = ClosingTimeLearner(0.85, ref[0])
    touched = stroke_speed(*close_stroke(0.85, touch=(0.05, 0.07)), 0.035, 0.08)  # brushed a neighbour
    assert touched[1] > learner.max_residual
    assert learner.observe(touched) is None
    assert learner.closing_time == 0.85
    # a clean close at the old speed after it: nothing changes, and the disturbed one is forgotten
    assert learner.observe(ref) is None
    assert learner.observe(touched) is None
    # two disturbed closes agreeing: taken
    assert learner.observe(touched) is not None
    assert learner.closing_time > 0.85


def test_bad_reference_is_an_error():
    with pytest.raises(ValueError):
        ClosingTimeLearner(0.0, 0.1)
    with pytest.raises(ValueError):
        ClosingTimeLearner(0.85, float("nan"))
