"""The movement server's core (movement.py): goal checks, the waiting pick's close, the robot's
state as the UR driver reports it, the follow's execution, the saved closing time."""
import math
from types import SimpleNamespace

import pytest
import yaml

from ur5e_controller.movement import (
    Aborted,
    ClosingTimeRecord,
    FollowExecution,
    Goal,
    RobotState,
    check_goal,
    wait_close_time,
)

NOW = 100.0


def pick(**kw):
    d = dict(frame_id="world", x=0.1, y=0.5, z=0.9, pick=True, max_duration=3.0, close_gripper_time=NOW + 3.0)
    d.update(kw)
    return Goal(**d)


@pytest.mark.parametrize("goal, why", [
    (pick(x=math.nan), "x not finite"),
    (pick(strategy="teleport"), "unknown strategy 'teleport'"),
    (pick(strategy="follow", point_time=NOW + 1, vx=0.0, vy=0.0), "follow needs a moving bottle"),
    (pick(strategy="follow", point_time=0.0, vx=0.1), "follow needs point_time"),
    (pick(close_gripper_time=NOW + 1e9), "at most 60 s ahead"),
    (pick(max_duration=0.0), "max_duration must be positive"),
    (pick(frame_id=""), "frame_id is empty"),
    (pick(close_gripper_time=NOW + 0.5), "too soon: the gripper needs 0.85 s"),
])
def test_each_bad_goal_says_what_is_wrong(goal, why):
    assert why in check_goal(goal, NOW, 0.85, 60.0)


def test_good_goals_pass_and_timed_ones_are_known():
    assert check_goal(pick(), NOW, 0.85, 60.0) is None
    assert check_goal(pick(pick=False, close_gripper_time=0.0), NOW, 0.85, 60.0) is None
    assert pick().timed and pick(strategy="follow", point_time=NOW + 1, vx=0.1).timed
    assert not pick(close_gripper_time=0.0).timed and not pick(pick=False).timed


def test_the_waiting_pick_closes_its_closing_time_early_and_refuses_a_late_arrival():
    assert wait_close_time(pick(), 0.85, NOW, 1.5) == pytest.approx(NOW + 3.0 - 0.85)
    assert wait_close_time(pick(close_gripper_time=0.0), 0.85, NOW, 1.5) == pytest.approx(NOW + 1.5)
    with pytest.raises(Aborted, match="more than 0.00 s after the gripper has to start closing") as e:
        wait_close_time(pick(), 0.85, NOW, 2.5)
    assert e.value.cause == "timing"
    with pytest.raises(Aborted, match="more than max_duration"):
        wait_close_time(pick(max_duration=1.0), 0.85, NOW, 1.5)
    # grasp.close_overlap: the close may start up to that long before the arm arrives, no longer
    assert wait_close_time(pick(), 0.85, NOW, 2.4, overlap=0.3) == pytest.approx(NOW + 3.0 - 0.85)
    with pytest.raises(Aborted, match="more than 0.30 s after the gripper has to start closing"):
        wait_close_time(pick(), 0.85, NOW, 2.5, overlap=0.3)


def test_a_protective_stop_stops_everything_until_the_program_runs_again():
    r = RobotState(required=True)
    assert "no robot state" in r.why_stopped(), "a real cell: nothing moves before the driver has spoken"
    assert r.update(1.0, program_running=True, safety_mode=1, robot_mode=7) is None
    assert r.why_stopped() is None
    why = r.update(2.0, safety_mode=3, program_running=False)
    assert "protective stop" in why and r.stops == 1
    r.update(3.0, safety_mode=1)  # unlocked on the pendant: the program still has to be played
    assert "program is not running" in r.why_stopped()
    r.update(4.0, program_running=True)
    assert r.why_stopped() is None and r.stops == 1


def test_without_a_required_robot_state_unheard_values_are_fine():
    assert RobotState(required=False).why_stopped() is None


def test_a_timed_pick_needs_the_full_speed():
    r = RobotState(required=False)
    assert r.why_not_timed() is None
    r.update(0.0, speed_scaling=0.5)
    assert "50 %" in r.why_not_timed()
    r.update(0.0, speed_scaling=1.0)
    assert r.why_not_timed() is None


def test_the_follow_sends_the_close_then_reaches_and_can_be_taken_over_only_before():
    plan = SimpleNamespace(t_grasp=10.0, t_follow_start=9.6)
    run = FollowExecution(plan, start=8.0, send=-0.2)
    assert run.tick(9.0) == []
    assert run.can_take_over(9.4) and not run.can_take_over(9.55)
    run.take_over(SimpleNamespace(t_grasp=10.1, t_follow_start=9.7), 9.4)
    assert run.tick(9.85) == [] and run.tick(9.9) == ["close"]
    with pytest.raises(ValueError):
        run.take_over(plan, 9.95)
    assert run.tick(10.1) == ["reached"] and run.reached_time == 10.1
    assert run.tick(11.0) == [] and run.events == ["close", "reached"]
    both = FollowExecution(SimpleNamespace(t_grasp=10.0, t_follow_start=9.6), start=8.0, send=0.0)
    assert both.tick(10.2) == ["close", "reached"]


def test_the_closing_time_survives_a_restart_in_its_file(tmp_path):
    path = str(tmp_path / "sub" / "closing.yaml")
    ClosingTimeRecord(0.912, 0.094, "measured", 1.0).save(path)
    rec = ClosingTimeRecord.load(path)
    assert (rec.closing_time, rec.free_speed, rec.source) == (0.912, 0.094, "file")
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["closing.yaml"], "no temporary file left"


@pytest.mark.parametrize("text, why", [(None, "no saved closing time"), ("[1, 2", "not yaml"), ("{a: 1}", "no closing_time"),
                                       ("{closing_time: -1}", "0.05-20 s"), ("{closing_time: x}", "could not convert")])
def test_a_missing_or_bad_file_is_a_clear_error(tmp_path, text, why):
    path = tmp_path / "c.yaml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ValueError, match=why):
        ClosingTimeRecord.load(str(path))
    assert yaml  # the file format is yaml
