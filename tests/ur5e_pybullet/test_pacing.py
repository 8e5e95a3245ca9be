"""The simulator's pacing (ur5e_pybullet.pacing): never ahead of the wall clock, a lag dropped
and counted, not caught up."""
import pytest

from ur5e_pybullet.pacing import Pacer


class Wall:
    def __init__(self):
        self.t, self.slept = 100.0, []

    def clock(self):
        return self.t

    def sleep(self, dt):
        self.slept.append(dt)
        self.t += dt


def test_a_fast_simulation_sleeps_until_each_step_is_due():
    w = Wall()
    p = Pacer(1.0, clock=w.clock, sleep=w.sleep)
    p.tick(0.0)                      # the reference
    for k in range(1, 11):
        w.t += 0.001                 # a step costs 1 ms of wall time, covers 10 ms of sim time
        assert p.tick(0.01 * k) == 0.0
    assert w.t == pytest.approx(100.1), "10 steps of 10 ms take 0.1 s of wall time at factor 1"
    assert all(dt == pytest.approx(0.009) for dt in w.slept)
    assert p.falls_behind == 0


def test_half_real_time_takes_twice_the_wall_time():
    w = Wall()
    p = Pacer(0.5, clock=w.clock, sleep=w.sleep)
    p.tick(0.0)
    p.tick(1.0)
    assert w.t == pytest.approx(102.0)


def test_a_lag_beyond_the_slack_is_dropped_and_counted_not_caught_up():
    w = Wall()
    p = Pacer(1.0, slack=0.5, clock=w.clock, sleep=w.sleep)
    p.tick(0.0)
    w.t += 0.3                       # 0.3 s behind: tolerated, still the old reference
    assert p.tick(0.0) == pytest.approx(0.3) and p.falls_behind == 0
    w.t += 0.5                       # 0.8 s behind: dropped
    assert p.tick(0.0) == pytest.approx(0.8)
    assert p.falls_behind == 1 and p.behind_s == pytest.approx(0.8)
    # from the new reference on, no sprint: the next step is due 10 ms after now
    assert p.tick(0.01) == 0.0 and w.slept[-1] == pytest.approx(0.01)


def test_no_pacing_at_factor_zero():
    w = Wall()
    p = Pacer(0.0, clock=w.clock, sleep=w.sleep)
    for k in range(5):
        assert p.tick(float(k)) == 0.0
    assert w.slept == [] and p.falls_behind == 0
