"""The gripper's driver contract and the state known from its action alone (gripper.py)."""
import math

import numpy as np
import pytest

from ur5e_controller.closing_time import full_stroke_time
from ur5e_controller.gripper import GripperContract, GripperError, GripperState

ROBOTIQ = GripperContract()  # ros-industrial robotiq_2f_gripper_action_server's launch defaults


def test_the_register_position_is_read_back_as_the_gap():
    # the server reports gPO * (max - min) / 255 + min_gap: fully open (gPO 0) reads min_gap
    assert ROBOTIQ.gap(-0.017) == pytest.approx(0.085)
    assert ROBOTIQ.gap(0.085) == pytest.approx(-0.017)
    assert ROBOTIQ.gap(0.048) == pytest.approx(0.020)
    assert GripperContract(0.0, 0.085, 0.0, 235.0, "gap").gap(0.02) == 0.02


@pytest.mark.parametrize("gap, effort, why", [
    (0.0, 0.0, "effort 0.0 N outside"),      # the opens of before: the driver would never run them
    (0.0, 150.0, "effort 150.0 N outside"),
    (0.10, 50.0, "gap 100.0 mm outside"),
    (-0.05, 50.0, "gap -50.0 mm outside"),
    (math.nan, 50.0, "not finite"),
])
def test_a_command_the_driver_would_never_run_is_never_made(gap, effort, why):
    with pytest.raises(GripperError, match=why):
        ROBOTIQ.goal(gap, effort)


def test_commands_within_the_bounds_pass_unchanged():
    assert ROBOTIQ.goal(0.0, 100.0) == (0.0, 100.0)
    assert ROBOTIQ.goal(0.085, ROBOTIQ.gentle_effort) == (0.085, 30.0)


@pytest.mark.parametrize("kw", [dict(min_gap=0.1, max_gap=0.05), dict(min_effort=50, max_effort=10),
                                dict(position="ticks"), dict(max_effort=math.inf)])
def test_a_contract_that_cannot_be_right_is_refused(kw):
    with pytest.raises(GripperError):
        GripperContract(**kw)


def _stroke(state, c, t, gaps, stalled):
    state.begin(gaps[-1], t[0])
    for ti, g in zip(t, gaps):
        state.feedback(ti, c.max_gap + c.min_gap - g)
    return state.result(t[-1], c.max_gap + c.min_gap - gaps[-1], stalled)


def test_holding_comes_from_the_result_not_from_finger_joints():
    s = GripperState(ROBOTIQ, hold_min_gap=0.005, hold_max_gap=0.045)
    assert s.holding is None and s.may_hold(), "nothing heard yet: something may be held"
    t = np.linspace(0, 0.6, 31)
    assert _stroke(s, ROBOTIQ, t, np.linspace(0.085, 0.021, 31), stalled=True), "stopped on a lip: held"
    assert s.gap == pytest.approx(0.021)
    # a release: opening past any lip holds nothing, even if the driver still says stalled
    assert not _stroke(s, ROBOTIQ, t, np.linspace(0.021, 0.050, 31), stalled=True)
    # a close on nothing runs to the end without a stall
    assert not _stroke(s, ROBOTIQ, t, np.linspace(0.085, 0.0, 31), stalled=False)
    assert not s.may_hold()


def test_a_strokes_samples_are_its_feedback():
    s = GripperState(ROBOTIQ)
    t = np.linspace(10.0, 10.85, 18)  # ~20 Hz feedback
    _stroke(s, ROBOTIQ, t, np.linspace(0.085, 0.0, 18), stalled=False)
    ts, gs = s.stroke()
    assert len(ts) == 18 and gs[0] == pytest.approx(0.085) and gs[-1] == pytest.approx(0.0)


def test_the_full_stroke_time_is_interpolated_between_sparse_feedback():
    T = 0.85
    for rate in (20.0, 50.0, 125.0):
        t = np.arange(0, 1.3, 1 / rate) + 0.013
        gap = np.clip(0.085 * (1 - (t - 0.2) / T), 0, 0.085)
        est = full_stroke_time(t, gap, 0.085)
        assert est == pytest.approx(T, abs=0.002), f"{rate} Hz: {est}"
    # a close that stalled on a lip, or began part-closed, says nothing
    t = np.linspace(0, 1, 40)
    assert full_stroke_time(t, np.clip(0.085 - 0.1 * t, 0.021, 0.085), 0.085) is None
    assert full_stroke_time(t, np.clip(0.05 - 0.1 * t, 0, 0.085), 0.085) is None
