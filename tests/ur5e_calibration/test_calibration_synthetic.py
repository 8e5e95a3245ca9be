"""Calibration solvers on synthetic data: known K, D and mount, noisy corners."""
import os

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ur5e_calibration import boards as B
from ur5e_calibration import handeye as HE
from ur5e_calibration import intrinsics as IN
from ur5e_calibration.errors import CalibrationError
from ur5e_calibration.viewpoints import board_viewpoints

K = np.array([[561.8, 0, 323.1], [0, 560.9, 236.4], [0, 0, 1.0]])
D = np.array([-0.2, 0.07, 0.0006, -0.0004, 0.0])
SIZE = (640, 480)
CB = B.load()["_checkerboard"]
W, H = CB.squares_x * CB.square, CB.squares_y * CB.square
T_WB = B.board_pose_world({"x": 0.0, "y": 0.0, "yaw": 0.3}, 0.5)


def synthetic_views(n, noise=0.1, seed=0, max_tilt=35.0, aim=0.6):
    rng = np.random.default_rng(seed)
    views = []
    for k, T_wc in enumerate(board_viewpoints(T_WB, (W, H), n, seed, distance=(0.32, 0.5), max_tilt_deg=max_tilt,
                                              aim_offset=aim)):
        T_cb = np.linalg.inv(T_wc) @ T_WB
        obj = CB.object_points()
        rvec = cv2.Rodrigues(T_cb[:3, :3])[0]
        uv, _ = cv2.projectPoints(obj, rvec, T_cb[:3, 3], K, D)
        uv = uv.reshape(-1, 2) + rng.normal(0, noise, (len(obj), 2))
        if np.all((uv > 0) & (uv < np.array(SIZE) - 1)):
            views.append(IN.View(f"v{k}", uv, obj))
    return views


def test_intrinsics_are_recovered_from_noisy_corners():
    views = synthetic_views(25)
    assert len(views) >= 15
    res = IN.calibrate(views, SIZE)
    IN.check(res, views)
    np.testing.assert_allclose(np.diag(res.K)[:2], np.diag(K)[:2], rtol=0.002)
    np.testing.assert_allclose(res.K[:2, 2], K[:2, 2], rtol=0.002)
    np.testing.assert_allclose(res.D[:2], D[:2], atol=0.01)
    assert res.rms == pytest.approx(0.1 * np.sqrt(2), rel=0.25)  # the corner noise, both axes


def test_checks_refuse_bad_runs_and_the_last_file_stays(tmp_path):
    out = tmp_path / "cam.yaml"
    out.write_text("last good\n")
    few = synthetic_views(25)[:5]
    res = IN.calibrate(few, SIZE)
    with pytest.raises(CalibrationError, match="only 5 views"):
        IN.check(res, few)
    centre_only = synthetic_views(25, aim=0.0, max_tilt=2.0)
    res = IN.calibrate(centre_only, SIZE)
    with pytest.raises(CalibrationError, match="cover|tilt"):
        IN.check(res, centre_only)
    noisy = synthetic_views(25, noise=1.5)
    res = IN.calibrate(noisy, SIZE)
    with pytest.raises(CalibrationError, match="RMS"):
        IN.check(res, noisy, max_rms=0.5)
    assert out.read_text() == "last good\n"
    good = synthetic_views(25)
    res = IN.calibrate(good, SIZE)
    IN.check(res, good)
    IN.write_camera_yaml(str(out), res)
    from ur5e_pybullet.camera import CameraIntrinsics

    back = CameraIntrinsics.from_calibration_yaml(str(out))
    np.testing.assert_allclose(back.K, res.K)


def _handeye_data(n=20, noise_px_like=0.0002, seed=0, one_axis=False):
    rng = np.random.default_rng(seed)
    X = np.eye(4)  # camera in the flange: the station's nominal mount plus a few mm and degrees
    X[:3, :3] = Rotation.from_euler("xyz", [-np.pi / 2 + 0.012, 0.017, -np.pi / 2 - 0.009]).as_matrix()
    X[:3, 3] = [0.003, -0.0726, 0.1018]
    T_base_board = np.eye(4)
    T_base_board[:3, 3] = [0.4, 0.3, -0.1]
    views = []
    for k in range(n):
        if one_axis:
            R = Rotation.from_euler("z", rng.uniform(-0.6, 0.6)).as_matrix() @ Rotation.from_euler("x", np.pi).as_matrix()
        else:
            R = Rotation.from_euler("xyz", rng.uniform(-0.5, 0.5, 3)).as_matrix() @ Rotation.from_euler("x", np.pi).as_matrix()
        T_bf = np.eye(4)
        T_bf[:3, :3] = R
        T_bf[:3, 3] = T_base_board[:3, 3] + [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), 0.45]
        T_cb = np.linalg.inv(X) @ np.linalg.inv(T_bf) @ T_base_board
        T_cb[:3, 3] += rng.normal(0, noise_px_like, 3)
        T_cb[:3, :3] = Rotation.from_rotvec(rng.normal(0, noise_px_like, 3)).as_matrix() @ T_cb[:3, :3]
        views.append(HE.BoardView(f"v{k}", T_bf, T_cb, 0.1, 24))
    return X, views


