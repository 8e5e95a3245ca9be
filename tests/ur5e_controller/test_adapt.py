"""The station's own setup from the belt it sees (ur5e_controller.adapt): the strategy from the
measured speed with hysteresis, and the ledger of why bottles passed."""
import pytest

from ur5e_controller.adapt import REASONS, PassLedger, StrategyChooser, reason


def test_the_crossover_is_the_original_timings_no_margin_speed():
    c = StrategyChooser()
    assert c.crossover(0.85) == pytest.approx(0.10, abs=1e-3)
    assert c.crossover(0.425) == pytest.approx(0.20, abs=2e-3), "a gripper twice as fast waits up to twice the speed"


def test_the_operating_point_waits_a_fast_belt_follows_with_hysteresis():
    c = StrategyChooser()
    assert c.strategy == "wait"
    assert not c.update(0.10, 0.849) and c.strategy == "wait", c.reason
    assert c.update(0.20, 0.849) and c.strategy == "follow"
    assert "0.200 m/s" in c.reason and "follow" in c.reason
    assert not c.update(0.12, 0.849) and c.strategy == "follow", "inside the band: no flip"
    assert c.update(0.105, 0.849) and c.strategy == "wait"
    assert not c.update(0.125, 0.849) and c.strategy == "wait", "inside the band: no flip back"
    assert not c.update(float("nan"), 0.849) and c.strategy == "wait"


def test_bad_chooser_settings_are_refused():
    with pytest.raises(ValueError):
        StrategyChooser(up=1.0, down=1.2)
    with pytest.raises(ValueError):
        StrategyChooser(initial="auto")


def test_the_ledger_says_busy_manual_or_the_last_reason_and_summarises_a_quiet_spell():
    led = PassLedger(quiet_period=30.0)
    assert led.summary(0.0) == ""
    led.note(1, reason("reach", "far"))
    led.note(1, reason("few_fresh", "1 of 3"))
    assert led.passed(1, 0.0, 4.0).key == "few_fresh", "the latest reason wins"
    assert led.passed(2, 0.0, 4.0, busy_spans=[[1.0, 3.5]]).key == "busy"
    assert led.passed(3, 0.0, 4.0, manual=True).key == "manual"
    assert led.passed(4, 0.0, 4.0).key == "unseen"
    assert led.summary(20.0) == "", "not quiet long enough"
    s = led.summary(31.0)
    assert s.startswith("no pick attempted for 31 s; 4 bottles passed") and REASONS["busy"] in s, s
    led.attempted(32.0, 5)
    assert led.summary(40.0) == ""
    with pytest.raises(ValueError):
        reason("bogus")
