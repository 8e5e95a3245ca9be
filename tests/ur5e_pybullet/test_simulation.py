"""The simulated station's physics without ROS: belt, bottles, bin, discard, gripper, grasp, arm."""

import numpy as np
import pytest
from sim_helpers import Arm

from conftest import OBSERVATION_Q, find_package
from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_pybullet import bottles as B
from ur5e_pybullet.simulation import SimConfig, Simulation
from ur5e_pybullet.trajectory import PiecewiseTrajectory, Waypoint

URDF_BOTTLE = bottle_urdf(BottleSpec())


def make_sim(urdf, **kw):
    kw.setdefault("camera_enabled", False)
    kw.setdefault("render_process", False)
    return Simulation(SimConfig(urdf=urdf, find_package=find_package, initial_joints=OBSERVATION_Q, **kw))


def run(sim, seconds):
    for _ in range(int(round(seconds / sim.dt))):
        sim.step()
    sim.update_bottles()


@pytest.fixture
def sim(station_urdf):
    s = make_sim(station_urdf)
    yield s
    s.close()


@pytest.mark.parametrize("speed", [0.10, 0.30])
def test_a_bottle_moves_at_the_belt_speed(station_urdf, speed):
    sim = make_sim(station_urdf, belt_speed=speed)
    try:
        p = sim.belt_path.point(-0.8, 0.0)
        b = sim.spawn_bottle(URDF_BOTTLE, p, velocity=sim.belt_path.surface_velocity(p, speed))
        run(sim, 0.5)
        s0, t0 = sim.belt_path.locate(b.last_pose[0])[0], sim.t
        run(sim, 2.0)
        s1, t1 = sim.belt_path.locate(b.last_pose[0])[0], sim.t
        assert (s1 - s0) / (t1 - t0) == pytest.approx(speed, rel=0.02)
        assert b.state == B.ON_BELT
    finally:
        sim.close()


def test_a_bottle_placed_at_rest_is_carried_along(sim):
    b = sim.spawn_bottle(URDF_BOTTLE, sim.belt_path.point(-0.5, 0.05))
    run(sim, 1.5)
    v = sim.belt_path.path_speed_of(b.last_pose[0], b.last_twist[0])
    assert v == pytest.approx(0.10, rel=0.02)
    assert b.state == B.ON_BELT, "friction from the belt must not tip a bottle over"


@pytest.mark.parametrize("speed", [0.0, 0.10])
def test_a_bottle_laid_on_its_side_stays_lying_and_rides_at_the_belts_speed(sim, speed):
    import pybullet as pb
    from scipy.spatial.transform import Rotation

    sim.belt.set_speed(speed, immediate=True)
    p = np.array(sim.belt_path.point(-0.5, 0.0)) + [0, 0, 0.025]
    b = sim.spawn_bottle(URDF_BOTTLE, p, quat=tuple(Rotation.from_euler("x", 90, degrees=True).as_quat()),
                         velocity=sim.belt_path.surface_velocity(p, speed))
    com = pb.getDynamicsInfo(b.body, -1, physicsClientId=sim.client)[3]
    assert com[2] == pytest.approx(BottleSpec().com_height, abs=1e-4), "the centre of mass is not the URDF's"
    run(sim, 1.0)
    s0 = sim.belt_path.locate(b.last_pose[0])[0]
    run(sim, 2.0)
    up = np.array(pb.getMatrixFromQuaternion(b.last_pose[1])).reshape(3, 3)[:, 2]
    assert abs(up[2]) < 0.1, f"it stood up again (its axis {np.degrees(np.arccos(up[2])):.0f} degrees from vertical)"
    assert b.state == B.FALLEN
    v = (sim.belt_path.locate(b.last_pose[0])[0] - s0) / 2.0
    assert v == pytest.approx(speed, abs=0.01), f"lying, it rides at {v:.3f} m/s on a {speed} m/s belt"


@pytest.mark.parametrize("fixture, length, radius", [("station_urdf_arc", 1.6, 0.6),
                                                      ("station_urdf_left_arc", 2.0, -0.6)], ids=["right", "left"])
