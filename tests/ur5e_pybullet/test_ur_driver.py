"""The driver:=real arm (ur5e_pybullet.ur_driver, ArmController in scaled mode): the scaled
trajectory controller's time, the protective-stop / program state machine, the joint states at
500 Hz, and the driver's fault kinds."""
import math

import numpy as np
import pytest

from conftest import OBSERVATION_Q, find_package
from ur5e_pybullet.arm import PATH_TOLERANCE_VIOLATED
from ur5e_pybullet.faults import FaultError, make_fault, schedule_from_dict
from ur5e_pybullet.simulation import SimConfig, Simulation
from ur5e_pybullet.trajectory import PiecewiseTrajectory, Waypoint
from ur5e_pybullet.ur_driver import (
    ANSWER_PLAY_FAILED,
    ANSWER_UNLOCK_EARLY,
    SAFETY_NORMAL,
    SAFETY_PROTECTIVE_STOP,
    DriverError,
    JointStateResampler,
    URRobot,
)


@pytest.fixture
def sim(station_urdf):
    s = Simulation(SimConfig(urdf=station_urdf, find_package=find_package, initial_joints=OBSERVATION_Q,
                             camera_enabled=False, render_process=False))
    yield s
    s.close()


def start_move(sim, dq, duration, goal_id=1):
    q, qd, _ = sim.arm.state()
    target = q + np.asarray(dq)
    tr = PiecewiseTrajectory.from_waypoints([Waypoint(duration, target, np.zeros(6))], q, qd)
    sim.arm.start(goal_id, tr, sim.t)
    return target


def step_until_outcome(sim, ur, timeout):
    """Step (as the bridge does: the driver after each step) until a goal ends: (outcome, canceled)."""
    t_end = sim.t + timeout
    while sim.t < t_end:
        out = sim.step()
        ur.step(sim.t)
        if out is not None:
            return out, False
        if ur.outcomes:
            return ur.outcomes.pop(0)
    raise AssertionError(f"no goal outcome within {timeout} s")


# ---------------------------------------------------------------------- scaled time
@pytest.mark.parametrize("slider", [1.0, 0.5, 0.25])
def test_a_trajectory_takes_its_time_divided_by_the_speed_scaling(sim, slider):
    ur = URRobot(sim.arm)
    ur.set_speed_slider(slider, sim.t)
    assert ur.speed_scaling == slider and sim.arm.scaling == slider
    t0 = sim.t
    target = start_move(sim, [0.3, -0.2, 0.2, 0.1, 0.2, -0.3], 1.0)
    out, canceled = step_until_outcome(sim, ur, 10.0)
    assert out.code == 0 and not canceled, out.message
    assert sim.t - t0 == pytest.approx(1.0 / slider, abs=0.03), f"took {sim.t - t0:.3f} s at {slider}"
    assert np.abs(sim.arm.state()[0] - target).max() < 0.01


def test_the_controller_clock_advances_at_dt_times_the_scaling(sim):
    ur = URRobot(sim.arm)
    ur.set_speed_slider(0.5, sim.t)
    c0, t0 = sim.arm.clock(sim.t), sim.t
    for _ in range(240):
        sim.step()
    # the controller last ran at the start of the last step: the clock went on at 0.5 until then,
    # and reads 1:1 beyond it (as the JTC maps times after its last update)
    assert sim.arm.clock(sim.t) - c0 == pytest.approx(0.5 * (sim.t - sim.dt - t0) + sim.dt, abs=1e-9)
    assert sim.arm.clock(sim.t + 2.0) - sim.arm.clock(sim.t) == pytest.approx(2.0), "stamps map 1:1"


def test_legacy_runs_on_sim_time_unchanged(sim):
    assert not sim.arm.scaled and sim.arm.clock(12.3) == 12.3
    t0 = sim.t
    start_move(sim, [0.2, 0, 0, 0, 0, 0], 1.0)
    while True:
        out = sim.step()
        if out is not None:
            break
    assert out.code == 0 and sim.t - t0 == pytest.approx(1.0, abs=0.03)


