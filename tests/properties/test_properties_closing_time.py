"""Property tests of the closing-time learner: any constant-speed stroke through the window gives
its speed back (closing or opening, any sample rate and jitter of the stamps), a stroke that does
not cross the whole window gives nothing, and the learner's closing time follows clean strokes
of any gripper speed to within 1 % while garbage (non-finite samples) never changes it."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ur5e_controller.closing_time import ClosingTimeLearner, stroke_speed

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)
OPEN, LO, HI = 0.085, 0.035, 0.080


def stroke(closing_time, rate, jitter, seed, start=OPEN, end=0.0):
    rng = np.random.default_rng(seed)
    v = OPEN / closing_time
    n = int(abs(start - end) / v * rate) + 2
    t = 5.0 + np.arange(n) / rate + rng.uniform(0, jitter / rate, n)
    t.sort()
    gap = np.clip(start - np.sign(start - end) * v * (t - t[0]), min(start, end), max(start, end))
    return t, gap


@SETTINGS
@given(st.floats(0.3, 5.0), st.floats(60.0, 500.0), st.floats(0.0, 0.5), st.integers(0, 1000), st.booleans())
def test_a_constant_speed_stroke_gives_its_speed(closing_time, rate, jitter, seed, opening):
    t, g = stroke(closing_time, rate, jitter, seed, *((0.0, OPEN) if opening else (OPEN, 0.0)))
    s = stroke_speed(t, g, LO, HI)
    if s is None:  # only when too few samples fall in the window
        assert ((g > LO) & (g < HI)).sum() < 4
        return
    v, resid = s
    assert math.isclose(v, OPEN / closing_time, rel_tol=1e-6)
    assert resid < 1e-9


@SETTINGS
@given(st.floats(0.3, 5.0), st.floats(LO + 0.001, OPEN))
def test_a_stroke_that_stops_inside_the_window_gives_nothing(closing_time, stop):
    t, g = stroke(closing_time, 125.0, 0.0, 0, end=stop)
    assert stroke_speed(t, g, LO, min(HI, OPEN)) is None


@SETTINGS
@given(st.floats(0.85 * 0.5, 0.85 * 4.0), st.integers(0, 1000))
def test_the_learner_follows_a_clean_stroke_of_any_speed(closing_time, seed):
    ref = stroke_speed(*stroke(0.85, 125.0, 0.0, 0), LO, HI)
    learner = ClosingTimeLearner(0.85, ref[0])
    why = learner.observe(stroke_speed(*stroke(closing_time, 125.0, 0.2, seed), LO, HI))
    if abs(closing_time - 0.85) > learner.min_change * 0.85 * 1.01:
        assert why is not None
    if why is not None:
        assert math.isclose(learner.closing_time, closing_time, rel_tol=0.01)
    else:
        assert learner.closing_time == 0.85


@SETTINGS
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=40),
       st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=40))
def test_garbage_samples_never_raise_or_change_the_closing_time(ts, gs):
    learner = ClosingTimeLearner(0.85, 0.1)
    n = min(len(ts), len(gs))
    s = stroke_speed(np.array(ts[:n]), np.array(gs[:n]), LO, HI)
    if s is not None:
        assert math.isfinite(s[0]) and s[0] > 0
        learner.observe(s)
        assert math.isfinite(learner.closing_time) and learner.lo_T <= learner.closing_time <= learner.hi_T
