"""The controller's pick cycle (cycle.py): nothing moves without an operator's intent, a held
bottle goes into the bin first, a stopped robot stops the cycle until the operator resumes."""
import pytest

from ur5e_controller.cycle import PickCycle, Situation, State, Step


def sit(**kw):
    d = dict(holding=False, at_home=True)
    d.update(kw)
    return Situation(**d)


def test_in_manual_mode_nothing_moves_by_itself_and_it_says_why():
    c = PickCycle()
    for s, why in ((sit(holding=None), "may hold a bottle"), (sit(at_home=False), "away from the observation pose"),
                   (sit(), "manual mode")):
        d = c.decide(s, 0.0)
        assert d.step == Step.WAIT and why in d.reason, (s, d)
        assert c.state == State.IDLE


def test_a_bottle_held_at_start_goes_into_the_bin_even_in_manual_mode_but_only_at_start():
    c = PickCycle()
    assert c.decide(sit(holding=True, gripper_known=False), 0.0).step == Step.WAIT  # not started yet
    d = c.decide(sit(holding=True), 0.0)
    assert d.step == Step.PLACE_HELD and "restart" in d.reason and c.state == State.PLACING
    c.done(Step.PLACE_HELD, True, "", "", 1.0)
    # later (someone else's pick through the movement action, say): it waits for an intent
    d = c.decide(sit(holding=True), 2.0)
    assert d.step == Step.WAIT and "may hold a bottle" in d.reason
    c2 = PickCycle()
    c2.stop("Stop pressed by the operator", 1.0)
    assert c2.decide(sit(holding=True), 1.0).step == Step.WAIT


def test_after_the_movement_server_restarts_a_held_bottle_goes_into_the_bin_in_manual_mode_too():
    c = PickCycle()
    assert c.decide(sit(), 0.0).step == Step.WAIT
    assert c.decide(sit(holding=True), 1.0).step == Step.WAIT, "held, but no restart: it waits for an intent"
    c.restarted()  # the movement server's new start stamp
    d = c.decide(sit(holding=True), 2.0)
    assert d.step == Step.PLACE_HELD and c.state == State.PLACING, d
    c.done(Step.PLACE_HELD, True, "", "", 3.0)
    c.restarted()  # restarted empty: nothing to place
    assert c.decide(sit(), 4.0).step == Step.WAIT


def test_with_an_intent_a_held_bottle_goes_to_the_bin_before_the_arm_goes_home_before_a_pick():
    c = PickCycle()
    assert c.decide(sit(holding=True, at_home=False, auto=True), 1.0).step == Step.PLACE_HELD
    assert c.state == State.PLACING
    c.done(Step.PLACE_HELD, True, "", "", 2.0)
    assert c.decide(sit(at_home=False, auto=True), 2.0).step == Step.GO_HOME and c.state == State.HOMING
    c.done(Step.GO_HOME, True, "", "", 3.0)
    d = c.decide(sit(request=7), 3.0)
    assert (d.step, d.track, c.state) == (Step.PICK, 7, State.PICKING)


def test_it_waits_for_the_first_robot_and_gripper_states():
    c = PickCycle()
    assert "robot's state" in c.decide(sit(robot_known=False, auto=True), 0.0).reason
    assert "gripper's state" in c.decide(sit(gripper_known=False, auto=True), 0.0).reason
    assert c.state == State.STARTING


@pytest.mark.parametrize("how", ["robot", "pick", "home", "place_held", "operator"])
def test_a_stop_holds_until_the_operator_resumes(how):
    c = PickCycle()
    if how == "robot":
        c.decide(sit(auto=True, robot_stopped="the robot is in protective stop"), 1.0)
    elif how == "pick":
        c.decide(sit(auto=True), 1.0)
        c.done(Step.PICK, False, "robot", "the arm controller ended the motion", 1.5)
    elif how == "home":
        c.decide(sit(auto=True, at_home=False), 1.0)
        c.done(Step.GO_HOME, False, "robot", "no plan home", 1.5)
    elif how == "place_held":
        c.decide(sit(auto=True, holding=True), 1.0)
        c.done(Step.PLACE_HELD, False, "reach", "no place plan", 1.5)
    else:
        c.stop("Stop pressed by the operator", 1.0)
    assert c.state == State.STOPPED and "Nothing moves until the operator resumes" in c.stop_reason
    # the robot runs again, auto is still asked for: still nothing moves
    for _ in range(3):
        assert c.decide(sit(auto=True), 2.0).step == Step.WAIT
    assert c.resume(3.0, robot_stopped="the robot program is not running") is not None, "not while the robot is stopped"
    assert c.state == State.STOPPED
    assert c.resume(4.0) is None and c.state == State.IDLE
    assert c.decide(sit(auto=True), 4.0).step == Step.PICK