def test_an_arc_belt_carries_bottles_along_its_arc(request, fixture, length, radius):
    sim = make_sim(request.getfixturevalue(fixture), belt_shape="arc", belt_length=length, belt_radius=radius,
                   belt_speed=0.1)
    try:  # turning right, towards the robot, the belt passes over the ChArUco board: named
        assert [("charuco_board" in w) for w in sim.layout_warnings] == ([True] if radius > 0 else [])
        p = sim.belt_path.point(-0.6, 0.0)
        b = sim.spawn_bottle(URDF_BOTTLE, p, velocity=sim.belt_path.surface_velocity(p, 0.1))
        run(sim, 0.5)
        s0, t0 = sim.belt_path.locate(b.last_pose[0])[0], sim.t
        run(sim, 6.0)
        s1, lat = sim.belt_path.locate(b.last_pose[0])
        assert (s1 - s0) / (sim.t - t0) == pytest.approx(0.10, rel=0.02)
        assert abs(lat) < 0.005, f"bottle drifted {lat * 1000:.1f} mm off the centre line"
        assert b.state == B.ON_BELT
    finally:
        sim.close()


def test_belt_speed_ramps_to_a_new_setpoint(sim):
    sim.belt.set_speed(0.3)
    run(sim, 0.2)
    assert 0.1 < sim.belt.speed < 0.3
    run(sim, 0.5)
    assert sim.belt.speed == pytest.approx(0.3)
    with pytest.raises(ValueError):
        sim.belt.set_speed(float("nan"))


def test_what_leaves_the_belt_end_is_discarded_and_removed(sim):
    sim.belt.set_speed(0.3, immediate=True)
    p = sim.belt_path.point(0.9, 0.0)
    b = sim.spawn_bottle(URDF_BOTTLE, p, velocity=sim.belt_path.surface_velocity(p, 0.3))
    run(sim, 2.0)
    assert b.state == B.DISCARDED and b.removed
    assert b.id not in [x.id for x in sim.bottles.live()]


def test_a_bottle_dropped_over_the_bin_is_in_the_bin(sim):
    centre = sim.bottles.bin.floor_center
    b = sim.spawn_bottle(URDF_BOTTLE, centre + [0.0, 0.0, 0.25])
    run(sim, 1.0)
    assert b.state == B.IN_BIN
    run(sim, 3.0)
    assert b.removed and b.state == B.IN_BIN, "settled bottles leave the physics, keeping their state"


@pytest.mark.parametrize("closing_time", [0.85, 0.5])
def test_full_close_takes_the_closing_time(station_urdf, closing_time):
    sim = make_sim(station_urdf, closing_time=closing_time)
    try:
        t0 = sim.t
        sim.gripper.command(0.0)
        while sim.gripper.moving and sim.t - t0 < 5:
            sim.step()
        st = sim.gripper.status()
        assert st.reached and not st.stalled
        assert sim.t - t0 == pytest.approx(closing_time, rel=0.02)
    finally:
        sim.close()


def grasp_a_standing_bottle(sim):
    """A bottle standing on the stopped belt, the fingers closed on its lip: (bottle, arm, lip)."""
    b = sim.spawn_bottle(URDF_BOTTLE, sim.belt_path.point(0.0, 0.0))
    run(sim, 0.3)
    arm = Arm(sim)
    lip = np.array(b.last_lip)
    arm.move(lip + [0, 0, 0.10], 2.0)
    arm.move(lip + [0, 0, -0.012], 1.0)
    sim.gripper.command(0.0, 100.0)
    run(sim, 1.0)
    return b, arm, lip


def test_a_bottle_between_the_fingers_is_held_lifted_and_released(station_urdf):
    sim = make_sim(station_urdf, belt_speed=0.0)
    try:
        b, arm, lip = grasp_a_standing_bottle(sim)
        assert sim.gripper.attached == b.body and b.state == B.GRASPED
        st = sim.gripper.status()
        assert st.stalled and 0.018 < st.gap < 0.024, f"fingers should stop on the 20 mm lip, gap {st.gap}"
        arm.move(lip + [0, 0, 0.15], 1.0)
        sim.update_bottles()
        assert b.last_lip[2] == pytest.approx(lip[2] + 0.162, abs=0.003), "the bottle must rise with the gripper"
        sim.gripper.command(0.085)
        run(sim, 1.0)
        assert sim.gripper.attached is None and b.state != B.GRASPED
        assert b.last_lip[2] < lip[2] + 0.05, "released, it falls"
    finally:
        sim.close()


