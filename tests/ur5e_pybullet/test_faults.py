"""Fault schedules (ur5e_pybullet.faults): validation, and what each fault does to the simulated
plant and camera, measured from the outside (frame stamps, finger motion, pixels, bottle poses)."""
import math

import numpy as np
import pybullet as pb
import pytest

from conftest import OBSERVATION_Q, find_package
from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_pybullet import bottles as B
from ur5e_pybullet.camera import CameraIntrinsics, Lighting
from ur5e_pybullet.faults import (
    NUDGE_DURATION,
    FaultError,
    load_schedule,
    make_fault,
    params_from_yaml,
    schedule_from_dict,
)
from ur5e_pybullet.simulation import SimConfig, Simulation

URDF_BOTTLE = bottle_urdf(BottleSpec())


def make_sim(urdf, **kw):
    kw.setdefault("camera_enabled", False)
    kw.setdefault("render_process", False)
    return Simulation(SimConfig(urdf=urdf, find_package=find_package, initial_joints=OBSERVATION_Q, **kw))


def run(sim, seconds, frames=None):
    for _ in range(int(round(seconds / sim.dt))):
        sim.step()
        for stamp, img in sim.camera_frames():
            if frames is not None:
                frames.append((sim.t, stamp, img))
    sim.update_bottles()


class FakeRenderer:
    """Stands in for the renderer: records lighting changes, returns blank frames."""

    last_render_s = 0.0

    def __init__(self):
        self.lighting = []
        self.pending = {}

    def submit(self, seq, snapshot):
        self.pending[seq] = np.zeros((2, 2, 3), np.uint8)

    def wait(self, seq, timeout=10.0):
        return self.pending.pop(seq)

    def set_lighting(self, lighting):
        self.lighting.append(lighting)

    def add_body(self, *a):
        pass

    def remove_body(self, *a):
        pass

    def close(self):
        pass


@pytest.fixture
def sim(station_urdf):
    s = make_sim(station_urdf, camera_latency=0.1, camera_rate=15.0)
    s.renderer = FakeRenderer()
    yield s
    s.close()


# ------------------------------------------------------------------------------ validation
@pytest.mark.parametrize("kind, start, duration, params, words", [
    ("camera_blur", 1.0, 1.0, {}, "unknown fault kind"),
    ("kill_detector", 1.0, 0.0, {}, "scenario runner"),
    ("camera_dropout", math.nan, 1.0, {}, "finite"),
    ("camera_dropout", 1.0, -0.5, {}, "within [0"),
    ("camera_dropout", -1.0, 1.0, {}, "within [0"),
    ("camera_dropout", "soon", 1.0, {}, "must be a number"),
    ("camera_dropout", 1.0, 1.0, {"length": 2}, "unknown parameter"),
    ("camera_latency", 1.0, 1.0, {}, "'latency' is required"),
    ("camera_latency", 1.0, 1.0, {"latency": -0.1}, "out of range"),
    ("camera_latency", 1.0, 1.0, {"latency": 0.1, "distribution": "poisson"}, "uniform or gaussian"),
    ("gripper_slow", 1.0, 1.0, {"factor": 0.5}, "out of range"),
    ("gripper_slow", 1.0, 1.0, {"factor": math.inf}, "out of range"),
    ("gripper_slow", 1.0, 1.0, {"factor": True}, "must be a number"),
    ("lighting", 1.0, 0.0, {}, "at least one"),
    ("lighting", 1.0, 0.0, {"direction": [0, 0]}, "3 finite numbers"),
    ("lighting", 1.0, 0.0, {"direction": [0, 0, 0]}, "zero vector"),
    ("lighting", 1.0, 0.0, {"color": [2, 1, 1]}, "within [0.0, 1.0]"),
    ("nudge", 1.0, 0.0, {"dy": 0.02}, "exactly one of 'id'"),
    ("nudge", 1.0, 0.0, {"dy": 0.02, "id": 3, "x": 0.0}, "exactly one of 'id'"),
    ("nudge", 1.0, 0.0, {"x": 0.0}, "'dy' is required"),
    ("nudge", 1.0, 0.0, {"x": 0.0, "dy": 0.0}, "too small"),
    ("nudge", 1.0, 0.0, {"id": 2.5, "dy": 0.02}, "integer"),
    ("topple", 1.0, 0.0, {}, "exactly one of 'id'"),
    ("topple", 1.0, 0.0, {"x": 0.0, "side": 2}, "'side' must be 1"),
    ("topple", 1.0, 0.0, {"x": 0.0, "side": True}, "'side' must be 1"),
    ("belt_speed", 1.0, 0.0, {"speed": 5.0}, "out of range"),
    ("belt_speed", 1.0, 0.0, [0.2], "must be a mapping"),
])
def test_bad_faults_are_refused_with_a_reason(kind, start, duration, params, words):
    with pytest.raises(FaultError) as e:
        make_fault(kind, start, duration, params)
    assert words in str(e.value), str(e.value)
    assert isinstance(e.value, ValueError)


