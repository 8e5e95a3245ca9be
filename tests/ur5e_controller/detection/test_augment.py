"""Training augmentation keeps labels on the lips they label."""
import numpy as np
import pytest

import math

from ur5e_controller.detection.train import FOCAL_OVER_WIDTH, _augment, _homography, _warp_points


def _scene(h=120, w=160, centres=((40.0, 30.0), (100.25, 70.75), (80.0, 60.0))):
    """Bright discs (radius 4 px) at sub-pixel centres on a mid-grey background (pixel i at i)."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.full((h, w, 3), 90.0)
    for cx, cy in centres:
        img[np.hypot(xx - cx, yy - cy) <= 4.0] = (230.0, 60.0, 40.0)
    c = np.array(centres, float)
    boxes = np.concatenate([c - 4.0 + 0.5, c + 4.0 + 0.5], 1)  # edge coords: pixel i spans [i, i + 1]
    return img.astype(np.uint8), boxes, c


def _disc_centre(img, c, r=9):
    """Centroid of the bright (non-background) pixels near c."""
    h, w = img.shape[:2]
    x0, x1 = int(max(0, c[0] - r)), int(min(w, c[0] + r + 1))
    y0, y1 = int(max(0, c[1] - r)), int(min(h, c[1] + r + 1))
    patch = np.abs(img[y0:y1, x0:x1] - img[0, 0]).sum(2)
    patch = np.where(patch > 0.5 * patch.max(), patch, 0.0)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    return np.array([(xx * patch).sum(), (yy * patch).sum()]) / patch.sum()


@pytest.mark.parametrize("seed", range(12))
def test_centres_and_boxes_follow_the_pixels(seed):
    img, boxes, centres = _scene()
    out, b, c, ign = _augment(np.random.default_rng(seed), img, boxes, centres, np.zeros((0, 4)))
    assert out.shape == img.shape and 0.0 <= out.min() and out.max() <= 1.0
    assert len(b) == len(c) and len(c) + len(ign) >= 1
    for bi, ci in zip(b, c):
        if min(ci[0], ci[1]) < 8 or ci[0] > img.shape[1] - 9 or ci[1] > img.shape[0] - 9:
            continue  # cut by the border: its centroid is not its centre
        found = _disc_centre(out, ci)
        assert np.hypot(*(found - ci)) < 0.35, f"label at {ci}, disc at {found}"
        box_centre = (bi[:2] + bi[2:]) / 2 - 0.5
        assert np.hypot(*(box_centre - ci)) < 0.35, f"box {bi} not centred on {ci}"
        assert 6.0 < bi[2] - bi[0] < 11.0, f"box width {bi[2] - bi[0]}"


def test_a_lip_pushed_out_of_the_image_becomes_ignored_not_lost():
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(200):
        img, boxes, centres = _scene(centres=((2.0, 2.0),))
        _, b, c, ign = _augment(rng, img, boxes, centres, np.zeros((0, 4)))
        assert len(c) + len(ign) == 1
        moved += len(ign)
    assert moved > 0, "a lip at the corner never left the image in 200 augmentations"


def test_the_view_change_tilts_the_camera_up_to_15_degrees_and_keeps_the_centre_in_view():
    """The homography is a turn of the camera about its centre (K R K^-1: its last row is
    sin(tilt) / f in the turn's direction) then a zoom/roll/shift: tilts up to 15 degrees, most
    of them large, none beyond; the image centre stays within the shift's 6 %."""
    h, w = 240, 320
    f = FOCAL_OVER_WIDTH * w
    tilts = []
    for seed in range(300):
        H = _homography(np.random.default_rng(seed), h, w)
        # with the zoom s and roll, the last row's norm is sin(tilt) / (f cos(tilt) s ...) ~ tan(tilt) / (f s)
        tilts.append(math.degrees(math.atan(np.linalg.norm(H[2, :2]) * f)))
        c = _warp_points(H, np.array([[(w - 1) / 2.0, (h - 1) / 2.0]]))[0]
        assert abs(c[0] - (w - 1) / 2.0) <= 0.061 * w + 1e-6 and abs(c[1] - (h - 1) / 2.0) <= 0.061 * h + 1e-6
    tilts = np.array(tilts)
    assert tilts.max() <= 15.0 * 1.25, "beyond 15 degrees (allowing for the zoom)"
    assert np.mean(tilts > 8.0) > 0.25 and np.mean(tilts < 0.01) > 0.2, "tilted and untilted views both"