def test_deleting_a_held_bottle_frees_the_gripper_and_leaves_the_arm_where_it_is(station_urdf):
    """A held bottle's body is parked for reuse (far below the floor), not destroyed: the grasp
    must let go of it first, or the parked body drags the arm away."""
    sim = make_sim(station_urdf, belt_speed=0.0)
    try:
        b, arm, lip = grasp_a_standing_bottle(sim)
        assert sim.gripper.attached == b.body
        arm.move(lip + [0, 0, 0.15], 1.0)
        q_held = sim.arm.state()[0].copy()
        sim.remove_bottle(b.id)
        assert sim.gripper.attached is None, "the gripper still holds a deleted bottle"
        run(sim, 1.0)
        q = sim.arm.state()[0]
        assert np.max(np.abs(q - q_held)) < 0.01, f"the arm moved after the delete: {q - q_held}"
        st = sim.gripper.status()
        assert not st.stalled, "the fingers should not hold on to nothing"
        sim.gripper.command(0.0)
        run(sim, 1.2)
        assert sim.gripper.status().gap < 0.002, "the fingers close freely where the bottle was"
    finally:
        sim.close()


def test_closing_on_nothing_holds_nothing(station_urdf):
    sim = make_sim(station_urdf, belt_speed=0.0)
    try:
        b = sim.spawn_bottle(URDF_BOTTLE, sim.belt_path.point(0.3, 0.0))
        arm = Arm(sim)
        lip = np.array(sim.belt_path.point(0.0, 0.0)) + [0, 0, BottleSpec().height]
        arm.move(lip + [0, 0, -0.012], 2.0)
        sim.gripper.command(0.0)
        run(sim, 1.2)
        assert sim.gripper.attached is None and sim.gripper.status().reached
        assert b.state == B.ON_BELT
    finally:
        sim.close()


def test_arm_reaches_the_end_of_a_trajectory_and_cancel_stops_it_smoothly(sim):
    q0, _, _ = sim.arm.state()
    goal = q0 + np.array([0.5, -0.2, 0.3, 0.2, 0.4, -0.6])
    tr = PiecewiseTrajectory.from_waypoints([Waypoint(2.0, goal, np.zeros(6))], q0, np.zeros(6))
    sim.arm.start(7, tr, sim.t)
    out = None
    for _ in range(int(3.0 / sim.dt)):
        out = sim.step() or out
        if out:
            break
    assert out is not None and out.goal_id == 7 and out.code == 0
    q, _, _ = sim.arm.state()
    assert np.abs(q - goal).max() < 0.005
    # cancel halfway through a motion back
    tr = PiecewiseTrajectory.from_waypoints([Waypoint(2.0, q0, np.zeros(6))], q, np.zeros(6))
    sim.arm.start(8, tr, sim.t)
    run(sim, 1.0)
    _, qd_before, _ = sim.arm.state()
    assert np.abs(qd_before).max() > 0.2
    out = sim.arm.cancel(sim.t)
    assert out.goal_id == 8 and out.preempted
    vels = []
    for _ in range(int(1.0 / sim.dt)):
        sim.step()
        vels.append(sim.arm.state()[1])
    vels = np.array(vels)
    assert np.abs(vels[-1]).max() < 0.01, "the arm must be at rest after the stop"
    accel = np.abs(np.diff(vels, axis=0)).max() / sim.dt
    assert accel < 3.0 * 1.5, f"stopping took {accel:.1f} rad/s^2: not smooth"


def test_a_goal_stamped_ahead_takes_over_at_its_stamp_and_the_motion_goes_on_without_a_jump(sim):
    """As the joint_trajectory_controller's trajectory replacement: the new goal preempts the old
    one at once, but the arm follows the old trajectory until the new one's start time; a new
    trajectory that starts where the old one is then continues the motion smoothly."""
    q0, _, _ = sim.arm.state()
    t0 = sim.t
    far = q0 + np.array([0.6, -0.3, 0.3, 0.3, 0.4, -0.5])
    a = PiecewiseTrajectory.from_waypoints([Waypoint(2.0, far, np.zeros(6))], q0, np.zeros(6))
    sim.arm.start(1, a, t0)
    run(sim, 0.8)
    t_switch = sim.t + 0.4
    q_s, qd_s, _ = sim.arm.setpoint_at(t_switch)
    np.testing.assert_allclose(q_s, a.sample(t_switch - t0)[0], atol=1e-12)
    other = q0 + np.array([-0.2, 0.1, -0.2, 0.1, 0.0, 0.3])
    b = PiecewiseTrajectory.from_waypoints([Waypoint(1.5, other, np.zeros(6))], q_s, qd_s)
    old = sim.arm.start(2, b, t_switch)
    assert old is not None and old.goal_id == 1 and old.preempted, "the old goal ends at once, preempted"
    vels, out = [], None
    while sim.t < t_switch + 2.0:
        if sim.t < t_switch - sim.dt:
            np.testing.assert_allclose(sim.arm.setpoint_at(sim.t)[0], a.sample(sim.t - t0)[0], atol=1e-12,
                                       err_msg="before its stamp the arm goes on along the old trajectory")
        out = sim.step() or out
        vels.append(sim.arm.state()[1])
    assert out is not None and out.goal_id == 2 and out.code == 0
    np.testing.assert_allclose(sim.arm.state()[0], other, atol=0.005)
    vels = np.array(vels)
    assert np.abs(vels).max() > 0.2
    accel = np.abs(np.diff(vels, axis=0)).max() / sim.dt
    # the bridge jumping to the new trajectory's first point 0.4 s early would show as a spike
    assert accel < 8.0, f"{accel:.1f} rad/s^2 at the switch: the motion jumped"