def test_good_faults_get_their_defaults_and_ends():
    f = make_fault("camera_latency", 2, 3, {"latency": 0.2})
    assert f.params == {"latency": 0.2, "jitter": 0.0, "distribution": "uniform"}
    assert f.end == 5.0 and f.active(2.0) and f.active(4.99) and not f.active(5.0) and not f.active(1.9)
    assert make_fault("camera_dropout", 1.0).end == math.inf, "duration 0: to the end of the run"
    assert make_fault("nudge", 1.0, 0.0, {"x": 0.1, "dy": 0.02}).end == 1.0 + NUDGE_DURATION
    assert make_fault("lighting", 0, 0, {"ambient": 0.2, "direction": [0, 0, 1]}).params == {
        "ambient": 0.2, "direction": (0.0, 0.0, 1.0)}


def test_params_from_yaml():
    assert params_from_yaml("") == {} and params_from_yaml("  ") == {}
    assert params_from_yaml("{factor: 2}") == {"factor": 2}
    with pytest.raises(FaultError, match="not valid yaml"):
        params_from_yaml("{factor: [2")
    with pytest.raises(FaultError, match="mapping"):
        params_from_yaml("[1, 2]")


def test_a_schedule_is_sorted_and_its_errors_say_where():
    faults = schedule_from_dict({
        "gripper_slow": [{"t": 30, "duration": 10, "factor": 2.0}],
        "camera_dropout": [{"t": 20, "duration": 1.5}, {"t": 5, "duration": 0.5}],
        "nudge": [{"t": 12, "x": 0.0, "dy": -0.03}],
        "lighting": None,
    })
    assert [(f.kind, f.start) for f in faults] == [("camera_dropout", 5), ("nudge", 12), ("camera_dropout", 20),
                                                   ("gripper_slow", 30)]
    with pytest.raises(FaultError, match=r"faults.gripper_slow\[1\]: gripper_slow: parameter 'factor' is required"):
        schedule_from_dict({"gripper_slow": [{"t": 1, "factor": 2}, {"t": 3}]})
    with pytest.raises(FaultError, match=r"faults.camera_dropout\[0\] must be a mapping with at least 't'"):
        schedule_from_dict({"camera_dropout": [[1, 2]]})
    with pytest.raises(FaultError, match="unknown fault kind 'smoke'"):
        schedule_from_dict({"smoke": []})
    with pytest.raises(FaultError, match="scenario runner"):
        schedule_from_dict({"kill_detector": [10]})
    with pytest.raises(FaultError, match="must be a list"):
        schedule_from_dict({"camera_dropout": {"t": 1}})


