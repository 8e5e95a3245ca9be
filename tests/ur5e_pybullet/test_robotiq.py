"""The driver:=real gripper (ur5e_pybullet.robotiq): robotiq_2f_gripper_action_server's register
mapping and result semantics, out-of-range goals, and the registers over the simulated fingers."""
import math

import numpy as np
import pytest

from conftest import OBSERVATION_Q, find_package
from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_pybullet.robotiq import (
    OBJ_AT_POSITION,
    OBJ_MOVING,
    OBJ_STOPPED_CLOSING,
    GoalOutOfRange,
    GripperInput,
    Registers2F85,
    ServerLogic,
    ServerParams,
    goal_to_registers,
    registers_to_result,
)
from ur5e_pybullet.simulation import SimConfig, Simulation

P = ServerParams()          # the upstream launch file's defaults
DPT = 0.102 / 255           # m per position tick with those
EPT = 70.0 / 255            # N per force tick


def test_defaults_are_the_upstream_launch_files():
    assert (P.min_gap, P.max_gap, P.min_effort, P.max_effort) == (-0.017, 0.085, 30.0, 100.0)
    assert P.dist_per_tick == pytest.approx(0.0004)


@pytest.mark.parametrize("position, effort, rpr, rfr", [
    (0.085, 30.0, 0, 0),         # open, weakest
    # 0.085 / 0.0004 = 212.5 and (100 - 30) / (70 / 255) = 254.99999999999997 in doubles (C++'s too):
    # truncated as static_cast<uint8_t> does
    (0.0, 100.0, 212, 254),
    (0.04, 50.0, 112, 72),       # 112.5 -> 112; (50 - 30) / (70 / 255) = 72.86 -> 72
    (0.02, 65.0, 162, 127),      # 162.5 -> 162; 127.5 -> 127
    (-0.017 + 1e-9, 30.0, 254, 0),
])
def test_a_goal_maps_to_the_position_and_force_registers_by_truncation(position, effort, rpr, rfr):
    assert goal_to_registers(position, effort, P) == (rpr, rfr)


@pytest.mark.parametrize("position, effort, message", [
    (0.0, 0.0, "Goal gripper effort out of range (30.000000 to 100.000000 N): 0.000000 N"),
    (0.0, 100.5, "Goal gripper effort out of range (30.000000 to 100.000000 N): 100.500000 N"),
    (0.09, 50.0, "Goal gripper gap size is out of range(-0.017000 to 0.085000): 0.090000 m"),
    (-0.02, 50.0, "Goal gripper gap size is out of range(-0.017000 to 0.085000): -0.020000 m"),
    (math.nan, 50.0, "Goal gripper gap size is out of range(-0.017000 to 0.085000): nan m"),
    (0.0, math.inf, "Goal gripper effort out of range (30.000000 to 100.000000 N): inf N"),
])
def test_a_goal_out_of_range_gives_the_real_servers_warning(position, effort, message):
    with pytest.raises(GoalOutOfRange) as e:
        goal_to_registers(position, effort, P)
    assert str(e.value) == message


def test_the_result_position_is_the_actual_register_and_so_inverted_against_the_gap():
    # reached rPR 212 (commanded 0.0 m, fingers closed): upstream reports 212 ticks + min_gap
    r = registers_to_result(GripperInput(gGTO=1, gOBJ=OBJ_AT_POSITION, gPR=212, gPO=212, gCU=0), 212, P)
    assert r.position == pytest.approx(212 * DPT - 0.017)
    assert r.position == pytest.approx(0.0678, abs=1e-9)
    assert r.effort == pytest.approx(30.0) and r.reached_goal and not r.stalled
    # open (gPO 0): the reported position is min_gap, not the 85 mm gap
    r = registers_to_result(GripperInput(gGTO=1, gOBJ=OBJ_AT_POSITION, gPO=0, gCU=255), 0, P)
    assert r.position == pytest.approx(-0.017) and r.effort == pytest.approx(100.0)
    # a commanded p reached: max_gap + min_gap - p, within a tick
    for p in (0.0, 0.02, 0.04, 0.07):
        rpr, _ = goal_to_registers(p, 50.0, P)
        r = registers_to_result(GripperInput(gGTO=1, gOBJ=OBJ_AT_POSITION, gPO=rpr), rpr, P)
        assert r.position == pytest.approx(0.085 - 0.017 - p, abs=DPT)