def test_the_slider_refuses_what_is_not_a_fraction(sim):
    ur = URRobot(sim.arm)
    for bad in (1.5, -0.1, math.nan, math.inf, True, "0.5"):
        with pytest.raises(DriverError):
            ur.set_speed_slider(bad, 0.0)
    assert ur.slider == 1.0
    ur.set_speed_slider(0.0, 0.0)
    assert ur.speed_scaling == 0.0


def test_a_cancel_stops_along_the_jtc_stop_segment_in_controller_time(sim):
    ur = URRobot(sim.arm, stop_trajectory_duration=0.5)
    ur.set_speed_slider(0.5, sim.t)
    start_move(sim, [1.0, 0, 0, 0, 0, 0], 4.0)
    for _ in range(int(2.0 * 240)):
        sim.step()
    v0 = sim.arm.state()[1][0]
    assert v0 > 0.1
    t0 = sim.t
    out = sim.arm.cancel(sim.t)
    assert out.preempted
    while sim.arm.desired[1][0] > 1e-6 and sim.t < t0 + 3.0:
        sim.step()
    # 0.5 s of controller time at scaling 0.5: 1 s of sim time
    assert sim.t - t0 == pytest.approx(1.0, abs=0.02)


# ---------------------------------------------------------------------- the state machine
def test_protective_stop_unlock_and_play():
    class FakeArm:
        scaling = 1.0

        def use_scaled_time(self, d, t_now=0.0):
            pass

        def halt(self, t, stop_time, why):
            self.halted = (t, stop_time, why)
            return None

        def hold(self, t):
            self.held = t

    arm = FakeArm()
    ur = URRobot(arm, start_delay=0.5)
    assert ur.program_running and ur.safety_mode == SAFETY_NORMAL and ur.accepts_goals
    ur.set_speed_slider(0.7, 0.0)
    ur.protective_stop(10.0)
    assert not ur.program_running and not ur.accepts_goals
    assert ur.safety_mode == SAFETY_PROTECTIVE_STOP and ur.speed_scaling == 0.0
    assert arm.halted[0] == 10.0 and arm.scaling == 1.0, "the robot's own stop runs in sim time"
    assert [e.message for e in ur.events] == ["protective stop"]
    assert ur.play(11.0) == (False, ANSWER_PLAY_FAILED)
    assert ur.resend_program(11.0)[0] is False
    assert ur.unlock(12.0) == (False, ANSWER_UNLOCK_EARLY), "PolyScope's 5 s"
    ok, _ = ur.unlock(15.0)
    assert ok and ur.safety_mode == SAFETY_NORMAL
    assert not ur.program_running, "unlocking does not start the program"
    ur.step(20.0)
    assert not ur.program_running
    assert ur.play(20.0)[0]
    ur.step(20.4)
    assert not ur.program_running, "the program connects back after the start delay"
    ur.step(20.5)
    assert ur.program_running and ur.accepts_goals and ur.speed_scaling == 0.7 and arm.scaling == 0.7
    assert arm.held == 20.5, "the restarted controller holds where the arm is"
    ur.program_stop(30.0)
    assert not ur.program_running and ur.safety_mode == SAFETY_NORMAL
    assert ur.resend_program(31.0)[0]
    ur.step(31.5)
    assert ur.program_running


@pytest.mark.parametrize("outcome", ["preempted", "aborted"])
def test_a_protective_stop_ends_the_goal_and_stops_the_arm_quickly(sim, outcome):
    ur = URRobot(sim.arm, stop_time=0.25, goal_outcome=outcome)
    start_move(sim, [1.2, 0, 0, 0, 0, 1.5], 2.5)
    for _ in range(int(1.0 * 240)):
        sim.step()
    v = np.abs(sim.arm.state()[1]).max()
    assert v > 0.5
    ur.protective_stop(sim.t)
    out, canceled = ur.outcomes.pop(0)
    if outcome == "preempted":   # what controller_stopper + the JTC's stopping() do
        assert canceled and out.preempted and out.code == 0 and out.message == ""
    else:
        assert not canceled and out.code == PATH_TOLERANCE_VIOLATED and "protective stop" in out.message
    t0 = sim.t
    for _ in range(int(0.4 * 240)):
        sim.step()
        ur.step(sim.t)
    assert np.abs(sim.arm.state()[1]).max() < 0.02, "the arm still moves 0.4 s after the protective stop"
    assert sim.arm.goal_id is None and not ur.accepts_goals
    assert sim.t - t0 == pytest.approx(0.4, abs=0.01)