def test_load_schedule(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text("faults:\n  belt_speed: [{t: 3, speed: 0.2, duration: 4}]\n")
    (f,) = load_schedule(str(p))
    assert (f.kind, f.start, f.duration, f.params) == ("belt_speed", 3.0, 4.0, {"speed": 0.2})
    p.write_text("camera_dropout: [{t: 1, duration: 0.5}]\n")
    assert len(load_schedule(str(p))) == 1
    p.write_text("camera_dropout: [{t: 1, duration: -0.5}]\n")
    with pytest.raises(FaultError, match=str(p)):
        load_schedule(str(p))
    with pytest.raises(FaultError, match="cannot read"):
        load_schedule(str(tmp_path / "missing.yaml"))


# ------------------------------------------------------------------------------ camera
def test_no_frames_are_captured_or_published_during_a_dropout(sim):
    sim.faults.add(make_fault("camera_dropout", 1.0, 0.5), sim.t)
    frames = []
    run(sim, 2.5, frames)
    stamps = np.array([s for _, s, _ in frames])
    assert not np.any((stamps >= 1.0 - 1e-9) & (stamps < 1.5 - 1e-9)), f"frames inside the dropout: {stamps}"
    gaps = np.diff(stamps)
    assert gaps.max() == pytest.approx(0.5 + 1 / 15, abs=1 / 15 + 1e-6), "one gap of the dropout's length"
    assert np.sum(gaps > 0.1) == 1
    assert stamps[0] < 1.0 and stamps[-1] > 2.0, "frames before and after it"


@pytest.mark.parametrize("distribution", ["uniform", "gaussian"])
def test_latency_delays_frames_keeps_their_stamps_and_order(sim, distribution):
    sim.faults.add(make_fault("camera_latency", 1.0, 2.0, {"latency": 0.3, "jitter": 0.05,
                                                           "distribution": distribution}), sim.t)
    frames = []
    run(sim, 4.0, frames)
    t_pub = np.array([t for t, _, _ in frames])
    stamps = np.array([s for _, s, _ in frames])
    assert np.all(np.diff(stamps) > 0) and np.all(np.diff(t_pub) >= 0), "frame order kept"
    assert np.diff(stamps).max() < 1 / 15 + 1e-6, "no frame lost: the stamps are the capture times"
    lat = t_pub - stamps
    normal = lat[(stamps < 0.95) | (stamps > 3.5)]
    late = lat[(stamps >= 1.0) & (stamps < 3.0)]
    assert np.all(np.abs(normal - 0.1) < sim.dt + 1e-9), "the camera's own latency outside the fault"
    assert np.median(late) == pytest.approx(0.4, abs=0.02)
    assert late.min() >= 0.4 - 0.05 * (1 if distribution == "uniform" else 4) - 1e-9
    assert late.max() - late.min() > 0.03, "the jitter is visible"


def test_lighting_fault_reaches_the_renderer_and_is_restored(sim):
    sim.faults.add(make_fault("lighting", 0.5, 1.0, {"ambient": 0.1, "diffuse": 0.2}), sim.t)
    run(sim, 0.4)
    assert sim.renderer.lighting == []
    run(sim, 0.3)
    (L,) = sim.renderer.lighting
    assert (L.ambient, L.diffuse, L.specular) == (0.1, 0.2, sim.cfg.lighting.specular)
    run(sim, 1.0)
    assert sim.renderer.lighting[-1] == sim.cfg.lighting


def test_darker_lighting_renders_a_darker_image(station_urdf):
    cam = CameraIntrinsics.from_fov(96, 72, 60.0)
    s = make_sim(station_urdf, camera_enabled=True, camera=cam, camera_latency=0.0, lighting=Lighting())
    try:
        s.faults.add(make_fault("lighting", 0.5, 0.0, {"ambient": 0.15, "diffuse": 0.15}), s.t)
        frames = []
        run(s, 1.0, frames)
        before = np.mean([img.mean() for _, st, img in frames if st < 0.45])
        after = np.mean([img.mean() for _, st, img in frames if st >= 0.5])
        assert after < 0.8 * before, f"mean brightness {before:.1f} -> {after:.1f}"
    finally:
        s.close()


# ------------------------------------------------------------------------------ gripper, belt
def _close_time(sim):
    sim.gripper.command(0.085)
    run(sim, 3.0)   # a slow gripper opens slowly too
    t0 = sim.t
    sim.gripper.command(0.0)
    while sim.gripper.moving and sim.t - t0 < 10:
        sim.step()
    assert sim.gripper.status().reached
    return sim.t - t0


def test_a_slow_gripper_takes_factor_times_its_closing_time(sim):
    closing = sim.cfg.closing_time
    assert _close_time(sim) == pytest.approx(closing, rel=0.02)
    sim.faults.add(make_fault("gripper_slow", sim.t, 6.0, {"factor": 2.5}), sim.t)
    assert _close_time(sim) == pytest.approx(2.5 * closing, rel=0.02)
    run(sim, 6.0)
    assert _close_time(sim) == pytest.approx(closing, rel=0.02), "restored at the fault's end"


def test_belt_speed_fault_changes_the_belt_and_restores_it(sim):
    sim.faults.add(make_fault("belt_speed", 0.5, 1.0, {"speed": 0.25}), sim.t)
    run(sim, 0.4)
    assert sim.belt.setpoint == pytest.approx(0.10)
    run(sim, 0.9)
    assert sim.belt.setpoint == pytest.approx(0.25) and sim.belt.speed == pytest.approx(0.25)
    run(sim, 0.5)
    assert sim.belt.setpoint == pytest.approx(0.10)


# ------------------------------------------------------------------------------ nudge
def two_bottles(sim):
    """Two bottles riding the belt 0.2 m apart, settled for 0.5 s: (the nearer one, the farther)."""
    path = sim.belt_path
    bottles = []
    for s_ in (-0.5, -0.3):
        p = path.point(s_, 0.0)
        bottles.append(sim.spawn_bottle(URDF_BOTTLE, p, velocity=path.surface_velocity(p, 0.1)))
    run(sim, 0.5)
    return bottles[1], bottles[0]


def test_a_nudge_pushes_the_nearest_bottle_sideways_by_physics(sim):
    path = sim.belt_path
    near, far = two_bottles(sim)
    x_target = near.last_pose[0][0] + 0.01
    sim.faults.add(make_fault("nudge", 1.0, 0.6, {"x": x_target, "dy": 0.05}), sim.t)
    lats, t = [], []
    for _ in range(int(2.0 / sim.dt)):
        sim.step()
        lats.append([path.locate(sim.faults._com(b))[1] for b in (near, far)])
        t.append(sim.t)
    sim.update_bottles()
    lats, t = np.array(lats), np.array(t)
    assert abs(lats[-1, 0] - lats[0, 0] - 0.05) < 0.005, f"pushed {lats[-1, 0] - lats[0, 0]:.4f} m, asked 0.05"
    assert abs(lats[-1, 1] - lats[0, 1]) < 0.001, "the other bottle is left alone"
    step = np.abs(np.diff(lats[:, 0])).max()
    assert step < 0.2 * sim.dt, f"moved {step * 1000:.2f} mm in one step: not a push but a jump"
    assert np.all(np.abs(lats[t < 0.99, 0] - lats[0, 0]) < 1e-3), "nothing before the fault's start"
    assert near.state == B.ON_BELT, "a gentle push keeps the bottle upright on the belt"
    speed = path.path_speed_of(near.last_pose[0], near.last_twist[0])
    assert speed == pytest.approx(0.10, abs=0.01), "still carried along by the belt"


@pytest.mark.parametrize("side", [1, -1])
def test_a_topple_knocks_the_nearest_bottle_over_onto_the_belt_by_physics(sim, side):
    path = sim.belt_path
    near, far = two_bottles(sim)
    sim.faults.add(make_fault("topple", 1.0, 0.0, {"x": near.last_pose[0][0] + 0.01, "side": side}), sim.t)
    run(sim, 0.45)
    sim.update_bottles()
    assert near.state == B.ON_BELT, "nothing before the fault's start"
    run(sim, 3.0)
    sim.update_bottles()
    assert near.state == B.FALLEN, f"the bottle was not knocked over ({B.STATE_NAMES[near.state]})"
    assert far.state == B.ON_BELT, "the other bottle is left alone"
    com = near.last_pose[0]
    s_, lat = path.locate(com)
    assert abs(com[2] - path.top_z) < 0.05, f"it lies on the belt (centre {com[2] - path.top_z:.3f} m above it)"
    assert side * lat > 0.02, f"it fell to the {'left' if side > 0 else 'right'} of travel (lateral {lat:.3f} m)"
    speed = path.path_speed_of(com, near.last_twist[0])
    assert speed == pytest.approx(0.10, abs=0.02), "the belt carries it on, lying"
    assert any("tipped 30 degrees" in m for _, m in sim.faults.log), sim.faults.log


def test_a_nudge_of_a_missing_bottle_does_nothing_and_says_so(sim):
    sim.faults.add(make_fault("nudge", 0.1, 0.0, {"id": 99, "dy": 0.02}), sim.t)
    run(sim, 0.8)
    assert any("no live bottle with id 99" in m for _, m in sim.faults.log)
    assert not sim.faults.pending


def test_a_fault_asked_for_in_the_past_starts_now(sim):
    run(sim, 0.5)
    f = sim.faults.add(make_fault("gripper_slow", 0.1, 1.0, {"factor": 2.0}), sim.t)
    assert f.start == pytest.approx(sim.t) and f.end == pytest.approx(sim.t + 1.0)


def test_a_schedule_in_the_config_is_applied(station_urdf):
    s = make_sim(station_urdf, faults=schedule_from_dict({"gripper_slow": [{"t": 0.2, "factor": 3.0}]}))
    try:
        run(s, 0.3)
        assert s.gripper.closing_time == pytest.approx(3 * s.cfg.closing_time)
    finally:
        s.close()


# ------------------------------------------------------------------------------ camera bump
@pytest.mark.parametrize("params, duration, words", [({}, 0.0, "give rpy_deg"), ({"rpy_deg": [0, 0, 0]}, 0.0, "zero"),
                                                     ({"rpy_deg": [30, 0, 0]}, 0.0, "within"),
                                                     ({"xyz_mm": [1, 2]}, 0.0, "list of 3"),
                                                     ({"rpy_deg": [2, 0, 0]}, 5.0, "'duration' must be 0")])
def test_a_bad_camera_bump_is_refused_with_a_reason(params, duration, words):
    with pytest.raises(FaultError, match=words):
        make_fault("camera_bump", 1.0, duration, params)


def test_a_camera_bump_moves_the_true_camera_at_its_time_and_for_good(sim):
    sim.faults.add(make_fault("camera_bump", 0.5, 0.0, {"rpy_deg": [2.0, 0.0, 0.0], "xyz_mm": [0.0, 3.0, 0.0]}), sim.t)
    run(sim, 0.4)
    p0, q0 = sim.true_camera_pose()
    nominal = pb.multiplyTransforms(*sim.robot.link_pose(sim.camera_link), *sim.camera_mount)
    np.testing.assert_allclose(p0, nominal[0], atol=1e-9)
    run(sim, 0.3)
    p1, q1 = sim.true_camera_pose()
    # the arm is still: the camera moved by the bump, in its own frame
    want = pb.multiplyTransforms(p0, q0, [0.0, 0.003, 0.0], pb.getQuaternionFromEuler([math.radians(2.0), 0, 0]))
    np.testing.assert_allclose(p1, want[0], atol=2e-5)
    angle = 2 * math.degrees(math.acos(min(1.0, abs(float(np.dot(q1, want[1]))))))
    assert angle < 0.01, f"the camera turned {angle:.3f} deg off the bump"
    run(sim, 1.0)
    np.testing.assert_allclose(sim.true_camera_pose()[0], p1, atol=2e-5, err_msg="the bump lasts")
    assert any("camera_bump" in what for _, what in sim.faults.log)


def test_tilt_is_the_angle_of_the_body_axis_from_the_vertical():
    from scipy.spatial.transform import Rotation

    from ur5e_pybullet.bottles import tilt

    for deg, axis in [(0, "x"), (30, "x"), (90, "y"), (135, "x"), (180, "y")]:
        q = Rotation.from_euler(axis, deg, degrees=True).as_quat()  # (x, y, z, w), as PyBullet
        assert abs(math.degrees(tilt(q)) - deg) < 1e-6, (deg, axis)
    # a turn about the vertical tilts nothing; an unnormalised quaternion reads the same
    assert tilt(Rotation.from_euler("zx", [70, 20], degrees=True).as_quat()) == pytest.approx(math.radians(20))
    assert tilt(2.0 * Rotation.from_euler("x", 40, degrees=True).as_quat()) == pytest.approx(math.radians(40))
