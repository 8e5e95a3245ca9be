"""Training augmentation keeps labels on the lips they label."""
import numpy as np
import pytest

from ur5e_controller.detection.train import _augment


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