@pytest.mark.parametrize("gobj, stalled", [(0, False), (1, True), (2, True), (3, False)])
def test_stalled_is_an_object_detected_and_reached_is_the_register_match(gobj, stalled):
    r = registers_to_result(GripperInput(gGTO=1, gOBJ=gobj, gPR=212, gPO=160, gCU=40), 212, P)
    assert r.stalled is stalled
    assert r.reached_goal is False
    assert r.effort == pytest.approx(40 * EPT + 30.0)


def test_an_out_of_range_goal_before_any_command_never_completes():
    logic = ServerLogic(P)
    regs, msg = logic.goal(0.0, 0.0)
    assert regs is None and "effort out of range" in msg
    # the gripper, activated and never commanded: gGTO 0; status after status, only feedback
    for gobj in (0, 3):
        what, _ = logic.status(GripperInput(gGTO=0, gOBJ=gobj, gPR=0, gPO=0))
        assert what == "feedback"


def test_an_out_of_range_goal_after_a_command_ends_as_that_command_does():
    """analysisCB compares the echo with the goal registers the refused goal left as they were."""
    logic = ServerLogic(P)
    regs, _ = logic.goal(0.04, 50.0)
    assert regs == (112, 72)
    moving = GripperInput(gGTO=1, gOBJ=OBJ_MOVING, gPR=112, gPO=60)
    done = GripperInput(gGTO=1, gOBJ=OBJ_AT_POSITION, gPR=112, gPO=112)
    assert logic.status(moving)[0] == "feedback"
    assert logic.status(done)[0] == "succeeded"
    regs, _ = logic.goal(0.0, 0.0)           # out of range: nothing sent
    assert regs is None and logic.goal_rpr == 112
    assert logic.status(moving)[0] == "feedback"   # while the old motion goes on
    what, r = logic.status(done)                   # and done when it is, with its result
    assert what == "succeeded" and r.reached_goal


def test_a_fault_aborts_and_a_new_position_needs_its_echo():
    logic = ServerLogic(P)
    logic.goal(0.0, 50.0)
    # the echo still shows the previous request: not done even though the fingers rest
    assert logic.status(GripperInput(gGTO=1, gOBJ=OBJ_AT_POSITION, gPR=0, gPO=0))[0] == "feedback"
    assert logic.status(GripperInput(gGTO=1, gOBJ=OBJ_AT_POSITION, gPR=212, gPO=212, gFLT=5))[0] == "aborted"


def test_server_parameters_are_checked():
    with pytest.raises(ValueError, match="max_gap"):
        ServerParams(min_gap=0.1, max_gap=0.085)
    with pytest.raises(ValueError, match="max_effort"):
        ServerParams(min_effort=100.0, max_effort=30.0)
    with pytest.raises(ValueError, match="finite"):
        ServerParams(min_gap=math.nan)


# ---------------------------------------------------------------------- over the simulated fingers
@pytest.fixture
def sim(station_urdf):
    s = Simulation(SimConfig(urdf=station_urdf, find_package=find_package, initial_joints=OBSERVATION_Q,
                             camera_enabled=False, render_process=False))
    yield s
    s.close()


def run_goal(sim, hw, logic, position, effort, timeout=3.0):
    """Send a goal as the bridge does and step until analysisCB ends it: (what, result, statuses)."""
    regs, _ = logic.goal(position, effort)
    if regs is not None:
        hw.command(*regs)
    n_status = 0
    next_status = sim.t
    t_end = sim.t + timeout
    while sim.t < t_end:
        sim.step()
        if sim.t + 1e-9 >= next_status:
            next_status += 1.0 / 50.0
            n_status += 1
            what, r = logic.status(hw.status(sim.t))
            if what != "feedback":
                return what, r, n_status
    return "timeout", None, n_status