def test_render_process_shows_the_same_image_as_in_process_rendering(station_urdf):
    a = make_sim(station_urdf, camera_enabled=True, render_process=False, camera_latency=0.0)
    b = make_sim(station_urdf, camera_enabled=True, render_process=True, camera_latency=0.0)
    try:
        for s in (a, b):
            s.spawn_bottle(URDF_BOTTLE, s.belt_path.point(-0.15, 0.02), color=(0.9, 0.1, 0.1, 1.0))
            s.step()
        fa, fb = a.camera_frames(), b.camera_frames()
        assert len(fa) == len(fb) == 1 and fa[0][0] == fb[0][0]
        img_a, img_b = fa[0][1], fb[0][1]
        assert img_a.shape == (480, 640, 3)
        assert np.abs(img_a.astype(int) - img_b).max() == 0
        red = (img_a[..., 0] > 150) & (img_a[..., 1] < 80)
        assert red.sum() > 200, "the red bottle below the camera must be in the image"
    finally:
        a.close()
        b.close()


def test_frames_are_published_after_the_latency_with_the_capture_stamp(station_urdf):
    sim = make_sim(station_urdf, camera_enabled=True, render_process=False, camera_latency=0.1, camera_rate=15.0)
    try:
        got = []
        for _ in range(int(1.0 / sim.dt)):
            sim.step()
            for stamp, _img in sim.camera_frames():
                got.append((sim.t, stamp))
        assert 13 <= len(got) <= 14
        lat = [t - s for t, s in got]
        assert min(lat) >= 0.1 - 1e-9 and max(lat) < 0.1 + sim.dt + 1e-9
        stamps = np.array([s for _, s in got])
        assert np.diff(stamps).mean() == pytest.approx(1 / 15, rel=0.05)
    finally:
        sim.close()


def test_the_true_camera_mount_differs_from_the_nominal_one_by_the_configured_offset(station_urdf):
    import pybullet as pb

    sim = make_sim(station_urdf, camera_mount_xyz=(0.003, -0.002, 0.004), camera_mount_rpy=(0.02, -0.01, 0.03))
    try:
        p_nom, q_nom = sim.robot.link_pose("camera_optical_frame")
        p_true, q_true = sim.true_camera_pose()
        inv_p, inv_q = pb.invertTransform(p_nom, q_nom)
        d_p, d_q = pb.multiplyTransforms(inv_p, inv_q, p_true, q_true)
        np.testing.assert_allclose(d_p, (0.003, -0.002, 0.004), atol=1e-6)
        np.testing.assert_allclose(pb.getEulerFromQuaternion(d_q), (0.02, -0.01, 0.03), atol=1e-6)
    finally:
        sim.close()


