"""Pixels -> points on the lip plane: the full distortion model, tilted cameras, rays that miss,
the heights scheme."""
import math
import os

import cv2
import numpy as np
import pytest
import yaml

from conftest import find_package
from model_spawner.bottle import BottleSpec
from ur5e_controller.tracking import CameraModel, reconstruct
from ur5e_controller.tracking import config as tcfg
from ur5e_controller.tracking import reconstruction as R
from ur5e_pybullet.camera import CameraIntrinsics

K = np.array([[560.0, 0.0, 330.3], [0.0, 555.0, 236.8], [0.0, 0.0, 1.0]])


def pose(position, roll=0.0, pitch=0.0, yaw=0.0):
    """Optical frame looking down (z = -world z, x = -world x), then tilted by roll/pitch/yaw (rad)
    about the world axes."""
    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    T = np.eye(4)
    T[:3, :3] = rz(yaw) @ ry(pitch) @ rx(roll) @ np.diag([-1.0, 1.0, -1.0])
    T[:3, 3] = position
    return T


def project(P, T, D):
    Pc = (P - T[:3, 3]) @ T[:3, :3]
    uv, _ = cv2.projectPoints(Pc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, np.asarray(D, float))
    return uv.reshape(-1, 2)


DISTORTIONS = [np.zeros(5), np.array([-0.25, 0.08, 0.001, -0.0015, -0.01]),
               np.array([0.1, -0.02, 0.0005, 0.0, 0.0, 0.02, 0.0, 0.0])]   # plumb_bob, barrel, rational


@pytest.mark.parametrize("D", DISTORTIONS)
@pytest.mark.parametrize("tilt", [(0.0, 0.0, 0.0), (0.35, -0.2, 1.1), (0.0, 0.6, -2.5)])
def test_points_on_the_plane_round_trip_through_the_image(D, tilt):
    h = 0.25
    T = pose([0.1, 0.45, h + 0.35], *tilt)
    rng = np.random.default_rng(4)
    # points the camera sees: back-project random pixels with the ideal model first
    cam = CameraModel(640, 480, K, D)
    px = rng.uniform([20, 20], [620, 460], (40, 2))
    P = cam.reconstruct(px, T, h).valid_points()
    assert len(P) == 40
    uv = project(P, T, D)
    assert np.abs(uv - px).max() < 1e-6, "reconstruct and cv2.projectPoints must be inverses"
    rec = reconstruct(uv, K, D, T, h)
    assert rec.valid.all()
    assert np.abs(rec.points - P).max() < 1e-7
    assert np.allclose(rec.points[:, 2], h)
    assert np.allclose(rec.ranges, np.linalg.norm(P - T[:3, 3], axis=1))


def test_the_principal_point_of_a_camera_looking_down_is_straight_below():
    T = pose([0.3, -0.2, 1.2])
    rec = reconstruct([[K[0, 2], K[1, 2]]], K, None, T, 0.9)
    assert np.allclose(rec.points[0], [0.3, -0.2, 0.9])
    # image x along world -x (the station's observation pose), y along world +y
    rec = reconstruct([[K[0, 2] + 100, K[1, 2] + 50]], K, None, T, 0.9)
    assert rec.points[0, 0] == pytest.approx(0.3 - 100 / K[0, 0] * 0.3)
    assert rec.points[0, 1] == pytest.approx(-0.2 + 50 / K[1, 1] * 0.3)


def test_the_simulated_cameras_own_projection_agrees():
    D = np.array([-0.12, 0.04, 0.0008, -0.0004, 0.0])
    intr = CameraIntrinsics(640, 480, 552.0, 551.0, 321.0, 238.0, D)
    cam = CameraModel.from_calibration_dict(intr.to_calibration_dict())
    T = pose([-0.22, 0.5, 1.2], 0.1, -0.15, 0.3)
    P = np.array([[-0.25, 0.48, 0.9], [-0.15, 0.55, 0.9], [-0.3, 0.42, 0.9]])
    uv = intr.project((P - T[:3, 3]) @ T[:3, :3])
    assert np.abs(cam.reconstruct(uv, T, 0.9).points - P).max() < 1e-7


