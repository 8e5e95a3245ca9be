"""Gripper timing analysis: the original's tables, and one row checked in the simulator."""
import pytest

from conftest import OBSERVATION_Q, find_package
from ur5e_motion.gripper_timing import ORIGINAL_GRIPPERS, GripperSpec, table


def test_the_2f85_tolerates_no_late_bottle_at_10_cm_s():
    g = ORIGINAL_GRIPPERS[0]
    assert g.time_to_contact == pytest.approx(0.85 * 65 / 85)
    assert g.catch_window == pytest.approx(0.020)
    assert g.max_speed == pytest.approx(0.10)
    assert g.tolerated_error(0.0) == pytest.approx(0.020)
    assert g.tolerated_error(0.05) == pytest.approx(0.010)
    assert g.tolerated_error(0.12) == 0.0


def test_faster_grippers_allow_faster_belts():
    speeds = [g.max_speed for g in ORIGINAL_GRIPPERS]
    assert speeds[1] > speeds[2] > speeds[3] > speeds[0]
    rows = table(ORIGINAL_GRIPPERS[3], [0.0, 0.1])
    assert rows[0]["tolerated_error_mm"] == pytest.approx((17.5 + 20) / 2)
    assert rows[1]["late_mm"] < rows[0]["late_mm"] < rows[1]["early_mm"]


def test_bad_specs_are_refused():
    with pytest.raises(ValueError):
        GripperSpec("x", 0.01, 0.5, 0.02)  # stroke below the lip


def _wait_and_close(station_urdf, late_by, speed=0.05):
    """The 2F-85 waits at the grasp pose; the bottle arrives `late_by` m later than predicted;
    the close starts the closing time before the predicted arrival (the original's timing).
    Returns whether the simulator's physics says the bottle is held."""
    from sim_helpers import Arm

    from model_spawner.bottle import BottleSpec, bottle_urdf
    from ur5e_pybullet import bottles as B
    from ur5e_pybullet.simulation import SimConfig, Simulation

    sim = Simulation(SimConfig(urdf=station_urdf, find_package=find_package, initial_joints=OBSERVATION_Q,
                               camera_enabled=False, render_process=False, belt_speed=speed))
    try:
        spec = BottleSpec()
        x_grasp, lip_z = 0.1, sim.belt_path.top_z + spec.height
        Arm(sim).move([x_grasp, 0.5, lip_z - 0.012], 2.0)
        x0 = x_grasp - 0.12
        p = sim.belt_path.point(x0, 0.0)
        b = sim.spawn_bottle(bottle_urdf(spec), p, velocity=sim.belt_path.surface_velocity(p, speed))
        t_arrive = sim.t + (x_grasp - x0) / speed
        t_close = (t_arrive - late_by / speed) - sim.cfg.closing_time
        while sim.t < t_close:
            sim.step()
        sim.gripper.command(0.0, 100.0)
        for _ in range(int(1.5 / sim.dt)):
            sim.step()
        sim.update_bottles()
        return b.state == B.GRASPED
    finally:
        sim.close()


def test_one_row_against_the_simulator(station_urdf):
    """2F-85 at 0.05 m/s: the table tolerates a bottle 10 mm late; the simulator agrees to within
    a few mm (its pads hold a round lip only within their friction cone, so its early-side
    window is a little narrower than the table's 30 mm)."""
    g = ORIGINAL_GRIPPERS[0]
    late = g.tolerated_late(0.05)
    assert late == pytest.approx(0.010)
    assert _wait_and_close(station_urdf, 0.5 * late)
    assert _wait_and_close(station_urdf, late - 0.002)
    assert not _wait_and_close(station_urdf, late + 0.004)
    assert not _wait_and_close(station_urdf, 1.6 * late)
    assert _wait_and_close(station_urdf, -0.8 * g.tolerated_early(0.05))
    assert not _wait_and_close(station_urdf, -1.2 * g.tolerated_early(0.05))
