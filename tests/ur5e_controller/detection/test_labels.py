"""Label geometry: projection, normalization, border clipping, occlusion."""
import numpy as np
import pytest

from ur5e_controller.detection.labels import fold_radius, lip_label, project, read_yolo, rim_points, write_yolo

K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
D0 = np.zeros(5)


def test_a_lip_straight_below_projects_to_a_centred_square_box():
    lab = lip_label(np.array([0.0, 0.0, 0.5]), np.array([0, 0, -1.0]), 0.01, K, D0, 640, 480)
    assert lab.center == pytest.approx((319.5, 239.5))
    x0, y0, x1, y1 = lab.box
    assert (x1 - x0) == pytest.approx(2 * 500 * 0.01 / 0.5, rel=1e-3)  # 20 px across
    assert (x0 + x1) / 2 - 0.5 == pytest.approx(319.5, abs=1e-6)        # box centre = lip centre
    assert not lab.truncated and lab.visible == 1.0


def test_yolo_lines_are_normalized_and_read_back(tmp_path):
    lab = lip_label(np.array([0.05, -0.03, 0.4]), np.array([0, 0, -1.0]), 0.01, K, D0, 640, 480)
    line = lab.yolo(640, 480).split()
    assert line[0] == "0" and all(0.0 <= float(v) <= 1.0 for v in line[1:])
    f = tmp_path / "a.txt"
    write_yolo(str(f), [lab], 640, 480)
    np.testing.assert_allclose(read_yolo(str(f), 640, 480)[0], lab.box, atol=1e-3)


def test_the_border_clips_the_box_and_drops_lips_whose_centre_is_outside():
    # centre 3 px inside the right border: the box is clipped at the border
    z = 0.5
    x = (639.5 - 3 - 319.5) * z / 500
    lab = lip_label(np.array([x, 0.0, z]), np.array([0, 0, -1.0]), 0.01, K, D0, 640, 480, min_visible=0.3)
    assert lab.truncated and lab.box[2] == pytest.approx(640.0)
    assert 0.3 <= lab.visible < 0.7
    # centre just outside: no label
    x = (639.5 + 2 - 319.5) * z / 500
    assert lip_label(np.array([x, 0.0, z]), np.array([0, 0, -1.0]), 0.01, K, D0, 640, 480, min_visible=0.0) is None
    # behind the camera
    assert lip_label(np.array([0.0, 0.0, -0.3]), np.array([0, 0, -1.0]), 0.01, K, D0, 640, 480) is None


def test_occlusion_drops_hidden_lips():
    c, ax = np.array([0.0, 0.0, 0.5]), np.array([0, 0, -1.0])
    occ = np.zeros(49, bool)
    occ[:30] = True  # most of the rim hidden
    assert lip_label(c, ax, 0.01, K, D0, 640, 480, occ) is None
    occ = np.zeros(49, bool)
    occ[-1] = True   # the centre hidden
    assert lip_label(c, ax, 0.01, K, D0, 640, 480, occ) is None
    occ = np.zeros(49, bool)
    occ[:10] = True  # a little of the rim hidden: still labelled
    assert lip_label(c, ax, 0.01, K, D0, 640, 480, occ).visible == pytest.approx(1 - 10 / 48)


def test_distortion_moves_the_label_as_it_moves_the_image():
    D = np.array([-0.2, 0.03, 0, 0, 0])
    c = np.array([0.2, 0.15, 0.5])
    a, b = lip_label(c, [0, 0, -1.0], 0.01, K, D0, 640, 480), lip_label(c, [0, 0, -1.0], 0.01, K, D, 640, 480)
    assert np.linalg.norm(np.subtract(a.center, b.center)) > 5.0  # barrel: towards the centre
    np.testing.assert_allclose(b.center, project(c[None], K, D)[0])


def test_a_lip_past_the_lens_fold_gets_no_label_although_projectpoints_puts_it_in_the_image():
    # a data set lens with strong barrel distortion: r (1 + k1 r^2 + k2 r^4) peaks and folds back
    D = np.array([-0.148, -0.036, 0.0, 0.0, 0.0])
    rf = fold_radius(D)
    r = np.array([rf - 1e-3, rf + 1e-3])
    rd = r * (1 + D[0] * r ** 2 + D[1] * r ** 4)
    assert 1.0 < rf < 1.5 and rd[1] < rd[0]                      # it is where the model stops growing
    far = np.array([1.8 * 0.5, 0.0, 0.5])                          # 61 degrees off the axis
    uv = project(far[None], K, D)[0]
    assert 0 <= uv[0] < 640 and 0 <= uv[1] < 480                 # cv2 folds it into the image ...
    assert lip_label(far, [0, 0, -1.0], 0.01, K, D, 640, 480) is None   # ... but nothing sees it
    assert lip_label(np.array([0.25, 0.0, 0.5]), [0, 0, -1.0], 0.01, K, D, 640, 480) is not None
    # a lens that grows everywhere (no distortion; the station's true camera) has no fold
    assert fold_radius(D0) == np.inf and fold_radius([-0.15, 0.06, 0.0006, -0.0004, 0.0]) == np.inf


def test_a_tilted_lip_is_an_ellipse():
    ax = np.array([0.0, np.sin(0.5), -np.cos(0.5)])
    lab = lip_label(np.array([0.0, 0.0, 0.5]), ax, 0.01, K, D0, 640, 480)
    x0, y0, x1, y1 = lab.box
    assert (y1 - y0) < 0.95 * (x1 - x0)
    r = rim_points([0, 0, 0], ax, 0.01)
    np.testing.assert_allclose(r @ ax, 0.0, atol=1e-12)