def test_an_ordinary_failed_pick_does_not_stop_the_cycle():
    c = PickCycle()
    c.decide(sit(auto=True), 1.0)
    c.done(Step.PICK, False, "grasp", "closed on nothing", 2.0)
    assert c.state == State.IDLE and c.decide(sit(auto=True), 2.0).step == Step.PICK


def test_a_timed_pick_waits_while_the_robot_runs_slow():
    c = PickCycle()
    d = c.decide(sit(auto=True, timed_blocked="the speed scaling is at 50 %"), 1.0)
    assert d.step == Step.WAIT and "50 %" in d.reason and c.state == State.IDLE


def test_the_states_are_the_status_messages_constants():
    from ur5e_station_msgs.msg import ControllerStatus

    assert {s.value for s in State} == {getattr(ControllerStatus, s.name) for s in State}


def test_a_check_runs_before_picks_and_a_failed_one_stops_picking_until_one_passes():
    c = PickCycle()
    d = c.decide(sit(auto=True, check_due="start"), 0.0)
    assert d.step == Step.CHECK and c.state == State.CHECKING
    c.done(Step.CHECK, False, "calibration", "the camera moved", 1.0)
    assert c.state == State.STOPPED and "calibration: the camera moved" in c.stop_reason
    assert c.decide(sit(auto=True), 2.0).step == Step.WAIT, "no pick on a bad calibration"
    assert "calibration check failed" in c.resume(2.5), "auto may resume only when a check passes"
    assert c.decide(sit(recalibrate_due=True), 3.0).step == Step.RECALIBRATE and c.state == State.CALIBRATING
    c.done(Step.RECALIBRATE, True, "", "", 4.0)
    assert c.decide(sit(check_due="after recalibration"), 4.0).step == Step.CHECK
    c.done(Step.CHECK, True, "", "calibration ok", 5.0)
    assert c.resume(5.5) is None and c.decide(sit(auto=True), 6.0).step == Step.PICK


def test_a_drift_alarms_check_waits_in_manual_mode_and_runs_with_auto():
    """The check moves the arm: in manual mode nothing moves by itself, so the drift monitor's
    check waits (and says so) until auto mode or a pick request; the start check does not wait."""
    c = PickCycle()
    d = c.decide(sit(check_due="drift: the lips jumped"), 0.0)
    assert d.step == Step.WAIT and "drift monitor asks for a calibration check" in d.reason, d
    assert c.decide(sit(auto=True, check_due="drift: the lips jumped"), 1.0).step == Step.CHECK
    assert PickCycle().decide(sit(check_due="start"), 0.0).step == Step.CHECK
    assert PickCycle().decide(sit(check_due="service"), 0.0).step == Step.CHECK


def test_no_check_with_a_bottle_held_or_the_robot_stopped():
    c = PickCycle()
    assert c.decide(sit(auto=True, holding=True, check_due="periodic"), 0.0).step == Step.PLACE_HELD
    c2 = PickCycle()
    assert c2.decide(sit(auto=True, robot_stopped="protective stop", check_due="periodic"), 0.0).step == Step.WAIT


@pytest.mark.parametrize("auto", [True, False])
def test_after_a_restart_mid_pick_it_waits_for_the_servers_goal_then_places_what_it_left(auto):
    """The controller killed during a pick's approach: the movement server goes on with it. The
    respawned controller must not send the arm home then (refused as busy, and a refused go
    home stops the cycle: crash_controller.test, 2026-12-18); it waits, then places the bottle
    the old goal grasped, in either mode (the pick was the operator's intent)."""
    c = PickCycle()
    d = c.decide(sit(holding=False, at_home=False, auto=auto, movement_busy=True), 10.0)
    assert d.step == Step.WAIT and "finishing a goal sent before" in d.reason and c.state == State.STARTING
    assert c.state != State.STOPPED
    d = c.decide(sit(holding=True, at_home=True, auto=auto), 12.0)   # it ended with a bottle held
    assert d.step == Step.PLACE_HELD, d