def test_hand_eye_recovers_the_mount_and_compares_the_methods():
    X, views = _handeye_data()
    res = HE.solve(views)
    HE.check(res, views)
    d = np.linalg.inv(X) @ res.T_flange_cam
    assert np.linalg.norm(d[:3, 3]) * 1000 < 0.5
    assert np.degrees(np.linalg.norm(Rotation.from_matrix(d[:3, :3]).as_rotvec())) < 0.05
    assert set(res.per_method) == set(HE.METHODS)
    assert res.spread_mm < 0.5


def test_hand_eye_refuses_degenerate_motions_and_writes_only_good_results(tmp_path):
    X, views = _handeye_data(one_axis=True)
    res = HE.solve(views)
    with pytest.raises(CalibrationError, match="one axis"):
        HE.check(res, views)
    _, few = _handeye_data(n=5)
    with pytest.raises(CalibrationError, match="only 5"):
        HE.check(HE.solve(few), few)
    X, views = _handeye_data()
    res = HE.solve(views)
    out = tmp_path / "mount.yaml"
    HE.write_mount_yaml(str(out), res, "tool0", "camera_optical_frame_calibrated")
    import yaml

    m = yaml.safe_load(out.read_text())
    assert m["parent_frame"] == "tool0" and m["method"] in HE.METHODS
    np.testing.assert_allclose([m["translation"][k] for k in "xyz"], res.T_flange_cam[:3, 3])


def test_board_meshes_match_the_patterns():
    cfg = B.load()
    cb, ch = cfg["_checkerboard"], cfg["_charuco"]
    assert len(B.black_rectangles(cb.image(10))) == cb.squares_x * cb.squares_y // 2
    assert cb.object_points().shape == (cb.pattern[0] * cb.pattern[1], 3)
    img = ch.image(1000.0)
    assert img.shape == (round(ch.squares_y * ch.square * 1000), round(ch.squares_x * ch.square * 1000))
    # the mesh shipped with the description is what the generator makes from the config
    with open(os.path.join(B.mesh_dir(), "charuco.obj")) as f:
        assert f.read() == B.obj_mesh(img, 0.001)


def test_viewpoints_look_at_the_board():
    poses = board_viewpoints(T_WB, (W, H), 20, seed=3)
    centre = (T_WB @ np.array([W / 2, H / 2, 0, 1]))[:3]
    tilts = []
    for T in poses:
        p = np.linalg.inv(T) @ np.r_[centre, 1]
        assert p[2] > 0.2 and abs(p[0] / p[2]) < 0.5 and abs(p[1] / p[2]) < 0.5
        tilts.append(np.degrees(np.arccos(-T[:3, 2] @ -T_WB[:3, 2])))
    assert max(tilts) - min(tilts) > 20


def _charuco_views(n=20, noise_px=0.2, seed=1):
    """Views of a fixed ChArUco board from an arm: its corners projected through the chain
    camera <- flange <- base <- board with pixel noise (what the routine records)."""
    rng = np.random.default_rng(seed)
    X, _ = _handeye_data(n=1)
    ch = B.load()["_charuco"]
    obj = np.asarray(ch.board().getChessboardCorners(), float).reshape(-1, 3)
    T_base_board = np.eye(4)
    T_base_board[:3, :3] = Rotation.from_euler("z", 0.3).as_matrix()
    T_base_board[:3, 3] = [0.4, 0.3, -0.1]
    size = ch.squares_x * ch.square, ch.squares_y * ch.square
    views = []
    for k, T_wc in enumerate(board_viewpoints(T_base_board, size, n, seed, distance=(0.32, 0.5), aim_offset=0.3)):
        T_bf = T_wc @ np.linalg.inv(X)
        T_cb = np.linalg.inv(T_wc) @ T_base_board
        uv, _ = cv2.projectPoints(obj, cv2.Rodrigues(T_cb[:3, :3])[0], T_cb[:3, 3], K, D)
        uv = uv.reshape(-1, 2) + rng.normal(0, noise_px, (len(obj), 2))
        ok, rvec, tvec = cv2.solvePnP(obj, uv, K, D)
        T_meas = HE.T_from(cv2.Rodrigues(rvec)[0], tvec)
        views.append(HE.BoardView(f"v{k}", T_bf, T_meas, noise_px, len(obj), obj, uv))
    return X, T_base_board, views


def _err(X, Y):
    d = np.linalg.inv(X) @ Y
    return np.linalg.norm(d[:3, 3]) * 1000, np.degrees(np.linalg.norm(Rotation.from_matrix(d[:3, :3]).as_rotvec()))