def test_rays_that_miss_the_plane_give_nan_and_a_status():
    T = pose([0.0, 0.0, 1.0], 0.0, math.radians(80.0))     # nearly horizontal
    cam = CameraModel(640, 480, K, DISTORTIONS[1])
    px = np.array([[0.0, 236.8], [639.0, 236.8], [np.nan, 3.0], [330.3, 236.8]])
    rec = cam.reconstruct(px, T, 0.25)
    assert rec.status[2] == R.INVALID_PIXEL
    assert set(rec.status[[0, 1]].tolist()) <= {R.BEHIND, R.TOO_FAR, R.OK}
    assert R.BEHIND in rec.status or R.TOO_FAR in rec.status, "a ray above the horizon cannot meet the plane"
    bad = ~rec.valid
    assert np.isnan(rec.points[bad]).all() and np.isnan(rec.ranges[bad]).all()
    # camera below the plane looking down: the plane is behind it
    rec = reconstruct([[320, 240]], K, None, pose([0, 0, 0.1]), 0.25)
    assert rec.status[0] == R.BEHIND
    # a ray exactly parallel to the plane
    rec = R.intersect_plane([0, 0, 1.0], [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]], 0.25)
    assert rec.status.tolist() == [R.PARALLEL, R.OK]
    assert rec.points[1] == pytest.approx([0.0, 0.0, 0.25])
    # no detections at all
    assert reconstruct(np.zeros((0, 2)), K, None, pose([0, 0, 1]), 0.25).points.shape == (0, 3)


def test_a_tilted_plane_normal_is_supported():
    n = np.array([0.0, math.sin(0.2), math.cos(0.2)])
    T = pose([0.0, 0.0, 1.0])
    rec = reconstruct([[300.0, 200.0], [10.0, 470.0]], K, None, T, 0.3, normal=n)
    assert np.allclose(rec.points @ n, 0.3)


@pytest.mark.parametrize("bad", [dict(K=np.eye(2)), dict(D=[0.1, 0.2, 0.3]), dict(T=np.diag([1, 1, 2, 1.0]))])
def test_bad_inputs_are_refused_with_a_value_error(bad):
    args = dict(K=K, D=None, T=pose([0, 0, 1]))
    args.update(bad)
    with pytest.raises(ValueError):
        reconstruct([[1.0, 2.0]], args["K"], args["D"], args["T"], 0.25)


def test_camera_model_view_and_calibration_file():
    path = os.path.join(find_package("wrist_camera_description"), "config", "nominal_640x480.yaml")
    with open(path) as f:
        cam = CameraModel.from_calibration_dict(yaml.safe_load(f))
    assert cam.width == 640 and cam.K[0, 2] == 319.5
    T = pose([-0.22, 0.5, 1.2])
    pts = np.array([[-0.22, 0.5, 0.9], [-0.05, 0.5, 0.9], [-0.6, 0.5, 0.9], [-0.22, 0.5, 1.5]])
    assert cam.in_view(pts, T).tolist() == [True, True, False, False]
    assert cam.view_checker(T)(pts[:1]).tolist() == [True]


def test_the_heights_scheme_matches_the_station():
    cfg = tcfg.load()
    hs = tcfg.heights(cfg)
    with open(os.path.join(find_package("ur5e_station_description"), "config", "layout.yaml")) as f:
        layout = yaml.safe_load(f)
    assert hs.conveyor_height == layout["conveyor"]["height"]
    assert hs.platform_height == layout["base_station"]["height"]
    assert hs.bottle_height == pytest.approx(BottleSpec().height)
    assert hs.lip_plane_z("world") == pytest.approx(0.90)
    assert hs.lip_plane_z("base_link") == pytest.approx(0.25) and hs.lip_plane_z("base") == pytest.approx(0.25)
    with pytest.raises(ValueError):
        hs.lip_plane_z("camera_link")


def test_camera_model_rejects_a_point_past_the_lens_fold_that_projects_into_the_image():
    # a data set lens: r (1 + k1 r^2 + k2 r^4) peaks at r = 1.195, 50 degrees off the axis
    K = np.array([[483.4, 0, 319.5], [0, 483.4, 239.5], [0, 0, 1]])
    cam = CameraModel(640, 480, K, np.array([-0.148, -0.036, 0.0, 0.0, 0.0]))
    assert R.fold_radius(cam.D) == pytest.approx(1.195, abs=1e-3)
    T = np.eye(4)
    r, a = 1.4, math.atan2(240.0, 320.0)      # past the fold, towards the image's corner
    far = np.array([[r * math.cos(a), r * math.sin(a), 1.0]])
    uv, front = cam.project(far, T)
    assert front[0] and cam.in_image(uv)[0], uv   # cv2 folds it into the image ...
    assert not cam.in_view(far, T)[0]              # ... but the camera does not see it
    near = np.array([[0.9 * math.cos(a), 0.9 * math.sin(a), 1.0]])
    assert cam.in_view(near, T)[0]
    # the rational models are not analysed (no fold assumed), nor is a lens that keeps growing
    assert R.fold_radius(np.r_[cam.D, 0.0, 0.0, 0.0]) == math.inf
    assert R.fold_radius([-0.15, 0.06, 0.0006, -0.0004, 0.0]) == math.inf