def test_registers_map_to_the_fingers_gap_and_force(sim):
    hw = Registers2F85(sim.gripper)
    assert hw.gap_of(0) == pytest.approx(0.085)
    assert hw.gap_of(112) == pytest.approx(0.085 - 112 * DPT)
    assert hw.gap_of(255) == 0.0 and hw.gap_of(213) == 0.0      # clamped to the real range
    assert hw.register_of(0.085) == 0 and hw.register_of(0.0) == 212
    assert hw.force_of(0) == pytest.approx(20.0) and hw.force_of(255) == pytest.approx(235.0)
    st = hw.status(0.0)
    assert (st.gACT, st.gSTA, st.gGTO, st.gPO) == (1, 3, 0, 0), "activated, not commanded, open"


def test_a_close_and_an_open_report_the_register_semantics(sim):
    hw, logic = Registers2F85(sim.gripper), ServerLogic(P)
    what, r, n = run_goal(sim, hw, logic, 0.0, 50.0)
    assert what == "succeeded", what
    st = sim.gripper.status()
    assert st.gap < 0.0005, f"fingers at {st.gap * 1000:.2f} mm"
    assert r.reached_goal and not r.stalled
    assert r.position == pytest.approx(212 * DPT - 0.017), "the result's position is gPO's, inverted"
    assert sim.gripper.force == pytest.approx(20.0 + 215.0 * 72 / 255), "grip force from rFR"
    assert 0.80 * 50 * sim.cfg.closing_time <= n <= 1.3 * 50 * sim.cfg.closing_time + 5, f"{n} statuses"
    what, r, _ = run_goal(sim, hw, logic, 0.085, 100.0)
    assert what == "succeeded" and r.reached_goal
    assert sim.gripper.status().gap == pytest.approx(0.085, abs=0.0005)
    assert r.position == pytest.approx(-0.017)


def test_an_out_of_range_goal_moves_nothing_and_does_not_end(sim):
    hw, logic = Registers2F85(sim.gripper), ServerLogic(P)
    gap0 = sim.gripper.status().gap
    what, _, n = run_goal(sim, hw, logic, 0.0, 0.0, timeout=2.0)
    assert what == "timeout" and n >= 99
    assert sim.gripper.status().gap == pytest.approx(gap0, abs=1e-5), "the fingers moved"


def test_closing_on_a_lip_stalls_and_the_bottle_is_held(sim):
    from sim_helpers import Arm

    sim.belt.set_speed(0.0, immediate=True)
    p = sim.belt_path.point(0.0, 0.0)
    b = sim.spawn_bottle(bottle_urdf(BottleSpec()), p)
    for _ in range(100):
        sim.step()
    sim.update_bottles()
    lip = np.array(b.last_lip)
    arm = Arm(sim)
    arm.move(lip + [0, 0, 0.10], 2.0)
    arm.move(lip + [0, 0, -0.012], 1.0)
    hw, logic = Registers2F85(sim.gripper), ServerLogic(P)
    what, r, _ = run_goal(sim, hw, logic, 0.0, 100.0)
    assert what == "succeeded"
    assert r.stalled and not r.reached_goal, r
    assert hw.status(sim.t).gOBJ == OBJ_STOPPED_CLOSING
    gap = sim.gripper.status().gap
    assert 0.015 < gap < 0.025
    assert r.position == pytest.approx(0.085 - 0.017 - gap, abs=DPT), "inverted gap"
    assert sim.gripper.attached == b.body, "held physically (both pads touch it)"
    # a second close while it is held (a restarted movement server's gentle probe) stalls on it at
    # once, as the real gripper re-stalls on its object: it succeeds, stalled, and drops nothing
    logic2 = ServerLogic(P)
    what, r, n = run_goal(sim, hw, logic2, 0.0, 30.0, timeout=3.0)
    assert what == "succeeded", f"a close on a held bottle never ended ({what})"
    assert r.stalled and n <= 10, (r, n)
    assert sim.gripper.attached == b.body and sim.gripper.status().gap == pytest.approx(gap, abs=1e-3)