def test_a_removed_bottles_body_is_reused_and_behaves_like_a_new_one(sim):
    """PyBullet keeps part of a removed URDF body's memory: the registry parks removed bodies and
    reuses them for the next bottle of the same model, which must fall, sit and ride the belt
    exactly as a freshly loaded one."""
    p = sim.belt_path.point(-0.5, 0.0)
    first = sim.spawn_bottle(URDF_BOTTLE, p + [0, 0, 0.05], color=(0.9, 0.1, 0.1, 1.0))
    run(sim, 1.0)
    fresh = np.array(first.last_pose[0]) - sim.belt_path.point(*sim.belt_path.locate(first.last_pose[0]))
    sim.remove_bottle(first.id)
    assert sim.bottles.pooled() == 1
    run(sim, 0.5)
    second = sim.spawn_bottle(URDF_BOTTLE, p + [0, 0, 0.05])
    assert second.body == first.body and second.id != first.id
    assert sim.bottles.pooled() == 0
    assert second.mass == pytest.approx(first.mass)
    assert second.color != (0.9, 0.1, 0.1, 1.0), "a reused body gets its model's own colour back"
    run(sim, 1.0)
    again = np.array(second.last_pose[0]) - sim.belt_path.point(*sim.belt_path.locate(second.last_pose[0]))
    assert np.abs(again - fresh).max() < 1e-3, "a reused body must come to rest as a new one does"
    assert second.state == B.ON_BELT
    s0 = sim.belt_path.locate(second.last_pose[0])[0]
    run(sim, 0.5)  # its speed over half a second: a bottle dropped 5 cm still rocks a little
    v = (sim.belt_path.locate(second.last_pose[0])[0] - s0) / 0.5
    assert v == pytest.approx(0.10, rel=0.02)


def test_spawning_and_removing_many_bottles_does_not_grow_the_world(sim):
    bodies = set()
    for _ in range(30):
        b = sim.spawn_bottle(URDF_BOTTLE, sim.belt_path.point(-0.5, 0.0))
        bodies.add(b.body)
        sim.step()
        sim.remove_bottle(b.id)
    assert len(bodies) == 1, "each removed body is reused"
    import pybullet as pb

    assert pb.getNumBodies(physicsClientId=sim.client) < 15


@pytest.mark.parametrize("filename, why", [
    ("/etc/passwd", "only package:// URIs"),
    ("file:///tmp/x.obj", "only package:// URIs"),
    ("package://no_such_package_here/x.obj", "no package"),
    ("package://model_spawner/../../../../etc/x.obj", "leaves the package"),
])
def test_a_bottle_model_reaching_outside_the_workspace_is_refused(sim, filename, why):
    evil = URDF_BOTTLE.replace("package://model_spawner/meshes/cylinder.obj", filename)
    assert evil != URDF_BOTTLE
    with pytest.raises(B.ModelError, match=why):
        sim.spawn_bottle(evil, sim.belt_path.point(-0.5, 0.0))
    assert not sim.bottles.bottles, "nothing was spawned"


def test_the_body_pool_is_bounded(sim):
    """Each new model is a new body (the pool reuses bodies of the same model only): past
    max_bodies a spawn is refused with why, and the bottles there are kept."""
    sim.bottles.max_bodies = 3
    for k in range(3):
        sim.spawn_bottle(URDF_BOTTLE.replace("<robot ", f"<!-- model {k} --><robot ", 1), sim.belt_path.point(-0.5 + 0.1 * k, 0))
    with pytest.raises(B.ModelError, match="its limit"):
        sim.spawn_bottle(URDF_BOTTLE.replace("<robot ", "<!-- model 4 --><robot ", 1), sim.belt_path.point(0.0, 0.0))
    assert len(sim.bottles.bottles) == 3


def test_removed_bottle_records_are_forgotten_after_a_while(sim):
    sim.bottles.keep_removed = 1.0
    b = sim.spawn_bottle(URDF_BOTTLE, sim.belt_path.point(-0.5, 0.0))
    sim.remove_bottle(b.id)
    run(sim, 0.5)
    assert b.id in sim.bottles.bottles
    run(sim, 1.0)
    assert b.id not in sim.bottles.bottles


def test_the_render_process_reuses_bodies_and_still_matches(station_urdf):
    a = make_sim(station_urdf, camera_enabled=True, render_process=False, camera_latency=0.0)
    b = make_sim(station_urdf, camera_enabled=True, render_process=True, camera_latency=0.0)
    try:
        for s in (a, b):
            old = s.spawn_bottle(URDF_BOTTLE, s.belt_path.point(-0.15, 0.02), color=(0.9, 0.1, 0.1, 1.0))
            s.remove_bottle(old.id)
            s.spawn_bottle(URDF_BOTTLE, s.belt_path.point(-0.10, -0.02), color=(0.1, 0.8, 0.1, 1.0))
            s.step()
        (_, img_a), (_, img_b) = a.camera_frames()[0], b.camera_frames()[0]
        assert np.abs(img_a.astype(int) - img_b).max() == 0
        red = (img_a[..., 0] > 150) & (img_a[..., 1] < 80)
        green = (img_a[..., 1] > 150) & (img_a[..., 0] < 80)
        assert red.sum() == 0 and green.sum() > 200, "only the new (green) bottle is in view"
    finally:
        a.close()
        b.close()
