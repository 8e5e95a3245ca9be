"""The calibration health check's core (health.py) on synthetic board views: residuals equal the
mount's true change; the verdict separates today's calibration from 0.5 degree or 2 mm, and a
changed lens from a moved camera."""
import math

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ur5e_calibration import boards as B
from ur5e_calibration.health import CheckView, Thresholds, check, residual
from ur5e_calibration.viewpoints import look_at

K = np.array([[600.0, 0, 320.0], [0, 600.0, 240.0], [0, 0, 1]])
D = np.zeros(5)


def T(xyz=(0, 0, 0), rpy_deg=(0, 0, 0)):
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("xyz", rpy_deg, degrees=True).as_matrix()
    out[:3, 3] = xyz
    return out


MOUNT = T((0.0, -0.073, 0.102), (0.8, -1.1, -89.5))      # flange -> camera, as calibrated
BOARD = T((0.45, -0.35, 0.02), (180.0, 0.0, 30.0))       # the board in the base, as calibrated


def board_points():
    ch = B.load()["_charuco"]
    return np.asarray(ch.board().getChessboardCorners(), float)


def views(true_mount, K_true=K, D_true=D, n=3, noise_px=0.1, seed=0):
    """Check views from n flange poses around one above the board: the board's corners projected
    with the TRUE mount and lens, measured (solvePnP) with the calibrated K, D."""
    rng = np.random.default_rng(seed)
    P = board_points()
    centre = (BOARD @ np.r_[P.mean(0), 1.0])[:3]
    out = []
    for i in range(n):
        cam = centre + np.array([0.05 * math.cos(2.1 * i), 0.05 * math.sin(2.1 * i), 0.30])
        T_base_cam = look_at(cam, centre, np.array([1.0, 0.0, 0.0]), roll=0.3 * (i - 1))
        T_base_flange = T_base_cam @ np.linalg.inv(true_mount)  # where the arm is
        T_cam_board = np.linalg.inv(T_base_flange @ true_mount) @ BOARD
        img, _ = cv2.projectPoints(P, cv2.Rodrigues(T_cam_board[:3, :3])[0], T_cam_board[:3, 3], K_true, D_true)
        img = img.reshape(-1, 2) + rng.normal(0, noise_px, (len(P), 2))
        ok, rv, tv = cv2.solvePnP(P, img, K, D)
        proj, _ = cv2.projectPoints(P, rv, tv, K, D)
        rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, 1))))
        Tm = np.eye(4)
        Tm[:3, :3], Tm[:3, 3] = cv2.Rodrigues(rv)[0], tv.reshape(3)
        out.append(CheckView(f"view_{i}", T_base_flange, Tm, rms, len(P)))
    return out


def test_todays_calibration_passes():
    r = check(views(MOUNT), MOUNT, BOARD)
    assert r.ok and r.verdict == "ok", r.reason
    assert r.translation_mm < 0.6 and r.rotation_deg < 0.12, r.reason  # 0.1 px of corner noise, 0.3 m away


@pytest.mark.parametrize("change, mm, deg", [(T((0.002, 0, 0)), 2.0, 0.0), (T((0, 0, 0), (0.5, 0, 0)), 0.0, 0.5),
                                             (T((0, 0.0015, 0.0015), (0, 0.35, 0.35)), 2.1, 0.49)])
def test_the_residuals_are_the_mounts_change_and_fail_the_check(change, mm, deg):
    moved = MOUNT @ change  # the camera turned or shifted on its mount
    r = check(views(moved), MOUNT, BOARD)
    assert not r.ok and r.verdict == "handeye", r.reason
    assert r.translation_mm == pytest.approx(mm, abs=0.5) and r.rotation_deg == pytest.approx(deg, abs=0.1), r.reason
    # the mount the board implies is the moved one
    np.testing.assert_allclose(r.T_flange_cam_seen[:3, 3], moved[:3, 3], atol=5e-4)


def test_a_changed_lens_is_told_from_a_moved_camera():
    r = check(views(MOUNT, D_true=np.array([-0.25, 0.08, 0, 0, 0])), MOUNT, BOARD, Thresholds(max_reproj_px=0.5))
    assert not r.ok and r.verdict == "intrinsics", r.reason
    assert "lens" in r.reason


def test_too_few_views_with_the_board_say_nothing():
    vs = views(MOUNT)
    for v in vs[1:]:
        v.T_cam_board = None
    r = check(vs, MOUNT, BOARD)
    assert not r.ok and r.verdict == "no_board" and "found in 1 view" in r.reason


def test_one_views_residual_is_exact_without_noise():
    moved = MOUNT @ T((0.001, -0.002, 0.0005), (0.2, -0.1, 0.3))
    v = views(moved, noise_px=0.0, n=1)[0]
    mm, deg = residual(v, MOUNT, BOARD)
    E = np.linalg.inv(MOUNT) @ moved
    assert mm == pytest.approx(np.linalg.norm(E[:3, 3]) * 1000, abs=0.05)
    assert deg == pytest.approx(math.degrees(np.linalg.norm(Rotation.from_matrix(E[:3, :3]).as_rotvec())), abs=0.01)


@pytest.mark.parametrize("kw", [dict(max_mm=0), dict(max_deg=-1), dict(max_reproj_px=math.nan), dict(min_views=0)])
def test_bad_thresholds_are_refused(kw):
    with pytest.raises(ValueError):
        Thresholds(**kw)