def test_reprojection_refinement_beats_ax_xb_on_noisy_corners():
    X, T_base_board, views = _charuco_views()
    plain = HE.solve(views)
    refined = HE.solve(views, K, D)
    assert refined.method.endswith("+reprojection"), refined.method
    mm0, deg0 = _err(X, plain.T_flange_cam)
    mm, deg = _err(X, refined.T_flange_cam)
    assert mm < 0.3 and deg < 0.03, (mm, deg)
    assert mm < mm0, f"refined {mm:.3f} mm is no better than AX = XB's {mm0:.3f} mm"
    r = refined.per_method["reprojection"]
    assert r["rms_px"] == pytest.approx(0.2 * np.sqrt(2), rel=0.2)  # the corner noise, both axes
    ref = HE.refine(views, K, D, plain.T_flange_cam)
    assert _err(T_base_board, ref.T_base_board)[0] < 0.5
    assert set(ref.per_view_rms) == {v.name for v in views}


def test_refinement_needs_corners():
    _, views = _handeye_data()
    with pytest.raises(CalibrationError, match="corners"):
        HE.refine(views, K, D, np.eye(4))
    assert not HE.solve(views, K, D).method.endswith("+reprojection")  # no corners: AX = XB only


def _arm_checkerboard_views(n=20, noise_px=0.2, seed=2, moved_after=None):
    """Checkerboard views from an arm (eye-in-hand), with each view's flange pose; the board
    shifted by 5 mm after `moved_after` views (a bumped board)."""
    rng = np.random.default_rng(seed)
    X, _ = _handeye_data(n=1)
    obj = CB.object_points()
    views, flanges = [], []
    for k, T_wc in enumerate(board_viewpoints(T_WB, (W, H), n, seed, distance=(0.32, 0.5), aim_offset=0.6)):
        board = T_WB.copy()
        if moved_after is not None and k >= moved_after:
            board[:3, 3] += [0.005, 0.0, 0.0]
        T_cb = np.linalg.inv(T_wc) @ board
        uv, _ = cv2.projectPoints(obj, cv2.Rodrigues(T_cb[:3, :3])[0], T_cb[:3, 3], K, D)
        uv = uv.reshape(-1, 2) + rng.normal(0, noise_px, (len(obj), 2))
        if np.all((uv > 0) & (uv < np.array(SIZE) - 1)):
            views.append(IN.View(f"v{k}", uv, obj))
            flanges.append(T_wc @ np.linalg.inv(X))
    return views, flanges


def test_robot_aided_intrinsics_recover_the_camera():
    """With independent corner noise both fits are about as good (the simulator's rendered
    corners are where the robot-aided one gains most, docs/calibration.md); over a few runs it is
    no worse, and always close."""
    err = lambda R: np.abs(np.r_[np.diag(R.K)[:2], R.K[:2, 2]] / np.r_[np.diag(K)[:2], K[:2, 2]] - 1)  # noqa: E731
    e_free, e_robot = [], []
    for seed in (2, 3, 4):
        views, flanges = _arm_checkerboard_views(seed=seed)
        assert len(views) >= 15
        free = IN.calibrate(views, SIZE)
        robot = IN.refine_with_flange_poses(free, views, flanges)
        IN.check(robot, views)
        assert err(robot).max() < 0.003, err(robot)
        assert abs(robot.D[0] - D[0]) < 0.01 and abs(robot.D[1] - D[1]) < 0.05  # k2 trades against k1
        assert robot.method == "robot" and robot.rms == pytest.approx(0.2 * np.sqrt(2), rel=0.2)
        assert robot.free_rms == free.rms and np.all(np.isfinite(robot.std_intrinsics[:4]))
        e_free.append(err(free))
        e_robot.append(err(robot))
    assert np.mean(e_robot) <= np.mean(e_free), (np.mean(e_robot), np.mean(e_free))


def test_a_view_with_its_corners_a_square_off_is_left_out():
    """findChessboardCorners can index a grid one square off (a free pose absorbs it; the robot's
    chain cannot): that view is left out, the rest fit as before."""
    views, flanges = _arm_checkerboard_views(seed=3)
    bad = views[5]
    views[5] = IN.View(bad.name, bad.image_points, bad.object_points + [CB.square, 0.0, 0.0])
    free = IN.calibrate(views, SIZE)
    robot = IN.refine_with_flange_poses(free, views, flanges)
    assert robot.dropped_views == [bad.name] and bad.name not in robot.names
    assert robot.rms == pytest.approx(0.2 * np.sqrt(2), rel=0.2)
    assert np.abs(np.diag(robot.K)[:2] / np.diag(K)[:2] - 1).max() < 0.003


def test_a_bumped_board_shows_in_the_robot_aided_fit():
    """The board moved by 5 mm halfway: the free-pose fit does not notice, the chain cannot fit
    both halves (the routine then keeps calibrateCamera's result)."""
    views, flanges = _arm_checkerboard_views(moved_after=10)
    free = IN.calibrate(views, SIZE)
    robot = IN.refine_with_flange_poses(free, views, flanges, max_dropped=0.0)
    assert robot.rms > max(1.5 * free.rms, free.rms + 0.05), (robot.rms, free.rms)
    with pytest.raises(CalibrationError, match="flange pose"):
        IN.refine_with_flange_poses(free, views, flanges[:-1])
