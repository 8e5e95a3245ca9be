"""The shipped detector on a rendered frame with bottles lying on the belt (issue 25, item 6): it
finds the standing bottles' lips and reports nothing on the lying ones, whose lips it sees from
the side. (What the controller does with a detection off the lip plane anyway: the off-plane check,
tests/ur5e_controller/test_controller_core.py.)"""
import numpy as np
from scipy.spatial.transform import Rotation

from conftest import OBSERVATION_Q, find_package
from model_spawner.bottle import BottleSpec, bottle_urdf
from ur5e_controller.detection.backends import make_detector
from ur5e_controller.detection.labels import project
from ur5e_pybullet.simulation import SimConfig, Simulation

URDF = bottle_urdf(BottleSpec())


def test_lying_bottles_give_no_detection_and_standing_ones_do(station_urdf):
    sim = Simulation(SimConfig(urdf=station_urdf, find_package=find_package, initial_joints=OBSERVATION_Q,
                               camera_enabled=True, render_process=False, camera_latency=0.0, belt_speed=0.0))
    try:
        path = sim.belt_path
        standing = [sim.spawn_bottle(URDF, path.point(s, lat), color=(0.2, 0.7, 0.3, 1.0))
                    for s, lat in ((-0.34, 0.0), (-0.10, 0.02))]
        lying = []
        for s, lat, ang in ((-0.20, 0.07, 90), (-0.26, -0.07, -90)):  # the lips in view
            p = np.array(path.point(s, lat)) + [0, 0, 0.025]
            q = Rotation.from_euler("x", ang, degrees=True).as_quat()
            lying.append(sim.spawn_bottle(URDF, p, quat=tuple(q), color=(0.9, 0.2, 0.2, 1.0)))
        frames = []
        for _ in range(250):
            sim.step()
            frames += sim.camera_frames()
        sim.update_bottles()
        assert all(b.state == 3 for b in lying), "the lying bottles did not stay down"
        img = frames[-1][1]
        p_cam, q_cam = sim.true_camera_pose()
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = Rotation.from_quat(q_cam).as_matrix(), p_cam
        cam = sim.cfg.camera

        def pixel(b):
            c = (np.linalg.inv(T) @ np.r_[b.last_lip, 1.0])[:3]
            return project(c[None], cam.K, cam.D)[0]

        dets = make_detector("onnx").detect(img)
        for b in standing:
            d = np.linalg.norm(dets.centres - pixel(b), axis=1) if len(dets) else [np.inf]
            assert min(d) < 4.0, f"no detection on a standing bottle's lip at {pixel(b)}: {dets.centres}"
        assert len(dets) == len(standing), f"{len(dets)} detections for {len(standing)} standing lips: {dets.centres}"
    finally:
        sim.close()