def test_the_driver_refuses_bad_settings(sim):
    with pytest.raises(DriverError, match="preempted"):
        URRobot(sim.arm, goal_outcome="ignored")
    with pytest.raises(DriverError, match="stop_time"):
        URRobot(sim.arm, stop_time=math.nan)


# ---------------------------------------------------------------------- joint states at 500 Hz
def test_joint_states_come_at_the_drivers_rate_interpolated_between_physics_states():
    rs = JointStateResampler(500.0)
    stamps, vals = [], []
    f = lambda t: np.array([2.0 * t - 1.0, 0.5])  # noqa: E731 (a linear motion: interpolated exactly)
    for k in range(0, 241):
        t = k / 240.0
        for ts, q, qd, e in rs.add(t, f(t), np.array([2.0, 0.0]), np.array([k, 0.0])):
            assert ts <= t + 1e-12, "a sample stamped after the physics state it needs"
            assert np.allclose(qd, [2.0, 0.0]) and e[0] == k, "velocity interpolated, effort the newer state's"
            stamps.append(ts)
            vals.append(q)
    s = np.array(stamps)
    assert len(s) == 501 and s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.allclose(np.diff(s), 0.002, atol=1e-12)
    assert np.allclose(np.array(vals), np.array([f(t) for t in s]))
    with pytest.raises(ValueError):
        JointStateResampler(0.0)


# ---------------------------------------------------------------------- fault kinds
def test_driver_fault_kinds_are_validated():
    assert make_fault("protective_stop", 5.0).params == {}
    assert make_fault("speed_slider", 1.0, 2.0, {"fraction": 0.3}).params == {"fraction": 0.3}
    with pytest.raises(FaultError, match="duration"):
        make_fault("protective_stop", 5.0, 1.0)
    with pytest.raises(FaultError, match="duration"):
        make_fault("program_stop", 5.0, 1.0)
    with pytest.raises(FaultError, match="fraction"):
        make_fault("speed_slider", 1.0, 0.0, {"fraction": 1.5})
    with pytest.raises(FaultError, match="required"):
        make_fault("speed_slider", 1.0)
    with pytest.raises(FaultError, match="unknown parameter"):
        make_fault("protective_stop", 1.0, 0.0, {"force": 3})
    kinds = [f.kind for f in schedule_from_dict({"speed_slider": [{"t": 1, "fraction": 0.5}],
                                                 "protective_stop": [{"t": 2}]})]
    assert kinds == ["speed_slider", "protective_stop"]


def test_scheduled_driver_faults_act_at_their_times(sim):
    ur = URRobot(sim.arm)
    sim.faults.attach_driver(ur)
    sim.faults.add(make_fault("speed_slider", 0.5, 0.5, {"fraction": 0.25}), sim.t)
    sim.faults.add(make_fault("protective_stop", 1.5), sim.t)
    seen = {}
    while sim.t < 2.0:
        sim.step()
        seen.setdefault(round(ur.speed_scaling, 3), sim.t)
    assert seen[0.25] == pytest.approx(0.5, abs=2 * sim.dt)
    assert seen[1.0] == pytest.approx(0.0, abs=2 * sim.dt)
    assert seen[0.0] == pytest.approx(1.5, abs=2 * sim.dt)
    assert ur.slider == 1.0, "the slider went back at the end of its fault"
    assert ur.safety_mode == SAFETY_PROTECTIVE_STOP


def test_a_driver_fault_without_the_real_profile_does_nothing_but_say_so(sim):
    sim.faults.add(make_fault("protective_stop", 0.0), sim.t)
    sim.step()
    assert any("driver:=real" in what for _, what in sim.faults.log)
